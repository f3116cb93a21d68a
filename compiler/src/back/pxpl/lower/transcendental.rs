//! Lowering of the non-polynomial built-ins — `smoothstep`, `inversesqrt`, `sin`, `cos` — to
//! the primitives of [`crate::back::pxpl::serial`], computing exactly the raw integers of
//! [`crate::analysis::fixed`] (`smoothstep`, `inversesqrt`, `sin_cos`) with the constants
//! the precision analysis chose (the plan's [`Internal`]s).
//!
//! - `smoothstep` with edges known to the controller: the division by the constant width
//!   `w` is a multiply by `K = ⌈2^s/w⌉` (canonical signed digits, shifted adds) with `s` the
//!   smallest shift that makes `⌊n·K/2^s⌋ = ⌊n/w⌋` for every `n` the operand can hold
//!   (`n_max·(K·w − 2^s) < 2^s`; negative `n` give a negative quotient either way, which the
//!   clamp turns into 0), the subtraction of the low edge folded into the accumulator's
//!   constant; then `t²` exactly and `t²·(3·2^ft − 2t)` in one accumulator with its half-up
//!   constant. Varying edges (whose difference is provably positive) use the restoring
//!   divide instead.
//! - `inversesqrt`: `isqrt(⌊2^(2fd+fa) / max(a, λ)⌋)`, two digit recurrences (restoring
//!   divide of a constant, then square root). Newton would need a seed (a table lookup the
//!   array cannot do cheaply) and two or three iterations of three multiplies each, more
//!   than the recurrences' `≈ 2·wq·wd + wq²/2` clocks at these widths, and would compute a
//!   different function than the contract.
//! - `sin`/`cos`: the angle times `1/(2π)` in signed digits, keeping only the turn's fraction
//!   bits (the integer turns wrap away for free); the quarter-wave fold is one xor of the two
//!   top bits and one conditional `2q − u` pass (`(u ⊕ x) + x·(2q + 1)`, one clock per bit);
//!   then `s²` and an odd polynomial by Horner, each step one accumulator with its
//!   coefficient as the preset constant and fewer fraction bits the higher its order (its
//!   rounding is multiplied by `s^(2j)`), so the high-order steps multiply narrow operands.
//!   The polynomial's error is in the analysis's bound.

use super::unsupported;
use crate::analysis::Plan;
use crate::analysis::fixed::{self, Internal, Trig};
use crate::back::pxpl::serial::{self, Bit, Serial, Src, Term};
use crate::back::pxpl::vprog::Role;
use crate::diag::Diagnostic;
use crate::ir::{Builtin, Handle, Value};

/// The operands of one call: its value, arguments' operands and fraction bits.
pub(super) struct Call<'a> {
    pub plan: &'a Plan,
    pub h: Handle<Value>,
    pub args: &'a [Handle<Value>],
    pub a: &'a [Vec<Src>],
    pub comps: Vec<usize>,
}

impl Call<'_> {
    fn fd(&self) -> i32 {
        i32::from(self.plan.formats[self.h.index()].frac_bits)
    }
    fn f(&self, i: usize) -> i32 {
        i32::from(self.plan.formats[self.args[i].index()].frac_bits)
    }
    /// Argument `i`'s operand for component `c` (scalars broadcast).
    fn arg(&self, i: usize, c: usize) -> Src {
        let v = &self.a[i];
        v[c.min(v.len() - 1)]
    }
    fn name(&self) -> String {
        crate::analysis::value_name(&self.plan.surface, self.h)
            .trim_start_matches("this ")
            .replace('`', "")
    }
    /// A field in the value's own format.
    fn out(&self, s: &mut Serial) -> (u16, bool, crate::arch::isa::Addr) {
        let f = self.plan.formats[self.h.index()];
        let w = f.width().max(1) as u16;
        (w, f.signed, s.field(self.name(), w, f.signed, Role::Value))
    }
}

/// Lowers `smoothstep`, `inversesqrt`, `sin` or `cos` (per demanded component).
pub(super) fn lower(s: &mut Serial, call: &Call, fun: Builtin) -> Result<Vec<Src>, Diagnostic> {
    let comps = call.comps.clone();
    comps
        .into_iter()
        .map(|c| match fun {
            Builtin::Smoothstep => smoothstep(s, call, c),
            Builtin::InverseSqrt => inversesqrt(s, call, c),
            Builtin::Sin | Builtin::Cos => match &call.plan.internals[call.h.index()] {
                Internal::Trig(t) => Ok(sin_cos(s, call, c, t, fun == Builtin::Cos)),
                _ => Err(unsupported(
                    call.plan,
                    call.h,
                    &format!("this `{}`", fun.name()),
                )),
            },
            _ => Err(unsupported(call.plan, call.h, &format!("`{}`", fun.name()))),
        })
        .collect()
}

