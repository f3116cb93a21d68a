//! The per-operation error rules of the precision analysis: each value's absolute error
//! bound against the exact (f64) result, given its operands' bounds and every value's
//! fraction bits. The search that chooses the fraction bits is [`super::precision`].
//!
//! **Error model.** A value's bound is `prop + local`: `prop` bounds how far the exact
//! operation moves when its operands move by their bounds (add: `ea + eb`; mul: `|a|·eb +
//! |b|·ea + ea·eb` with interval maxima; functions by their Lipschitz constants over the
//! operand intervals, e.g. `1/max(λ, |v| − √k·ev)` for `normalize`), and `local` bounds
//! the distance between the machine's result and the exact operation *on the machine's
//! operands*: its own rounding (floor: 1 ulp, half-up: ½ ulp, none when the destination keeps
//! every bit) and, for approximations (the sin/cos polynomial, `pow`'s rounded intermediate
//! products), their approximation error. The per-op rules are in [`op_error`]; they follow the
//! exact semantics of [`super::fixed`] one for one. Errors are per value (the maximum over
//! components). Discontinuities (comparisons, `step`, `floor`, `fract`) are not propagated:
//! their operand-difference bound is recorded instead, and validation treats pixels within it
//! as marginal.
//!
use super::fixed::{Internal, PowStep, Trig, pow_steps};
use super::format::{Format, exp2};
use super::range::{self, Ranges};
use super::sample_error::{BoundTexture, BoundTextures};
use crate::ir::{BinaryOp, Builtin, Expr, Handle, Input, Surface, UnaryOp, Value, View};

/// One op's error: `prop` (from its operands' errors), `local` (its own), the op-specific
/// constants of the exact semantics and the widest internal register in bits.
#[derive(Debug, Clone, PartialEq)]
pub struct OpError {
    pub prop: f64,
    pub local: f64,
    pub internal: Internal,
    pub internal_bits: u32,
}

impl OpError {
    fn simple(prop: f64, local: f64) -> Self {
        OpError {
            prop,
            local,
            internal: Internal::None,
            internal_bits: 0,
        }
    }
    /// The whole bound, `prop + local`.
    pub fn total(&self) -> f64 {
        self.prop + self.local
    }
}

/// The inputs of the per-op rules.
pub struct Ctx<'a> {
    pub surface: &'a Surface,
    pub ranges: &'a Ranges,
    /// The view the inputs come from (the QEE-delivered slopes' guard bits depend on it).
    pub view: View,
    /// Per value, [`exact_fracs`].
    pub grains: Vec<Option<u8>>,
    /// The bound textures by parameter, with their Lipschitz facts (`sample`).
    pub textures: BoundTextures,
}

impl<'a> Ctx<'a> {
    pub fn new(surface: &'a Surface, ranges: &'a Ranges, view: View) -> Self {
        Ctx {
            surface,
            ranges,
            view,
            grains: exact_fracs(surface),
            textures: Vec::new(),
        }
    }

    /// The texture a `sample`'s first operand is bound to, if any.
    pub fn bound_texture(&self, args: &[Handle<Value>]) -> Option<&BoundTexture> {
        match self.surface.values[*args.first()?].expr {
            Expr::Param(p) => self.textures.get(p)?.as_ref(),
            _ => None,
        }
    }
}

/// Per value, a count `g` of fraction bits that its exact value never exceeds (it is a
/// multiple of `2^-g`), when one is known: `floor`, `step`, bools and ints have none, dyadic
/// literals their own, and the ops that neither divide nor approximate carry it along (add,
/// sub, min, max, clamp, abs, select, vector moves: the most of their operands'; mul: the
/// sum; `fract`: its operand's). The machine's value of it is then a multiple of
/// `2^-min(g, its fraction bits)` too (by induction: each rounding only drops bits), so a
/// rounding that keeps that many bits drops only zeros and adds no error: `(cell.x +
/// cell.y) * 0.5` of two `floor`s is computed exactly, whatever the formats.
pub fn exact_fracs(surface: &Surface) -> Vec<Option<u8>> {
    let mut g: Vec<Option<u8>> = Vec::with_capacity(surface.values.len());
    let most = |g: &[Option<u8>], hs: &[Handle<Value>]| {
        hs.iter()
            .map(|h| g[h.index()])
            .try_fold(0u8, |m, x| x.map(|x| m.max(x)))
    };
    for (_, v) in surface.values.iter() {
        let x = if !v.ty.is_float_like() {
            Some(0)
        } else {
            match &v.expr {
                Expr::Literal(c) => c
                    .components()
                    .iter()
                    .map(|&x| dyadic_fracs(x))
                    .try_fold(0u8, |m, x| x.map(|x| m.max(x))),
                Expr::Input(Input::Screen) => Some(1),
                Expr::Compose(parts) => most(&g, parts),
                Expr::Splat { value: a, .. } | Expr::Extract { vector: a, .. } => g[a.index()],
                Expr::Unary {
                    op: UnaryOp::Neg | UnaryOp::IntToFloat,
                    arg,
                } => g[arg.index()],
                Expr::Binary {
                    op: BinaryOp::Add | BinaryOp::Sub,
                    lhs,
                    rhs,
                } => most(&g, &[*lhs, *rhs]),
                Expr::Binary {
                    op: BinaryOp::Mul,
                    lhs,
                    rhs,
                } => match (g[lhs.index()], g[rhs.index()]) {
                    (Some(a), Some(b)) if a as u32 + b as u32 <= 250 => Some(a + b),
                    _ => None,
                },
                Expr::Select { accept, reject, .. } => most(&g, &[*accept, *reject]),
                Expr::Call { fun, args } => match fun {
                    Builtin::Step | Builtin::Floor => Some(0),
                    Builtin::Abs | Builtin::Min | Builtin::Max | Builtin::Clamp => most(&g, args),
                    Builtin::Fract => g[args[0].index()],
                    _ => None,
                },
                _ => None,
            }
        };
        g.push(x);
    }
    g
}

/// The fraction bits a finite literal needs to be held exactly (`None`: more than 62).
fn dyadic_fracs(x: f64) -> Option<u8> {
    (0..=62u8).find(|&k| {
        let y = x * exp2(k as i32);
        y.is_finite() && y.fract() == 0.0 && y.abs() < 9.0e15
    })
}

