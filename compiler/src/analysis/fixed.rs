//! THE EXACT FIXED-POINT SEMANTICS of the IR, and an evaluator of it in ordinary integer
//! arithmetic. This module is the contract the microcode lowering implements bit for bit:
//! the simulator must produce, for every value, exactly the raw integers [`eval_pixel`]
//! produces. A disagreement is a lowering bug; an error beyond the analysis's bound with
//! agreement here is an analysis bug.
//!
//! Every value has a [`Format`] (`raw · 2^-F`, F = its `frac_bits`); vectors hold one raw per
//! component, all in the value's format. Raw integers below are written `a` (operand with
//! `fa` fraction bits), `d` the destination with `fd`. Two rounding rules exist, chosen for
//! what a bit-serial ALU does cheaply:
//!
//! - **floor** (`⌊·⌋` at `fd`): drop the low bits. Free when reading a stored value at fewer
//!   fraction bits (address the upper bits only); for a sum the low bits are still computed
//!   for their carries but not stored. Error in `[0, 2^-fd)`.
//! - **half-up** (`⌊· + ½⌋` at `fd`, ties toward +∞): used after products. On the machine it is
//!   free too: the product accumulator is preset with `2^(k−1)` (k = dropped bits) before the
//!   partial products are added. Error in `[−2^-fd/2, 2^-fd/2)`.
//!
//! | op | exact definition (all intermediate integers exact, unbounded) |
//! | --- | --- |
//! | literal | `⌊x·2^fd + ½⌋` (compile time) |
//! | varying, `depth`, `P`, `I`, `sample` | the input quantized the same way ([`quantize_input`]) |
//! | `screen` | `2·column + 1` at `fd = 1` (exact pixel centers from the QEE) |
//! | compose, splat, extract, neg, abs, min, max, clamp, select | exact on the aligned operands, then floor to `fd` |
//! | add, sub | exact sum of the operands aligned to `max(fa, fb)`, floor to `fd` |
//! | mul, dot, cross | exact products (and their exact sum), half-up to `fd` |
//! | div | `⌊a·2^(fd+fb−fa) / b⌋` (digit recurrence: the floor of the exact quotient) |
//! | comparisons, `&&`, `\|\|`, `!` | exact on aligned operands; a bool is one bit |
//! | step | `x < edge ? 0 : 1` exactly, at `fd = 0` |
//! | floor | `⌊a / 2^fa⌋` (mask the fraction bits), at `fd = 0` |
//! | fract | `a mod 2^fa` (the fraction bits, non-negative), floor to `fd` |
//! | sqrt | `isqrt(⌊max(a, 0)·2^(2fd−fa)⌋)` = `⌊√a·2^fd⌋` (digit recurrence) |
//! | inversesqrt | `isqrt(⌊2^(2fd+fa) / max(a, λ)⌋)` = `⌊2^fd/√max(a, λ)⌋`, `λ` the plan's limit (raw) |
//! | length | `s = Σ aᵢ²` exact (at `2fa`), then sqrt of `s` |
//! | normalize | `s = Σ aᵢ²` exact, `s' = s + λ` where `s < λ` (`λ` a power of two: one bit set); `ℓ = isqrt(s'·2^(2fl−2fa))` (the length at `fl ≥ fa`); `dᵢ = sign(aᵢ)·⌊\|aᵢ\|·2^(fd+fl−fa) / ℓ + ½⌋` (a digit-recurrence divide per component with one more quotient bit, rounded to nearest, ties away from 0) |
//! | reflect | `k = half-up(2·Σ nⱼiⱼ)` at `fk`; `dⱼ = half-up(iⱼ − k·nⱼ)` (exact difference) |
//! | mix | `half-up(a + t·(b − a))` with `b − a`, the product and the sum exact |
//! | smoothstep | see [`smoothstep`]: a floor division for `t`, then `t²(3 − 2t)` exact, half-up |
//! | pow | repeated squaring, each product half-up to its own step's fraction bits, the last one to `fd` ([`pow`]) |
//! | sin, cos | turns, quarter-wave fold, odd Taylor polynomial by Horner ([`sin_cos`]) |
//!
//! Saturation is never needed: the analysis chooses formats that hold every result
//! ([`eval_pixel_checked`] reports any that does not; results are wrapped like the
//! machine's storage wraps them, so even then the evaluator and the machine agree). The stored 8-bit result is [`output_code`].

