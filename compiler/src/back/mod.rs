//! Backends: `jit` compiles a surface to native code through Cranelift (f32, SIMD across
//! pixels), the fast floating-point reference.

pub mod jit;