/// `x · y` for error terms, where an exact zero factor gives 0 even against an unbounded
/// other (`0 · ∞` is NaN, and `f64::max` drops a NaN: an unbounded operand error times an
/// exact constant came out as no error at all, `1.0 / max(q, 0.5) * 0.25`).
fn times(x: f64, y: f64) -> f64 {
    if x == 0.0 || y == 0.0 { 0.0 } else { x * y }
}

pub(super) fn ulp(f: u8) -> f64 {
    exp2(-(f as i32))
}

/// Local error of a floor conversion from `from` to `to` fraction bits.
fn floor_local(to: u8, from: u8) -> f64 {
    if to >= from { 0.0 } else { ulp(to) }
}

/// Local error of a half-up rounding of an exact result at `from` bits to `to`.
fn half_local(to: u8, from: u32) -> f64 {
    if to as u32 >= from {
        0.0
    } else {
        0.5 * ulp(to)
    }
}

/// `⌈log2 x⌉`, kept within ±200 (so fraction counts derived from it cannot overflow).
fn clog2(x: f64) -> i32 {
    if x <= 0.0 || x.is_nan() {
        -200
    } else {
        (x.log2().ceil()).clamp(-200.0, 200.0) as i32
    }
}

/// A fraction count from an integer expression, within what formats can hold.
fn frac_u8(x: i32) -> u8 {
    x.clamp(0, 250) as u8
}

/// The error of value `h` under the fraction counts `fracs`, its operands' errors read
/// through `err`. Mirrors [`super::fixed`] op by op.
pub fn op_error(
    ctx: &Ctx,
    h: Handle<Value>,
    fracs: &[u8],
    err: &dyn Fn(Handle<Value>) -> f64,
) -> OpError {
    let s = ctx.surface;
    let v = &s.values[h];
    let r = |o: Handle<Value>| &ctx.ranges.ranges[o.index()];
    let fd = fracs[h.index()];
    let f = |o: Handle<Value>| fracs[o.index()];
    // The fraction bits of an operand that can be nonzero: what an exact rounding keeps.
    let fg = |o: Handle<Value>| ctx.grains[o.index()].map_or(f(o), |g| g.min(f(o)));
    let k = v.ty.components();
    match &v.expr {
        Expr::Literal(c) => {
            if !v.ty.is_float_like() {
                return OpError::simple(0.0, 0.0);
            }
            let fmt = Format {
                signed: true,
                int_bits: 62 - fd.min(61),
                frac_bits: fd,
            };
            let e = c
                .components()
                .iter()
                .map(|&x| (fmt.value(fmt.quantize(x)) - x).abs())
                .fold(0.0, f64::max);
            OpError::simple(0.0, e)
        }
        Expr::Input(Input::Screen) => OpError::simple(0.0, 0.0),
        // Rounding and the QEE coefficients' rounding, half a unit each (`super::qee`).
        Expr::Input(Input::EyeSlope) => OpError::simple(0.0, ulp(fd)),
        Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => {
            OpError::simple(0.0, 0.5 * ulp(fd))
        }
        Expr::Compose(parts) => OpError::simple(
            parts.iter().map(|&p| err(p)).fold(0.0, f64::max),
            parts
                .iter()
                .map(|&p| floor_local(fd, fg(p)))
                .fold(0.0, f64::max),
        ),
        Expr::Splat { value: a, .. } | Expr::Extract { vector: a, .. } => {
            OpError::simple(err(*a), floor_local(fd, fg(*a)))
        }
        Expr::Unary { op, arg } => match op {
            UnaryOp::Not => OpError::simple(0.0, 0.0),
            UnaryOp::Neg | UnaryOp::IntToFloat => {
                OpError::simple(err(*arg), floor_local(fd, fg(*arg)))
            }
        },
        Expr::Binary { op, lhs, rhs } => {
            let (a, b) = (*lhs, *rhs);
            let (ea, eb) = (err(a), err(b));
            match op {
                BinaryOp::Add | BinaryOp::Sub => {
                    OpError::simple(ea + eb, floor_local(fd, fg(a).max(fg(b))))
                }
                BinaryOp::Mul => {
                    let prop = (0..k)
                        .map(|i| {
                            times(r(a).mag_i(i), eb) + times(r(b).mag_i(i), ea) + times(ea, eb)
                        })
                        .fold(0.0, f64::max);
                    OpError::simple(prop, half_local(fd, fg(a) as u32 + fg(b) as u32))
                }
                BinaryOp::Div => {
                    let mut prop: f64 = 0.0;
                    for i in 0..k {
                        let bmin = r(b).iv(i).dist0() - eb;
                        let q = r(h).mag_i(i);
                        prop = prop.max(if bmin > 0.0 {
                            (ea + q * eb) / bmin
                        } else {
                            f64::INFINITY
                        });
                    }
                    let e = fd as i32 + f(b) as i32 - f(a) as i32;
                    // Saturating: an unbounded numerator (`mag` infinite) must not overflow;
                    // the width then exceeds every limit and is refused downstream.
                    let bits = ((r(a).mag() + ea).max(1.0).log2().ceil() as i32)
                        .saturating_add(f(a) as i32)
                        .saturating_add(e.max(0))
                        .saturating_add(2);
                    OpError {
                        internal_bits: bits.max(0) as u32,
                        ..OpError::simple(prop, ulp(fd))
                    }
                }
                // Bools: exact, discontinuities are not propagated.
                _ => OpError::simple(0.0, 0.0),
            }
        }
        Expr::Select { accept, reject, .. } => OpError::simple(
            err(*accept).max(err(*reject)),
            floor_local(fd, fg(*accept)).max(floor_local(fd, fg(*reject))),
        ),
        Expr::Call { fun, args } => call_error(ctx, h, *fun, args, fracs, err),
    }
}

