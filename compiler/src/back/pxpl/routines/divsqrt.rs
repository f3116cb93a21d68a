//! Division and square root by restoring digit recurrence.
//!
//! Each result digit takes two passes on a 3-input ALU: a trial compare of the partial
//! remainder's window against the divisor (or the root's trial subtrahend), run in every PE
//! and ending in the digit itself, then the subtraction, masked by that digit (the digit is
//! loaded into the enable register outright, since only scratch bits are written under it;
//! the outer mask is saved first and restored after). Only the window of the remainder that
//! can be nonzero is touched, so a digit costs about `2m + 2` clocks for an m-bit divisor and
//! the root's digits shrink (about `n²/4` in all for an n-bit radicand).

use super::arith::{Cmp, SUB, cneg, compare_stream};
use super::bits::{Bit, Bits, ONE, ZERO};
use super::stream::{Carry, KEEP, MapSpec, Reduce, Stream};
use super::{Emitter, Loc};
use crate::target::isa::{Addr, Alu, Dst, SrcB, tt};

impl Emitter<'_> {
    /// `dst = trunc(a·2^shift / b)`, rounding toward zero, for `b ≠ 0` (any signedness).
    ///
    /// The quotient magnitude is computed in `Q = min(dst.width − 1, a.width + shift)` bits
    /// for a signed `dst` (`min(dst.width, a.width + shift)` for an unsigned one), then given
    /// the sign of `a·b` (negative iff exactly one of `a`, `b` is), modulo 2^dst.width:
    /// exact whenever `|q| ≤ 2^Q − 1`. When the magnitude does not fit, the result is
    /// deterministic but unspecified, except **`b = 0`**, which gives magnitude `2^Q − 1`
    /// with the sign of `a` (signed `dst`: `+max` for `a ≥ 0`, `−max` for `a < 0`).
    /// Clocks: exactly [`super::cost::div`], about `Q·(2m + 2) + n + shift + m + w + 4`.
    pub fn div(&mut self, dst: Loc, a: Loc, b: Loc, shift: u32) -> u64 {
        let m = self.begin(|| format!("div {a} << {shift} / {b} → {dst}"));
        assert!(
            a.width <= 64 && b.width <= 64 && shift <= 64,
            "div operands too wide"
        );
        self.div_raw(dst, a, b, shift as usize);
        self.end(m)
    }

    fn div_raw(&mut self, dst: Loc, a: Loc, b: Loc, shift: usize) {
        let w = usize::from(dst.width);
        if w == 0 {
            return;
        }
        let nn = usize::from(a.width) + shift;
        let dm = usize::from(b.width);
        let q = if dst.signed { w - 1 } else { w }.min(nn);
        if q == 0 {
            self.copy_bits(dst, &Bits::zero());
            return;
        }
        let saved = self.save_enable();
        let sgn = (a.signed || b.signed).then(|| {
            let t = self.take(1, false);
            let (x, y) = (Bits::splat(a.ext_bit()), Bits::splat(b.ext_bit()));
            self.stream_into(
                t,
                0,
                &Stream {
                    f: tt::XOR,
                    g: KEEP,
                    x: &x,
                    y: &y,
                    carry: Carry::Unknown,
                    unmasked: false,
                },
            );
            t
        });
        let r = self.take(nn as u16, false);
        self.abs_bits(r, &Bits::of_loc(a).shifted(shift as i64), a);
        let dabs = b.signed.then(|| {
            let t = self.take(b.width, false);
            self.abs_bits(t, &Bits::of_loc(b), b);
            t
        });
        let d = Bits::of_loc(dabs.unwrap_or(b).with_signed(false));
        let quo = self.take(q as u16, false);
        let rb = Bits::of_loc(r);
        for k in (0..q).rev() {
            let win = rb.window(k, (dm + 1).min(nn - k));
            let qk = quo.start + k as Addr;
            self.digit(&win, &d, qk, k > 0, r.start + k as Addr, dm.min(nn - k));
        }
        self.restore_enable(saved);
        let qb = Bits::of_loc(quo);
        match sgn {
            Some(t) => {
                let (f, g) = cneg();
                let y = Bits::splat(Bit::Mem(t.start));
                self.stream_into(
                    dst,
                    0,
                    &Stream {
                        f,
                        g,
                        x: &qb,
                        y: &y,
                        carry: Carry::Equals(t.start),
                        unmasked: false,
                    },
                );
            }
            None => self.copy_bits(dst, &qb),
        }
        self.give(quo);
        if let Some(t) = dabs {
            self.give(t);
        }
        self.give(r);
        if let Some(t) = sgn {
            self.give(t);
        }
        self.give(Loc::unsigned(saved, 1));
    }

    /// One digit: `digit = (window ≥ subtrahend)` in every PE; then, if `update`, where the
    /// digit is 1, the remainder bits `rem..rem + len` −= subtrahend.
    fn digit(&mut self, win: &Bits, sub: &Bits, digit: Addr, update: bool, rem: Addr, len: usize) {
        let (mut s, inv) = compare_stream(Cmp::Ge, win, sub);
        s.unmasked = true;
        let plan = s.reduce(0, Reduce::Flag(digit, inv));
        self.push_all(&plan.alus);
        if !update {
            return;
        }
        self.push(Alu::new(tt::A, KEEP, Dst::Enable, digit, SrcB::Const(false)).unmasked());
        let low = win.window(0, len);
        let out: Vec<Option<Addr>> = (0..len).map(|p| Some(rem + p as Addr)).collect();
        let plan = Stream {
            f: SUB.0,
            g: SUB.1,
            x: &low,
            y: sub,
            carry: Carry::Known(true),
            unmasked: false,
        }
        .map(&MapSpec::plain(&out));
        self.push_all(&plan.alus);
    }

    /// `dst = floor(sqrt(a·2^shift))` for `a ≥ 0`, and 0 for `a < 0`, modulo 2^dst.width (the
    /// root has `ceil(n/2)` bits for an n-bit radicand `a·2^shift`). Clocks: exactly
    /// [`super::cost::sqrt`], about `n²/4 + 3n + w` for an n-bit radicand.
    pub fn sqrt(&mut self, dst: Loc, a: Loc, shift: u32) -> u64 {
        let m = self.begin(|| format!("sqrt {a} << {shift} → {dst}"));
        assert!(a.width <= 64 && shift <= 64, "sqrt operand too wide");
        self.sqrt_raw(dst, a, shift as usize);
        self.end(m)
    }

    fn sqrt_raw(&mut self, dst: Loc, a: Loc, shift: usize) {
        if dst.width == 0 {
            return;
        }
        let mag = a.width - u16::from(a.signed && a.width > 0);
        let n0 = usize::from(mag) + shift;
        if n0 == 0 {
            self.copy_bits(dst, &Bits::zero());
            return;
        }
        let nn = n0 + (n0 & 1);
        let rr = nn / 2;
        let saved = self.save_enable();
        let rm = self.take(nn as u16, false);
        self.copy_bits(
            rm,
            &Bits::of_loc(Loc::unsigned(a.start, mag)).shifted(shift as i64),
        );
        let y = self.take(rr as u16, false);
        let rb = Bits::of_loc(rm);
        for k in (0..rr).rev() {
            let mut low = vec![ONE, ZERO];
            low.extend((k + 1..rr).map(|j| Bit::Mem(y.start + j as Addr)));
            let trial = Bits::new(low, ZERO);
            let win = rb.window(2 * k, (rr - k + 2).min(nn - 2 * k));
            let len = (rr - k + 1).min(nn - 2 * k);
            self.digit(
                &win,
                &trial,
                y.start + k as Addr,
                k > 0,
                rm.start + (2 * k) as Addr,
                len,
            );
        }
        self.restore_enable(saved);
        let yb = Bits::of_loc(y);
        if a.signed && a.width > 0 {
            let sign = Bits::splat(a.ext_bit());
            self.stream_into(
                dst,
                0,
                &Stream {
                    f: tt::ANDN,
                    g: KEEP,
                    x: &yb,
                    y: &sign,
                    carry: Carry::Unknown,
                    unmasked: false,
                },
            );
        } else {
            self.copy_bits(dst, &yb);
        }
        self.give(y);
        self.give(rm);
        self.give(Loc::unsigned(saved, 1));
    }
}