/// Bits of an unsigned integer holding `v ≥ 0`.
fn ubits(v: i128) -> u16 {
    (128 - v.max(0).leading_zeros()).max(1) as u16
}

/// Bits of a signed integer holding every value in `[lo, hi]`.
fn sbits(lo: i128, hi: i128) -> u16 {
    let m = hi.max(!lo).max(0);
    ubits(m) + 1
}

/// `max(x, 0)` of a signed field by clearing every bit where the sign is set (one clock per
/// bit); unsigned operands and constants pass through.
fn max0(s: &mut Serial, name: &str, x: Src) -> Src {
    match x {
        Src::Const(k) => Src::Const(k.max(0)),
        Src::Field { signed: false, .. } => x,
        Src::Field { .. } => {
            let w = (x.signed_bits() - 1).max(1) as u16;
            let sign = x.bit(x.signed_bits() + 4);
            let dst = s.field(format!("{name} ≥ 0"), w, false, Role::Value);
            let Bit::Mem(sb) = sign else {
                // A known sign: the value is that sign's for every pixel.
                if sign == Bit::K(true) {
                    return Src::Const(0);
                }
                s.copy(dst, w, x);
                return Src::field(dst, w, false);
            };
            s.bitwise(dst, w, x, Src::field(sb, 1, true), |a, b| a & !b);
            Src::field(dst, w, false)
        }
    }
}

/// `min(x, k)` for a non-negative `x` whose raw maximum is `hi` (a compare and a select when
/// `hi > k`).
fn min_const(s: &mut Serial, name: &str, x: Src, hi: i128, k: i128) -> Src {
    if hi <= k {
        return x;
    }
    let w = ubits(k);
    let dst = s.field(format!("{name} ≤ 1"), w, false, Role::Value);
    s.less_into_carry(Src::Const(k), x);
    s.select_by_carry(dst, w, Src::Const(k), x);
    Src::field(dst, w, false)
}

