//! The modeled Pixel-Planes 5 renderer: the fast bit-plane [`Simulator`] of one region (with
//! its QEE, backing store and cycle count), running one program on many regions in parallel,
//! the naive reference model the tests compare it with, a compiled shading pass over a
//! region's G-buffer ([`pass`]). Its benchmarks are in [`crate::bench`].

pub mod naive;
pub mod pass;
pub mod qee;
pub mod raster;
mod sim;

pub use naive::NaiveSimulator;
pub use sim::{CHUNK_WORDS, DecodedProgram, SimError, Simulator, Vector};