fn call_error(
    ctx: &Ctx,
    h: Handle<Value>,
    fun: Builtin,
    args: &[Handle<Value>],
    fracs: &[u8],
    err: &dyn Fn(Handle<Value>) -> f64,
) -> OpError {
    let s = ctx.surface;
    let r = |o: Handle<Value>| &ctx.ranges.ranges[o.index()];
    let fd = fracs[h.index()];
    let f = |o: Handle<Value>| fracs[o.index()];
    let k = s.values[h].ty.components();
    let e: Vec<f64> = args.iter().map(|&a| err(a)).collect();
    let fg = |o: Handle<Value>| ctx.grains[o.index()].map_or(f(o), |g| g.min(f(o)));
    let fmax = args.iter().map(|&a| fg(a)).max().unwrap_or(0);
    match fun {
        Builtin::Abs => OpError::simple(e[0], floor_local(fd, fg(args[0]))),
        Builtin::Min | Builtin::Max => OpError::simple(e[0].max(e[1]), floor_local(fd, fmax)),
        Builtin::Clamp => OpError::simple(e[0].max(e[1]).max(e[2]), floor_local(fd, fmax)),
        Builtin::Mix => {
            let (a, b, t) = (args[0], args[1], args[2]);
            let (ea, eb, et) = (e[0], e[1], e[2]);
            let mut prop: f64 = 0.0;
            for i in 0..k {
                // mix' − mix = (1 − t')(a' − a) + t'(b' − b) + (t' − t)(b − a): the first two
                // terms are convex in t', so their worst case is at an end of t''s range.
                let tv = r(t).iv(i);
                let at = |x: f64| (1.0 - x).abs() * ea + x.abs() * eb;
                let ends = at(tv.lo - et).max(at(tv.hi + et));
                let diff = r(b).iv(i).minus(r(a).iv(i)).mag();
                prop = prop.max(ends + et * diff);
            }
            let m = f(a).max(f(b)) as u32 + f(t) as u32;
            OpError::simple(prop, half_local(fd, m))
        }
        Builtin::Step | Builtin::Floor => OpError::simple(0.0, 0.0),
        Builtin::Fract => OpError::simple(e[0], floor_local(fd, fg(args[0]))),
        Builtin::Smoothstep => {
            let (e0, e1, x) = (args[0], args[1], args[2]);
            let mut prop: f64 = 0.0;
            for i in 0..k {
                let w = r(e1).iv(i).minus(r(e0).iv(i));
                if w.hi <= 0.0 {
                    continue; // a step: exact 0 or 1
                }
                if w.lo <= 0.0 {
                    prop = f64::INFINITY;
                    continue;
                }
                let ew = e[0] + e[1];
                let en = e[2] + e[0];
                prop = prop.max(if w.lo - ew > 0.0 {
                    1.5 * (en + ew) / (w.lo - ew)
                } else {
                    f64::INFINITY
                });
            }
            let ft = fd.saturating_add(2);
            let any_active = (0..k).any(|i| r(e1).iv(i).minus(r(e0).iv(i)).hi > 0.0);
            let local = if any_active {
                1.5 * ulp(ft) + half_local(fd, 3 * ft as u32)
            } else {
                0.0
            };
            let _ = x;
            OpError {
                internal: Internal::Smoothstep { t_frac: ft },
                internal_bits: 3 * ft as u32 + 4,
                ..OpError::simple(prop, local)
            }
        }
        Builtin::Sqrt => {
            let a = args[0];
            let ea = e[0];
            let mut prop: f64 = 0.0;
            for i in 0..k {
                let lo = r(a).lo[i];
                let den = lo.max(0.0).sqrt() + (lo - ea).max(0.0).sqrt();
                let p = if den > 0.0 {
                    (ea / den).min(ea.sqrt())
                } else {
                    ea.sqrt()
                };
                prop = prop.max(p);
            }
            OpError::simple(prop, ulp(fd))
        }
        Builtin::InverseSqrt => {
            let a = args[0];
            let lam = ctx.ranges.limits[h.index()]
                .unwrap_or(range::DomainLimits::default().inversesqrt_min);
            let limit = ((lam * exp2(f(a) as i32)).floor() as i64).max(1);
            let lam_q = limit as f64 * ulp(f(a));
            let low = lam_q.min(lam);
            let prop = 0.5 * low.powf(-1.5) * (e[0] + (lam_q - lam).max(0.0));
            let bits = 2 * fd as u32 + f(a) as u32 + 1;
            OpError {
                internal: Internal::InverseSqrt { limit },
                internal_bits: bits,
                ..OpError::simple(prop, ulp(fd))
            }
        }
        Builtin::Pow => {
            let n = range::exponent(r(args[1])).unwrap_or(0);
            let mut oe = pow_error(r(args[0]).mag(), e[0], n, f(args[0]), fd);
            if let Some(p) = pow_of_sqrt(ctx, args[0], n, fracs, err) {
                oe.prop = oe.prop.min(p);
            }
            if let Some(p) = pow_of_unit_dot(ctx, args[0], n, fracs, err) {
                oe.prop = oe.prop.min(p);
            }
            oe
        }
        Builtin::Sin | Builtin::Cos => trig_error(r(args[0]).mag(), e[0], f(args[0]), fd),
        Builtin::Dot => {
            let (a, b) = (args[0], args[1]);
            let n = r(a).components();
            let root = (n as f64).sqrt();
            let sum_a = (0..n)
                .map(|i| r(a).mag_i(i))
                .sum::<f64>()
                .min(root * r(a).len_hi());
            let sum_b = (0..n)
                .map(|i| r(b).mag_i(i))
                .sum::<f64>()
                .min(root * r(b).len_hi());
            let prop = sum_a * e[1] + sum_b * e[0] + n as f64 * e[0] * e[1];
            OpError::simple(prop, half_local(fd, f(a) as u32 + f(b) as u32))
        }
        Builtin::Cross => {
            let (a, b) = (args[0], args[1]);
            let prop = 2.0 * (r(a).mag() * e[1] + r(b).mag() * e[0] + e[0] * e[1]);
            OpError::simple(prop, half_local(fd, f(a) as u32 + f(b) as u32))
        }
        Builtin::Length => {
            let n = r(args[0]).components() as f64;
            OpError::simple(n.sqrt() * e[0], ulp(fd))
        }
        Builtin::Normalize => normalize_error(ctx, h, args[0], e[0], fracs),
        Builtin::Reflect => {
            let (i, n) = (args[0], args[1]);
            let (ei, en) = (e[0], e[1]);
            let kk = r(i).components();
            let root = (kk as f64).sqrt();
            let sum_n = (0..kk)
                .map(|j| r(n).mag_i(j))
                .sum::<f64>()
                .min(root * r(n).len_hi());
            let sum_i = (0..kk)
                .map(|j| r(i).mag_i(j))
                .sum::<f64>()
                .min(root * r(i).len_hi());
            let ed = sum_n * ei + sum_i * en + kk as f64 * ei * en;
            let mut dmax = 0.0;
            for j in 0..kk {
                dmax += r(n).mag_i(j) * r(i).mag_i(j);
            }
            let dmax: f64 = f64::min(dmax, r(n).len_hi() * r(i).len_hi());
            let nmax = r(n).mag();
            let prop = ei + 2.0 * (ed * (nmax + en) + dmax * en);
            let fk = frac_u8(fd as i32 + 2 + clog2(nmax + en).max(0));
            let k_local = half_local(fk, f(i) as u32 + f(n) as u32);
            let m = (f(i) as u32).max(fk as u32 + f(n) as u32);
            let local = (nmax + en) * k_local + half_local(fd, m);
            OpError {
                internal: Internal::Reflect { k_frac: fk },
                internal_bits: m + 4,
                ..OpError::simple(prop, local)
            }
        }
        Builtin::Sample => match ctx.bound_texture(args) {
            Some(b) => {
                let footprint = (args.len() > 2).then(|| e[2]);
                let (prop, local) =
                    super::sample_error::sample_error(&b.table, &b.facts, e[1], footprint, fd);
                OpError {
                    internal_bits: (b.table.hc + b.table.kt) as u32 + 4,
                    internal: Internal::Sample(b.table.clone()),
                    ..OpError::simple(prop, local)
                }
            }
            None => OpError::simple(0.0, 0.5 * ulp(fd)),
        },
    }
}