use super::Plan;
use super::format::Format;
pub use super::round::{floor_to, half_up_to};
use crate::ir::{BinaryOp, Builtin, Expr, Handle, Input, Type, UnaryOp, Value};

/// Op-specific constants of the exact semantics, chosen by the precision analysis and part
/// of the contract (the lowering reads them from the plan).
#[derive(Debug, Clone, PartialEq)]
pub enum Internal {
    None,
    /// `inversesqrt`: the operand is clamped below at `limit` (raw, in the operand's format).
    InverseSqrt {
        limit: i64,
    },
    /// `normalize`: `limit` (raw at twice the operand's fraction bits) is added to a `Σ vᵢ²`
    /// below it (a power of two: one bit set); the length has `len_frac` fraction bits (at
    /// least the operand's).
    Normalize {
        limit: i128,
        len_frac: u8,
    },
    /// `reflect`: `2·dot(n, i)` is rounded to `k_frac` fraction bits.
    Reflect {
        k_frac: u8,
    },
    /// `smoothstep`: `t` has `t_frac` fraction bits.
    Smoothstep {
        t_frac: u8,
    },
    /// `pow`: the product of step `i` of [`pow_steps`] has `fracs[i]` fraction bits (the
    /// entries of copies unused; the last product's is the result's).
    Pow {
        fracs: Vec<u8>,
    },
    /// `sin` / `cos`: see [`sin_cos`].
    Trig(Trig),
    /// `sample`: the bound texture and the formats of [`super::sample`].
    Sample(std::sync::Arc<super::sample::SampleTable>),
}

/// The constants of [`sin_cos`].
#[derive(Debug, Clone, PartialEq)]
pub struct Trig {
    /// `1/(2π)` quantized: raw at `c_frac` fraction bits.
    pub c_raw: i64,
    pub c_frac: u8,
    /// Fraction bits of the angle in turns.
    pub t_frac: u8,
    /// Fraction bits of `s²` (and of the lowest-order Horner result).
    pub h_frac: u8,
    /// The polynomial's coefficients `a₁, a₃, a₅, …` of `sin(2πs) ≈ s·Σ aₖ s^(k−1)`, each raw
    /// at its own `step_fracs[j]` (`aₖ = (−1)^j (2π)^k / k!`, `k = 2j + 1`).
    pub coeffs: Vec<i64>,
    /// Fraction bits of the Horner partial result `h_j` (the one that adds `a_{2j+1}`): the
    /// higher the order, the fewer (its error is multiplied by `s^(2j)`, `|s| ≤ ¼`), so the
    /// high-order steps multiply narrow operands. `step_fracs[j] ≤ h_frac + step_fracs[j+1]`.
    pub step_fracs: Vec<u8>,
}

/// `⌊n / d⌋` for `d ≠ 0` (the mathematical floor, whatever the signs).
pub fn floor_div(n: i128, d: i128) -> i128 {
    let q = n / d;
    if (n % d != 0) && ((n < 0) != (d < 0)) {
        q - 1
    } else {
        q
    }
}

/// `⌊√x⌋` for `x ≥ 0` (0 for negative `x`), exact.
pub fn isqrt(x: i128) -> i128 {
    if x <= 0 {
        return 0;
    }
    let x = x as u128;
    let mut r = (x as f64).sqrt() as u128;
    while r * r > x {
        r -= 1;
    }
    while (r + 1) * (r + 1) <= x {
        r += 1;
    }
    r as i128
}

/// The two operands aligned to the larger fraction count.
fn align(a: i128, fa: u8, b: i128, fb: u8) -> (i128, i128, u8) {
    let m = fa.max(fb);
    (a << (m - fa), b << (m - fb), m)
}

/// add: exact sum at `max(fa, fb)`, floor to `fd`.
pub fn add(a: i128, fa: u8, b: i128, fb: u8, fd: u8) -> i128 {
    let (x, y, m) = align(a, fa, b, fb);
    floor_to(x + y, m, fd)
}

