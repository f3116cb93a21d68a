//! The bit-serial stream engine: one pass over bit positions, least significant first, of a
//! logical operation `r = f(x, y, c)`, `c' = g(x, y, c)` on two operands given as [`Bits`].
//! Every routine is one or more such passes.
//!
//! The engine turns logical steps into ALU instructions and saves what it can:
//!
//! * **operand binding**: the ALU reads operand A from memory and B from memory or a
//!   constant, so each step binds x and y to A/B (or folds a constant into the tables);
//! * **known carries**: the carry state is tracked symbolically ([`Carry`]); while it is a
//!   known constant it is folded into the tables (no `clc`/`sec`), and a step that would only
//!   recompute a known carry is dropped — so leading zero bits of shifted operands cost nothing
//!   below the first output bit;
//! * **the extension tail**: from the position where both operands have reached their
//!   extension, every further result bit is the same (true of every table the routines use:
//!   add, subtract, conditional negate, select, logic). The step at that position puts the
//!   next result bit in the carry and higher outputs copy the carry, so the tail never
//!   re-reads memory (no aliasing problem for in-place updates) and costs one clock per bit;
//! * **reductions** (compares): only the value "at infinity" is wanted; it is computed at the
//!   last position that reads a new memory bit, as a truth table found by simulating the
//!   constant tail symbolically.

use std::collections::HashSet;

use super::bits::{Bit, Bits};
use crate::target::isa::{Addr, Alu, Dst, SrcB, tt};

/// What the engine knows about the carry register before a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Carry {
    /// A known constant (not necessarily in the register: tables are specialized instead).
    Known(bool),
    /// The register holds the value.
    Unknown,
    /// Logically equal to a memory bit that has not been loaded yet.
    Equals(Addr),
}

/// The carry-keeping table `g = C`.
pub(crate) const KEEP: u8 = tt::C;

/// Builds a truth table (bit `4x + 2y + c`) from a function.
pub(crate) fn table(f: impl Fn(bool, bool, bool) -> bool) -> u8 {
    (0..8u8).fold(0, |t, i| {
        if f(i & 4 != 0, i & 2 != 0, i & 1 != 0) {
            t | 1 << i
        } else {
            t
        }
    })
}

#[derive(Debug, Clone, Copy)]
enum In {
    A,
    B,
    C,
    K(bool),
}

/// The physical table of a logical one whose inputs x, y, c are bound to `x`, `y`, `c`.
fn remap(t: u8, x: In, y: In, c: In) -> u8 {
    table(|a, b, cc| {
        let v = |i: In| match i {
            In::A => a,
            In::B => b,
            In::C => cc,
            In::K(k) => k,
        };
        tt::eval(t, v(x), v(y), v(c))
    })
}

fn depends_on(t: u8, bit: u8) -> bool {
    (0..8u8)
        .filter(|i| i & bit == 0)
        .any(|i| (t >> i) & 1 != (t >> (i | bit)) & 1)
}

#[derive(Default)]
struct Slots {
    a: Option<Addr>,
    b: Option<Addr>,
}

impl Slots {
    fn bind(&mut self, m: Addr) -> Option<In> {
        if self.a == Some(m) {
            Some(In::A)
        } else if self.b == Some(m) {
            Some(In::B)
        } else if self.a.is_none() {
            self.a = Some(m);
            Some(In::A)
        } else if self.b.is_none() {
            self.b = Some(m);
            Some(In::B)
        } else {
            None
        }
    }
}

/// Accumulates instructions and the carry state.
pub(crate) struct Builder {
    pub alus: Vec<Alu>,
    pub carry: Carry,
}

impl Builder {
    pub fn new(carry: Carry) -> Builder {
        Builder {
            alus: Vec::new(),
            carry,
        }
    }

    pub fn push(&mut self, alu: Alu) {
        self.alus.push(alu);
    }