fn normalize_error(
    ctx: &Ctx,
    h: Handle<Value>,
    a: Handle<Value>,
    ea: f64,
    fracs: &[u8],
) -> OpError {
    let r = &ctx.ranges.ranges[a.index()];
    let fa = fracs[a.index()];
    let fd = fracs[h.index()];
    let k = r.components() as f64;
    let lam =
        ctx.ranges.limits[h.index()].unwrap_or(range::DomainLimits::default().normalize_min_length);
    let lo = lam.max(r.len_lo());
    // Both the exact and the machine's operand are at least r1 long on in-domain pixels.
    let r1 = lo - k.sqrt() * ea;
    // The limit: the largest power of two at or below r1² (raw, at 2fa; a hair under for
    // the f64 rounding), so that it never acts on an in-domain pixel — whose result is then
    // the unclamped one — and the machine adds it by setting one bit.
    let raw = r1 * r1 * exp2(2 * fa as i32) * (1.0 - 1e-12);
    let p = if r1 > 0.0 && raw >= 1.0 {
        raw.log2().floor().min(120.0) as u32
    } else {
        0
    };
    let limit = 1i128 << p;
    let prop = if r1 > 0.0 {
        k.sqrt() * ea / r1
    } else {
        f64::INFINITY
    };
    // The length is floored at `fl` bits: its relative error `ulp(fl)/ℓ` moves every
    // component by at most that (|aᵢ|/ℓ ≤ 1); `fl` keeps it within ½ ulp of the result.
    let fl = frac_u8((fd as i32 + 1 + clog2(1.0 / lo.max(1e-30)).max(0)).max(fa as i32));
    let len_min = (r1 - ulp(fl)).max(ulp(fl));
    // Then the divide, one quotient bit more and rounded to nearest: at most ½ ulp.
    let local = ulp(fl) / len_min + 0.5 * ulp(fd);
    let int = clog2(r.mag() + ea).max(0) as u32 + 1;
    let dividend = int + fa as u32 + fd as u32 + 1 + (fl - fa) as u32;
    let square = 2 * (int + fa as u32) + 2 + 2 * (fl - fa) as u32;
    OpError {
        internal: Internal::Normalize {
            limit,
            len_frac: fl,
        },
        internal_bits: dividend.max(square) + 2,
        ..OpError::simple(prop, local)
    }
}

/// Error of [`super::fixed::pow`]'s chain relative to `x0^n` for `|x0| ≤ mag`, the input
/// having error `e0`, step `i`'s product at `fracs[i]` fraction bits: the mul rule applied
/// along the chain.
pub fn pow_chain(mag: f64, e0: f64, n: u64, fx: u8, fracs: &[u8], fd: u8) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let steps = pow_steps(n);
    let last = steps.iter().rposition(|s| *s != PowStep::Copy);
    let mut base = (mag, e0, fx);
    let mut acc: Option<(f64, f64, u8)> = None;
    for (i, step) in steps.iter().enumerate() {
        let to = if Some(i) == last {
            fd
        } else {
            fracs.get(i).copied().unwrap_or(fd)
        };
        match step {
            PowStep::Copy => acc = Some(base),
            PowStep::Square => {
                let (m, e, fb) = base;
                base = (
                    m * m,
                    2.0 * m * e + e * e + half_local(to, 2 * fb as u32),
                    to,
                );
            }
            PowStep::Accumulate => {
                let (ma, ea, fa) = acc.unwrap_or((1.0, 0.0, 0));
                let (mb, eb, fb) = base;
                acc = Some((
                    ma * mb,
                    ma * eb + mb * ea + ea * eb + half_local(to, fa as u32 + fb as u32),
                    to,
                ));
            }
        }
    }
    let (_, e, fa) = acc.unwrap_or((1.0, 0.0, fd));
    e + floor_local(fd, fa)
}

/// `prop` of `pow(sqrt(y), n)` for an even `n` and `y ≥ 0`, through `y` instead of the
/// square root's error: the square root is not Lipschitz at 0 (its error bound there is
/// `√e_y`, which `pow` would multiply by `n`), yet `sqrt(y)^n = y^(n/2)` is. With `x' =
/// √max(y', 0) − δ` the machine's root (`0 ≤ δ <` its ulp, the floor of the digit
/// recurrence) and `X ≥ x', √y'`, `Y ≥ y, y'`:
/// `|x'^n − y^(n/2)| ≤ n·X^(n−1)·δ + (n/2)·Y^(n/2−1)·e_y`.
fn pow_of_sqrt(
    ctx: &Ctx,
    x: Handle<Value>,
    n: u64,
    fracs: &[u8],
    err: &dyn Fn(Handle<Value>) -> f64,
) -> Option<f64> {
    let Expr::Call {
        fun: Builtin::Sqrt,
        args,
    } = &ctx.surface.values[x].expr
    else {
        return None;
    };
    let y = args[0];
    let ry = &ctx.ranges.ranges[y.index()];
    if n < 2 || n % 2 == 1 || ry.lo.iter().any(|&v| v < 0.0) {
        return None;
    }
    let ey = err(y);
    let ymax = ry.mag() + ey;
    let xmax = ymax.sqrt();
    let delta = ulp(fracs[x.index()]);
    let half = (n / 2).min(i32::MAX as u64) as i32;
    let m = n.min(i32::MAX as u64) as i32;
    Some(n as f64 * xmax.powi(m - 1) * delta + half as f64 * ymax.powi(half - 1) * ey)
}

