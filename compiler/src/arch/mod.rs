//! The target description of the modeled Pixel-Planes 5: machine parameters, the
//! micro-instruction set, its text form and its costs. Shared by the compiler and the runtime.

pub mod asm;
pub mod isa;
pub mod machine;

pub use machine::{Machine, MachineError, MachineOverrides};
