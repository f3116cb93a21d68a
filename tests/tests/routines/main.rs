//! The bit-serial routine library run on the simulator against exact integer arithmetic.

mod costs;
mod exhaustive;
mod harness;
mod masks;
mod random;