fn pow_error(mag: f64, ex: f64, n: u64, fx: u8, fd: u8) -> OpError {
    if n == 0 {
        return OpError::simple(0.0, 0.0);
    }
    let m1 = mag + ex;
    let fracs = pow_fracs(m1, n, fx, fd);
    let local = pow_chain(m1, 0.0, n, fx, &fracs, fd);
    let total = pow_chain(mag, ex, n, fx, &fracs, fd);
    // Both `total − local` and the mean-value bound `n·|x'|^(n−1)·ex` are valid for `prop`.
    let mean_value = n as f64 * m1.powi((n - 1).min(i32::MAX as u64) as i32) * ex;
    let prop = (total - local).max(0.0).min(mean_value);
    let int = clog2(m1.powi(n.min(i32::MAX as u64) as i32).max(m1).max(1.0)).max(0) as u32;
    OpError {
        internal_bits: 2 * (fracs.iter().copied().max().unwrap_or(fd) as u32 + int) + 2,
        internal: Internal::Pow { fracs },
        ..OpError::simple(prop.max(0.0), local)
    }
}

/// The fraction bits of each product of `pow`'s chain (by step of [`pow_steps`]) for `x` of
/// magnitude at most `m1` at `fx` bits: the chain's own rounding within ¾ ulp of the result.
/// First one count for every intermediate product, the fewest beyond `fd` that meet it. Then
/// per step, since an early product's rounding is multiplied on by every later step (the
/// error of `x^(2^j)` by about `2^(k−j)` at the `k`-th squaring) and a late one's hardly:
/// from two bits above that count, the step whose lowering moves the chain's error least is
/// lowered, while the error stays within the limit; the per-step counts are kept when their
/// products' widths (the sum of squares of the counts) are smaller.
pub(super) fn pow_fracs(m1: f64, n: u64, fx: u8, fd: u8) -> Vec<u8> {
    let steps = pow_steps(n);
    let limit = 0.75 * ulp(fd);
    let local = |fr: &[u8]| pow_chain(m1, 0.0, n, fx, fr, fd);
    let top = fd.saturating_add(40);
    let mut fp = fd;
    let mut uniform = vec![fp; steps.len()];
    while local(&uniform) > limit && fp < top {
        fp += 1;
        uniform.fill(fp);
    }
    let last = steps.iter().rposition(|s| *s != PowStep::Copy);
    let free: Vec<usize> = (0..steps.len())
        .filter(|&i| steps[i] != PowStep::Copy && Some(i) != last)
        .collect();
    if free.is_empty() || local(&uniform) > limit {
        return uniform;
    }
    let mut fracs: Vec<u8> = uniform
        .iter()
        .map(|&x| x.saturating_add(2).min(top))
        .collect();
    if local(&fracs) > limit {
        return uniform;
    }
    loop {
        let best = free
            .iter()
            .filter(|&&i| fracs[i] > 0)
            .map(|&i| {
                let mut t = fracs.clone();
                t[i] -= 1;
                (local(&t), i)
            })
            .filter(|(e, _)| *e <= limit)
            .min_by(|a, b| a.0.total_cmp(&b.0));
        match best {
            Some((_, i)) => fracs[i] -= 1,
            None => break,
        }
    }
    let cost = |fr: &[u8]| free.iter().map(|&i| u32::from(fr[i]).pow(2)).sum::<u32>();
    let mut out = if cost(&fracs) < cost(&uniform) {
        fracs
    } else {
        uniform
    };
    // The copies' and the last product's entries are not read: the result's count.
    for (i, x) in out.iter_mut().enumerate() {
        if !free.contains(&i) {
            *x = fd;
        }
    }
    out
}

/// The sin/cos rule: constants of [`super::fixed::sin_cos`] for a result at `fd` bits, and
/// its error (Lipschitz 1 for `prop`; turn quantization, Taylor remainder, coefficient
/// quantization, Horner roundings and the final rounding for `local`).
pub fn trig_error(xmag: f64, ex: f64, fx: u8, fd: u8) -> OpError {
    use std::f64::consts::{FRAC_PI_2, TAU};
    let xm = xmag + ex;
    let ft = fd.saturating_add(4);
    let fh = fd.saturating_add(4);
    let fc = frac_u8((ft as i32 + clog2(xm.max(1.0)).max(0) + 3).min(60));
    let c_raw = (exp2(fc as i32) / TAU + 0.5).floor() as i64;
    let dc = (c_raw as f64 * ulp(fc) - 1.0 / TAU).abs();
    let turn = xm * dc + half_local(ft, fx as u32 + fc as u32);
    // Terms: the fewest whose Taylor remainder is at most ulp(fd)/8.
    let mut terms = 1usize;
    let remainder = |j: usize| {
        let kk = 2 * j + 1;
        (1..=kk).fold(1.0, |p, i| p * FRAC_PI_2 / i as f64)
    };
    while remainder(terms) > ulp(fd) / 8.0 && terms < 14 {
        terms += 1;
    }
    // Step j's result is multiplied by z^j·s (|z| ≤ 1/16, |s| ≤ ¼) on its way to the
    // result: 4 fewer fraction bits per order keep every step's rounding at the same weight.
    let step_fracs: Vec<u8> = (0..terms)
        .map(|j| fh.saturating_sub((4 * j).min(255) as u8).max(4.min(fh)))
        .collect();
    let mut coeffs = Vec::with_capacity(terms);
    let mut coef_err = 0.0;
    for (j, &fj) in step_fracs.iter().enumerate() {
        let kk = 2 * j + 1;
        let exact =
            (if j % 2 == 0 { 1.0 } else { -1.0 }) * (1..=kk).fold(1.0, |p, i| p * TAU / i as f64);
        let raw = (exact * exp2(fj as i32) + 0.5).floor() as i64;
        coef_err += (raw as f64 * ulp(fj) - exact).abs() * 0.25f64.powi(kk as i32);
        coeffs.push(raw);
    }
    let zmax = 1.0 / 16.0;
    let ez = half_local(fh, 2 * ft as u32);
    let mut hmax = (coeffs[terms - 1] as f64 * ulp(step_fracs[terms - 1])).abs();
    let mut eh = 0.0;
    for j in (0..terms - 1).rev() {
        let (fj, fr) = (step_fracs[j], step_fracs[j + 1]);
        eh = zmax * eh + hmax * ez + ez * eh + half_local(fj, fh as u32 + fr as u32);
        hmax = (coeffs[j] as f64 * ulp(fj)).abs() + zmax * hmax;
    }
    let local = TAU * turn
        + remainder(terms)
        + coef_err
        + 0.25 * eh
        + half_local(fd, ft as u32 + step_fracs[0] as u32);
    let t_int = clog2((xm / TAU).max(1.0) + 1.0).max(0) as u32 + 1;
    OpError {
        internal: Internal::Trig(Trig {
            c_raw,
            c_frac: fc,
            t_frac: ft,
            h_frac: fh,
            coeffs,
            step_fracs,
        }),
        internal_bits: (fx as u32 + fc as u32 + t_int + 2).max(2 * fh as u32 + 8),
        ..OpError::simple(ex, local)
    }
}