    /// One logical step; dropped when it would change nothing.
    pub fn step(&mut self, f: u8, g: u8, x: Bit, y: Bit, d: Dst, unmasked: bool) {
        let mut s = Slots::default();
        let bind = |bit: Bit, s: &mut Slots| match bit {
            Bit::Const(k) => In::K(k),
            Bit::Mem(m) => s.bind(m).expect("two operands fit the A and B slots"),
        };
        let xb = bind(x, &mut s);
        let yb = bind(y, &mut s);
        let mut ldc = None;
        let cb = match self.carry {
            Carry::Known(k) => In::K(k),
            Carry::Unknown => In::C,
            Carry::Equals(m) => s.bind(m).unwrap_or_else(|| {
                ldc = Some(m);
                In::C
            }),
        };
        let mut fp = remap(f, xb, yb, cb);
        let gp = remap(g, xb, yb, cb);
        let a = s.a.unwrap_or(0);
        let mut b = s.b.map_or(SrcB::Const(false), SrcB::Mem);
        let mut d = d;
        if let Dst::Mem(m) = d
            && ((s.a == Some(m) && fp == tt::A) || (s.b == Some(m) && fp == tt::B))
        {
            d = Dst::None;
        }
        let after = match gp {
            0x00 => Carry::Known(false),
            0xff => Carry::Known(true),
            KEEP => self.carry,
            _ => Carry::Unknown,
        };
        if d == Dst::None && (matches!(after, Carry::Known(_)) || gp == KEEP) {
            self.carry = after;
            return;
        }
        if d == Dst::None {
            fp = tt::ZERO;
        }
        let reads_c = depends_on(fp, 1) && d != Dst::None || depends_on(gp, 1);
        let mut after = after;
        if let Some(m) = ldc
            && reads_c
        {
            let load = Alu::new(tt::ZERO, tt::A, Dst::None, m, SrcB::Const(false));
            self.alus
                .push(if unmasked { load.unmasked() } else { load });
            if gp == KEEP {
                after = Carry::Unknown;
            }
        }
        // A constant result reads better as `mov d, #k`.
        if d != Dst::None && s.b.is_none() && (fp == 0x00 || fp == 0xff) {
            b = SrcB::Const(fp == 0xff);
            fp = tt::B;
        }
        let alu = Alu::new(fp, gp, d, a, b);
        self.alus.push(if unmasked { alu.unmasked() } else { alu });
        self.carry = after;
    }

    /// Writes the carry's value (a constant when it is known) to `addr`, keeping the carry.
    pub fn write_carry(&mut self, addr: Addr, unmasked: bool) {
        let alu = match self.carry {
            Carry::Known(k) => Alu::new(tt::B, KEEP, Dst::Mem(addr), 0, SrcB::Const(k)),
            Carry::Unknown => Alu::new(tt::C, KEEP, Dst::Mem(addr), 0, SrcB::Const(false)),
            Carry::Equals(m) => Alu::new(tt::A, KEEP, Dst::Mem(addr), m, SrcB::Const(false)),
        };
        self.alus.push(if unmasked { alu.unmasked() } else { alu });
    }
}

/// The result of planning a pass.
pub(crate) struct Plan {
    pub alus: Vec<Alu>,
    /// The carry state after the pass.
    pub carry: Carry,
    /// Whether a [`Tail::switch`] instruction was emitted.
    pub switched: bool,
}

/// Positions from `from` on are emitted differently (used by the masked multiply rows, whose
/// new high bits must be written in every pixel, not only where the row adds).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tail {
    pub from: usize,
    /// Emitted once before the first tail position (e.g. re-enabling the outer mask).
    pub switch: Option<Alu>,
    /// Tail steps ignore the enable register.
    pub unmasked: bool,
}

/// Where a map pass writes.
pub(crate) struct MapSpec<'a> {
    /// `out[p]`: where result bit `p` goes (`None`: computed for its carry only, or not at
    /// all). Positions `>= out.len()` are not computed.
    pub out: &'a [Option<Addr>],
    /// Positions below `start` are not computed (the carry into `start` is the initial one).
    pub start: usize,
    /// Leave the extension value (the result bit above every computed position) in the carry.
    pub ext_to_carry: bool,
    pub tail: Option<Tail>,
}

impl<'a> MapSpec<'a> {
    pub fn plain(out: &'a [Option<Addr>]) -> Self {
        MapSpec {
            out,
            start: 0,
            ext_to_carry: false,
            tail: None,
        }
    }
}

/// Where a reduction's value goes.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Reduce {
    /// To a memory bit, optionally inverted.
    Flag(Addr, bool),
    /// To the carry, optionally inverted.
    Carry(bool),
}

/// A logical pass.
pub(crate) struct Stream<'a> {
    pub f: u8,
    pub g: u8,
    pub x: &'a Bits,
    pub y: &'a Bits,
    pub carry: Carry,
    /// Every step ignores the enable register.
    pub unmasked: bool,
}

