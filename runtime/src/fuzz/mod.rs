//! Differential testing with random programs: the generator of random, well-ranged shader
//! source ([`generator`]), the shrinker that reduces a failing one to a few lines ([`shrink`]),
//! and the campaign that runs programs through every oracle and judges them
//! ([`campaign`]). `ppsl fuzz` and the differential test suite both run it.

pub mod campaign;
pub mod generator;
pub mod shrink;

pub use campaign::{Config, Failure, Outcome, Summary, campaign, run, run_files};
pub use generator::{Program, SurfaceText, generate};
