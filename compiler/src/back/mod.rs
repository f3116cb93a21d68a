//! Backends: `jit` compiles a surface to native code through Cranelift (f32, SIMD across
//! pixels), the fast floating-point reference; `pxpl` compiles it to bit-serial microcode
//! for the modeled Pixel-Planes 5.

pub mod jit;
pub mod pxpl;
