//! The streaming routines: one pass (or two) over bit positions. Moves and constants, the QEE,
//! add and subtract with alignment shifts, negate, absolute value, bitwise logic, floor and
//! fraction, comparisons, select, min and max.

use super::bits::{Bit, Bits};
use super::stream::{Carry, KEEP, MapSpec, Reduce, Stream, conflicts, table};
use super::{Emitter, Loc, Operand, dst_map};
use crate::target::isa::{Alu, Dst, QeeLoad, SrcB, tt};

/// `x + y` (carry in 0).
pub(crate) const ADD: (u8, u8) = (tt::SUM, tt::CARRY);
/// `x − y` as `x + ¬y + 1` (carry in 1 = no borrow).
pub(crate) const SUB: (u8, u8) = (tt::DIFF, tt::NO_BORROW);

/// Conditional negate: `y ? −x : x` with the carry starting equal to `y`.
pub(crate) fn cneg() -> (u8, u8) {
    (table(|x, y, c| x ^ y ^ c), table(|x, y, c| (x ^ y) & c))
}

/// Equality so far, carried: `c & (x == y)`, carry in 1.
fn eq_table() -> u8 {
    table(|x, y, c| c & (x == y))
}

/// A comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

impl Cmp {
    fn symbol(self) -> &'static str {
        match self {
            Cmp::Lt => "<",
            Cmp::Le => "<=",
            Cmp::Gt => ">",
            Cmp::Ge => ">=",
            Cmp::Eq => "==",
            Cmp::Ne => "!=",
        }
    }

    /// The exact comparison (the reference semantics).
    pub fn eval(self, x: i128, y: i128) -> bool {
        match self {
            Cmp::Lt => x < y,
            Cmp::Le => x <= y,
            Cmp::Gt => x > y,
            Cmp::Ge => x >= y,
            Cmp::Eq => x == y,
            Cmp::Ne => x != y,
        }
    }
}

/// A bitwise operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Logic {
    And,
    Or,
    Xor,
    /// `x & !y`.
    AndNot,
}

fn op_bits(op: Operand) -> Bits {
    Bits::of_operand(op)
}

fn check_op(op: Operand) {
    if let Operand::Field { loc, shift } = op {
        assert!(loc.width <= 64, "routine operands are at most 64 bits");
        assert!(shift.unsigned_abs() <= 64, "operand shifts are at most 64");
    }
}