/// sub: exact difference at `max(fa, fb)`, floor to `fd`.
pub fn sub(a: i128, fa: u8, b: i128, fb: u8, fd: u8) -> i128 {
    let (x, y, m) = align(a, fa, b, fb);
    floor_to(x - y, m, fd)
}

/// mul: exact product at `fa + fb`, half-up to `fd`.
pub fn mul(a: i128, fa: u8, b: i128, fb: u8, fd: u8) -> i128 {
    half_up_to(a * b, fa + fb, fd)
}

/// div: `⌊(a/b)·2^fd⌋` exactly (the caller guarantees `b ≠ 0`; a zero divisor, impossible
/// when the analysis's ranges hold, gives 0).
pub fn div(a: i128, fa: u8, b: i128, fb: u8, fd: u8) -> i128 {
    if b == 0 {
        return 0;
    }
    let e = fd as i32 + fb as i32 - fa as i32;
    if e >= 0 {
        floor_div(a << e, b)
    } else {
        floor_div(a, b << (-e))
    }
}

/// sqrt: `⌊√max(a, 0)·2^fd⌋` exactly.
pub fn sqrt(a: i128, fa: u8, fd: u8) -> i128 {
    if a <= 0 {
        return 0;
    }
    let e = 2 * fd as i32 - fa as i32;
    let y = if e >= 0 { a << e } else { a >> (-e) };
    isqrt(y)
}

/// inversesqrt: `⌊2^fd / √max(a, limit)⌋` exactly (`limit ≥ 1`, raw in `a`'s format).
pub fn inversesqrt(a: i128, fa: u8, limit: i64, fd: u8) -> i128 {
    let x = a.max(limit.max(1) as i128);
    isqrt((1i128 << (2 * fd as u32 + fa as u32)) / x)
}

/// Exact comparison of two aligned scalars.
pub fn compare(op: BinaryOp, a: i128, fa: u8, b: i128, fb: u8) -> bool {
    let (x, y, _) = align(a, fa, b, fb);
    match op {
        BinaryOp::Lt => x < y,
        BinaryOp::Le => x <= y,
        BinaryOp::Gt => x > y,
        BinaryOp::Ge => x >= y,
        BinaryOp::Eq => x == y,
        BinaryOp::Ne => x != y,
        _ => false,
    }
}

/// dot: `Σ aᵢbᵢ` exact at `fa + fb`, half-up to `fd`.
pub fn dot(a: &[i128], fa: u8, b: &[i128], fb: u8, fd: u8) -> i128 {
    let s: i128 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    half_up_to(s, fa + fb, fd)
}

/// cross: each component `aᵢbⱼ − aⱼbᵢ` exact at `fa + fb`, half-up to `fd`.
pub fn cross(a: &[i128], fa: u8, b: &[i128], fb: u8, fd: u8) -> [i128; 3] {
    let c = |i: usize, j: usize| half_up_to(a[i] * b[j] - a[j] * b[i], fa + fb, fd);
    [c(1, 2), c(2, 0), c(0, 1)]
}

/// length: `⌊√(Σ aᵢ²)·2^fd⌋` exactly.
pub fn length(a: &[i128], fa: u8, fd: u8) -> i128 {
    let s: i128 = a.iter().map(|x| x * x).sum();
    sqrt(s, 2 * fa, fd)
}

/// normalize: `s = Σ aᵢ²` (at `2fa`), `s' = s + limit` where `s < limit` (else `s`; the
/// analysis makes `limit` a power of two at or below every in-domain operand's `s`, so on the
/// machine it is one bit set and in domain it never acts), `ℓ = ⌊√s'·2^(fl−fa)⌋` (the length at
/// `fl ≥ fa` fraction bits, by the square-root recurrence), then per component
/// `dᵢ = sign(aᵢ)·⌊|aᵢ|·2^(fd+fl−fa) / ℓ + ½⌋` at `fd`: a divide by digit recurrence that
/// computes one quotient bit more, `q = ⌊|aᵢ|·2^(fd+1+fl−fa) / ℓ⌋`, and rounds it,
/// `⌊(q + 1) / 2⌋` (the magnitude to nearest, so the sign's restore keeps the error
/// symmetric: within ½ ulp, against 1 ulp inward for a truncation). Because `ℓ ≥
/// |aᵢ|·2^(fl−fa)` exactly, `|dᵢ| ≤ ⌊2^fd + ½⌋ = 2^fd`. A zero vector gives zero.
pub fn normalize(a: &[i128], fa: u8, limit: i128, fl: u8, fd: u8) -> Vec<i128> {
    let s: i128 = a.iter().map(|x| x * x).sum();
    let limit = limit.max(1);
    let s = if s < limit { s + limit } else { s };
    let up = 2 * (fl as u32).saturating_sub(fa as u32);
    let len = isqrt(s << up).max(1);
    let e = fd as u32 + 1 + (fl as u32).saturating_sub(fa as u32);
    a.iter()
        .map(|&x| {
            let q = ((x.abs() << e) / len + 1) >> 1;
            if x < 0 { -q } else { q }
        })
        .collect()
}

