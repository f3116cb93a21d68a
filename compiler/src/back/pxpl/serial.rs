//! The bit-serial primitives the lowering composes, on *virtual* fields (see
//! [`super::vprog`]): carry chains (add, subtract, compare), per-bit selects, and an exact
//! accumulator for sums of products (`mul`, `dot`, `mul` by a constant in canonical signed
//! digits) with the half-up rounding of `analysis::fixed` preset as a constant. Each computes
//! an exact integer function; the lowering supplies the fixed-point alignment through
//! operand shifts.
//!
//! Every operand bit is a memory bit or a constant; truth tables are specialized to constant
//! operands and to a carry whose value is known, so setting the carry costs no clock and
//! constant bits cost nothing where the result is dropped.
//!
//! This is the one set of primitives: a general library on physical fields (`routines`)
//! once overlapped it, and its cheaper algorithms were folded in here — compares that fold
//! the sign extension into the last memory step (`chain`), the sign read as an
//! operand by `cond_negate`, one-instruction row masks, an accumulator that grows with the
//! exact range of its partial sum (linear passes and masked rows) — while this side's
//! division and square root (no copy of the operand, remainders trimmed to the bits they
//! can have) stayed cheaper. Clocks per primitive are asserted in `tests/tests/serial/`.

use super::floor::{FloorKind, FloorOp};
use super::vprog::{Role, VField, VProgram};
use crate::arch::isa::{Addr, Alu, Dst, SrcB};
use crate::span::Span;

/// One operand bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bit {
    Mem(Addr),
    K(bool),
}

/// An integer operand: a field's raw value times `2^shift` (a negative shift floors), or a
/// constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Src {
    Field {
        start: Addr,
        width: u16,
        signed: bool,
        shift: i32,
    },
    Const(i128),
}

impl Src {
    pub fn field(start: Addr, width: u16, signed: bool) -> Src {
        Src::Field {
            start,
            width,
            signed,
            shift: 0,
        }
    }

    /// Its bits in memory (0 for a constant).
    pub fn in_memory(&self) -> u32 {
        match self {
            Src::Field { width, .. } => u32::from(*width),
            Src::Const(_) => 0,
        }
    }

    /// The same value times `2^by` (floor for negative `by`).
    ///
    /// A floor is kept as a narrower view of the upper bits (the start moves up), never as a
    /// negative shift: a floored view shifted up again (`floor(uv * 8.0) / 8.0`) must read
    /// the dropped bits as zeros, not bring them back.
    pub fn shifted(self, by: i32) -> Src {
        match self {
            Src::Field {
                start,
                width,
                signed,
                shift,
            } => {
                let shift = shift + by;
                if shift >= 0 {
                    return Src::Field {
                        start,
                        width,
                        signed,
                        shift,
                    };
                }
                let cut = (-shift) as u32;
                if cut < u32::from(width) {
                    Src::Field {
                        start: start + cut as u16,
                        width: width - cut as u16,
                        signed,
                        shift: 0,
                    }
                } else if signed {
                    // Only the sign is left: −1 or 0.
                    Src::Field {
                        start: start + width - 1,
                        width: 1,
                        signed,
                        shift: 0,
                    }
                } else {
                    Src::Const(0)
                }
            }
            Src::Const(k) => Src::Const(if by >= 0 {
                k << by.min(100)
            } else {
                k >> (-by).min(127)
            }),
        }
    }

    /// Bit `j` of the (infinitely sign-extended) two's-complement value.
    pub fn bit(&self, j: i64) -> Bit {
        match *self {
            Src::Field {
                start,
                width,
                signed,
                shift,
            } => {
                let k = j - i64::from(shift);
                if k < 0 || width == 0 {
                    Bit::K(false)
                } else if k >= i64::from(width) {
                    if signed {
                        Bit::Mem(start + width - 1)
                    } else {
                        Bit::K(false)
                    }
                } else {
                    Bit::Mem(start + k as u16)
                }
            }
            Src::Const(c) => Bit::K((c >> j.clamp(0, 127)) & 1 == 1),
        }
    }

    /// The number of bits of a signed integer that holds every value the operand can take.
    pub fn signed_bits(&self) -> i64 {
        match *self {
            Src::Field {
                width,
                signed,
                shift,
                ..
            } => (i64::from(width) + i64::from(shift) + i64::from(!signed)).max(1),
            Src::Const(c) => {
                let mag = if c < 0 { !c } else { c };
                (128 - mag.leading_zeros()) as i64 + 1
            }
        }
    }

    /// The lowest bit position that can be nonzero.
    pub fn low(&self) -> i64 {
        match *self {
            Src::Field { shift, .. } => i64::from(shift).max(0),
            Src::Const(0) => i64::MAX / 4,
            Src::Const(c) => i64::from(c.trailing_zeros()),
        }
    }

    /// The raw bits of a field with their positions and weights' signs: `(bit, position,
    /// negative)`, for multiplier rows (bits a negative shift drops are left out).
    pub fn rows(&self) -> Vec<(Addr, i64, bool)> {
        match *self {
            Src::Field {
                start,
                width,
                signed,
                shift,
            } => (0..width)
                .filter_map(|k| {
                    let pos = i64::from(k) + i64::from(shift);
                    let top = signed && k + 1 == width;
                    // A dropped bit (floor) contributes nothing, except that the sign bit of a
                    // floored value still weighs −2^(its position) when it lands at or above 0.
                    (pos >= 0).then_some((start + k, pos, top))
                })
                .collect(),
            Src::Const(_) => Vec::new(),
        }
    }
}

/// The canonical signed digits of `k` (non-adjacent form): `(position, negative)`, lowest
/// first.
pub fn csd_digits(k: i128) -> Vec<(i64, bool)> {
    let mut out = Vec::new();
    let mut v = k;
    let mut pos = 0;
    while v != 0 {
        if v & 1 == 1 {
            // Digit +1 when v ≡ 1 (mod 4), −1 when v ≡ 3.
            let neg = v & 2 == 2;
            out.push((pos, neg));
            v = if neg { v + 1 } else { v - 1 };
        }
        v >>= 1;
        pos += 1;
    }
    out
}

/// The emitter: appends instructions to a virtual program and hands out virtual fields.
pub struct Serial {
    pub v: VProgram,
    /// The carry's value when the emitter knows it without reading `C`.
    carry: Option<bool>,
    /// The current source span (for field names and origins).
    span: Span,
    /// A bit holding the enable mask at entry (for restoring after masked rows).
    vis: Option<Addr>,
    next: u32,
    /// The operations emitted so far, for the cost floor ([`super::floor`]).
    pub floors: Vec<FloorOp>,
    /// Above 0 while a primitive that recorded its own floor runs the primitives it is
    /// made of (their floors are part of its own).
    mute: u32,
}

/// Virtual addresses are `u16`; the last few are kept free.
const VIRTUAL_LIMIT: u32 = 65_000;

/// The lowering ran out of virtual addresses (an enormous shader).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TooLarge;

impl Serial {
    pub fn new() -> Self {
        Serial {
            v: VProgram::default(),
            carry: None,
            span: Span::default(),
            vis: None,
            next: 0,
            floors: Vec::new(),
            mute: 0,
        }
    }

    /// Records one operation's floor at the current span.
    fn floor(&mut self, kind: FloorKind) {
        if self.mute == 0 {
            self.floors.push(FloorOp {
                span: self.span,
                kind,
            });
        }
    }

    /// Whether virtual addresses ran out (checked by the lowering after each value).
    pub fn exhausted(&self) -> bool {
        self.next > VIRTUAL_LIMIT
    }

    /// Sets the source span of what follows.
    pub fn at(&mut self, span: Span) {
        self.span = span;
        let at = self.v.program.instrs.len() as u32;
        match self.v.origins.last_mut() {
            Some((last, s)) if *last == at => *s = span,
            Some((_, s)) if *s == span => {}
            _ => self.v.origins.push((at, span)),
        }
    }

