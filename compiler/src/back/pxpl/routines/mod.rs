//! The bit-serial arithmetic routine library of the microcode backend: the layer the IR
//! lowering composes. Each routine appends micro-instructions to a [`Program`] that compute an
//! exact integer function of bit fields ([`Loc`]) in every PE's memory, in every enabled PE.
//!
//! Conventions shared by every routine (each routine's doc states its function on the raw
//! two's-complement integers; fixed point is the caller's business, through explicit shifts):
//!
//! * **Extension.** Reading a field beyond its width gives its sign (signed) or 0 (unsigned);
//!   a width-0 field is the value 0. No routine reads memory outside its operand fields.
//! * **Wrapping.** A result is written modulo 2^width of its destination (read back as the
//!   destination's signedness says). The caller guarantees that values fit where it matters;
//!   only `div` documents a different overflow behaviour (saturation).
//! * **Masking.** Every write to a destination is gated by the enable register: disabled PEs
//!   keep every destination bit and every other field. Scratch bits (from the [`Scratch`]
//!   provider, released before the routine returns) may change in any PE. The enable register
//!   is the same after a routine as before (except the enable-management routines). The carry
//!   register is undefined after every routine, in every PE.
//! * **Aliasing.** A destination may overlap its sources; streaming routines then stage the
//!   result in scratch when (and only when) the order of bit reads requires it.
//! * **Clocks.** Every routine returns the clocks it appended (a deterministic function of its
//!   arguments and the machine); `cost` has closed forms for most, and [`Emitter::measure`]
//!   counts any routine without keeping its code. The emitter comments each top-level call in
//!   the program (`; mul s16@m0 × u8@m16 >> 8 → s16@m40`).

mod arith;
mod bits;
pub mod cost;
mod divsqrt;
mod enable;
mod mul;
mod stream;

use std::fmt;

pub use arith::{Cmp, Logic};
pub use enable::Saved;
pub use mul::csd_digits;

use crate::target::Machine;
use crate::target::isa::{Addr, Alu, Program};

/// A field in PE memory: bits `start..start + width`, least significant first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Loc {
    pub start: Addr,
    /// 0 means the value 0 (nothing is read or written).
    pub width: u16,
    pub signed: bool,
}

impl Loc {
    pub fn new(start: Addr, width: u16, signed: bool) -> Loc {
        Loc {
            start,
            width,
            signed,
        }
    }

    pub fn signed(start: Addr, width: u16) -> Loc {
        Loc::new(start, width, true)
    }

    pub fn unsigned(start: Addr, width: u16) -> Loc {
        Loc::new(start, width, false)
    }

    /// One past the last bit.
    pub fn end(&self) -> u32 {
        u32::from(self.start) + u32::from(self.width)
    }

    /// Bit `i` (`i < width`).
    pub fn bit(&self, i: u16) -> Addr {
        debug_assert!(i < self.width);
        self.start + i
    }

    /// Whether the two fields share a bit.
    pub fn overlaps(&self, other: &Loc) -> bool {
        self.width > 0
            && other.width > 0
            && u32::from(self.start) < other.end()
            && u32::from(other.start) < self.end()
    }

    /// The same bits read with the other signedness.
    pub fn with_signed(self, signed: bool) -> Loc {
        Loc { signed, ..self }
    }

    /// The smallest and largest value the field can hold.
    pub fn range(&self) -> (i128, i128) {
        let w = u32::from(self.width);
        match (self.width, self.signed) {
            (0, _) => (0, 0),
            (_, true) => (-(1i128 << (w - 1)), (1i128 << (w - 1)) - 1),
            (_, false) => (0, (1i128 << w) - 1),
        }
    }

    /// The source of every bit above the field.
    fn ext_bit(&self) -> bits::Bit {
        if self.signed && self.width > 0 {
            bits::Bit::Mem(self.start + self.width - 1)
        } else {
            bits::ZERO
        }
    }
}

impl fmt::Display for Loc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = if self.signed { 's' } else { 'u' };
        write!(f, "{s}{}@m{}", self.width, self.start)
    }
}