/// reflect: `k = half-up(2·Σ nⱼiⱼ)` at `fk`; `dⱼ = half-up(iⱼ − k·nⱼ)` at `fd`, the
/// difference exact at `max(fi, fk + fn)`.
pub fn reflect(i: &[i128], fi: u8, n: &[i128], fnn: u8, fk: u8, fd: u8) -> Vec<i128> {
    let d: i128 = i.iter().zip(n).map(|(x, y)| x * y).sum();
    let k = half_up_to(2 * d, fi + fnn, fk);
    i.iter()
        .zip(n)
        .map(|(&ij, &nj)| {
            let (x, y, m) = align(ij, fi, k * nj, fk + fnn);
            half_up_to(x - y, m, fd)
        })
        .collect()
}

/// mix: `half-up(a + t·(b − a))`, everything before the rounding exact.
pub fn mix(a: i128, fa: u8, b: i128, fb: u8, t: i128, ft: u8, fd: u8) -> i128 {
    let (x, y, m) = align(a, fa, b, fb);
    let s = (x << ft) + t * (y - x);
    half_up_to(s, m + ft, fd)
}

/// smoothstep: `w = e1 − e0`, `n = x − e0` exact; if `w ≤ 0` a step at `e0` (`x < e0 ? 0 :
/// 1`); else `t = clamp(⌊(n/w)·2^ft⌋, 0, 2^ft)` and `d = half-up(t²(3·2^ft − 2t))` from
/// `3ft` to `fd`.
#[allow(clippy::too_many_arguments)]
pub fn smoothstep(e0: i128, f0: u8, e1: i128, f1: u8, x: i128, fx: u8, ft: u8, fd: u8) -> i128 {
    let (a0, a1, m) = align(e0, f0, e1, f1);
    let w = a1 - a0;
    let (xx, ee, mx) = align(x, fx, e0, f0);
    if w <= 0 {
        return if xx < ee { 0 } else { 1i128 << fd };
    }
    let n = xx - ee;
    let t = div(n, mx, w, m, ft).clamp(0, 1i128 << ft);
    let p = t * t * (3 * (1i128 << ft) - 2 * t);
    half_up_to(p, 3 * ft, fd)
}

/// pow: `x^n` by repeated squaring, LSB first: `base₀ = x`; for each bit `k` of `n` from the
/// lowest, `acc = acc·baseₖ` if the bit is set (the first time, `acc = baseₖ`, a copy), and
/// `baseₖ₊₁ = baseₖ²` while a higher bit remains. The product of step `i` is half-up to
/// `fracs[i]` (`fd` where `fracs` has no entry) except the last product made, which is
/// half-up to `fd`; `n = 0` gives 1 and `n = 1` is a floor copy.
pub fn pow(x: i128, fx: u8, n: u64, fracs: &[u8], fd: u8) -> i128 {
    if n == 0 {
        return 1i128 << fd;
    }
    let steps = pow_steps(n);
    let last = steps.iter().rposition(|s| *s != PowStep::Copy);
    let mut base = (x, fx);
    let mut acc: Option<(i128, u8)> = None;
    for (i, step) in steps.iter().enumerate() {
        let to = if Some(i) == last {
            fd
        } else {
            fracs.get(i).copied().unwrap_or(fd)
        };
        match step {
            PowStep::Copy => acc = Some(base),
            PowStep::Square => base = (half_up_to(base.0 * base.0, 2 * base.1, to), to),
            PowStep::Accumulate => {
                let (a, fa) = acc.unwrap_or((1, 0));
                acc = Some((half_up_to(a * base.0, fa + base.1, to), to));
            }
        }
    }
    let (a, fa) = acc.unwrap_or((1, 0));
    floor_to(a, fa, fd)
}