    /// A fresh virtual field.
    pub fn field(&mut self, name: impl Into<String>, width: u16, signed: bool, role: Role) -> Addr {
        let start = self.next.min(VIRTUAL_LIMIT) as Addr;
        self.next += u32::from(width);
        self.v.fields.push(VField {
            name: name.into(),
            start,
            width,
            signed,
            role,
            span: self.span,
        });
        start
    }

    /// Appends one instruction computing `(r, g) = fun(x, y, carry)` with `r` to `dst`; the
    /// tables are specialized to constant operands and a known carry. No instruction when
    /// nothing observable happens.
    pub fn op(
        &mut self,
        x: Bit,
        y: Bit,
        dst: Option<Addr>,
        fun: impl Fn(bool, bool, bool) -> (bool, bool),
    ) {
        self.op_to(x, y, dst.map_or(Dst::None, Dst::Mem), false, fun)
    }

    fn op_to(
        &mut self,
        x: Bit,
        y: Bit,
        d: Dst,
        unmasked: bool,
        fun: impl Fn(bool, bool, bool) -> (bool, bool),
    ) {
        self.op_full(x, y, d, unmasked, false, fun);
    }

    /// [`Serial::op_to`]; with `physical`, the carry table is emitted even when its value
    /// is a constant, and the emitter forgets the carry: masked off PEs keep a different
    /// one (a masked row leaves its sign there for the unmasked tail).
    fn op_full(
        &mut self,
        x: Bit,
        y: Bit,
        d: Dst,
        unmasked: bool,
        physical: bool,
        fun: impl Fn(bool, bool, bool) -> (bool, bool),
    ) {
        // Slot A gets the first memory operand, B the second.
        let (a, b, x_on_a, y_slot) = match (x, y) {
            (Bit::Mem(xa), Bit::Mem(ya)) => (xa, SrcB::Mem(ya), true, 2),
            (Bit::Mem(xa), Bit::K(_)) => (xa, SrcB::Const(false), true, 0),
            (Bit::K(_), Bit::Mem(ya)) => (ya, SrcB::Const(false), false, 4),
            (Bit::K(_), Bit::K(_)) => (0, SrcB::Const(false), false, 0),
        };
        let known = self.carry;
        let (mut f, mut g) = (0u8, 0u8);
        for idx in 0..8u8 {
            let (ia, ib, ic) = (idx & 4 != 0, idx & 2 != 0, idx & 1 != 0);
            let xv = match x {
                Bit::K(k) => k,
                Bit::Mem(_) => {
                    debug_assert!(x_on_a);
                    ia
                }
            };
            let yv = match (y, y_slot) {
                (Bit::K(k), _) => k,
                (_, 2) => ib,
                _ => ia,
            };
            let cv = known.unwrap_or(ic);
            let (r, c) = fun(xv, yv, cv);
            f |= (r as u8) << idx;
            g |= (c as u8) << idx;
        }
        let new_carry = match g {
            _ if physical => None,
            0x00 => Some(false),
            0xff => Some(true),
            _ => None,
        };
        if d == Dst::None && new_carry.is_some() {
            // Only the carry changes, to a known value: nothing to emit.
            self.carry = new_carry;
            return;
        }
        if d == Dst::None && known.is_none() && g == crate::arch::isa::tt::C {
            // Nothing changes at all (a carry chain over constant bits that keeps C).
            return;
        }
        let mut alu = Alu::new(f, g, d, a, b);
        if new_carry.is_some() {
            // Leave the register alone; the emitter remembers the value.
            alu.g = crate::arch::isa::tt::C;
        }
        if unmasked {
            alu = alu.unmasked();
        }
        self.v.program.alu(alu);
        self.carry = new_carry;
    }

    /// [`Serial::op`] unmasked: the carry (and `dst`) change in every PE, whatever the enable
    /// (a broadcast lookup compares in every PE while `E` selects the previous texel's).
    pub fn op_unmasked(
        &mut self,
        x: Bit,
        y: Bit,
        dst: Option<Addr>,
        fun: impl Fn(bool, bool, bool) -> (bool, bool),
    ) {
        self.op_to(x, y, dst.map_or(Dst::None, Dst::Mem), true, fun)
    }

    /// `E = f(x, y, C)` in every PE (unmasked), the carry kept.
    pub fn enable_from(&mut self, x: Bit, y: Bit, fun: impl Fn(bool, bool, bool) -> bool) {
        self.op_to(x, y, Dst::Enable, true, move |a, b, c| (fun(a, b, c), c))
    }

    /// The bit holding the entry enable mask ([`Serial::vis`]).
    pub fn entry_mask(&mut self) -> Addr {
        self.vis()
    }

    /// `E` = the entry mask again (one unmasked clock).
    pub fn restore_entry(&mut self) {
        let v = self.vis();
        self.restore_enable(v);
    }

    /// Forgets the carry (after instructions the emitter did not model).
    fn carry_unknown(&mut self) {
        self.carry = None;
    }

    /// Sets the carry to a known value for free (the next table uses it).
    pub fn set_carry(&mut self, c: bool) {
        self.carry = Some(c);
    }

    /// `C = bit` (one clock unless the bit is constant).
    pub fn load_carry(&mut self, bit: Bit) {
        self.op(bit, Bit::K(false), None, |a, _, _| (false, a));
    }

    /// `dst[0..w) = floor((x ± y) / 2^drop)` bits, modulo 2^w.
    pub fn add(&mut self, dst: Addr, w: u16, x: Src, y: Src, subtract: bool, drop: i64) {
        let n = u32::from(w);
        self.floor(if x.in_memory() + y.in_memory() > 0 {
            FloorKind::Add { n }
        } else {
            FloorKind::Copy { n }
        });
        self.set_carry(subtract);
        let start = x.low().min(y.low()).min(drop).max(0);
        // Below both operands' lowest bits the sum is 0 with no carry (for a difference,
        // ~0 + 1 carries exactly the 1 along): start there.
        for j in start..drop + i64::from(w) {
            let d = (j >= drop).then(|| dst + (j - drop) as u16);
            self.op(x.bit(j), y.bit(j), d, move |a, b, c| {
                let b = b ^ subtract;
                (a ^ b ^ c, (a & b) | (c & (a ^ b)))
            });
        }
        self.zero_fill(dst, w, start - drop);
    }

    /// Writes 0 to `dst` bits below `upto` (relative), which a chain starting late skipped.
    fn zero_fill(&mut self, dst: Addr, w: u16, upto: i64) {
        for j in 0..upto.clamp(0, i64::from(w)) {
            self.op(
                Bit::K(false),
                Bit::K(false),
                Some(dst + j as u16),
                |_, _, c| (false, c),
            );
        }
    }

    /// `C = (x < y)` exactly (any signs, widths and shifts): the sign of the difference,
    /// one clock per bit position up to the higher operand's top memory bit (the sign
    /// extension above it is folded into that position's carry table).
    pub fn less_into_carry(&mut self, x: Src, y: Src) {
        // Below the higher of the two lowest nonzero positions the order is decided (`x < y`
        // is `⌊x/2^t⌋ < y/2^t` for `y` a multiple of `2^t`, and `k < y` is `k + 1 ≤ y`): only
        // the positions from there up are operands of the comparison.
        let lx = match x {
            Src::Const(k) => Src::Const(k.saturating_add(1)).low(),
            _ => x.low(),
        };
        let lo = lx.max(y.low());
        let top = [x, y]
            .iter()
            .filter(|s| s.in_memory() > 0)
            .map(|s| i64::from(s.in_memory()) + s.low() - 1)
            .max()
            .unwrap_or(-1);
        let signed = [x, y]
            .iter()
            .any(|s| matches!(s, Src::Field { signed: true, .. }));
        let n = if lo <= top {
            (top - lo + 1) as u32
        } else {
            u32::from(signed)
        };
        let top = x.signed_bits().max(y.signed_bits());
        let start = x.low().min(y.low()).min(top);
        // The positions the carry already decides emit nothing: the floor counts no more
        // positions than the chain reads.
        let before = self.v.program.instrs.len();
        self.set_carry(true);
        self.chain(
            |j| x.bit(j),
            |j| y.bit(j),
            start,
            top,
            |_| None,
            |a, b, c| (false, (a & !b) | (c & (a ^ !b))),
            // Bit `top` of the (top + 1)-bit difference is its sign: x < y.
            |a, b, c| a ^ !b ^ c,
        );
        let read = (self.v.program.instrs.len() - before) as u32;
        if n.min(read) > 0 {
            self.floor(FloorKind::Compare { n: n.min(read) });
        }
    }