/// An operand of the streaming routines: a field scaled by a power of two, or a constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Operand {
    /// `floor(loc · 2^shift)` (a negative shift drops low bits, rounding toward −∞).
    Field { loc: Loc, shift: i32 },
    /// A constant, sent as instruction bits.
    Const(i128),
}

impl Operand {
    /// `loc · 2^shift` (or `floor(loc / 2^−shift)`).
    pub fn shifted(loc: Loc, shift: i32) -> Operand {
        Operand::Field { loc, shift }
    }

    /// The smallest and largest value.
    pub fn range(&self) -> (i128, i128) {
        match *self {
            Operand::Field { loc, shift } => {
                let (lo, hi) = loc.range();
                if shift >= 0 {
                    (lo << shift, hi << shift)
                } else {
                    (lo >> -shift, hi >> -shift)
                }
            }
            Operand::Const(k) => (k, k),
        }
    }
}

impl From<Loc> for Operand {
    fn from(loc: Loc) -> Operand {
        Operand::Field { loc, shift: 0 }
    }
}

impl fmt::Display for Operand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Operand::Field { loc, shift: 0 } => write!(f, "{loc}"),
            Operand::Field { loc, shift } if shift > 0 => write!(f, "{loc}<<{shift}"),
            Operand::Field { loc, shift } => write!(f, "{loc}>>{}", -shift),
            Operand::Const(k) => write!(f, "#{k}"),
        }
    }
}

/// The caller's supply of temporary bits. Routines release everything they take before they
/// return (except [`Emitter::push_enable`]'s saved bit, released by `pop_enable`).
///
/// `scratch` must succeed: the lowering learns a routine's need beforehand with
/// [`Emitter::measure`] and makes room (spilling if it must).
pub trait Scratch {
    /// A field of `width` free bits (its signedness is the routine's business).
    fn scratch(&mut self, width: u16) -> Loc;
    /// Returns a field obtained from `scratch`.
    fn release(&mut self, loc: Loc);
}

/// A first-fit allocator over one memory range, for tests and simple callers; it records the
/// most bits live at once.
#[derive(Debug, Clone)]
pub struct BumpScratch {
    start: Addr,
    end: u32,
    live: Vec<(Addr, u16)>,
    peak: u32,
}

impl BumpScratch {
    /// Allocates from bits `start..end`.
    pub fn new(start: Addr, end: u32) -> Self {
        BumpScratch {
            start,
            end,
            live: Vec::new(),
            peak: 0,
        }
    }

    /// The most bits that were live at once.
    pub fn peak(&self) -> u32 {
        self.peak
    }

    /// Bits live now.
    pub fn live_bits(&self) -> u32 {
        self.live.iter().map(|&(_, w)| u32::from(w)).sum()
    }
}

impl Scratch for BumpScratch {
    fn scratch(&mut self, width: u16) -> Loc {
        self.live.sort_unstable();
        let mut at = u32::from(self.start);
        for &(s, w) in &self.live {
            if at + u32::from(width) <= u32::from(s) {
                break;
            }
            at = at.max(u32::from(s) + u32::from(w));
        }
        assert!(
            at + u32::from(width) <= self.end,
            "scratch exhausted: {width} bits wanted, range m{}..m{}",
            self.start,
            self.end
        );
        let start = at as Addr;
        self.live.push((start, width));
        self.peak = self.peak.max(self.live_bits());
        Loc::unsigned(start, width)
    }

    fn release(&mut self, loc: Loc) {
        if let Some(i) = self
            .live
            .iter()
            .position(|&(s, w)| s == loc.start && w == loc.width)
        {
            self.live.swap_remove(i);
        }
    }
}

/// A scratch provider that never runs out, for measuring ([`Emitter::measure`]).
struct MeasureScratch {
    inner: BumpScratch,
}

impl Scratch for MeasureScratch {
    fn scratch(&mut self, width: u16) -> Loc {
        self.inner.scratch(width)
    }
    fn release(&mut self, loc: Loc) {
        self.inner.release(loc);
    }
}