/// One step of [`pow`]'s chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PowStep {
    /// `acc = base` (the first set bit).
    Copy,
    /// `acc = acc · base` (a product).
    Accumulate,
    /// `base = base²` (a product).
    Square,
}

/// The chain of [`pow`] for exponent `n ≥ 1`, in order; the "last product" is the last step
/// that is not a `Copy`.
pub fn pow_steps(n: u64) -> Vec<PowStep> {
    let mut steps = Vec::new();
    let top = 63 - n.leading_zeros();
    let mut started = false;
    for k in 0..=top {
        if n >> k & 1 == 1 {
            steps.push(if started {
                PowStep::Accumulate
            } else {
                PowStep::Copy
            });
            started = true;
        }
        if k < top {
            steps.push(PowStep::Square);
        }
    }
    steps
}

/// sin / cos of `x` (radians):
/// 1. `t = half-up(x·c)` from `fx + c_frac` to `t_frac` (turns; `c ≈ 1/(2π)`);
///    for cos, `t += 2^(t_frac−2)` (a quarter turn);
/// 2. `u = t mod 2^t_frac` (the fraction bits: a mask), `q = 2^(t_frac−2)`;
/// 3. fold: `s = u` if `u < q`; `2q − u` if `u < 3q`; else `u − 4q` (so `s ∈ [−q, q]` and
///    `sin(2πu) = sin(2πs)`);
/// 4. `z = half-up(s²)` from `2·t_frac` to `h_frac`;
/// 5. Horner: `h = a_last` (at `step_fracs[last]`); for the other coefficients from the
///    highest, `h = half-up(a_j + z·h)` (exact at `h_frac + f_{j+1}`) to `f_j = step_fracs[j]`;
/// 6. `d = half-up(s·h)` from `t_frac + f_0` to `fd`.
pub fn sin_cos(x: i128, fx: u8, trig: &Trig, cos: bool, fd: u8) -> i128 {
    let ft = trig.t_frac;
    let fh = trig.h_frac;
    let mut t = half_up_to(x * trig.c_raw as i128, fx + trig.c_frac, ft);
    if cos {
        t += 1i128 << (ft - 2);
    }
    let one = 1i128 << ft;
    let q = one >> 2;
    let u = t.rem_euclid(one);
    let s = if u < q {
        u
    } else if u < 3 * q {
        2 * q - u
    } else {
        u - one
    };
    let z = half_up_to(s * s, 2 * ft, fh);
    let f = |j: usize| trig.step_fracs.get(j).copied().unwrap_or(fh);
    let last = trig.coeffs.len().saturating_sub(1);
    let mut h = trig.coeffs.last().copied().unwrap_or(0) as i128;
    let mut fr = f(last);
    for j in (0..last).rev() {
        let fj = f(j);
        let a = (trig.coeffs[j] as i128) << (fh + fr - fj);
        h = half_up_to(a + z * h, fh + fr, fj);
        fr = fj;
    }
    half_up_to(s * h, ft + fr, fd)
}

/// Per-pixel inputs as real (f64) values, in the oracle's terms (their raw integers are [`RawInputs`]): the value of every varying parameter (by
/// [`crate::ir::ParamId`]; empty for others), `screen`, `depth`, and the colors of `sample`
/// calls (by value index; empty when the surface samples nothing). `P` and `I` follow from
/// `screen` and `depth` through the plan's view.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RealInputs {
    pub params: Vec<Vec<f64>>,
    pub screen: [f64; 2],
    pub depth: f64,
    pub samples: Vec<Vec<f64>>,
}

/// The raw integers of every leaf value (parameters, inputs, samples) of one pixel, as pixel
/// memory (or the QEE) holds them: by value index, empty for computed values.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawInputs {
    pub leaves: Vec<Vec<i64>>,
}

/// How an input reaches the machine: rounded to the nearest value of its format (ties up),
/// saturating at the format's ends.
pub fn quantize_input(format: Format, x: f64) -> i64 {
    format.quantize(x)
}

