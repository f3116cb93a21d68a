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
//! NOTE: written before the `routines` branch had any commit; its routines should replace
//! these where they compute the same function at lower cost (see the report).

use super::vprog::{Role, VField, VProgram};
use crate::span::Span;
use crate::target::isa::{Addr, Alu, Dst, SrcB};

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
            0x00 => Some(false),
            0xff => Some(true),
            _ => None,
        };
        if d == Dst::None && new_carry.is_some() {
            // Only the carry changes, to a known value: nothing to emit.
            self.carry = new_carry;
            return;
        }
        let mut alu = Alu::new(f, g, d, a, b);
        if new_carry.is_some() {
            // Leave the register alone; the emitter remembers the value.
            alu.g = crate::target::isa::tt::C;
        }
        if unmasked {
            alu = alu.unmasked();
        }
        self.v.program.alu(alu);
        self.carry = new_carry;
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

    /// `C = (x < y)` exactly (any signs, widths and shifts).
    pub fn less_into_carry(&mut self, x: Src, y: Src) {
        let top = x.signed_bits().max(y.signed_bits());
        let start = x.low().min(y.low()).min(top);
        self.set_carry(true);
        for j in start..top {
            self.op(x.bit(j), y.bit(j), None, |a, b, c| {
                let b = !b;
                (false, (a & b) | (c & (a ^ b)))
            });
        }
        // Bit `top` of the (top + 1)-bit difference is its sign: x < y.
        self.op(x.bit(top), y.bit(top), None, |a, b, c| (false, a ^ !b ^ c));
    }

    /// `C = (x == y)`.
    pub fn equal_into_carry(&mut self, x: Src, y: Src) {
        let top = x.signed_bits().max(y.signed_bits());
        let start = x.low().min(y.low()).min(top);
        self.set_carry(true);
        for j in start..=top {
            self.op(x.bit(j), y.bit(j), None, |a, b, c| (false, c & (a == b)));
        }
    }

    /// `dst[0..w) = C ? x : y` bits `shift..shift + w` of the operands (carry kept).
    pub fn select_by_carry(&mut self, dst: Addr, w: u16, x: Src, y: Src) {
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
        for j in 0..i64::from(w) {
            self.op(x.bit(j), y.bit(j), Some(dst + j as u16), move |a, b, c| {
                (f(a, b), c)
            });
        }
    }

    /// Copies bits `0..w` of `x` into `dst`.
    pub fn copy(&mut self, dst: Addr, w: u16, x: Src) {
        self.bitwise(dst, w, x, Src::Const(0), |a, _| a);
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

    /// `E = E & M[bit]` (masked write to the enable register).
    fn narrow_enable(&mut self, bit: Addr) {
        self.op_to(
            Bit::Mem(bit),
            Bit::K(false),
            Dst::Enable,
            false,
            |a, _, c| (a, c),
        );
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

    /// An exact sum of terms, rounded: `floor((Σ terms + bias) / 2^drop)` with `bias =
    /// 2^(drop−1)` when `half_up` (ties up), as a `w`-bit field. Returns the result's operand
    /// (a window of the accumulator: no copy).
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
        // Expand terms into passes: linear passes (±x·2^p) and masked rows.
        let mut passes: Vec<Pass> = Vec::new();
        for t in terms {
            let sh = t.shift;
            match (t.x, t.y) {
                (Src::Const(a), None) => constant += shift_const(if t.neg { -a } else { a }, sh),
                (Src::Const(a), Some(Src::Const(b))) => {
                    constant += shift_const(if t.neg { -(a * b) } else { a * b }, sh)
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
        let width = (top - lo).max(1) as u16;
        let acc = self.field(name, width, signed, Role::Value);
        let accb = |j: i64| Bit::Mem(acc + (j - lo) as u16);
        // The first pass also writes the constant into every accumulator bit. A row pass
        // can be first when its bit is ANDed in (unmasked), so any pass can.
        for (i, pass) in passes.iter().enumerate() {
            match *pass {
                Pass::Lin { x, pos, neg } => {
                    let first = i == 0;
                    let start = if first { lo } else { (x.low() + pos).max(lo) };
                    self.set_carry(neg);
                    for j in start..top {
                        let xb = x.bit(j - pos);
                        if first {
                            let kb = Bit::K((constant >> j.clamp(0, 127)) & 1 == 1);
                            // acc = constant ± term: A = term bit, constant folded.
                            let Bit::K(kv) = kb else { unreachable!() };
                            self.op(
                                xb,
                                Bit::K(false),
                                Some(acc + (j - lo) as u16),
                                move |a, _, c| {
                                    let a = a ^ neg;
                                    sum3(a, kv, c)
                                },
                            );
                        } else {
                            self.op(accb(j), xb, Some(acc + (j - lo) as u16), move |a, b, c| {
                                sum3(a, b ^ neg, c)
                            });
                        }
                    }
                }
                Pass::Row {
                    x,
                    bit,
                    pos,
                    neg,
                    one,
                } => {
                    // The row's operand bit j: x's, or the constant 1 of a square's row.
                    let xbit = |j: i64| {
                        if one == Some(j - pos) {
                            Bit::K(true)
                        } else {
                            x.bit(j - pos)
                        }
                    };
                    if i == 0 {
                        // acc = constant ± (x·bit)·2^pos, unmasked by the bit: AND it in.
                        self.set_carry(neg);
                        for j in lo..top {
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
                        let vis = self.vis();
                        self.narrow_enable(bit);
                        let low = x.low().min(one.unwrap_or(i64::MAX / 4));
                        let start = (low + pos).max(lo);
                        self.set_carry(neg);
                        for j in start..top {
                            let xb = xbit(j);
                            self.op(accb(j), xb, Some(acc + (j - lo) as u16), move |a, b, c| {
                                sum3(a, b ^ neg, c)
                            });
                        }
                        self.restore_enable(vis);
                    }
                }
            }
            if i == 0 {
                constant = 0;
            }
        }
        if constant != 0 {
            // Only reachable when the constant was folded after the first pass (never).
            unreachable!("accumulator constant left over");
        }
        Src::Field {
            start: acc + (drop - lo) as u16,
            width: w,
            signed,
            shift: 0,
        }
    }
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
    /// Copies a QEE expression's `w` low bits into `dst` (`qee_setup_clocks + w`).
    pub fn from_qee(&mut self, dst: Addr, w: u16, load: crate::target::isa::QeeLoad) {
        self.v.program.load_qee(load);
        for j in 0..w {
            self.v.program.alu(Alu::new(
                crate::target::isa::tt::B,
                crate::target::isa::tt::C,
                Dst::Mem(dst + j),
                0,
                SrcB::Qee,
            ));
        }
    }

    /// `q = floor(n / d)` for a non-negative operand `n` and an unsigned divisor field `d`
    /// (`d ≥ 1`, `d < 2^wd`), by restoring division from quotient bit `wq − 1` down (the
    /// caller guarantees `q < 2^wq`, so `n / 2^wq < d`: the first partial remainder is a view
    /// of `n`'s upper bits). Each step subtracts (`wd + 1` clocks) and selects the new
    /// remainder into the difference's own bits (`wd` clocks), so two remainders are live at
    /// most.
    pub fn div_floor(&mut self, name: &str, n: Src, d: Src, wd: u16, wq: u16) -> Src {
        let q = self.field(format!("{name} quotient"), wq, false, Role::Value);
        let mut r = n.shifted(-i32::from(wq));
        for i in (0..wq).rev() {
            let ni = n.bit(i64::from(i));
            let t = |j: i64, r: &Src| if j == 0 { ni } else { r.bit(j - 1) };
            let dt = self.field(format!("{name} remainder"), wd, false, Role::Value);
            self.set_carry(true);
            for j in 0..=i64::from(wd) {
                let dst = (j < i64::from(wd)).then(|| dt + j as u16);
                self.op(t(j, &r), d.bit(j), dst, |a, b, c| sum3(a, !b, c));
            }
            self.store_carry(q + i, false);
            if i > 0 {
                // No borrow: keep the difference; else restore `t` into the same bits.
                for j in 0..i64::from(wd) {
                    self.op(
                        Bit::Mem(dt + j as u16),
                        t(j, &r),
                        Some(dt + j as u16),
                        |a, b, c| (if c { a } else { b }, c),
                    );
                }
                r = Src::field(dt, wd, false);
            }
        }
        Src::field(q, wq, false)
    }

    /// `dst[0..w) = sign ? −x : x` (two's complement), one clock per bit plus one to load
    /// the sign into the carry: `(x ⊕ s) + s`.
    pub fn cond_negate(&mut self, dst: Addr, w: u16, x: Src, sign: Bit) {
        self.load_carry(sign);
        for j in 0..i64::from(w) {
            self.op(x.bit(j), sign, Some(dst + j as u16), |a, s, c| {
                (a ^ s ^ c, (a ^ s) & c)
            });
        }
    }

    /// `r = floor(sqrt(y))` for a non-negative operand with `wy` significant bits, by the
    /// restoring digit recurrence, one root bit per step from the top.
    pub fn isqrt(&mut self, name: &str, y: Src, wy: u16) -> Src {
        let wr = wy.div_ceil(2).max(1);
        let root = self.field(format!("{name} root"), wr, false, Role::Value);
        let mut rem = Src::Const(0);
        for k in (0..wr).rev() {
            let wx = wr - k + 2;
            let kk = i64::from(k);
            let x = |j: i64, rem: &Src| match j {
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
            let tb = |j: i64| match j {
                0 => Bit::K(true),
                1 => Bit::K(false),
                _ => so_far.bit(j - 2),
            };
            let d = self.field(format!("{name} remainder"), wx, false, Role::Value);
            self.set_carry(true);
            for j in 0..i64::from(wx) {
                self.op(x(j, &rem), tb(j), Some(d + j as u16), |a, b, c| {
                    sum3(a, !b, c)
                });
            }
            self.store_carry(root + k, false);
            if k > 0 {
                // No borrow: keep the difference; else restore into the same bits.
                for j in 0..i64::from(wx) {
                    self.op(
                        Bit::Mem(d + j as u16),
                        x(j, &rem),
                        Some(d + j as u16),
                        |a, b, c| (if c { a } else { b }, c),
                    );
                }
                rem = Src::field(d, wx, false);
            }
        }
        Src::field(root, wr, false)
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