    /// `C = (x == y)`.
    pub fn equal_into_carry(&mut self, x: Src, y: Src) {
        self.compare_floor(x, y);
        let top = x.signed_bits().max(y.signed_bits());
        let start = x.low().min(y.low()).min(top);
        self.set_carry(true);
        let eq = |a: bool, b: bool, c: bool| c & (a == b);
        self.chain(
            |j| x.bit(j),
            |j| y.bit(j),
            start,
            top,
            |_| None,
            move |a, b, c| (false, eq(a, b, c)),
            eq,
        );
    }

    fn compare_floor(&mut self, x: Src, y: Src) {
        let n = x.in_memory().max(y.in_memory());
        if n > 0 {
            self.floor(FloorKind::Compare { n });
        }
    }

    /// A carry chain over positions `start..=top`: `step` gives `(result, carry)` at every
    /// position (the result written to `dst(j)` where that is an address), `last` the carry
    /// left after `top`. Positions above the last one that reads a new memory bit (and
    /// writes nothing) only repeat its bits or constants, so they are folded into that
    /// position's carry table: a sign extension costs no clock.
    #[allow(clippy::too_many_arguments)]
    fn chain(
        &mut self,
        xb: impl Fn(i64) -> Bit,
        yb: impl Fn(i64) -> Bit,
        start: i64,
        top: i64,
        dst: impl Fn(i64) -> Option<Addr>,
        step: impl Fn(bool, bool, bool) -> (bool, bool) + Copy,
        last: impl Fn(bool, bool, bool) -> bool + Copy,
    ) {
        if start > top {
            return;
        }
        // Whether every position above `p` reads only constants or the bits read at `p`.
        let foldable = |p: i64| {
            let (xp, yp) = (xb(p), yb(p));
            (p + 1..=top).all(|q| {
                dst(q).is_none()
                    && [xb(q), yb(q)]
                        .iter()
                        .all(|&b| matches!(b, Bit::K(_)) || b == xp || b == yp)
            })
        };
        let mut t = top;
        while t > start && foldable(t - 1) {
            t -= 1;
        }
        for j in start..t {
            self.op(xb(j), yb(j), dst(j), step);
        }
        let (xt, yt) = (xb(t), yb(t));
        let rest: Vec<(Bit, Bit)> = (t..=top).map(|q| (xb(q), yb(q))).collect();
        self.op(xt, yt, dst(t), move |a, b, c| {
            let val = |bit: Bit| match bit {
                Bit::K(k) => k,
                m if m == xt => a,
                _ => b,
            };
            let r = step(a, b, c).0;
            let mut c = c;
            let n = rest.len();
            for &(qx, qy) in &rest[..n - 1] {
                c = step(val(qx), val(qy), c).1;
            }
            let (qx, qy) = rest[n - 1];
            (r, last(val(qx), val(qy), c))
        });
    }

    /// `dst[0..w) = C ? x : y` bits `shift..shift + w` of the operands (carry kept).
    pub fn select_by_carry(&mut self, dst: Addr, w: u16, x: Src, y: Src) {
        self.floor(FloorKind::PerBit { n: u32::from(w) });
        for j in 0..i64::from(w) {
            let (xb, yb) = (x.bit(j), y.bit(j));
            self.op(xb, yb, Some(dst + j as u16), |a, b, c| {
                (if c { a } else { b }, c)
            });
        }
    }

    /// `dst = C` (one bit).
    pub fn store_carry(&mut self, dst: Addr, invert: bool) {
        self.op(Bit::K(false), Bit::K(false), Some(dst), move |_, _, c| {
            (c ^ invert, c)
        });
    }

    /// `dst[0..w) = f(x_j, y_j)` bit by bit.
    pub fn bitwise(&mut self, dst: Addr, w: u16, x: Src, y: Src, f: fn(bool, bool) -> bool) {
        self.floor(FloorKind::PerBit { n: u32::from(w) });
        self.bits(dst, w, x, y, f);
    }

    fn bits(&mut self, dst: Addr, w: u16, x: Src, y: Src, f: fn(bool, bool) -> bool) {
        for j in 0..i64::from(w) {
            self.op(x.bit(j), y.bit(j), Some(dst + j as u16), move |a, b, c| {
                (f(a, b), c)
            });
        }
    }

    /// Copies bits `0..w` of `x` into `dst`.
    pub fn copy(&mut self, dst: Addr, w: u16, x: Src) {
        self.floor(FloorKind::Copy { n: u32::from(w) });
        self.bits(dst, w, x, Src::Const(0), |a, _| a);
    }

    /// The bit holding the entry enable mask, made on first use (2 clocks): unmasked
    /// `M[vis] = 0`, then masked `M[vis] = 1`.
    fn vis(&mut self) -> Addr {
        if let Some(v) = self.vis {
            return v;
        }
        let v = self.field("enable at entry", 1, false, Role::Value);
        self.op_to(
            Bit::K(false),
            Bit::K(false),
            Dst::Mem(v),
            true,
            |_, _, c| (false, c),
        );
        self.op(Bit::K(false), Bit::K(false), Some(v), |_, _, c| (true, c));
        self.vis = Some(v);
        v
    }

    /// `E = M[vis]` (unmasked).
    fn restore_enable(&mut self, vis: Addr) {
        self.op_to(
            Bit::Mem(vis),
            Bit::K(false),
            Dst::Enable,
            true,
            |a, _, c| (a, c),
        );
    }

    /// Every later instruction reads the vis bit at the end, so it stays live: the lowering
    /// calls this once at the end of the program (a read of it with no effect but liveness is
    /// not needed: the last restore is its last use).
    pub fn finish(&mut self) {
        self.carry_unknown();
    }

    /// An exact sum of terms moved by `drop` bits toward a result format: rounded half-up
    /// when `drop > 0`, shifted up exactly (every term scaled by `2^-drop`) when `drop < 0`.
    pub fn accumulate_to(
        &mut self,
        name: &str,
        terms: &[Term],
        drop: i32,
        w: u16,
        signed: bool,
    ) -> Src {
        if drop < 0 {
            let up: Vec<Term> = terms
                .iter()
                .map(|t| Term {
                    shift: t.shift - i64::from(drop),
                    ..*t
                })
                .collect();
            return self.accumulate(name, &up, 0, w, signed, false);
        }
        self.accumulate(name, terms, i64::from(drop), w, signed, true)
    }

