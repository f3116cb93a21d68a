//! Code generation backends: `pxpl` (bit-serial microcode for the modeled Pixel-Planes 5).
pub mod pxpl;