/// `smoothstep(e0, e1, x)` for component `c` ([`fixed::smoothstep`]).
fn smoothstep(s: &mut Serial, call: &Call, c: usize) -> Result<Src, Diagnostic> {
    let plan = call.plan;
    let (e0, e1, x) = (call.arg(0, c), call.arg(1, c), call.arg(2, c));
    let (f0, f1, fx, fd) = (call.f(0), call.f(1), call.f(2), call.fd());
    let ft = match plan.internals[call.h.index()] {
        Internal::Smoothstep { t_frac } => i32::from(t_frac),
        _ => fd + 2,
    };
    if let (Src::Const(k0), Src::Const(k1), Src::Const(kx)) = (e0, e1, x) {
        return Ok(Src::Const(fixed::smoothstep(
            k0, f0 as u8, k1, f1 as u8, kx, fx as u8, ft as u8, fd as u8,
        )));
    }
    let name = call.name();
    let m = f0.max(f1);
    let mx = fx.max(f0);
    // t = ⌊n·2^e / w⌋ with n = x − e0 at mx and w = e1 − e0 at m.
    let e = ft + m - mx;
    let (en, ew) = (e.max(0), (-e).max(0));
    let one = 1i128 << ft;
    let q = match (e0, e1) {
        (Src::Const(k0), Src::Const(k1)) => {
            let w = (k1 << (m - f1)) - (k0 << (m - f0));
            if w <= 0 {
                // A step at e0: x < e0 ? 0 : 1.
                let (ow, _, dst) = call.out(s);
                s.less_into_carry(x.shifted(mx - fx), Src::Const(k0 << (mx - f0)));
                s.select_by_carry(dst, ow, Src::Const(0), Src::Const(1i128 << fd));
                return Ok(Src::field(dst, ow, false));
            }
            let wd = w << ew;
            let (xlo, xhi) = serial::src_range(x.shifted(mx - fx));
            let e0s = k0 << (mx - f0);
            let (nlo, nhi) = ((xlo - e0s) << en, (xhi - e0s) << en);
            // The smallest s with n_max·(K·w − 2^s) < 2^s.
            let nmax = nhi.max(0);
            let Some((sh, k)) = (0..110u32).find_map(|sh| {
                let p = 1i128 << sh;
                let k = (p + wd - 1) / wd;
                nmax.checked_mul(k * wd - p)
                    .is_some_and(|v| v < p)
                    .then_some((sh, k))
            }) else {
                return Err(unsupported(
                    plan,
                    call.h,
                    "this `smoothstep` (its edges are too close)",
                ));
            };
            let qlo = fixed::floor_div(nlo * k, 1i128 << sh);
            let qhi = fixed::floor_div(nhi * k, 1i128 << sh);
            let terms = [
                Term::prod(x, Src::Const(k), i64::from(mx - fx + en)),
                Term::lin(Src::Const(-e0s * k), i64::from(en)),
            ];
            let signed = qlo < 0;
            let w = if signed { sbits(qlo, qhi) } else { ubits(qhi) };
            let q = s.accumulate(
                &format!("{name} t"),
                &terms,
                i64::from(sh),
                w,
                signed,
                false,
            );
            let t = max0(s, &name, q);
            min_const(s, &name, t, qhi, one)
        }
        _ => {
            // Varying edges: a restoring divide, when the width is positive on every pixel.
            let b = &plan.machine_bounds;
            let (lo1, hi0) = (
                b[call.args[1].index()].lo[c.min(b[call.args[1].index()].lo.len() - 1)],
                b[call.args[0].index()].hi[c.min(b[call.args[0].index()].hi.len() - 1)],
            );
            let wmin = ((lo1 * 2f64.powi(f1)).ceil() as i128) * (1i128 << (m - f1))
                - ((hi0 * 2f64.powi(f0)).floor() as i128) * (1i128 << (m - f0));
            if wmin < 1 {
                return Err(unsupported(
                    plan,
                    call.h,
                    "a `smoothstep` whose varying edges may coincide or cross",
                ));
            }
            let (a1, a0) = (e1.shifted(m - f1), e0.shifted(m - f0));
            let ww = (a1.signed_bits().max(a0.signed_bits()) + 1) as u16;
            let wf = s.field(format!("{name} width"), ww, true, Role::Value);
            s.add(wf, ww, a1, a0, true, 0);
            let (xa, ea) = (x.shifted(mx - fx), e0.shifted(mx - f0));
            let nw = (xa.signed_bits().max(ea.signed_bits()) + 1) as u16;
            let nf = s.field(format!("{name} offset"), nw, true, Role::Value);
            s.add(nf, nw, xa, ea, true, 0);
            let n = max0(s, &name, Src::field(nf, nw, true));
            let (_, nhi) = serial::src_range(n);
            let qhi = (nhi << en) / (wmin << ew);
            let wq = ubits(qhi);
            let d = Src::field(wf, ww, true).shifted(ew);
            let q = s.div_floor(&name, n.shifted(en), d, ww + ew as u16, wq);
            min_const(s, &name, q, qhi, one)
        }
    };
    // d = half-up(t²·(3·2^ft − 2t)) from 3ft to fd.
    let sq = s.accumulate(
        &format!("{name} t²"),
        &[Term::prod(q, q, 0)],
        0,
        (2 * ft + 1) as u16,
        false,
        false,
    );
    let f = plan.formats[call.h.index()];
    let terms = [
        Term::lin(sq, i64::from(ft + 2)),
        Term::lin(sq, i64::from(ft)).negated(),
        Term::prod(q, sq, 1).negated(),
    ];
    Ok(s.accumulate(
        &name,
        &terms,
        i64::from(3 * ft - fd),
        f.width().max(1) as u16,
        f.signed,
        true,
    ))
}

/// `inversesqrt(a)` for component `c` ([`fixed::inversesqrt`]).
fn inversesqrt(s: &mut Serial, call: &Call, c: usize) -> Result<Src, Diagnostic> {
    let plan = call.plan;
    let (x, fa, fd) = (call.arg(0, c), call.f(0), call.fd());
    let limit = match plan.internals[call.h.index()] {
        Internal::InverseSqrt { limit } => i128::from(limit.max(1)),
        _ => return Err(unsupported(plan, call.h, "this `inversesqrt`")),
    };
    if let Src::Const(k) = x {
        return Ok(Src::Const(fixed::inversesqrt(
            k,
            fa as u8,
            limit as i64,
            fd as u8,
        )));
    }
    let name = call.name();
    let (lo, hi) = serial::src_range(x);
    let lo_b = plan.machine_bounds[call.args[0].index()].lo
        [c.min(plan.machine_bounds[call.args[0].index()].lo.len() - 1)];
    let lo_m = (lo_b * 2f64.powi(fa)).ceil() as i128;
    let xmin = lo.max(lo_m).max(limit);
    let wd = ubits(hi.max(limit));
    // x' = max(x, λ) (a compare and a select, unless every value is at least λ).
    let d = if lo_m >= limit {
        x
    } else {
        let dst = s.field(format!("{name} operand"), wd, false, Role::Value);
        s.less_into_carry(x, Src::Const(limit));
        s.select_by_carry(dst, wd, Src::Const(limit), x);
        Src::field(dst, wd, false)
    };
    let e = 2 * fd + fa;
    let qmax = (1i128 << e) / xmin;
    let wq = ubits(qmax);
    let q = s.div_floor(&name, Src::Const(1i128 << e), d, wd, wq);
    Ok(s.isqrt(&name, q, wq))
}