    /// An exact sum of terms, rounded: `floor((Σ terms + bias) / 2^drop)` with `bias =
    /// 2^(drop−1)` when `half_up` (ties up), as a `w`-bit field. Returns the result's operand
    /// (a window of the accumulator: no copy) — narrower than `w` bits, extended by its
    /// range's sign, when the exact sum needs fewer (it then equals the `w`-bit value).
    ///
    /// Each term becomes passes: a linear `±x·2^p` per field term and per nonzero canonical
    /// signed digit of a constant factor, a masked row per multiplier bit of a product (the
    /// narrower operand's; a square's rows start at bit `2p`, each cross product once). The
    /// first pass writes the constant too; every pass after it covers only the positions
    /// from its lowest operand bit to the partial sum's exact width (the accumulator grows
    /// by its range, so a full `n × n` product costs about `n²` + `3n`, not `2n²`); rows run
    /// under `E = entry ∧ bit`, one instruction each.
    pub fn accumulate(
        &mut self,
        name: &str,
        terms: &[Term],
        drop: i64,
        w: u16,
        signed: bool,
        half_up: bool,
    ) -> Src {
        let mut constant: i128 = if half_up && drop > 0 {
            1i128 << (drop - 1)
        } else {
            0
        };
        for t in terms {
            if let Some(kind) = t.floor() {
                self.floor(kind);
            }
        }
        let passes = expand_terms(terms, &mut constant);
        let top = drop + i64::from(w);
        if passes.is_empty() {
            let v = floor_shift(constant, drop);
            return Src::Const(wrap(v, w, signed));
        }
        let low_of = |p: &Pass| match p {
            Pass::Lin { x, pos, .. } => x.low() + pos,
            Pass::Row { x, pos, one, .. } => x.low().min(one.unwrap_or(i64::MAX / 4)) + pos,
        };
        let lo = passes
            .iter()
            .map(low_of)
            .min()
            .unwrap_or(0)
            .min(drop)
            .max(0);
        // The accumulator grows with the exact range of the partial sum: pass `i` computes
        // positions up to `widths[i]` only, and the bits above are the extension of the top
        // one (its sign, or 0 for a sum that cannot be negative).
        let (widths, range_signed) = pass_widths(&passes, constant, lo, top, drop, signed);
        let wtop = widths.last().expect("passes").0;
        let acc = self.field(name, (wtop - lo).max(1) as u16, signed, Role::Value);
        let mut st = Accumulator {
            acc,
            lo,
            narrowed: None,
        };
        let (mut wprev, mut sprev) = (lo, false);
        // The first pass also writes the constant into every accumulator bit. A row pass
        // can be first when its bit is ANDed in (unmasked), so any pass can.
        for (i, pass) in passes.iter().enumerate() {
            let (wi, si) = widths[i];
            let step = Step {
                first: i == 0,
                constant,
                wi,
                wprev,
                sprev,
            };
            match *pass {
                Pass::Lin { x, pos, neg } => self.lin_pass(&mut st, &step, x, pos, neg),
                Pass::Row {
                    x,
                    bit,
                    pos,
                    neg,
                    one,
                } => self.row_pass(&mut st, &step, x, bit, pos, neg, one),
            }
            if i == 0 {
                constant = 0;
            }
            (wprev, sprev) = (wi, si);
        }
        if let Some(vis) = st.narrowed {
            self.restore_enable(vis);
        }
        if constant != 0 {
            // Only reachable when the constant was folded after the first pass (never).
            unreachable!("accumulator constant left over");
        }
        let (width, signed) = if wtop < top {
            // The exact sum fits below `top` and the requested format: a narrower window,
            // extended by the range's sign.
            ((wtop - drop) as u16, range_signed)
        } else {
            (w, signed)
        };
        Src::Field {
            start: acc + (drop - lo) as u16,
            width,
            signed,
            shift: 0,
        }
    }

    /// One linear pass `±x·2^pos` of [`Serial::accumulate`] into the accumulator `st`.
    fn lin_pass(&mut self, st: &mut Accumulator, step: &Step, x: Src, pos: i64, neg: bool) {
        let (acc, lo) = (st.acc, st.lo);
        let accb = |j: i64| Bit::Mem(acc + (j - lo) as u16);
        let Step {
            first,
            constant,
            wi,
            wprev,
            sprev,
        } = *step;
        if let Some(vis) = st.narrowed.take() {
            self.restore_enable(vis);
        }
        self.set_carry(neg);
        if first {
            for j in lo..wi {
                let kv = (constant >> j.clamp(0, 127)) & 1 == 1;
                // acc = constant ± term: A = term bit, constant folded.
                self.op(
                    x.bit(j - pos),
                    Bit::K(false),
                    Some(acc + (j - lo) as u16),
                    move |a, _, c| sum3(a ^ neg, kv, c),
                );
            }
        } else {
            let start = (x.low() + pos).max(lo);
            let add = move |a: bool, b: bool, c: bool| sum3(a, b ^ neg, c);
            if wi == wprev {
                for j in start..wi {
                    self.op(accb(j), x.bit(j - pos), Some(acc + (j - lo) as u16), add);
                }
            } else {
                // Growing: from the position `u` where both operands are
                // their extensions (the old top `t` when the old sum's top bit
                // is its sign, else `t + 1`, where it reads 0; the widths put
                // the addend's memory bits below), every new bit equals bit
                // `u + 1`: the step at `u` leaves that in the carry, and the new
                // bits above copy the carry (no read of an overwritten bit).
                let t = wprev - 1;
                let u = if sprev { t } else { wprev };
                debug_assert!(start <= t);
                for j in start..u {
                    self.op(accb(j), x.bit(j - pos), Some(acc + (j - lo) as u16), add);
                }
                let (xu, x1) = (x.bit(u - pos), x.bit(u + 1 - pos));
                debug_assert!(matches!(x1, Bit::K(_)) || x1 == xu);
                let au = if sprev { accb(t) } else { Bit::K(false) };
                self.op(au, xu, Some(acc + (u - lo) as u16), move |a, b, c| {
                    let (r, c1) = add(a, b, c);
                    (r, add(a, b, c1).0)
                });
                for q in u + 1..wi {
                    self.store_carry(acc + (q - lo) as u16, false);
                }
            }
        }
    }

    /// One masked row `±(x·bit)·2^pos` of [`Serial::accumulate`] (`one`: the position of a
    /// square's constant 1) into the accumulator `st`.
    #[allow(clippy::too_many_arguments)]
    fn row_pass(
        &mut self,
        st: &mut Accumulator,
        step: &Step,
        x: Src,
        bit: Addr,
        pos: i64,
        neg: bool,
        one: Option<i64>,
    ) {
        let (acc, lo) = (st.acc, st.lo);
        let accb = |j: i64| Bit::Mem(acc + (j - lo) as u16);
        let Step {
            first,
            constant,
            wi,
            wprev,
            sprev,
        } = *step;
        // The row's operand bit j: x's, or the constant 1 of a square's row.
        let xbit = |j: i64| {
            if one == Some(j - pos) {
                Bit::K(true)
            } else {
                x.bit(j - pos)
            }
        };
        if first {
            // acc = constant ± (x·bit)·2^pos, unmasked by the bit: AND it in.
            self.set_carry(neg);
            for j in lo..wi {
                let kv = (constant >> j.clamp(0, 127)) & 1 == 1;
                let xb = xbit(j);
                self.op(
                    xb,
                    Bit::Mem(bit),
                    Some(acc + (j - lo) as u16),
                    move |a, b, c| sum3((a & b) ^ neg, kv, c),
                );
            }
        } else {
            // Rows after the first run under `E = entry ∧ bit`: one unmasked
            // write from the saved entry mask, no restore between rows.
            let vis = self.vis();
            let low = x.low().min(one.unwrap_or(i64::MAX / 4));
            let start = (low + pos).max(lo);
            let add = move |a: bool, b: bool, c: bool| sum3(a, b ^ neg, c);
            if wi == wprev {
                self.op_to(
                    Bit::Mem(vis),
                    Bit::Mem(bit),
                    Dst::Enable,
                    true,
                    |a, b, c| (a & b, c),
                );
                st.narrowed = Some(vis);
                self.set_carry(neg);
                for j in start..wi {
                    self.op(accb(j), xbit(j), Some(acc + (j - lo) as u16), add);
                }
            } else {
                // Growing under a mask: the new high bits must be written where
                // the row is masked off too, with the old sum's extension. When
                // the old top bit is a sign, the carry holds it in every PE
                // first (loaded unmasked); the row's step at the old top (as for
                // a linear pass) leaves the new extension there where the row
                // runs; then, under the entry mask again, the new bits copy the
                // carry. Else the old extension is 0 and the step at the first
                // new position runs under the entry mask, gated by the row's bit
                // (0 with carry 0 where it is clear).
                let t = wprev - 1;
                let u = if sprev { t } else { wprev };
                debug_assert!(start <= t);
                if sprev {
                    self.op_full(accb(t), Bit::K(false), Dst::None, true, true, |a, _, _| {
                        (false, a)
                    });
                }
                self.op_to(
                    Bit::Mem(vis),
                    Bit::Mem(bit),
                    Dst::Enable,
                    true,
                    |a, b, c| (a & b, c),
                );
                self.set_carry(neg);
                for j in start..u {
                    self.op(accb(j), xbit(j), Some(acc + (j - lo) as u16), add);
                }
                let (xu, x1) = (xbit(u), xbit(u + 1));
                debug_assert!(matches!(x1, Bit::K(_)) || x1 == xu);
                let fold = move |a: bool, b: bool, c: bool| {
                    let (r, c1) = add(a, b, c);
                    (r, add(a, b, c1).0)
                };
                if sprev {
                    self.op_full(
                        accb(t),
                        xu,
                        Dst::Mem(acc + (u - lo) as u16),
                        false,
                        true,
                        fold,
                    );
                    self.restore_enable(vis);
                } else {
                    self.restore_enable(vis);
                    self.op_full(
                        xu,
                        Bit::Mem(bit),
                        Dst::Mem(acc + (u - lo) as u16),
                        false,
                        true,
                        move |b, m, c| {
                            if m { fold(false, b, c) } else { (false, false) }
                        },
                    );
                }
                st.narrowed = None;
                for q in u + 1..wi {
                    self.store_carry(acc + (q - lo) as u16, false);
                }
            }
        }
    }
}

