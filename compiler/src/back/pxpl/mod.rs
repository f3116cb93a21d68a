//! The microcode backend for the modeled Pixel-Planes 5.

#[cfg(test)]
pub mod fixtures;

pub mod alloc;
pub mod check;
pub mod vprog;
