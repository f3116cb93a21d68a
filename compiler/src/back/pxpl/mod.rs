//! The Pixel-Planes microcode backend: `routines` is the bit-serial arithmetic library that the
//! IR lowering composes.
pub mod routines;