/// The values whose errors (and fraction bits) value `h`'s rule reads: its operands, and for
/// a `pow(max(±dot(u, v), 0), n)` of unit vectors also the dot, `u`, `v` and what their
/// unit-vector bounds read ([`pow_of_unit_dot`]). The precision search's gains and its
/// readers lists follow these, so that lowering `u` is seen to move the `pow`.
pub fn error_operands(ctx: &Ctx, h: Handle<Value>) -> Vec<Handle<Value>> {
    let s = ctx.surface;
    let mut out = s.values[h].expr.operands();
    if let Expr::Call {
        fun: Builtin::Pow,
        args,
    } = &s.values[h].expr
        && let Some(d) = unit_dot_of(ctx, args[0])
    {
        out.push(d.dot);
        for u in [d.u, d.v] {
            unit_reads(ctx, u, 0, &mut out);
        }
    }
    out.sort();
    out.dedup();
    out
}

/// A lit `pow`'s operand `max(±dot(u, v), 0)` of vectors whose exact values are unit.
struct UnitDot {
    dot: Handle<Value>,
    u: Handle<Value>,
    v: Handle<Value>,
    /// −1 for `max(−dot(u, v), 0)`.
    sign: f64,
}

/// How far an exact length may be from 1 and still count as unit (the f64 oracle's own
/// rounding of a declared unit constant).
const UNIT_SLACK: f64 = 1e-9;

/// Deepest nesting of `reflect` the unit-vector bounds follow before the plain bound.
const UNIT_DEPTH: u32 = 4;

fn is_unit(ctx: &Ctx, u: Handle<Value>) -> bool {
    let r = &ctx.ranges.ranges[u.index()];
    r.components() >= 2
        && (r.len_lo() - 1.0).abs() <= UNIT_SLACK
        && (r.len_hi() - 1.0).abs() <= UNIT_SLACK
}

fn unit_dot_of(ctx: &Ctx, x: Handle<Value>) -> Option<UnitDot> {
    let s = ctx.surface;
    let Expr::Call {
        fun: Builtin::Max,
        args,
    } = &s.values[x].expr
    else {
        return None;
    };
    let zero = |h: Handle<Value>| matches!(&s.values[h].expr, Expr::Literal(c) if c.components().iter().all(|&z| z == 0.0));
    let inner = match (zero(args[0]), zero(args[1])) {
        (false, true) => args[0],
        (true, false) => args[1],
        _ => return None,
    };
    let (dot, sign) = match &s.values[inner].expr {
        Expr::Unary {
            op: UnaryOp::Neg,
            arg,
        } => (*arg, -1.0),
        _ => (inner, 1.0),
    };
    let Expr::Call {
        fun: Builtin::Dot,
        args: dargs,
    } = &s.values[dot].expr
    else {
        return None;
    };
    let (u, v) = (dargs[0], dargs[1]);
    (is_unit(ctx, u) && is_unit(ctx, v)).then_some(UnitDot { dot, u, v, sign })
}

/// The values [`unit_error`] of `u` reads, pushed onto `out`.
fn unit_reads(ctx: &Ctx, u: Handle<Value>, depth: u32, out: &mut Vec<Handle<Value>>) {
    out.push(u);
    if let Expr::Call {
        fun: Builtin::Reflect,
        args,
    } = &ctx.surface.values[u].expr
        && depth < UNIT_DEPTH
        && is_unit(ctx, args[0])
        && is_unit(ctx, args[1])
    {
        for &a in &args[..2] {
            unit_reads(ctx, a, depth + 1, out);
        }
    }
}

