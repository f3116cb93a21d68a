//! The JIT's f32 rounding bound: a first-order forward error analysis along one pixel's f64
//! trace (from [`crate::interp::Interpreter::trace`]). Per value and component it bounds
//! `|jit − oracle|` from its operands' bounds, the local slope of the operation at the
//! oracle's values, and f32 rounding (unit roundoff `u = 2⁻²⁴`, times the number of roundings
//! the lowering makes). It assumes the oracle saw the same f32 input planes as the JIT
//! (inputs exact), uniforms and literals rounded to f32, and `P`, `I` planes filled from the
//! view in f64 and rounded.
//!
//! An operation on exactly known operands whose result f32 represents exactly (small
//! integers, halves, powers of two) is exact in the JIT too, and gets no rounding term: that
//! keeps `floor` and `fract` of such values decidable.
//!
//! Discontinuities have no finite bound: a comparison, `step`, `floor`/`fract` or a
//! degenerate `smoothstep` whose decision lies within the error of its operands makes the
//! pixel *marginal* (docs/design.md, "Validation"), and so does a division or `inversesqrt` whose
//! operand's error reaches zero. Texture lookups count one rounding for exact coordinates
//! plus what a footprint error can do to the level of detail (texels in [0, 1]); inexact
//! coordinates are unbounded (the slope of an image is unknown).

use crate::interp::Trace;
use crate::ir::{BinaryOp, Builtin, ConstValue, Expr, Input, ParamKind, Surface, Type, UnaryOp};

/// f32 unit roundoff.
pub const U: f64 = 1.0 / 16_777_216.0;

/// `sin`/`cos` arguments up to this size get the polynomials' few-ulp error (the JIT's
/// Cody–Waite reduction is exact while `k` fits 16 bits).
const SIN_ACCURATE_LIMIT: f64 = 1.0e4;
/// From this size on, `k = nearest(x·2/π)` in f32 may be off by more than one and the
/// reduced `r` leaves the polynomials' interval: the JIT's `sin` has no bound there.
const SIN_REDUCED_LIMIT: f64 = 8_388_608.0;

/// The bound for one pixel.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorBound {
    /// Per output component: the largest `|jit − oracle|` the analysis allows.
    pub output: Vec<f64>,
    /// Some decision lies within the error of its operands: the bound does not hold there.
    pub marginal: bool,
}

