//! Benchmark code, out of the runtime's core modules: the simulator against the yardstick
//! loop ([`sim`], `ppsl bench sim`; with the compile-at-defaults helpers the benches share),
//! the paper's timing table beside the compiled shaders ([`paper`], `ppsl bench paper`; its
//! geometry rows from the machine's geometry pass, [`geometry`]), the
//! JIT against hand-written Rust and the interpreter ([`jit`], `ppsl bench jit`) and the
//! machine compiler's speed ([`compile`], `ppsl bench compile`); the design-space sweep of
//! the library over other machines ([`sweep`], `ppsl bench sweep`); whole frames on the
//! modeled machine, modeled and wall time ([`frame`], `ppsl bench frame`).

pub mod compile;
pub mod frame;
pub mod geometry;
pub mod jit;
pub mod paper;
pub mod sim;
pub mod sweep;