/// What [`Emitter::measure`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Measure {
    pub clocks: u64,
    /// Most scratch bits live at once.
    pub scratch_bits: u32,
}

/// Appends routines to a program.
pub struct Emitter<'a> {
    program: &'a mut Program,
    machine: &'a Machine,
    scratch: &'a mut dyn Scratch,
    depth: u32,
}

/// Where a routine started (for its clock count).
struct Mark(usize);

impl<'a> Emitter<'a> {
    pub fn new(
        program: &'a mut Program,
        machine: &'a Machine,
        scratch: &'a mut dyn Scratch,
    ) -> Self {
        Emitter {
            program,
            machine,
            scratch,
            depth: 0,
        }
    }

    /// The program being appended to.
    pub fn program(&self) -> &Program {
        self.program
    }

    pub fn machine(&self) -> &Machine {
        self.machine
    }

    /// Runs `f` on an emitter over a throwaway program with scratch placed after the
    /// machine's memory (so it overlaps no operand, as real scratch would not) and reports
    /// its clocks and scratch need.
    pub fn measure(machine: &Machine, f: impl FnOnce(&mut Emitter)) -> Measure {
        let mut p = Program::new();
        let mut s = MeasureScratch {
            inner: BumpScratch::new(
                machine.memory_bits.min(u32::from(Addr::MAX)) as Addr,
                u32::from(Addr::MAX),
            ),
        };
        let mut e = Emitter::new(&mut p, machine, &mut s);
        e.depth = 1;
        f(&mut e);
        Measure {
            clocks: machine.program_clocks(&p),
            scratch_bits: s.inner.peak(),
        }
    }

    /// Starts a routine: a comment if it is a top-level call.
    fn begin(&mut self, text: impl FnOnce() -> String) -> Mark {
        if self.depth == 0 {
            self.program.comment(text());
        }
        self.depth += 1;
        Mark(self.program.instrs.len())
    }

    /// Ends a routine; its clocks.
    fn end(&mut self, m: Mark) -> u64 {
        self.depth -= 1;
        self.program.instrs[m.0..]
            .iter()
            .map(|i| self.machine.instr_clocks(i))
            .sum()
    }

    fn push(&mut self, alu: Alu) {
        self.program.alu(alu);
    }

    fn push_all(&mut self, alus: &[Alu]) {
        for a in alus {
            self.program.alu(*a);
        }
    }

    fn take(&mut self, width: u16, signed: bool) -> Loc {
        let loc = self.scratch.scratch(width);
        debug_assert_eq!(loc.width, width);
        loc.with_signed(signed)
    }

    fn give(&mut self, loc: Loc) {
        self.scratch.release(loc.with_signed(false));
    }
}

/// Bits needed to hold every integer in `lo..=hi` (two's complement when `lo < 0`).
pub(crate) fn width_for(lo: i128, hi: i128) -> usize {
    let len = |v: i128| (128 - (v as u128).leading_zeros()) as usize;
    if lo >= 0 {
        len(hi)
    } else {
        1 + len(!lo).max(len(hi.max(0)))
    }
}

/// The address map of a destination with its low `drop` result bits discarded.
pub(crate) fn dst_map(dst: Loc, drop: usize) -> Vec<Option<Addr>> {
    let mut out = vec![None; drop];
    out.extend((0..dst.width).map(|i| Some(dst.start + i)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widths() {
        assert_eq!(width_for(0, 0), 0);
        assert_eq!(width_for(0, 255), 8);
        assert_eq!(width_for(-128, 127), 8);
        assert_eq!(width_for(-129, 0), 9);
        assert_eq!(width_for(-1, 128), 9);
        assert_eq!(width_for(-1, 0), 1);
    }

    #[test]
    fn bump_scratch_reuses_gaps() {
        let mut s = BumpScratch::new(100, 120);
        let a = s.scratch(4);
        let b = s.scratch(4);
        assert_eq!((a.start, b.start), (100, 104));
        s.release(a);
        assert_eq!(s.scratch(3).start, 100);
        assert_eq!(s.scratch(2).start, 108);
        assert_eq!(s.peak(), 9);
    }
}