/// The f32 rounding bound of the JIT's output at the pixel `trace` evaluated.
pub fn f32_error_bound(surface: &Surface, trace: &Trace) -> ErrorBound {
    let mut errors: Vec<Vec<f64>> = Vec::with_capacity(surface.values.len());
    let mut marginal = false;
    for (h, value) in surface.values.iter() {
        let v = trace.value(h);
        let ops = value.expr.operands();
        let x = |k: usize| trace.value(ops[k]);
        let e = |k: usize| errors[ops[k].index()].clone();
        let round = |v: &[f64]| v.iter().map(|c| U * c.abs()).collect::<Vec<_>>();
        // A decision is marginal when its operands' difference is within their error (an
        // exact tie of exactly computed operands is decided the same way by both).
        let mut near = |diff: f64, err: f64| {
            if err > 0.0 && diff.abs() <= err * (1.0 + 4.0 * U) {
                marginal = true;
            }
        };
        let err: Vec<f64> = match &value.expr {
            Expr::Literal(c) => literal_error(c),
            Expr::Param(p) => match surface.params[*p].kind {
                ParamKind::Varying => vec![0.0; v.len()],
                // The uniform block holds the value rounded to f32: exactly that error.
                ParamKind::Uniform if value.ty == Type::Float || value.ty.components() > 1 => {
                    v.iter().map(|&c| ((c as f32) as f64 - c).abs()).collect()
                }
                ParamKind::Uniform => vec![0.0],
            },
            Expr::Input(Input::Position | Input::Incident | Input::EyeSlope) => round(v),
            Expr::Input(_) | Expr::Derivative { .. } => vec![0.0; v.len()],
            Expr::Compose(_) => ops.iter().map(|h| errors[h.index()][0]).collect(),
            Expr::Splat { size, .. } => vec![e(0)[0]; *size as usize],
            Expr::Extract { index, .. } => vec![e(0)[*index as usize]],
            Expr::Unary { op, .. } => match op {
                UnaryOp::Neg => e(0),
                UnaryOp::Not => vec![0.0],
                UnaryOp::IntToFloat => round(v),
            },
            Expr::Binary { op, .. } => {
                let (a, b, ea, eb) = (x(0), x(1), e(0), e(1));
                if !surface.values[ops[0]].ty.is_float_like() {
                    vec![0.0; v.len()]
                } else if op.is_comparison() {
                    // A value compared with itself is decided alike whatever its error.
                    if ops[0] != ops[1] {
                        near(a[0] - b[0], ea[0] + eb[0]);
                    }
                    vec![0.0]
                } else {
                    (0..v.len())
                        .map(|k| {
                            // Exact operands and a result that f32 holds exactly: f32
                            // arithmetic returns it (the f64 result of f32 operands is exact
                            // for + − ×, and within far less than half an f32 ulp for ÷).
                            if ea[k] == 0.0 && eb[k] == 0.0 && (v[k] as f32) as f64 == v[k] {
                                0.0
                            } else {
                                arith(*op, a[k], b[k], ea[k], eb[k], v[k])
                            }
                        })
                        .collect()
                }
            }
            Expr::Select { .. } => {
                if x(0)[0] != 0.0 {
                    e(1)
                } else {
                    e(2)
                }
            }
            Expr::Call { fun, .. } => {
                let n = v.len();
                match fun {
                    Builtin::Abs => e(0),
                    Builtin::Min | Builtin::Max => (0..n)
                        .map(|k| pick_error(x(0)[k], x(1)[k], e(0)[k], e(1)[k], *fun))
                        .collect(),
                    Builtin::Clamp => (0..n)
                        .map(|k| {
                            let (xv, lo, hi) = (x(0)[k], x(1)[k], x(2)[k]);
                            let m = xv.max(lo);
                            let em = pick_error(xv, lo, e(0)[k], e(1)[k], Builtin::Max);
                            pick_error(m, hi, em, e(2)[k], Builtin::Min)
                        })
                        .collect(),
                    Builtin::Mix => (0..n)
                        .map(|k| {
                            let (a, b, t) = (x(0)[k], x(1)[k], x(2)[k]);
                            let (ea, eb, et) = (e(0)[k], e(1)[k], e(2)[k]);
                            let d = b - a;
                            let ed = ea + eb + U * d.abs();
                            let p = t * d;
                            let ep = t.abs() * ed + d.abs() * et + et * ed + U * p.abs();
                            ea + ep + U * (v[k].abs() + ea + ep)
                        })
                        .collect(),
                    Builtin::Step => {
                        for k in (0..n).filter(|_| ops[0] != ops[1]) {
                            near(x(1)[k] - x(0)[k], e(0)[k] + e(1)[k]);
                        }
                        vec![0.0; n]
                    }
                    Builtin::Smoothstep => (0..n)
                        .map(|k| {
                            let (e0, e1, xv) = (x(0)[k], x(1)[k], x(2)[k]);
                            let (ee0, ee1, ex) = (e(0)[k], e(1)[k], e(2)[k]);
                            near(e1 - e0, ee0 + ee1);
                            if e1 <= e0 {
                                near(xv - e0, ex + ee0);
                                return 0.0;
                            }
                            let num = xv - e0;
                            let den = e1 - e0;
                            let en = ex + ee0 + U * num.abs();
                            let ed = ee0 + ee1 + U * den.abs();
                            let t = num / den;
                            let et = arith_div(num, den, en, ed, t);
                            1.5 * et + 6.0 * U
                        })
                        .collect(),
                    Builtin::Floor | Builtin::Fract => (0..n)
                        .map(|k| {
                            let xv = x(0)[k];
                            near(xv - xv.round(), e(0)[k]);
                            if *fun == Builtin::Floor || (e(0)[k] == 0.0 && xv >= 0.0) {
                                // x − floor(x) of an f32 x ≥ 0 is exact in f32.
                                0.0
                            } else if e(0)[k] == 0.0 {
                                // Of a negative x it is not (`-0.046 + 1` drops x's low
                                // bits): one rounding of a result below 1.
                                U
                            } else {
                                e(0)[k] + U * (xv.abs() + 1.0)
                            }
                        })
                        .collect(),
                    Builtin::Sqrt => (0..n)
                        .map(|k| {
                            let (xv, ex) = (x(0)[k], e(0)[k]);
                            let hi = (xv + ex).max(0.0).sqrt();
                            let lo = (xv - ex).max(0.0).sqrt();
                            hi - lo + U * v[k].abs()
                        })
                        .collect(),
                    Builtin::InverseSqrt => (0..n)
                        .map(|k| {
                            let (xv, ex) = (x(0)[k], e(0)[k]);
                            if xv <= 2.0 * ex || xv <= 0.0 {
                                marginal = true;
                                return f64::INFINITY;
                            }
                            0.5 * (xv - ex).powf(-1.5) * ex + 2.0 * U * v[k].abs()
                        })
                        .collect(),
                    Builtin::Pow => {
                        let exponent = x(1)[0].max(0.0);
                        (0..n)
                            .map(|k| {
                                if exponent == 0.0 {
                                    return 0.0;
                                }
                                let (xv, ex) = (x(0)[k].abs(), e(0)[k]);
                                exponent * (xv + ex).powf(exponent - 1.0) * ex
                                    + exponent * U * (xv + ex).powf(exponent)
                            })
                            .collect()
                    }
                    Builtin::Sin | Builtin::Cos => (0..n)
                        .map(|k| {
                            let reach = x(0)[k].abs() + e(0)[k];
                            if reach >= SIN_REDUCED_LIMIT {
                                // The reduction's `k·π/2` is no longer exact enough to keep
                                // `r` within the polynomials' interval: no bound.
                                marginal = true;
                                return f64::INFINITY;
                            }
                            let reduction = if reach <= SIN_ACCURATE_LIMIT {
                                U * x(0)[k].abs() / 256.0
                            } else {
                                // `k·π/2`'s leading part is no longer exact: its rounding,
                                // at most u·|x| (twice that for the parts after it).
                                2.0 * U * reach
                            };
                            // Both results lie in [−1, 1] (within a few ulps), so their
                            // difference never exceeds 2.
                            (e(0)[k] + 6.0 * U + reduction).min(2.0 + 8.0 * U)
                        })
                        .collect(),
                    Builtin::Dot => vec![dot_error(x(0), x(1), &e(0), &e(1))],
                    Builtin::Cross => {
                        let (a, b, ea, eb) = (x(0), x(1), e(0), e(1));
                        let term = |i: usize, j: usize| {
                            let prod = |p: usize, q: usize| {
                                a[p].abs() * eb[q]
                                    + b[q].abs() * ea[p]
                                    + ea[p] * eb[q]
                                    + U * (a[p] * b[q]).abs()
                            };
                            prod(i, j) + prod(j, i) + U * (a[i] * b[j] - a[j] * b[i]).abs()
                        };
                        vec![term(1, 2), term(2, 0), term(0, 1)]
                    }
                    Builtin::Length => {
                        let a = x(0);
                        let len = v[0];
                        vec![e(0).iter().sum::<f64>() + (a.len() as f64 + 2.0) * U * len]
                    }
                    Builtin::Normalize => {
                        let a = x(0);
                        let len = a.iter().map(|c| c * c).sum::<f64>().sqrt();
                        let sum: f64 = e(0).iter().sum();
                        let bound = if len <= 2.0 * sum + 1e-300 {
                            if sum > 0.0 || len > 0.0 {
                                marginal = true;
                            }
                            2.0
                        } else {
                            (2.0 * sum / len + (a.len() as f64 + 3.0) * U).min(2.0)
                        };
                        vec![bound; n]
                    }
                    Builtin::Reflect => {
                        let (i, nn, ei, en) = (x(0), x(1), e(0), e(1));
                        let d = 2.0 * nn.iter().zip(i).map(|(a, b)| a * b).sum::<f64>();
                        let ed = 2.0 * dot_error(nn, i, &en, &ei);
                        (0..n)
                            .map(|k| {
                                let p = d * nn[k];
                                let ep =
                                    d.abs() * en[k] + nn[k].abs() * ed + ed * en[k] + U * p.abs();
                                ei[k] + ep + U * v[k].abs()
                            })
                            .collect()
                    }
                    Builtin::Sample => {
                        let uv_exact = errors[ops[1].index()].iter().all(|&c| c == 0.0);
                        let lod = match ops.get(2) {
                            None => Some(0.0),
                            Some(f) => lod_error(trace.value(*f), &errors[f.index()]),
                        };
                        match (uv_exact, lod) {
                            (true, Some(lod)) => round(v).iter().map(|c| c + U + lod).collect(),
                            _ => vec![f64::INFINITY; 3],
                        }
                    }
                }
            }
        };
        // An error term that came out NaN (`0 · ∞`: an exact zero times an operand whose
        // error is unbounded) bounds nothing: it is unbounded, not dropped by a later `max`
        // (which kept the other operand: a clamp after it reported a bound of ~0).
        let err = err
            .into_iter()
            .map(|e| if e.is_nan() { f64::INFINITY } else { e })
            .collect();
        errors.push(err);
    }
    ErrorBound {
        output: errors[surface.output.index()].clone(),
        marginal,
    }
}