/// The exact (f64) components of a leaf value for a pixel; `None` for computed values.
pub fn leaf_value(plan: &Plan, h: Handle<Value>, inputs: &RealInputs) -> Option<Vec<f64>> {
    let v = &plan.surface.values[h];
    match &v.expr {
        Expr::Param(p) => Some(inputs.params.get(*p).cloned().unwrap_or_default()),
        Expr::Input(Input::Screen) => Some(inputs.screen.to_vec()),
        Expr::Input(Input::Depth) => Some(vec![inputs.depth]),
        Expr::Input(Input::Position) => {
            Some(plan.view.eye_position(inputs.screen, inputs.depth).to_vec())
        }
        Expr::Input(Input::Incident) => {
            Some(plan.view.incident(inputs.screen, inputs.depth).to_vec())
        }
        Expr::Input(Input::EyeSlope) => Some(plan.view.eye_slope(inputs.screen).to_vec()),
        Expr::Call {
            fun: Builtin::Sample,
            ..
        } => Some(inputs.samples.get(h.index()).cloned().unwrap_or_default()),
        _ => None,
    }
}

/// Quantizes every leaf of a pixel to its format ([`quantize_input`]).
pub fn quantize_inputs(plan: &Plan, inputs: &RealInputs) -> RawInputs {
    let leaves = plan
        .surface
        .values
        .handles()
        .map(|h| {
            let format = plan.formats[h.index()];
            let k = plan.surface.values[h].ty.components();
            if plan.surface.values[h].expr == Expr::Input(Input::EyeSlope) {
                // The QEE's integer, not a rounding of the exact slope (`super::qee`).
                let (x, y) = (
                    inputs.screen[0].floor() as i64,
                    inputs.screen[1].floor() as i64,
                );
                return (0..2)
                    .map(|axis| super::qee::eye_slope_raw(&plan.view, axis, format, x, y))
                    .collect();
            }
            match leaf_value(plan, h, inputs) {
                Some(mut x) => {
                    x.resize(k, 0.0);
                    x.into_iter().map(|c| quantize_input(format, c)).collect()
                }
                None => Vec::new(),
            }
        })
        .collect();
    RawInputs { leaves }
}

/// Evaluates every value of the plan's surface for one pixel, exactly as the machine does.
/// Returns every value's raw components, flat: value `h` occupies
/// `plan.slots[h.index()] .. + its component count`.
///
/// A result that does not fit its format (which the analysis's formats rule out) is wrapped
/// to its width, as the machine's finite storage wraps it: low bits kept, sign-extended for
/// signed formats.
pub fn eval_pixel(plan: &Plan, inputs: &RawInputs) -> Vec<i64> {
    eval_pixel_checked(plan, inputs).0
}

/// [`eval_pixel`], also returning the values whose result had to be wrapped (must be none:
/// a test oracle for the analysis's formats).
pub fn eval_pixel_checked(plan: &Plan, inputs: &RawInputs) -> (Vec<i64>, Vec<Handle<Value>>) {
    let mut out = vec![0i64; plan.slot_count];
    let mut overflowed = Vec::new();
    for (h, v) in plan.surface.values.iter() {
        let i = h.index();
        let res = eval_value(plan, h, v, &out, inputs);
        let base = plan.slots[i];
        let format = plan.formats[i];
        for (j, r) in res.into_iter().enumerate() {
            let w = wrap(r, format);
            if w as i128 != r && v.ty != Type::Texture {
                overflowed.push(h);
            }
            out[base + j] = w;
        }
    }
    overflowed.dedup();
    (out, overflowed)
}

/// `raw` reduced to the width of `format` (two's-complement wrap-around).
pub fn wrap(raw: i128, format: Format) -> i64 {
    let w = format.width();
    if w == 0 {
        return 0;
    }
    let low = raw & ((1i128 << w) - 1);
    let v = if format.signed && low >> (w - 1) & 1 == 1 {
        low - (1i128 << w)
    } else {
        low
    };
    v as i64
}

/// The raw components of value `h` in the flat result of [`eval_pixel`].
pub fn components<'a>(plan: &Plan, raws: &'a [i64], h: Handle<Value>) -> &'a [i64] {
    let base = plan.slots[h.index()];
    &raws[base..base + plan.surface.values[h].ty.components()]
}

