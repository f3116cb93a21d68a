//! Benchmark code, out of the runtime's core modules: the simulator against the yardstick
//! loop ([`sim`], `ppsl bench sim`; with the compile-at-defaults helpers the benches share)
//! and the paper's timing table beside the compiled shaders ([`paper`], `ppsl bench paper`).

pub mod paper;
pub mod sim;