/// How far a texture lookup's color can move when its footprint is off by `error`: the level
/// of detail is `log2(max(fu · width, fv · height))`, so a relative footprint error `ρ` moves
/// it by at most `ρ / ln 2` levels, and the color changes by at most the difference of two
/// levels' filtered colors per level, at most 1 for texels in [0, 1] (images: 8-bit PNGs).
/// `None` (unbounded) when a footprint component is within twice its error of zero.
fn lod_error(footprint: &[f64], error: &[f64]) -> Option<f64> {
    let mut rho: f64 = 0.0;
    for (&f, &e) in footprint.iter().zip(error) {
        if e == 0.0 {
            continue;
        }
        if f.abs() <= 2.0 * e {
            return None;
        }
        rho = rho.max(e / (f.abs() - e));
    }
    Some(rho / std::f64::consts::LN_2)
}

/// The error of `min(a, b)` or `max(a, b)`: the chosen operand's when the choice is clear,
/// else the larger (the function is continuous, so a close choice costs nothing more).
fn pick_error(a: f64, b: f64, ea: f64, eb: f64, fun: Builtin) -> f64 {
    let a_wins = match fun {
        Builtin::Min => a < b,
        _ => a > b,
    };
    if (a - b).abs() > ea + eb {
        if a_wins { ea } else { eb }
    } else {
        ea.max(eb)
    }
}