/// The passes of a sum of terms (linear passes `±x·2^p` per field term and per nonzero
/// canonical signed digit of a constant factor, masked rows per multiplier bit of a product),
/// with the constant terms folded into `constant`.
fn expand_terms(terms: &[Term], constant: &mut i128) -> Vec<Pass> {
    // Expand terms into passes: linear passes (±x·2^p) and masked rows.
    let mut passes: Vec<Pass> = Vec::new();
    for t in terms {
        let sh = t.shift;
        match (t.x, t.y) {
            (Src::Const(a), None) => *constant += shift_const(if t.neg { -a } else { a }, sh),
            (Src::Const(a), Some(Src::Const(b))) => {
                *constant += shift_const(if t.neg { -(a * b) } else { a * b }, sh)
            }
            (x @ Src::Field { .. }, None) => passes.push(Pass::Lin {
                x,
                pos: sh,
                neg: t.neg,
            }),
            (x @ Src::Field { .. }, Some(Src::Const(k)))
            | (Src::Const(k), Some(x @ Src::Field { .. })) => {
                for (p, neg) in csd_digits(k) {
                    passes.push(Pass::Lin {
                        x,
                        pos: sh + p,
                        neg: neg ^ t.neg,
                    });
                }
            }
            (x @ Src::Field { .. }, Some(y)) if x == y => {
                // A square: x² = Σᵢ bᵢ·(2^(2pᵢ) + 2^(pᵢ+1)·Σ_{j>i} bⱼwⱼ) — each product of
                // two different bits once, doubled, and bᵢ² = bᵢ — so row i starts at bit
                // 2pᵢ: about half the clocks of a general product.
                // The sign bit's row is its own square, positive: (−2^p)² = 2^(2p).
                for (bit, p, _) in x.rows() {
                    let above = match x {
                        Src::Field {
                            width,
                            signed,
                            start,
                            ..
                        } if bit + 1 < start + width => Src::Field {
                            start: bit + 1,
                            width: start + width - bit - 1,
                            signed,
                            // Σ_{j>i} bⱼwⱼ at its own positions.
                            shift: (p + 1) as i32,
                        },
                        _ => Src::Const(0),
                    };
                    passes.push(Pass::Row {
                        x: above.shifted((p + 1) as i32),
                        bit,
                        pos: sh,
                        neg: t.neg,
                        one: Some(2 * p),
                    });
                }
            }
            (x @ Src::Field { .. }, Some(y @ Src::Field { .. })) => {
                // The narrower operand supplies the rows.
                let (x, y) = if x.rows().len() <= y.rows().len() {
                    (y, x)
                } else {
                    (x, y)
                };
                for (bit, p, negw) in y.rows() {
                    passes.push(Pass::Row {
                        x,
                        bit,
                        pos: sh + p,
                        neg: negw ^ t.neg,
                        one: None,
                    });
                }
            }
        }
    }
    passes
}

/// The accumulator a sum's passes write: its field, its lowest position, and — while the
/// enable register is narrowed to a row's bit — the saved entry mask's bit.
struct Accumulator {
    acc: Addr,
    lo: i64,
    narrowed: Option<Addr>,
}

/// What one pass of a sum knows of the others: whether it is the first (which writes the
/// constant into every accumulator bit), the constant, its exact width and the previous
/// pass's (and whether the previous partial sum's top bit is a sign).
#[derive(Clone, Copy)]
struct Step {
    first: bool,
    constant: i128,
    wi: i64,
    wprev: i64,
    sprev: bool,
}

impl Default for Serial {
    fn default() -> Self {
        Serial::new()
    }
}

/// One term of [`Serial::accumulate`]: `±x·y·2^shift` (`y` absent: `±x·2^shift`).
#[derive(Debug, Clone, Copy)]
pub struct Term {
    pub x: Src,
    pub y: Option<Src>,
    pub shift: i64,
    pub neg: bool,
}

impl Term {
    pub fn lin(x: Src, shift: i64) -> Term {
        Term {
            x,
            y: None,
            shift,
            neg: false,
        }
    }
    pub fn prod(x: Src, y: Src, shift: i64) -> Term {
        Term {
            x,
            y: Some(y),
            shift,
            neg: false,
        }
    }
    /// The term's floor ([`super::floor`]): none for a constant.
    fn floor(&self) -> Option<FloorKind> {
        let (nx, ny) = (self.x.in_memory(), self.y.map_or(0, |y| y.in_memory()));
        match (self.x, self.y) {
            (_, None) => (nx > 0).then_some(FloorKind::Add { n: nx }),
            (x, Some(y)) if nx > 0 && x == y => Some(FloorKind::Square { n: nx }),
            (_, Some(_)) if nx > 0 && ny > 0 => Some(FloorKind::Mul { n: nx, m: ny }),
            (Src::Const(k), Some(_)) | (_, Some(Src::Const(k))) if nx + ny > 0 && k != 0 => {
                Some(FloorKind::ConstMul {
                    digits: csd_digits(k).len() as u32,
                    n: nx + ny,
                })
            }
            _ => None,
        }
    }