impl Stream<'_> {
    fn top(&self) -> usize {
        self.x.extent().max(self.y.extent())
    }

    /// Whether every source at positions `t + 1..=top + 1` is a constant or one of the
    /// sources at `t`, so the value above `top` is a function of the step at `t`.
    fn foldable_from(&self, t: usize, top: usize) -> bool {
        let (xt, yt) = (self.x.at(t), self.y.at(t));
        (t + 1..=top + 1).all(|p| {
            [self.x.at(p), self.y.at(p)]
                .iter()
                .all(|&b| matches!(b, Bit::Const(_)) || b == xt || b == yt)
        })
    }

    /// The result bit above every position, as a table of (x, y, c) at position `t`.
    fn ext_table(&self, t: usize, top: usize) -> u8 {
        let xt = self.x.at(t);
        let last = t.max(top);
        table(|vx, vy, vc| {
            let val = |bit: Bit| match bit {
                Bit::Const(k) => k,
                m if m == xt => vx,
                _ => vy,
            };
            let mut c = vc;
            for p in t..=last {
                c = tt::eval(self.g, val(self.x.at(p)), val(self.y.at(p)), c);
            }
            let q = last + 1;
            tt::eval(self.f, val(self.x.at(q)), val(self.y.at(q)), c)
        })
    }

    /// A pass that writes result bits.
    pub fn map(&self, spec: &MapSpec) -> Plan {
        let out = spec.out;
        let end = out.len();
        let written = |p: usize| p < end && out[p].is_some();
        let top = self.top();
        let mut t = top.max(spec.start);
        while t > spec.start && !written(t) && self.foldable_from(t - 1, top) {
            t -= 1;
        }
        let need_ext = spec.ext_to_carry || (t + 1..end).any(written);
        let mut bld = Builder::new(self.carry);
        let mut switched = false;
        let mut mode = |p: usize, bld: &mut Builder| match spec.tail {
            Some(tail) if p >= tail.from => {
                if !switched {
                    switched = true;
                    if let Some(sw) = tail.switch {
                        bld.push(sw);
                    }
                }
                tail.unmasked
            }
            _ => self.unmasked,
        };
        #[allow(clippy::needless_range_loop)] // p also indexes the operands
        for p in spec.start..end.min(t + 1) {
            let g = if p == t && need_ext {
                self.ext_table(t, top)
            } else {
                self.g
            };
            let d = out[p].map_or(Dst::None, Dst::Mem);
            let unmasked = mode(p, &mut bld);
            bld.step(self.f, g, self.x.at(p), self.y.at(p), d, unmasked);
        }
        for (p, o) in out.iter().enumerate().skip(t + 1) {
            if let Some(addr) = *o {
                debug_assert!(p > top, "outputs between the fold point and the top");
                let unmasked = mode(p, &mut bld);
                bld.write_carry(addr, unmasked);
            }
        }
        Plan {
            alus: bld.alus,
            carry: bld.carry,
            switched,
        }
    }

    /// A pass that computes only the result bit above every position (a sign or a flag).
    pub fn reduce(&self, start: usize, to: Reduce) -> Plan {
        let top = self.top();
        let mut t = top.max(start);
        while t > start && self.foldable_from(t - 1, top) {
            t -= 1;
        }
        let mut bld = Builder::new(self.carry);
        for p in start..t {
            bld.step(
                self.f,
                self.g,
                self.x.at(p),
                self.y.at(p),
                Dst::None,
                self.unmasked,
            );
        }
        let ext = self.ext_table(t, top);
        let (x, y) = (self.x.at(t), self.y.at(t));
        match to {
            Reduce::Flag(addr, inv) => {
                let e = if inv { !ext } else { ext };
                bld.step(e, KEEP, x, y, Dst::Mem(addr), self.unmasked);
            }
            Reduce::Carry(inv) => {
                let e = if inv { !ext } else { ext };
                bld.step(tt::ZERO, e, x, y, Dst::None, self.unmasked);
            }
        }
        Plan {
            alus: bld.alus,
            carry: bld.carry,
            switched: false,
        }
    }
}

/// Whether some instruction reads a memory bit that an earlier one of `alus` wrote (the pass
/// then needs its result staged in scratch).
pub(crate) fn conflicts(alus: &[Alu]) -> bool {
    let mut written = HashSet::new();
    for alu in alus {
        if alu.reads_a() && written.contains(&alu.a) {
            return true;
        }
        if let SrcB::Mem(b) = alu.b
            && alu.reads_b()
            && written.contains(&b)
        {
            return true;
        }
        if let Dst::Mem(d) = alu.d {
            written.insert(d);
        }
    }
    false
}