fn eval_value(
    plan: &Plan,
    h: Handle<Value>,
    v: &Value,
    out: &[i64],
    inputs: &RawInputs,
) -> Vec<i128> {
    let fd = plan.formats[h.index()].frac_bits;
    let k = v.ty.components();
    let get = |o: Handle<Value>| -> Vec<i128> {
        components(plan, out, o)
            .iter()
            .map(|&r| r as i128)
            .collect()
    };
    let fr = |o: Handle<Value>| plan.formats[o.index()].frac_bits;
    let leaf = || -> Vec<i128> {
        let mut raw: Vec<i128> = inputs
            .leaves
            .get(h.index())
            .map(|l| l.iter().map(|&r| r as i128).collect())
            .unwrap_or_default();
        raw.resize(k, 0);
        raw
    };
    match &v.expr {
        Expr::Literal(c) => {
            let f = plan.formats[h.index()];
            c.components()
                .iter()
                .map(|&x| f.quantize(x) as i128)
                .collect()
        }
        Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => leaf(),
        Expr::Compose(parts) => parts
            .iter()
            .map(|&p| floor_to(get(p)[0], fr(p), fd))
            .collect(),
        Expr::Splat { value, size } => {
            vec![floor_to(get(*value)[0], fr(*value), fd); *size as usize]
        }
        Expr::Extract { vector, index } => {
            vec![floor_to(get(*vector)[*index as usize], fr(*vector), fd)]
        }
        Expr::Unary { op, arg } => {
            let a = get(*arg);
            match op {
                UnaryOp::Neg => a.iter().map(|&x| floor_to(-x, fr(*arg), fd)).collect(),
                UnaryOp::Not => vec![(a[0] == 0) as i128],
                UnaryOp::IntToFloat => a.iter().map(|&x| floor_to(x, fr(*arg), fd)).collect(),
            }
        }
        Expr::Binary { op, lhs, rhs } => {
            let (a, b) = (get(*lhs), get(*rhs));
            let (fa, fb) = (fr(*lhs), fr(*rhs));
            let zip = |f: &dyn Fn(i128, i128) -> i128| -> Vec<i128> {
                a.iter().zip(&b).map(|(&x, &y)| f(x, y)).collect()
            };
            match op {
                BinaryOp::Add => zip(&|x, y| add(x, fa, y, fb, fd)),
                BinaryOp::Sub => zip(&|x, y| sub(x, fa, y, fb, fd)),
                BinaryOp::Mul => zip(&|x, y| mul(x, fa, y, fb, fd)),
                BinaryOp::Div => zip(&|x, y| div(x, fa, y, fb, fd)),
                BinaryOp::And => vec![(a[0] != 0 && b[0] != 0) as i128],
                BinaryOp::Or => vec![(a[0] != 0 || b[0] != 0) as i128],
                cmp => vec![compare(*cmp, a[0], fa, b[0], fb) as i128],
            }
        }
        Expr::Select {
            cond,
            accept,
            reject,
        } => {
            let pick = if get(*cond)[0] != 0 { *accept } else { *reject };
            get(pick)
                .iter()
                .map(|&x| floor_to(x, fr(pick), fd))
                .collect()
        }
        Expr::Call { fun, args } => {
            let a: Vec<Vec<i128>> = args.iter().map(|&o| get(o)).collect();
            let f: Vec<u8> = args.iter().map(|&o| fr(o)).collect();
            eval_call(plan, h, *fun, &a, &f, fd, k, inputs)
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn eval_call(
    plan: &Plan,
    h: Handle<Value>,
    fun: Builtin,
    a: &[Vec<i128>],
    f: &[u8],
    fd: u8,
    k: usize,
    inputs: &RawInputs,
) -> Vec<i128> {
    let internal = &plan.internals[h.index()];
    let per = |g: &dyn Fn(usize) -> i128| -> Vec<i128> { (0..k).map(g).collect() };
    match fun {
        Builtin::Abs => per(&|j| floor_to(a[0][j].abs(), f[0], fd)),
        Builtin::Min | Builtin::Max => per(&|j| {
            let (x, y, m) = align(a[0][j], f[0], a[1][j], f[1]);
            let r = if fun == Builtin::Min {
                x.min(y)
            } else {
                x.max(y)
            };
            floor_to(r, m, fd)
        }),
        Builtin::Clamp => per(&|j| {
            let m = f[0].max(f[1]).max(f[2]);
            let x = a[0][j] << (m - f[0]);
            let lo = a[1][j] << (m - f[1]);
            let hi = a[2][j] << (m - f[2]);
            floor_to(x.max(lo).min(hi), m, fd)
        }),
        Builtin::Mix => per(&|j| mix(a[0][j], f[0], a[1][j], f[1], a[2][j], f[2], fd)),
        Builtin::Step => per(&|j| compare(BinaryOp::Ge, a[1][j], f[1], a[0][j], f[0]) as i128),
        Builtin::Smoothstep => {
            let ft = match internal {
                Internal::Smoothstep { t_frac } => *t_frac,
                _ => fd + 2,
            };
            per(&|j| smoothstep(a[0][j], f[0], a[1][j], f[1], a[2][j], f[2], ft, fd))
        }
        Builtin::Floor => per(&|j| floor_to(a[0][j] >> f[0], 0, fd)),
        Builtin::Fract => per(&|j| floor_to(a[0][j].rem_euclid(1i128 << f[0]), f[0], fd)),
        Builtin::Sqrt => per(&|j| sqrt(a[0][j], f[0], fd)),
        Builtin::InverseSqrt => {
            let limit = match internal {
                Internal::InverseSqrt { limit } => *limit,
                _ => 1,
            };
            per(&|j| inversesqrt(a[0][j], f[0], limit, fd))
        }
        Builtin::Pow => {
            let n = a[1][0].max(0) as u64 >> f[1];
            let fracs: &[u8] = match internal {
                Internal::Pow { fracs } => fracs,
                _ => &[],
            };
            per(&|j| pow(a[0][j], f[0], n, fracs, fd))
        }
        Builtin::Sin | Builtin::Cos => match internal {
            Internal::Trig(trig) => per(&|j| sin_cos(a[0][j], f[0], trig, fun == Builtin::Cos, fd)),
            _ => vec![0; k],
        },
        Builtin::Dot => vec![dot(&a[0], f[0], &a[1], f[1], fd)],
        Builtin::Cross => cross(&a[0], f[0], &a[1], f[1], fd).to_vec(),
        Builtin::Length => vec![length(&a[0], f[0], fd)],
        Builtin::Normalize => match internal {
            Internal::Normalize { limit, len_frac } => {
                normalize(&a[0], f[0], *limit, *len_frac, fd)
            }
            _ => vec![0; k],
        },
        Builtin::Reflect => {
            let fk = match internal {
                Internal::Reflect { k_frac } => *k_frac,
                _ => fd,
            };
            reflect(&a[0], f[0], &a[1], f[1], fk, fd)
        }
        Builtin::Sample if matches!(internal, Internal::Sample(_)) => {
            let Internal::Sample(t) = internal else {
                unreachable!()
            };
            let fw = (a.len() > 2).then(|| ([a[2][0], a[2][1]], f[2]));
            super::sample::eval(t, [a[1][0], a[1][1]], f[1], fw, fd).to_vec()
        }
        Builtin::Sample => {
            let mut raw: Vec<i128> = inputs
                .leaves
                .get(h.index())
                .map(|l| l.iter().map(|&r| r as i128).collect())
                .unwrap_or_default();
            raw.resize(k, 0);
            raw
        }
    }
}

/// The stored `bits`-bit result of one output component with raw `raw` in `format`:
/// `c = clamp(raw, 0, 2^F)` (two compares), then `⌊(c·(2^bits − 1) + 2^(F−1)) / 2^F⌋` (a
/// multiply by the constant `2^bits − 1` = a shift and a subtract, a half-LSB add, and the
/// upper bits). This is `round(maxcode · clamp(v, 0, 1))` with ties up.
pub fn output_code(raw: i64, format: Format, bits: u8) -> u32 {
    let fo = format.frac_bits;
    let one = 1i128 << fo;
    let c = (raw as i128).clamp(0, one);
    let maxcode = (1i128 << bits) - 1;
    half_up_to(c * maxcode, fo, 0) as u32
}