    pub fn negated(self) -> Term {
        Term {
            neg: !self.neg,
            ..self
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Pass {
    Lin {
        x: Src,
        pos: i64,
        neg: bool,
    },
    Row {
        x: Src,
        bit: Addr,
        pos: i64,
        neg: bool,
        /// A constant 1 added at this position of the row (a square's `2^(2p)`).
        one: Option<i64>,
    },
}

/// Bits needed to hold every integer in `lo..=hi` (two's complement when `lo < 0`).
pub(crate) fn width_for(lo: i128, hi: i128) -> i64 {
    let len = |v: i128| i64::from(128 - (v as u128).leading_zeros());
    if lo >= 0 {
        len(hi)
    } else {
        1 + len(!lo).max(len(hi.max(0)))
    }
}

/// The values an operand can take: `[lo, hi]` of its raw field scaled by its shift (floored
/// when the shift is negative; a width-0 field is 0).
pub fn src_range(x: Src) -> (i128, i128) {
    match x {
        Src::Const(k) => (k, k),
        Src::Field {
            width,
            signed,
            shift,
            ..
        } => {
            let w = u32::from(width).min(100);
            let (lo, hi) = match (w, signed) {
                (0, _) => (0, 0),
                (_, true) => (-(1i128 << (w - 1)), (1i128 << (w - 1)) - 1),
                (_, false) => (0, (1i128 << w) - 1),
            };
            // `w + shift ≤ 126` in every real program (fields are at most 64 bits, shifts
            // align formats of at most 64 fraction bits); the clamp only keeps a bound from
            // overflowing.
            let up = i64::from(shift).clamp(0, 126 - i64::from(w));
            let down = (-i64::from(shift)).clamp(0, 127);
            (lo << up >> down, hi << up >> down)
        }
    }
}

/// `(lo, hi)` scaled by `±2^pos`, `None` when that would not fit comfortably in `i128`.
fn scaled(r: (i128, i128), pos: i64, neg: bool) -> Option<(i128, i128)> {
    let bits = width_for(r.0.min(0), r.1.max(0));
    if !(0..=100).contains(&pos) || bits + pos > 110 {
        return None;
    }
    let (a, b) = (r.0 << pos, r.1 << pos);
    Some(if neg { (-b, -a) } else { (a, b) })
}

/// The accumulator's stored top (exclusive) after each pass of [`Serial::accumulate`] with
/// whether the partial sum can be negative there (its top bit is a sign), and whether the
/// final sum can be. A pass's width is the exact range's, widened so
/// that the next pass's operand is all extension above the old top (its memory bits lie
/// below), non-decreasing, capped at `top`. A sum that may not fit the requested format
/// below `top` keeps the full window.
fn pass_widths(
    passes: &[Pass],
    constant: i128,
    lo: i64,
    top: i64,
    drop: i64,
    signed: bool,
) -> (Vec<(i64, bool)>, bool) {
    let full = (vec![(top, true); passes.len()], signed);
    let need = |p: &Pass| match *p {
        // The addend is its extension from the old top bit on: its sign bit, or 0 above it.
        Pass::Lin { x, pos, .. } => match x {
            Src::Field {
                width,
                shift,
                signed,
                ..
            } => (pos + i64::from(shift) + i64::from(width) + i64::from(!signed))
                .max(pos + x.low() + 1),
            Src::Const(_) => lo + 1,
        },
        Pass::Row { x, pos, one, .. } => {
            let above = match x {
                Src::Field {
                    width,
                    shift,
                    signed,
                    ..
                } => pos + i64::from(shift) + i64::from(width) + i64::from(!signed),
                Src::Const(_) => pos,
            };
            above.max(pos + one.unwrap_or(0) + 1).max(pos + x.low() + 1)
        }
    };
    let (mut l, mut h) = (constant, constant);
    let mut widths = Vec::with_capacity(passes.len());
    let mut wprev = lo + 1;
    for (i, p) in passes.iter().enumerate() {
        let contribution = match *p {
            Pass::Lin { x, pos, neg } => scaled(src_range(x), pos, neg),
            Pass::Row {
                x, pos, neg, one, ..
            } => {
                let (a, b) = src_range(x);
                let k = one.map_or(0, |o| if (0..100).contains(&o) { 1i128 << o } else { 0 });
                if one.is_some_and(|o| !(0..100).contains(&o)) {
                    None
                } else {
                    scaled((a + k, b + k), pos, neg).map(|(a, b)| (a.min(0), b.max(0)))
                }
            }
        };
        let Some((cl, ch)) = contribution else {
            return full;
        };
        l += cl;
        h += ch;
        if width_for(l, h) > 115 {
            return full;
        }
        let next = passes.get(i + 1).map_or(0, need);
        let wi = width_for(l, h).max(next).max(wprev).min(top);
        widths.push((wi, l < 0));
        wprev = wi;
    }
    let fits = signed || l >= 0;
    let last = widths.last_mut().expect("passes");
    last.0 = if fits {
        last.0.max(drop + 1).min(top)
    } else {
        top
    };
    // Growing a masked row costs a restore of the entry mask (and a load of the old sign
    // for a signed sum): where that outweighs the positions it saves, the rows from some
    // pass on run at the full width instead. The cheapest such suffix, by the clocks below.
    let start = |p: &Pass| {
        match p {
            Pass::Lin { x, pos, .. } => x.low() + pos,
            Pass::Row { x, pos, one, .. } => x.low().min(one.unwrap_or(i64::MAX / 4)) + pos,
        }
        .max(lo)
    };
    let cost = |ws: &[(i64, bool)]| -> i64 {
        let mut total = 0;
        for (i, p) in passes.iter().enumerate() {
            let (wi, _) = ws[i];
            total += wi - if i == 0 { lo } else { start(p).min(wi) };
            if i > 0 && matches!(p, Pass::Row { .. }) && wi > ws[i - 1].0 {
                total += 1 + i64::from(ws[i - 1].1);
            }
        }
        total
    };
    let mut best = (cost(&widths), widths.clone());
    for m in 0..passes.len() {
        let mut alt = widths.clone();
        for w in &mut alt[m..] {
            w.0 = top;
        }
        let c = cost(&alt);
        if c < best.0 {
            best = (c, alt);
        }
    }
    (best.1, l < 0)
}

fn sum3(a: bool, b: bool, c: bool) -> (bool, bool) {
    (a ^ b ^ c, (a & b) | (c & (a ^ b)))
}

fn shift_const(k: i128, by: i64) -> i128 {
    if by >= 0 { k << by } else { k >> -by }
}

fn floor_shift(k: i128, by: i64) -> i128 {
    shift_const(k, -by)
}

/// `v` modulo 2^w, read back with the signedness.
pub fn wrap(v: i128, w: u16, signed: bool) -> i128 {
    if w == 0 {
        return 0;
    }
    let w = u32::from(w).min(126);
    let low = v & ((1i128 << w) - 1);
    if signed && (low >> (w - 1)) & 1 == 1 {
        low - (1i128 << w)
    } else {
        low
    }
}

impl Serial {
    /// Copies bits `skip .. skip + w` of a QEE expression into `dst`
    /// (`qee_setup_clocks + skip + w`): the stream only moves forward, so the `skip` guard
    /// bits below are consumed into `dst`'s first bit, which the kept bits then overwrite.
    pub fn from_qee(&mut self, dst: Addr, w: u16, skip: u8, load: crate::arch::isa::QeeLoad) {
        self.floor(FloorKind::Qee {
            bits: u32::from(skip) + u32::from(w),
        });
        self.v.program.load_qee(load);
        let guard = (0..u16::from(skip)).map(|_| 0);
        for j in guard.chain(0..w) {
            self.v.program.alu(Alu::new(
                crate::arch::isa::tt::B,
                crate::arch::isa::tt::C,
                Dst::Mem(dst + j),
                0,
                SrcB::Qee,
            ));
        }
    }

    /// One step of a restoring recurrence (division, square root): the trial subtraction
    /// `a − b` over positions `0..=top` (borrow in the carry), its no-borrow bit stored at
    /// `out`, and the new remainder — the difference where there was no borrow, `a` restored
    /// where there was — in the difference's own `rw` bits at `dt` (`None`: the last step
    /// keeps no remainder, and the result is 0).
    fn restoring_step(
        &mut self,
        a: impl Fn(i64) -> Bit,
        b: impl Fn(i64) -> Bit,
        top: i64,
        dt: Option<Addr>,
        rw: u16,
        out: Addr,
    ) -> Src {
        self.set_carry(true);
        self.chain(
            &a,
            b,
            0,
            top,
            |j| dt.filter(|_| j < i64::from(rw)).map(|dt| dt + j as u16),
            |a, b, c| sum3(a, !b, c),
            |a, b, c| sum3(a, !b, c).1,
        );
        self.store_carry(out, false);
        let Some(dt) = dt else {
            return Src::Const(0);
        };
        for j in 0..i64::from(rw) {
            self.op(
                Bit::Mem(dt + j as u16),
                a(j),
                Some(dt + j as u16),
                |a, b, c| (if c { a } else { b }, c),
            );
        }
        Src::field(dt, rw, false)
    }

    /// `q = floor(n / d)` for a non-negative operand `n` and an unsigned divisor field `d`
    /// (`d ≥ 1`, `d < 2^wd`), by restoring division from quotient bit `wq − 1` down (the
    /// caller guarantees `q < 2^wq`, so `n / 2^wq < d`: the first partial remainder is a view
    /// of `n`'s upper bits). Each step subtracts for the borrow (`wd + 1` positions, the
    /// constant top folded: `wd` clocks when `d` is a field), stores the quotient bit (1)
    /// and selects the new remainder into the difference's own bits — only the bits a
    /// remainder can have there, `min(wd, bits of n above the step)` — so two remainders are
    /// live at most and the top steps are short. The last step keeps no remainder.
    pub fn div_floor(&mut self, name: &str, n: Src, d: Src, wd: u16, wq: u16) -> Src {
        self.floor(FloorKind::Div {
            q: u32::from(wq),
            n: u32::from(wd),
        });
        let q = self.field(format!("{name} quotient"), wq, false, Role::Value);
        // n < 2^nbits (n ≥ 0).
        let nbits = n.signed_bits() - 1;
        let mut r = n.shifted(-i32::from(wq));
        for i in (0..wq).rev() {
            let ni = n.bit(i64::from(i));
            let t = move |j: i64, r: &Src| if j == 0 { ni } else { r.bit(j - 1) };
            // The new remainder is at most t = floor(n / 2^i) and below d.
            let rw = (nbits - i64::from(i)).clamp(0, i64::from(wd)) as u16;
            let rw = if i > 0 { rw } else { 0 };
            let dt =
                (rw > 0).then(|| self.field(format!("{name} remainder"), rw, false, Role::Value));
            let rr = r;
            r = self.restoring_step(|j| t(j, &rr), |j| d.bit(j), i64::from(wd), dt, rw, q + i);
        }
        Src::field(q, wq, false)
    }

    /// `dst[0..w) = sign ? −x : x` (two's complement), one clock per bit: `(x ⊕ s) + s`,
    /// where the first position reads the sign as an operand instead of loading it into the
    /// carry (there `c = s`, so the sum bit is `x₀` and the carry `¬x₀ ∧ s`).
    pub fn cond_negate(&mut self, dst: Addr, w: u16, x: Src, sign: Bit) {
        self.floor(FloorKind::Add { n: u32::from(w) });
        if w == 0 {
            return;
        }
        match sign {
            Bit::K(s) => {
                self.set_carry(s);
                self.op(x.bit(0), sign, Some(dst), |a, s, c| {
                    (a ^ s ^ c, (a ^ s) & c)
                });
            }
            Bit::Mem(_) => self.op(x.bit(0), sign, Some(dst), |a, s, _| (a, !a & s)),
        }
        for j in 1..i64::from(w) {
            self.op(x.bit(j), sign, Some(dst + j as u16), |a, s, c| {
                (a ^ s ^ c, (a ^ s) & c)
            });
        }
    }

    /// `dst[0..w) = ⌊((x ⊕ s) + 1) / 2⌋` for a non-negative `x`: with `s` clear
    /// `⌊(x + 1) / 2⌋`, with `s` set `⌊(−x) / 2⌋ = −⌊(x + 1) / 2⌋` (`x ⊕ 1 = −x − 1`). So a
    /// quotient with one bit more is rounded to nearest and given the sign in one carry chain,
    /// one clock per position (`w + 1`: the dropped low bit's carry first).
    pub fn round_half_negate(&mut self, dst: Addr, w: u16, x: Src, sign: Bit) {
        self.floor(FloorKind::Add { n: u32::from(w) });
        self.set_carry(true);
        for j in 0..=i64::from(w) {
            let d = (j > 0).then(|| dst + (j - 1) as u16);
            self.op(x.bit(j), sign, d, |a, s, c| (a ^ s ^ c, (a ^ s) & c));
        }
    }

    /// `r = floor(sqrt(y))` for a non-negative operand with `wy` significant bits, by the
    /// restoring digit recurrence, one root bit per step from the top: subtract `4·root + 1`
    /// from the remainder with the next two radicand bits for the borrow (the constant top
    /// folded), store the root bit, select the new remainder — which has at most
    /// `min(R − k + 1, wy − 2k)` bits at step `k` of `R` — into the difference's bits. The
    /// last step keeps no remainder.
    pub fn isqrt(&mut self, name: &str, y: Src, wy: u16) -> Src {
        self.floor(FloorKind::Sqrt { n: u32::from(wy) });
        let wr = wy.div_ceil(2).max(1);
        let root = self.field(format!("{name} root"), wr, false, Role::Value);
        let mut rem = Src::Const(0);
        for k in (0..wr).rev() {
            let wx = wr - k + 2;
            let kk = i64::from(k);
            let x = move |j: i64, rem: &Src| match j {
                0 => y.bit(2 * kk),
                1 => y.bit(2 * kk + 1),
                _ => rem.bit(j - 2),
            };
            // T = 4·root_so_far + 1: root bits above k, read through a flooring view.
            let so_far = Src::Field {
                start: root,
                width: wr,
                signed: false,
                shift: -(i32::from(k) + 1),
            };
            let tb = move |j: i64| match j {
                0 => Bit::K(true),
                1 => Bit::K(false),
                _ => so_far.bit(j - 2),
            };
            let rw = if k > 0 {
                (i64::from(wr - k) + 1).min(i64::from(wy) - 2 * kk).max(0) as u16
            } else {
                0
            };
            let d =
                (rw > 0).then(|| self.field(format!("{name} remainder"), rw, false, Role::Value));
            let rr = rem;
            rem = self.restoring_step(|j| x(j, &rr), tb, i64::from(wx) - 1, d, rw, root + k);
        }
        Src::field(root, wr, false)
    }
}

/// The angle constants of [`Serial::atan2`]: `atan(2^-i)` in units of `2^-zf` turns, rounded
/// to nearest (f64 once, on the graphics processor: the same integers on every host, since
/// `atan` of a power of two is far from a rounding boundary at these widths).
pub fn cordic_angles(iters: u32, zf: u32) -> Vec<i128> {
    (0..iters)
        .map(|i| {
            let a = (2f64.powi(-(i as i32))).atan() / std::f64::consts::TAU;
            (a * 2f64.powi(zf as i32)).round() as i128
        })
        .collect()
}

/// The CORDIC gain of `iters` vectoring steps, `Π √(1 + 2^-2i)` (the magnitude
/// [`Serial::atan2`] returns is the input's times this, less the shifts' floors).
pub fn cordic_gain(iters: u32) -> f64 {
    (0..iters)
        .map(|i| (1.0 + 2f64.powi(-2 * i as i32)).sqrt())
        .product()
}

/// What [`Serial::atan2`] computes, as integers: the angle of `(x, y)` in units of `2^-zf`
/// turns (within about `±½` turn; `x < 0` is first turned by a half turn, toward the sign of
/// `y`: `+½` for `y ≥ 0`, `−½` below) and the vector's final `x` (the magnitude times the
/// gain, floors included), after `iters` vectoring steps with floored shifts:
/// `s = (y < 0)`, `x += ±(y >> i)`, `y −= ±(x >> i)`, `z += ±a_i` (`+` where `s` is 0).
pub fn atan2_model(y: i128, x: i128, iters: u32, zf: u32) -> (i128, i128) {
    let a = cordic_angles(iters, zf);
    let half = 1i128 << (zf - 1);
    let (mut x, mut y, mut z) = if x < 0 {
        (-x, -y, if y >= 0 { half } else { -half })
    } else {
        (x, y, 0)
    };
    for (i, ai) in a.iter().enumerate() {
        let (xs, ys) = (x >> i, y >> i);
        if y < 0 {
            (x, y, z) = (x - ys, y + xs, z - ai);
        } else {
            (x, y, z) = (x + ys, y - xs, z + ai);
        }
    }
    (z, x)
}

/// What [`Serial::asin`] computes: `atan2(y, ⌊√(one² − y²)⌋)` by [`atan2_model`] (`|y| ≤ one`).
pub fn asin_model(y: i128, one: i128, iters: u32, zf: u32) -> i128 {
    let c = one * one - y * y;
    let mut r = (c.max(0) as f64).sqrt() as i128;
    while r * r > c {
        r -= 1;
    }
    while (r + 1) * (r + 1) <= c {
        r += 1;
    }
    atan2_model(y, r.max(0), iters, zf).0
}

/// The outputs of [`Serial::atan2`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cordic {
    /// The angle, signed, in units of `2^-zf` turns (`zf + 2` bits, more for very few
    /// fraction bits).
    pub angle: Src,
    /// The final `x`: `|(x, y)|` times the gain (unsigned).
    pub magnitude: Src,
}

impl Serial {
    /// `atan2(y, x)` by CORDIC vectoring, exactly [`atan2_model`]: `x` and `y` hold at most
    /// `w` signed bits. The shifts are free (address offsets), so each of the `iters` steps
    /// is additions only; the vector is kept as `x ≥ 0` and `y` as its one's-complement
    /// magnitude `v = y ⊕ s` with its sign `s`, which makes both updates plain additions
    /// with the carry preset: `x' = x + (v >> i) + s`, and `y' = (v − (x >> i)) ⊕ s`, whose
    /// next `v` is the difference `D` xor its own sign and whose next sign is `s ⊕ sign(D)`
    /// — the xor with `s` never materializes. `z ± a_i` is one clock per angle bit (the
    /// constant's bit xor `s` in the table). Clocks: the half-turn `2(w+2) + 3`, then per
    /// step about `3(w+2) + zf + 2`.
    pub fn atan2(&mut self, name: &str, y: Src, x: Src, w: u16, iters: u16, zf: u16) -> Cordic {
        self.floor(FloorKind::Cordic {
            iters: u32::from(iters),
            n: u32::from(w),
            z: u32::from(zf),
        });
        self.mute += 1;
        let out = self.vectoring(name, y, x, w, iters, zf);
        self.mute -= 1;
        out
    }

    fn vectoring(&mut self, name: &str, y: Src, x: Src, w: u16, iters: u16, zf: u16) -> Cordic {
        // |x|, |y| ≤ K·√2·2^(w−1) (< 2.33·2^(w−1)) plus one unit per step from the floors
        // (an `x − (−1 >> i)` adds 1 however far it shifts): `w + 2` bits unless the steps
        // outnumber the units.
        let reach = (2.33 * 2f64.powi(i32::from(w) - 1)).ceil() as i128 + i128::from(iters) + 1;
        let ww = ((128 - reach.leading_zeros()) as u16 + 1).max(w + 2);
        let top = i64::from(ww) + 64;
        let sx = x.bit(top);
        let xf = self.field(format!("{name} x"), ww, false, Role::Value);
        self.cond_negate(xf, ww - 1, x, sx);
        let y0 = self.field(format!("{name} y"), ww, true, Role::Value);
        self.cond_negate(y0, ww, y, sx);
        let s = self.field(format!("{name} sign"), 1, false, Role::Value);
        let sy = Bit::Mem(y0 + ww - 1);
        self.op(sy, Bit::K(false), Some(s), |a, _, c| (a, c));
        // v = y ⊕ s over the bits below the sign.
        for j in 0..ww - 1 {
            self.op(Bit::Mem(y0 + j), sy, Some(y0 + j), |a, b, c| (a ^ b, c));
        }
        // z = the half turn toward y's sign where x < 0, else 0.
        // |z| ≤ ½ turn + Σ a_i (< 0.78 turn, plus the constants' roundings).
        let angles = cordic_angles(u32::from(iters), u32::from(zf));
        let zmax = (1i128 << (zf - 1)) + angles.iter().sum::<i128>();
        let zw = ((128 - zmax.leading_zeros()) as u16 + 1).max(zf + 2);
        let z = self.field(format!("{name} angle"), zw, true, Role::Value);
        for j in 0..zw {
            match j {
                _ if j + 1 == zf => self.op(sx, Bit::K(false), Some(z + j), |a, _, c| (a, c)),
                _ if j >= zf => self.op(sx, y.bit(top), Some(z + j), |a, b, c| (a & b, c)),
                _ => self.op(Bit::K(false), Bit::K(false), Some(z + j), |_, _, c| {
                    (false, c)
                }),
            }
        }
        let xs = Src::field(xf, ww - 1, false);
        let mut v = Src::field(y0, ww - 1, false);
        for (i, &ai) in angles.iter().enumerate() {
            let last = i + 1 == angles.len();
            let d = (!last).then(|| {
                let d = self.field(format!("{name} y{}", i + 1), ww, true, Role::Value);
                self.add(d, ww, v, xs.shifted(-(i as i32)), true, 0);
                d
            });
            // x += (v >> i) + s.
            self.load_carry(Bit::Mem(s));
            let vi = v.shifted(-(i as i32));
            for j in 0..i64::from(ww - 1) {
                self.op(xs.bit(j), vi.bit(j), Some(xf + j as u16), |a, b, c| {
                    sum3(a, b, c)
                });
            }
            // z += (a_i ⊕ s) + s: at bit 0 the carry-in is s itself, read as the operand.
            for j in 0..i64::from(zw) {
                let k = (ai >> j.min(127)) & 1 == 1;
                let zb = Bit::Mem(z + j as u16);
                if j == 0 {
                    self.op(zb, Bit::Mem(s), Some(z), move |a, s, _| sum3(a, k ^ s, s));
                } else {
                    self.op(zb, Bit::Mem(s), Some(z + j as u16), move |a, s, c| {
                        sum3(a, k ^ s, c)
                    });
                }
            }
            if let Some(d) = d {
                let sd = Bit::Mem(d + ww - 1);
                self.op(Bit::Mem(s), sd, Some(s), |a, b, c| (a ^ b, c));
                for j in 0..ww - 1 {
                    self.op(Bit::Mem(d + j), sd, Some(d + j), |a, b, c| (a ^ b, c));
                }
                v = Src::field(d, ww - 1, false);
            }
        }
        Cordic {
            angle: Src::field(z, zw, true),
            magnitude: xs,
        }
    }

    /// `asin(y / one)` in units of `2^-zf` turns, exactly [`asin_model`]: `|y| ≤ one`, `y`
    /// of at most `w` signed bits, `one = 2^f ≤ 2^(w − 1)`; `√(one² − y²)` by the exact
    /// accumulator and [`Serial::isqrt`], then [`Serial::atan2`] (its `x ≥ 0`, so no half
    /// turn).
    pub fn asin(&mut self, name: &str, y: Src, one: i128, w: u16, iters: u16, zf: u16) -> Src {
        let cw = (2 * w).max(2);
        let c = self.accumulate(
            &format!("{name} 1 − y²"),
            &[
                Term::lin(Src::Const(one * one), 0),
                Term::prod(y, y, 0).negated(),
            ],
            0,
            cw,
            true,
            false,
        );
        // c ≥ 0 for |y| ≤ one: read it unsigned.
        let c = match c {
            Src::Field {
                start,
                width,
                shift,
                ..
            } => Src::Field {
                start,
                width: width.min(cw - 1),
                signed: false,
                shift,
            },
            k => k,
        };
        let r = self.isqrt(&format!("{name} √(1 − y²)"), c, cw - 1);
        self.atan2(name, y, r, w + 1, iters, zf).angle
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csd_digits_sum_to_k() {
        for k in [-77i128, -1, 0, 1, 3, 7, 255, 1000, 12345] {
            let s: i128 = csd_digits(k)
                .iter()
                .map(|&(p, n)| if n { -(1i128 << p) } else { 1i128 << p })
                .sum();
            assert_eq!(s, k);
            let d = csd_digits(k);
            assert!(
                d.windows(2).all(|w| w[1].0 > w[0].0 + 1),
                "non-adjacent: {k}"
            );
        }
        assert_eq!(csd_digits(255).len(), 2);
    }
}