impl Emitter<'_> {
    /// Streams a pass into `dst` (result bit `drop + i` to bit `i`), staging the result in
    /// scratch when the pass would read a bit it has already overwritten.
    pub(crate) fn stream_into(&mut self, dst: Loc, drop: usize, s: &Stream) {
        if dst.width == 0 {
            return;
        }
        let out = dst_map(dst, drop);
        let plan = s.map(&MapSpec::plain(&out));
        if !conflicts(&plan.alus) {
            self.push_all(&plan.alus);
            return;
        }
        let tmp = self.take(dst.width, dst.signed);
        let plan = s.map(&MapSpec::plain(&dst_map(tmp, drop)));
        self.push_all(&plan.alus);
        self.copy_bits(dst, &Bits::of_loc(tmp));
        self.give(tmp);
    }

    /// `dst = src` (masked).
    pub(crate) fn copy_bits(&mut self, dst: Loc, src: &Bits) {
        let zero = Bits::zero();
        self.stream_into(
            dst,
            0,
            &Stream {
                f: tt::A,
                g: KEEP,
                x: src,
                y: &zero,
                carry: Carry::Unknown,
                unmasked: false,
            },
        );
    }

    fn two_op(
        &mut self,
        dst: Loc,
        (f, g): (u8, u8),
        x: Operand,
        y: Operand,
        carry: Carry,
        drop: u32,
    ) {
        check_op(x);
        check_op(y);
        let (xb, yb) = (op_bits(x), op_bits(y));
        self.stream_into(
            dst,
            drop as usize,
            &Stream {
                f,
                g,
                x: &xb,
                y: &yb,
                carry,
                unmasked: false,
            },
        );
    }

    /// `dst = floor(src · 2^shift)`: a left shift for `shift ≥ 0`, an arithmetic right shift
    /// (rounding toward −∞) for `shift < 0`; sign- or zero-extended by `src`'s signedness,
    /// modulo 2^dst.width. Clocks: `dst.width` (less the bits already in place).
    pub fn mov(&mut self, dst: Loc, src: Loc, shift: i32) -> u64 {
        let m = self.begin(|| format!("mov {} → {dst}", Operand::shifted(src, shift)));
        check_op(Operand::shifted(src, shift));
        self.copy_bits(dst, &Bits::of_loc(src).shifted(i64::from(shift)));
        self.end(m)
    }

    /// `dst = k` modulo 2^dst.width. Clocks: `dst.width`.
    pub fn set_const(&mut self, dst: Loc, k: i128) -> u64 {
        let m = self.begin(|| format!("set {dst} = {k}"));
        self.copy_bits(dst, &Bits::of_int(k));
        self.end(m)
    }

    /// `dst = k` in every PE, ignoring the enable register (for initialisation).
    /// Clocks: `dst.width`.
    pub fn set_const_unmasked(&mut self, dst: Loc, k: i128) -> u64 {
        let m = self.begin(|| format!("set.u {dst} = {k}"));
        let (kb, zero) = (Bits::of_int(k), Bits::zero());
        let s = Stream {
            f: tt::A,
            g: KEEP,
            x: &kb,
            y: &zero,
            carry: Carry::Unknown,
            unmasked: true,
        };
        let out = dst_map(dst, 0);
        let plan = s.map(&MapSpec::plain(&out));
        self.push_all(&plan.alus);
        self.end(m)
    }

    /// Loads the QEE with `load` and streams its value into `dst`: bit `i` of the delivered
    /// `load.bits`-bit two's-complement value for `i < load.bits`; above, `dst`'s signedness
    /// extends it (the delivered top bit, or 0). QEE bits beyond `dst.width` are not read.
    /// Clocks: `qee_setup_clocks + dst.width`.
    pub fn mov_from_qee(&mut self, dst: Loc, load: QeeLoad) -> u64 {
        let m = self.begin(|| format!("qee {:?}/{} → {dst}", load.coeffs, load.bits));
        self.program.load_qee(load);
        let n = dst.width.min(u16::from(load.bits));
        for i in 0..n {
            // The last delivered bit also goes to the carry when the rest extends it.
            let g = if i + 1 == n && dst.signed && dst.width > n {
                tt::B
            } else {
                KEEP
            };
            self.push(Alu::new(tt::B, g, Dst::Mem(dst.bit(i)), 0, SrcB::Qee));
        }
        for i in n..dst.width {
            let alu = if dst.signed && n > 0 {
                Alu::new(tt::C, KEEP, Dst::Mem(dst.bit(i)), 0, SrcB::Const(false))
            } else {
                Alu::new(tt::B, KEEP, Dst::Mem(dst.bit(i)), 0, SrcB::Const(false))
            };
            self.push(alu);
        }
        self.end(m)
    }

    /// `dst = a·2^sa + b·2^sb`. Clocks: `dst.width`.
    pub fn add(&mut self, dst: Loc, a: Loc, sa: u32, b: Loc, sb: u32) -> u64 {
        self.add_shr(dst, a, sa, b, sb, 0)
    }

    /// `dst = floor((a·2^sa + b·2^sb) / 2^r)`: the dropped low bits still carry.
    /// Clocks: `dst.width + max(0, r − max(sa, sb))` (see [`super::cost::add`]).
    pub fn add_shr(&mut self, dst: Loc, a: Loc, sa: u32, b: Loc, sb: u32, r: u32) -> u64 {
        self.add_ops(dst, sh(a, sa), sh(b, sb), r)
    }

    /// `dst = floor((x + y) / 2^r)` for any two operands.
    pub fn add_ops(&mut self, dst: Loc, x: Operand, y: Operand, r: u32) -> u64 {
        let m = self.begin(|| format!("add {x} + {y}{} → {dst}", shr_text(r)));
        self.two_op(dst, ADD, x, y, Carry::Known(false), r);
        self.end(m)
    }

    /// `dst = a·2^sa − b·2^sb`. Clocks: `dst.width`.
    pub fn sub(&mut self, dst: Loc, a: Loc, sa: u32, b: Loc, sb: u32) -> u64 {
        self.sub_shr(dst, a, sa, b, sb, 0)
    }

    /// `dst = floor((a·2^sa − b·2^sb) / 2^r)`. Clocks: `dst.width + max(0, r − sb)`.
    pub fn sub_shr(&mut self, dst: Loc, a: Loc, sa: u32, b: Loc, sb: u32, r: u32) -> u64 {
        self.sub_ops(dst, sh(a, sa), sh(b, sb), r)
    }

    /// `dst = floor((x − y) / 2^r)` for any two operands.
    pub fn sub_ops(&mut self, dst: Loc, x: Operand, y: Operand, r: u32) -> u64 {
        let m = self.begin(|| format!("sub {x} − {y}{} → {dst}", shr_text(r)));
        self.two_op(dst, SUB, x, y, Carry::Known(true), r);
        self.end(m)
    }

    /// `dst = a + k`. Clocks: `dst.width` at most (constant low zeros of k are copies).
    pub fn add_const(&mut self, dst: Loc, a: Loc, k: i128) -> u64 {
        self.add_ops(dst, a.into(), Operand::Const(k), 0)
    }

    /// `dst = k − a`. Clocks: `dst.width` at most.
    pub fn rsub_const(&mut self, dst: Loc, k: i128, a: Loc) -> u64 {
        self.sub_ops(dst, Operand::Const(k), a.into(), 0)
    }

    /// `dst = −a`. Clocks: `dst.width`.
    pub fn neg(&mut self, dst: Loc, a: Loc) -> u64 {
        let m = self.begin(|| format!("neg {a} → {dst}"));
        self.two_op(dst, SUB, Operand::Const(0), a.into(), Carry::Known(true), 0);
        self.end(m)
    }

    /// `dst = |a|` (a copy for unsigned `a`). Clocks: `dst.width`.
    pub fn abs(&mut self, dst: Loc, a: Loc) -> u64 {
        let m = self.begin(|| format!("abs {a} → {dst}"));
        self.abs_bits(dst, &Bits::of_loc(a), a);
        self.end(m)
    }

    /// `dst = sign(a) ? −x : x` where the sign is `a`'s (so `x = a` gives `|a|`).
    pub(crate) fn abs_bits(&mut self, dst: Loc, x: &Bits, a: Loc) {
        if !a.signed || a.width == 0 {
            self.copy_bits(dst, x);
            return;
        }
        let sign = a.bit(a.width - 1);
        let (f, g) = cneg();
        let y = Bits::splat(Bit::Mem(sign));
        self.stream_into(
            dst,
            0,
            &Stream {
                f,
                g,
                x,
                y: &y,
                carry: Carry::Equals(sign),
                unmasked: false,
            },
        );
    }

    /// `dst = x op y`, bit by bit on the extended two's-complement values. Clocks: `dst.width`.
    pub fn logic(&mut self, dst: Loc, op: Logic, x: Operand, y: Operand) -> u64 {
        let m = self.begin(|| format!("{op:?} {x}, {y} → {dst}").to_lowercase());
        let f = match op {
            Logic::And => tt::AND,
            Logic::Or => tt::OR,
            Logic::Xor => tt::XOR,
            Logic::AndNot => tt::ANDN,
        };
        self.two_op(dst, (f, KEEP), x, y, Carry::Unknown, 0);
        self.end(m)
    }

    /// `dst = !x` (bitwise; for a 1-bit flag, logical not). Clocks: `dst.width`.
    pub fn not(&mut self, dst: Loc, x: Operand) -> u64 {
        let m = self.begin(|| format!("not {x} → {dst}"));
        self.two_op(
            dst,
            (tt::NOT_A, KEEP),
            x,
            Operand::Const(0),
            Carry::Unknown,
            0,
        );
        self.end(m)
    }

    /// `dst = floor(a / 2^f) · 2^f`: `a` with its low `f` bits cleared. Clocks: `dst.width`.
    pub fn floor(&mut self, dst: Loc, a: Loc, frac_bits: u32) -> u64 {
        let m = self.begin(|| format!("floor {a} frac {frac_bits} → {dst}"));
        let f = frac_bits as usize;
        let src = Bits::of_loc(a);
        let low = (0..f.max(src.extent()))
            .map(|p| if p < f { Bit::Const(false) } else { src.at(p) })
            .collect();
        self.copy_bits(dst, &Bits::new(low, src.high()));
        self.end(m)
    }

    /// `dst = a − floor(a / 2^f) · 2^f = a mod 2^f` (the low `f` bits, non-negative).
    /// Clocks: `dst.width`.
    pub fn fract(&mut self, dst: Loc, a: Loc, frac_bits: u32) -> u64 {
        let m = self.begin(|| format!("fract {a} frac {frac_bits} → {dst}"));
        let src = Bits::of_loc(a);
        self.copy_bits(dst, &src.window(0, frac_bits as usize));
        self.end(m)
    }

    /// `flag = (x cmp y)` on the exact values (any signedness, widths and shifts): bit 0 of
    /// `flag` is 1 or 0 and its other bits are cleared. Clocks: one per bit position from the
    /// lowest that matters to the highest memory bit read, e.g. `max(wa, wb)` for two
    /// unshifted fields (see [`super::cost::compare`]), plus `flag.width − 1`.
    pub fn compare(&mut self, flag: Loc, cmp: Cmp, x: Operand, y: Operand) -> u64 {
        let m = self.begin(|| format!("cmp {x} {} {y} → {flag}", cmp.symbol()));
        assert!(flag.width >= 1, "a flag needs a bit");
        check_op(x);
        check_op(y);
        let (xb, yb) = (op_bits(x), op_bits(y));
        let (s, inv) = compare_stream(cmp, &xb, &yb);
        let plan = s.reduce(0, Reduce::Flag(flag.start, inv));
        self.push_all(&plan.alus);
        if flag.width > 1 {
            self.copy_bits(Loc::unsigned(flag.start + 1, flag.width - 1), &Bits::zero());
        }
        self.end(m)
    }

    /// `flag = (a < b)`.
    pub fn lt(&mut self, flag: Loc, a: impl Into<Operand>, b: impl Into<Operand>) -> u64 {
        self.compare(flag, Cmp::Lt, a.into(), b.into())
    }

    /// `flag = (a <= b)`.
    pub fn le(&mut self, flag: Loc, a: impl Into<Operand>, b: impl Into<Operand>) -> u64 {
        self.compare(flag, Cmp::Le, a.into(), b.into())
    }

    /// `flag = (a == b)`.
    pub fn eq(&mut self, flag: Loc, a: impl Into<Operand>, b: impl Into<Operand>) -> u64 {
        self.compare(flag, Cmp::Eq, a.into(), b.into())
    }

    /// `flag = (a cmp k)`.
    pub fn cmp_const(&mut self, flag: Loc, cmp: Cmp, a: Loc, k: i128) -> u64 {
        self.compare(flag, cmp, a.into(), Operand::Const(k))
    }

    /// `dst = flag ? x : y` (bit 0 of `flag`). Clocks: `dst.width + 1` (the flag is loaded into
    /// the carry), or `dst.width` when an operand's constant bits leave room to read the
    /// flag as operand B.
    pub fn select(&mut self, dst: Loc, flag: Loc, x: Operand, y: Operand) -> u64 {
        let m = self.begin(|| format!("select {flag} ? {x} : {y} → {dst}"));
        assert!(flag.width >= 1, "a flag needs a bit");
        self.two_op(dst, (tt::SEL, KEEP), x, y, Carry::Equals(flag.start), 0);
        self.end(m)
    }

    /// `dst = min(x, y)`. Clocks: the compare's (without a flag write) plus `dst.width`.
    pub fn min(&mut self, dst: Loc, x: Operand, y: Operand) -> u64 {
        let m = self.begin(|| format!("min {x}, {y} → {dst}"));
        self.min_max(dst, x, y, true);
        self.end(m)
    }

    /// `dst = max(x, y)`. Clocks as [`Emitter::min`].
    pub fn max(&mut self, dst: Loc, x: Operand, y: Operand) -> u64 {
        let m = self.begin(|| format!("max {x}, {y} → {dst}"));
        self.min_max(dst, x, y, false);
        self.end(m)
    }

    fn min_max(&mut self, dst: Loc, x: Operand, y: Operand, min: bool) {
        check_op(x);
        check_op(y);
        if dst.width == 0 {
            return;
        }
        let (xb, yb) = (op_bits(x), op_bits(y));
        let plan_into = |dst: Loc| {
            // carry = x < y; then dst = carry ? (min: x, max: y) : the other.
            let (s, inv) = compare_stream(Cmp::Lt, &xb, &yb);
            let c = s.reduce(0, Reduce::Carry(inv));
            let (p, q) = if min { (&xb, &yb) } else { (&yb, &xb) };
            let out = dst_map(dst, 0);
            let s = Stream {
                f: tt::SEL,
                g: KEEP,
                x: p,
                y: q,
                carry: c.carry,
                unmasked: false,
            };
            let mut alus = c.alus;
            alus.extend(s.map(&MapSpec::plain(&out)).alus);
            alus
        };
        let alus = plan_into(dst);
        if !conflicts(&alus) {
            self.push_all(&alus);
            return;
        }
        let tmp = self.take(dst.width, dst.signed);
        let alus = plan_into(tmp);
        self.push_all(&alus);
        self.copy_bits(dst, &Bits::of_loc(tmp));
        self.give(tmp);
    }
}

/// The stream that decides `x cmp y` (masked), and whether its value is to be inverted.
pub(crate) fn compare_stream<'a>(cmp: Cmp, x: &'a Bits, y: &'a Bits) -> (Stream<'a>, bool) {
    // x < y is the sign of x − y, found above every operand bit.
    let (tables, p, q, inv) = match cmp {
        Cmp::Lt => (SUB, x, y, false),
        Cmp::Ge => (SUB, x, y, true),
        Cmp::Gt => (SUB, y, x, false),
        Cmp::Le => (SUB, y, x, true),
        Cmp::Eq => ((eq_table(), eq_table()), x, y, false),
        Cmp::Ne => ((eq_table(), eq_table()), x, y, true),
    };
    let s = Stream {
        f: tables.0,
        g: tables.1,
        x: p,
        y: q,
        carry: Carry::Known(true),
        unmasked: false,
    };
    (s, inv)
}

fn sh(loc: Loc, s: u32) -> Operand {
    Operand::shifted(loc, s as i32)
}

fn shr_text(r: u32) -> String {
    if r == 0 {
        String::new()
    } else {
        format!(" >> {r}")
    }
}