/// `sin`/`cos` of component `c` ([`fixed::sin_cos`]).
fn sin_cos(s: &mut Serial, call: &Call, c: usize, trig: &Trig, cos: bool) -> Src {
    let (x, fx, fd) = (call.arg(0, c), call.f(0), call.fd());
    if let Src::Const(k) = x {
        return Src::Const(fixed::sin_cos(k, fx as u8, trig, cos, fd as u8));
    }
    let name = call.name();
    let (ft, fh, fc) = (
        i32::from(trig.t_frac),
        i32::from(trig.h_frac),
        i32::from(trig.c_frac),
    );
    // 1. u = (half-up(x·c) + [cos] q) mod 2^ft: only the turn's fraction bits are computed.
    let drop = fx + fc - ft;
    let mut terms = vec![Term::prod(x, Src::Const(i128::from(trig.c_raw)), 0)];
    if cos {
        terms.push(Term::lin(Src::Const(1), i64::from(ft - 2 + drop)));
    }
    let u = s.accumulate_to(&format!("{name} turns"), &terms, drop, ft as u16, false);
    // 2. The fold: x = u[ft−1] ⊕ u[ft−2]; s = x ? 2q − u : u, as (u ⊕ x) + x·(2q + 1).
    let xb = s.field(format!("{name} folded quadrant"), 1, false, Role::Value);
    s.op(
        u.bit(i64::from(ft - 1)),
        u.bit(i64::from(ft - 2)),
        Some(xb),
        |a, b, c| (a ^ b, c),
    );
    let sf = s.field(format!("{name} s"), ft as u16, true, Role::Value);
    s.set_carry(false);
    for j in 0..ft {
        let addend = j == 0 || j == ft - 1;
        s.op(
            u.bit(i64::from(j)),
            Bit::Mem(xb),
            Some(sf + j as u16),
            move |a, x, c| {
                let a = a ^ x;
                let b = addend & x;
                (a ^ b ^ c, (a & b) | (c & (a ^ b)))
            },
        );
    }
    let sv = Src::field(sf, ft as u16, true);
    // 3. z = half-up(s²) from 2ft to fh.
    let q = 1i128 << (ft - 2);
    let zmax = fixed::half_up_to(q * q, (2 * ft) as u8, fh as u8);
    let z = s.accumulate_to(
        &format!("{name} s²"),
        &[Term::prod(sv, sv, 0)],
        2 * ft - fh,
        ubits(zmax),
        false,
    );
    // 4. Horner from the highest coefficient; bounds of every partial result in raw units.
    let coeffs: Vec<i128> = trig.coeffs.iter().map(|&k| i128::from(k)).collect();
    let fj = |j: usize| i32::from(trig.step_fracs.get(j).copied().unwrap_or(trig.h_frac));
    let last = coeffs.len().saturating_sub(1);
    let mut h = Src::Const(coeffs.last().copied().unwrap_or(0));
    let mut hmax = coeffs.last().copied().unwrap_or(0).abs();
    let mut fr = fj(last);
    for j in (0..last).rev() {
        let (a, f) = (coeffs[j], fj(j));
        let drop = fh + fr - f;
        hmax = ((a.abs() << drop) + zmax * hmax + (1i128 << drop)) >> drop;
        let w = ubits(hmax) + 1;
        h = s.accumulate_to(
            &format!("{name} polynomial"),
            &[
                Term::lin(Src::Const(a), i64::from(drop)),
                Term::prod(z, h, 0),
            ],
            drop,
            w,
            true,
        );
        fr = f;
    }
    // 5. d = half-up(s·h) from ft + f_0 to fd.
    let f = call.plan.formats[call.h.index()];
    s.accumulate_to(
        &name,
        &[Term::prod(sv, h, 0)],
        ft + fr - fd,
        f.width().max(1) as u16,
        f.signed,
    )
}
