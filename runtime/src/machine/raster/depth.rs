//! The depth test and write of one triangle on the machine.
//!
//! The shared setup's depth plane `Z = a·px + b·py + c` (code units · 2^8) lies in
//! `[0, 2^32)` over the closed triangle (`crate::raster::setup`), so at every covered pixel
//! the QEE's 32 low bits of `Z` are `Z` itself and its bits 8..32 are the code, already in
//! range: no clamp. The z-buffer field is one bit wider than a code: the background's all
//! ones (`2^25 − 1`) is above every code, as the CPU's `u32::MAX` is, so a surface at the
//! far plane (code `2^24 − 1`) still beats the background.
//!
//! Per triangle, under the coverage in `E`: stream `Z`, its 8 fraction bits passing by, the
//! code through the borrow chain `stored − code − 1` (`E &=` its carry: strictly nearer wins,
//! so the first drawn keeps ties), then stream `Z` again and write the code (and a 0 in the
//! top bit) under the narrowed enable. Reloading costs `6 + 32` clocks; keeping the code in
//! scratch instead would cost 25 reserved bits of every pixel and 25 more clocks.

use ppsl_compiler::arch::isa::Program;

use super::FrameLayout;
use super::emit;
use crate::raster::setup::{DEPTH_BITS, DEPTH_FRACTION_BITS, DEPTH_PLANE_BITS, Linear};

/// Emits the depth test and write of the plane `z` (absolute pixel indices).
pub fn test_and_write(p: &mut Program, z: &Linear<i128>, layout: &FrameLayout) {
    let start = layout.depth_start;
    let width = u32::from(layout.depth_bits);
    emit::load_linear(p, z.a, z.b, z.c, DEPTH_PLANE_BITS);
    emit::skip(p, DEPTH_FRACTION_BITS);
    emit::less_than_field_to_enable(p, start, width, DEPTH_BITS);
    emit::load_linear(p, z.a, z.b, z.c, DEPTH_PLANE_BITS);
    emit::skip(p, DEPTH_FRACTION_BITS);
    emit::stream_to_field(p, start, DEPTH_BITS);
    emit::const_to_field(p, start + DEPTH_BITS as u16, width - DEPTH_BITS, 0, false);
}