/// Bounds of the error vector `δ = u' − u` of a value whose exact value `u` is unit: its
/// Euclidean length, and its radial part `|δ·u|`. Plainly both are `√k·e` (`e` the
/// per-component bound); a `normalize` moves its operand's error only across the sphere
/// (the direction change `d` has radial part `1 − cos φ = d²/2`), so its radial part is that
/// plus the length's relative error, the clamp at the accuracy limit and the components'
/// roundings; a `reflect` `r = i − 2(i·n)n` of unit vectors has `r·δr = i·δi + 4(i·n)²(n·δn)`
/// to first order, so its radial part is `rad_i + 4·rad_n` plus the second-order terms and its
/// two roundings; a literal's error vector is known exactly.
fn unit_error(
    ctx: &Ctx,
    u: Handle<Value>,
    fracs: &[u8],
    err: &dyn Fn(Handle<Value>) -> f64,
    depth: u32,
) -> (f64, f64) {
    let s = ctx.surface;
    let eu = err(u);
    let k = ctx.ranges.ranges[u.index()].components() as f64;
    let plain = (k.sqrt() * eu, k.sqrt() * eu);
    let fd = fracs[u.index()];
    match &s.values[u].expr {
        Expr::Literal(c) => {
            let fmt = Format {
                signed: true,
                int_bits: 62 - fd.min(61),
                frac_bits: fd,
            };
            let x = c.components();
            let len = x.iter().map(|a| a * a).sum::<f64>().sqrt();
            let d: Vec<f64> = x.iter().map(|&a| fmt.value(fmt.quantize(a)) - a).collect();
            let l2 = d.iter().map(|a| a * a).sum::<f64>().sqrt();
            let rad = (d.iter().zip(x).map(|(a, b)| a * b).sum::<f64>() / len).abs();
            // The f64 sums' own rounding, far below any bit.
            (l2 * (1.0 + 1e-9) + 1e-15, rad * (1.0 + 1e-9) + 1e-15)
        }
        Expr::Call {
            fun: Builtin::Normalize,
            args,
        } => {
            // `err(u) = d + (clamp + length + ½ ulp)`, the direction change `d` at most all
            // of it; the components' roundings (each within ½ ulp) add `√k·½ ulp` radially.
            let fixed = normalize_error(ctx, u, args[0], 0.0, fracs).total();
            let floors = (k.sqrt() - 1.0) * 0.5 * ulp(fd);
            let l2 = eu + floors;
            let rad = eu * eu / 2.0 + fixed + floors;
            (l2.min(plain.0), rad.min(plain.1))
        }
        Expr::Call {
            fun: Builtin::Reflect,
            args,
        } if depth < UNIT_DEPTH && is_unit(ctx, args[0]) && is_unit(ctx, args[1]) => {
            let (i, n) = (args[0], args[1]);
            let (li, ri) = unit_error(ctx, i, fracs, err, depth + 1);
            let (ln, rn) = unit_error(ctx, n, fracs, err, depth + 1);
            let Internal::Reflect { k_frac } =
                call_error(ctx, u, Builtin::Reflect, args, fracs, err).internal
            else {
                return plain;
            };
            let (fi, fnn) = (fracs[i.index()], fracs[n.index()]);
            let k_local = half_local(k_frac, fi as u32 + fnn as u32);
            let m = (fi as u32).max(k_frac as u32 + fnn as u32);
            let round = k_local * (1.0 + UNIT_SLACK + ln) + k.sqrt() * half_local(fd, m);
            let lu = 1.0 + UNIT_SLACK;
            // The terms of (i'·n')n' − (i·n)n with two or more errors.
            let q = lu * (ln * ln + 2.0 * li * ln + li * ln * ln);
            let l2 = li + 4.0 * lu * ln + 2.0 * q + round;
            let rad = lu * (ri + 4.0 * rn) + 2.0 * q + round;
            (l2.min(plain.0), rad.min(plain.1))
        }
        _ => plain,
    }
}

/// Cells of the angle between `u` and `v` over `[0, π]` in [`pow_of_unit_dot`].
const ANGLE_CELLS: usize = 512;

/// `prop` of `pow(max(±dot(u, v), 0), n)` for vectors `u`, `v` whose exact values are unit,
/// through the angle `θ` between them: with `δu = u' − u` split into its radial part
/// (`|δu·u| ≤ ρ_u`) and the rest (`|δu| ≤ λ_u`), `|u'·v' − u·v| ≤ |cos θ|·(ρ_u + ρ_v) + sin θ·
/// (λ_u + λ_v) + λ_u·λ_v` plus the dot's rounding — so where `x = cos θ` nears 1 and
/// `n·x^(n−1)` is largest, only the radial parts count (a highlight's peak). The bound is
/// the largest, over cells of θ, of the mean-value bound `n·(y + e)^(n−1)·e` at the cell's
/// largest `y = max(±cos θ, 0)` and error `e`.
fn pow_of_unit_dot(
    ctx: &Ctx,
    x: Handle<Value>,
    n: u64,
    fracs: &[u8],
    err: &dyn Fn(Handle<Value>) -> f64,
) -> Option<f64> {
    if n < 2 {
        return None;
    }
    let d = unit_dot_of(ctx, x)?;
    let (lu, ru) = unit_error(ctx, d.u, fracs, err, 0);
    let (lv, rv) = unit_error(ctx, d.v, fracs, err, 0);
    let local_dot = half_local(
        fracs[d.dot.index()],
        fracs[d.u.index()] as u32 + fracs[d.v.index()] as u32,
    );
    // The `neg` and `max` between the dot and the operand: their floors.
    let chain = (err(x) - err(d.dot)).max(0.0);
    let len = 1.0 + UNIT_SLACK;
    let (radial, across) = (len * (ru + rv), len * (lu + lv));
    let fixed = lu * lv + local_dot + chain;
    if !(radial + across + fixed).is_finite() {
        return None;
    }
    let m = n.min(i32::MAX as u64) as i32 - 1;
    Some(angle_sweep(d.sign, len, radial, across, fixed, n, m))
}

/// One cell of [`ANGLE_CELLS`]: the cosines at its ends, its largest `|cos θ|` and `sin θ`.
#[derive(Debug, Clone, Copy)]
struct AngleCell {
    c0: f64,
    c1: f64,
    cmax: f64,
    smax: f64,
}

/// [`ANGLE_BLOCK`] consecutive cells: the largest of their `cos θ0`, of their `−cos θ1`, of
/// their `cmax` and of their `smax`.
#[derive(Debug, Clone, Copy)]
struct AngleBlock {
    first: usize,
    pos: f64,
    neg: f64,
    cmax: f64,
    smax: f64,
}

/// Cells per [`AngleBlock`].
const ANGLE_BLOCK: usize = 16;

/// The cells and blocks of the sweep, computed once: the sweep ran their sines and cosines on
/// every `pow` evaluation (the precision search makes thousands), most of a compile's time.
struct AngleTable {
    cells: Vec<AngleCell>,
    blocks: Vec<AngleBlock>,
}

fn angle_table() -> &'static AngleTable {
    static TABLE: std::sync::LazyLock<AngleTable> = std::sync::LazyLock::new(|| {
        use std::f64::consts::{FRAC_PI_2, PI};
        let step = PI / ANGLE_CELLS as f64;
        let cells: Vec<AngleCell> = (0..ANGLE_CELLS)
            .map(|c| {
                let (t0, t1) = (c as f64 * step, (c + 1) as f64 * step);
                let (c0, c1) = (t0.cos(), t1.cos());
                let cmax = c0.abs().max(c1.abs());
                let smax = if t0 <= FRAC_PI_2 && t1 >= FRAC_PI_2 {
                    1.0
                } else {
                    t0.sin().max(t1.sin())
                };
                AngleCell { c0, c1, cmax, smax }
            })
            .collect();
        let blocks = cells
            .chunks(ANGLE_BLOCK)
            .enumerate()
            .map(|(b, cs)| {
                let most = |f: &dyn Fn(&AngleCell) -> f64| {
                    cs.iter().map(f).fold(f64::NEG_INFINITY, f64::max)
                };
                AngleBlock {
                    first: b * ANGLE_BLOCK,
                    pos: most(&|c| c.c0),
                    neg: most(&|c| -c.c1),
                    cmax: most(&|c| c.cmax),
                    smax: most(&|c| c.smax),
                }
            })
            .collect();
        AngleTable { cells, blocks }
    });
    &TABLE
}

