//! The depth test and write of one triangle (or a sphere's per-pixel code) on the machine.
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

use ppsl_compiler::arch::isa::{Addr, Alu, Dst, Program, SrcB, tt};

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

/// Emits the depth test and write of a code held in memory bits `code` (least significant
/// first, at most [`DEPTH_BITS`]): a sphere's, computed per pixel. The same borrow chain,
/// its `B` operand the code's bits.
pub fn test_and_write_bits(p: &mut Program, code: &[Addr], layout: &FrameLayout) {
    let start = layout.depth_start;
    let width = u32::from(layout.depth_bits);
    for i in 0..width {
        let b = code
            .get(i as usize)
            .map_or(SrcB::Const(false), |&a| SrcB::Mem(a));
        let g = if i == 0 { tt::ANDN } else { tt::NO_BORROW };
        p.alu(Alu::new(tt::ZERO, g, Dst::None, start + i as Addr, b));
    }
    p.alu(Alu::new(tt::C, tt::C, Dst::Enable, 0, SrcB::Const(false)));
    for (i, &a) in code.iter().enumerate() {
        p.alu(Alu::new(
            tt::A,
            tt::C,
            Dst::Mem(start + i as Addr),
            a,
            SrcB::Const(false),
        ));
    }
    let n = code.len() as u32;
    emit::const_to_field(p, start + n as Addr, width - n, 0, false);
}