fn literal_error(c: &ConstValue) -> Vec<f64> {
    match c {
        ConstValue::Bool(_) | ConstValue::Int(_) => vec![0.0],
        other => other
            .components()
            .iter()
            .map(|&x| ((x as f32) as f64 - x).abs())
            .collect(),
    }
}

fn arith(op: BinaryOp, a: f64, b: f64, ea: f64, eb: f64, v: f64) -> f64 {
    match op {
        BinaryOp::Add | BinaryOp::Sub => ea + eb + U * (v.abs() + ea + eb),
        BinaryOp::Mul => {
            a.abs() * eb + b.abs() * ea + ea * eb + U * (v.abs() + a.abs() * eb + b.abs() * ea)
        }
        BinaryOp::Div => arith_div(a, b, ea, eb, v),
        _ => 0.0,
    }
}

fn arith_div(a: f64, b: f64, ea: f64, eb: f64, v: f64) -> f64 {
    let margin = b.abs() - eb;
    if margin <= 0.5 * b.abs() || margin <= 0.0 {
        return f64::INFINITY;
    }
    let _ = a;
    (ea + v.abs() * eb) / margin + U * (v.abs() + (ea + v.abs() * eb) / margin)
}

fn dot_error(a: &[f64], b: &[f64], ea: &[f64], eb: &[f64]) -> f64 {
    let n = a.len() as f64;
    let mut err = 0.0;
    let mut mag = 0.0;
    for k in 0..a.len() {
        err += a[k].abs() * eb[k] + b[k].abs() * ea[k] + ea[k] * eb[k];
        mag += (a[k] * b[k]).abs();
    }
    err + (n + 1.0) * U * (mag + err)
}
