//! Benchmark code, out of the compiler's core modules: the Phong fixture and its Rust
//! reference ([`phong`]), and timing the JIT on it ([`jit`]).

pub mod jit;
pub mod phong;

pub use jit::{
    COMPILE_RUNS, CompileTimes, FixtureAgreement, PhongBench, agreement_with_fixture, bench_phong,
    bench_phong_surface, cold_compile_ms, phong_gbuffer, phong_uniforms, pixels_per_second,
};
pub use phong::{PhongUniforms, phong_native, phong_surface};