/// The largest over the cells of `n·(y + e)^m·e` in [`pow_of_unit_dot`] (`m = n − 1`).
///
/// Every cell is the same chain of roundings of `+`, `·` and `max` on non-negative numbers
/// (`powi` a chain of products), each monotone in its operands: a block's largest cosine,
/// `cmax` and `smax` put through the chain bound every cell of the block from above, so a
/// block whose bound is no more than the largest cell found so far cannot change the
/// maximum, and is skipped. Blocks go in decreasing bound, so most are. The result is the
/// value the plain sweep of every cell gives, bit for bit ([`angle_sweep_all`], tested).
fn angle_sweep(sign: f64, len: f64, radial: f64, across: f64, fixed: f64, n: u64, m: i32) -> f64 {
    angle_sweep_counted(sign, len, radial, across, fixed, n, m).0
}

/// [`angle_sweep`] and the number of cells it evaluated.
fn angle_sweep_counted(
    sign: f64,
    len: f64,
    radial: f64,
    across: f64,
    fixed: f64,
    n: u64,
    m: i32,
) -> (f64, usize) {
    let monotone = radial >= 0.0 && across >= 0.0 && fixed >= 0.0 && len > 0.0;
    if !monotone {
        return (
            angle_sweep_all(sign, len, radial, across, fixed, n, m),
            ANGLE_CELLS,
        );
    }
    let table = angle_table();
    let value = |lead: f64, cmax: f64, smax: f64| {
        let y = lead.max(0.0) * len * len;
        let e = cmax * radial + smax * across + fixed;
        n as f64 * (y + e).powi(m) * e
    };
    let mut bounds: Vec<(f64, usize)> = table
        .blocks
        .iter()
        .map(|b| {
            let lead = if sign > 0.0 { b.pos } else { b.neg };
            (value(lead, b.cmax, b.smax), b.first)
        })
        .collect();
    bounds.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut worst: f64 = 0.0;
    let mut evaluated = 0;
    for (bound, first) in bounds {
        if bound <= worst {
            continue;
        }
        for c in &table.cells[first..(first + ANGLE_BLOCK).min(ANGLE_CELLS)] {
            let lead = if sign > 0.0 { c.c0 } else { -c.c1 };
            worst = worst.max(value(lead, c.cmax, c.smax));
            evaluated += 1;
        }
    }
    (worst, evaluated)
}

/// [`angle_sweep`] over every cell, in order: its definition.
fn angle_sweep_all(
    sign: f64,
    len: f64,
    radial: f64,
    across: f64,
    fixed: f64,
    n: u64,
    m: i32,
) -> f64 {
    let mut worst: f64 = 0.0;
    for c in &angle_table().cells {
        // The largest `±cos θ` on the cell, the exact lengths' slack on top.
        let y = (if sign > 0.0 { c.c0 } else { -c.c1 }).max(0.0) * len * len;
        let e = c.cmax * radial + c.smax * across + fixed;
        worst = worst.max(n as f64 * (y + e).powi(m) * e);
    }
    worst
}

#[cfg(test)]
mod sweep_tests {
    use super::*;

    /// The plain sweep as it was written before the table: sines and cosines per cell.
    fn sweep_reference(sign: f64, radial: f64, across: f64, fixed: f64, n: u64) -> f64 {
        let len = 1.0 + UNIT_SLACK;
        let m = n.min(i32::MAX as u64) as i32 - 1;
        let mut worst: f64 = 0.0;
        let step = std::f64::consts::PI / ANGLE_CELLS as f64;
        for c in 0..ANGLE_CELLS {
            let (t0, t1) = (c as f64 * step, (c + 1) as f64 * step);
            let (c0, c1) = (t0.cos(), t1.cos());
            let cmax = c0.abs().max(c1.abs());
            let smax = if t0 <= std::f64::consts::FRAC_PI_2 && t1 >= std::f64::consts::FRAC_PI_2 {
                1.0
            } else {
                t0.sin().max(t1.sin())
            };
            let y = (if sign > 0.0 { c0 } else { -c1 }).max(0.0) * len * len;
            let e = cmax * radial + smax * across + fixed;
            worst = worst.max(n as f64 * (y + e).powi(m) * e);
        }
        worst
    }

    /// The pruned sweep equals the sweep of every cell bit for bit, over errors from far
    /// below an ulp to above 1, radial parts small and large against the rest, both signs
    /// and exponents from 2 to 4096 (a deterministic pseudo-random walk over them).
    #[test]
    fn pruned_angle_sweep_is_the_full_sweep_bit_for_bit() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let len = 1.0 + UNIT_SLACK;
        let mut evaluated = 0;
        for _ in 0..4000 {
            let mag = |r: u64| exp2(-((r % 48) as i32)) * (1.0 + (r >> 40) as f64 / 2e7);
            let (radial, across, fixed) = (mag(next()), mag(next()), mag(next()) * 1e-3);
            let n = [2u64, 3, 5, 8, 16, 20, 32, 50, 64, 100, 128, 500, 4096][next() as usize % 13];
            let sign = if next() % 2 == 0 { 1.0 } else { -1.0 };
            let m = n as i32 - 1;
            let (fast, cells) = angle_sweep_counted(sign, len, radial, across, fixed, n, m);
            evaluated += cells;
            let all = angle_sweep_all(sign, len, radial, across, fixed, n, m);
            let reference = sweep_reference(sign, radial, across, fixed, n);
            assert_eq!(
                fast.to_bits(),
                all.to_bits(),
                "n {n} sign {sign} ({radial}, {across}, {fixed})"
            );
            assert_eq!(all.to_bits(), reference.to_bits());
        }
        // The point of the blocks: far fewer cells than the plain sweep's.
        assert!(evaluated * 4 < 4000 * ANGLE_CELLS, "{evaluated} cells");
    }
}
