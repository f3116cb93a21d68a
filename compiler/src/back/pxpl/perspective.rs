//! Perspective-correct varyings on the machine (docs/language.md "Parameters", docs/design.md "the
//! paper's figures": `u = (Ax+By+C)/(Gx+Hy+I)`, divides deferred to the shading pass).
//!
//! Before analysis, every `perspective` varying with a declared `in [lo, hi]` range is
//! rewritten into arithmetic on quantities that are *linear in screen space*, so the geometry
//! pass can load them with the QEE like any plane equation, and the divides run in the shading
//! pass on visible pixels only:
//!
//! - `uv/num` = `u·q` per component (the numerators `Ax+By+C`), and one shared denominator
//!   `persp.q` = `q` (`Gx+Hy+I`), scaled by the geometry pass per primitive so that its
//!   largest value over the primitive is 1. A primitive whose depth ratio (far vertex over near
//!   vertex, in eye space) exceeds [`DEPTH_RATIO`] is split, so `q ∈ [1/DEPTH_RATIO, 1]`:
//!   that is the bound away from 0 the divide needs;
//! - the derivative numerators `uv/ddx` = `∂u/∂x · q² / SLOPE_SCALE` and `uv/ddy` (the
//!   same for `y`; [`SLOPE_SCALE`] a power of two that keeps the fields narrow). These
//!   are linear too: with `n = Ax+By+C`, `∂(n/q)/∂x = (A·q − n·G)/q² = ((AH − BG)·y +
//!   (AI − CG))/q²`, the same for `y` with `x`. Their range is `±DERIVATIVE_BOUND` before scaling
//!   ([`DERIVATIVE_BOUND`]): the geometry pass clamps them there (a texture coordinate
//!   changing faster than that is fully minified for every use the library makes of
//!   `fwidth`), so `|∂u| ≤ DERIVATIVE_BOUND/q² ≤` [`DERIVATIVE_REACH`], the range the
//!   validator draws derivatives from at each pixel's `q`.
//!
//! The shading pass then computes `r = 1/q` once (a digit-recurrence divide), `u =
//! clamp(num·r, lo, hi)` (the clamp only on the sides the interval of `num·r` exceeds) and
//! `∂u = dd·(r²·SLOPE_SCALE)`. Intervals cannot see that `num = u·q`, so they bound `num·r` by
//! `[lo, hi]·[1, DEPTH_RATIO]`; the expansion hands the analysis what it knows instead
//! ([`Expansion::facts`]): the exact `num·r` is `u`, within `[lo, hi]`, and the exact
//! `dd·(r²·SLOPE_SCALE)` is `∂u`, within `±DERIVATIVE_REACH` (the fields and the fades
//! after them then spend no bits on a range four, or sixteen, times too wide). And since `r²`
//! is positive, `fwidth(u·k)` (`k` a non-negative constant) becomes `(|ddx·k| + |ddy·k|)·r²`:
//! one product per component rather than one per axis and component. The rewritten surface is ordinary IR, so the analysis bounds it, the exact
//! evaluator defines it and the lowering emits it like any other arithmetic; the f64 oracle
//! runs the same rewritten surface on the decoded G-buffer (what the machine holds).
//!
//! [`Expansion::params_of`] turns the oracle's per-pixel inputs (`u` and its derivatives)
//! into the G-buffer quantities: `q` follows the pixel's `depth` across its whole range
//! (`q = 1/DEPTH_RATIO + (1 − 1/DEPTH_RATIO)·depth`), so the range corners reach both ends.

use crate::analysis::Fact;
pub use crate::interp::random::DERIVATIVE_BOUND;
use crate::interp::{InputLayout, PixelSample};
use crate::ir::builder::Builder;
use crate::ir::specialize::remap;
use crate::ir::{
    Axis, BinaryOp, Builtin, Expr, Handle, Param, ParamId, ParamKind, ParamRange, Surface, Type,
    Value,
};
use crate::span::Span;

pub use crate::interp::random::{DEPTH_RATIO, denominator_of, derivative_reach};

/// The largest `|∂u|` of a perspective varying: its derivative numerators are clamped to
/// `±DERIVATIVE_BOUND` and `q ≥ 1/DEPTH_RATIO`, so `|∂u| = |∂u·q²|/q² ≤ 0.01·16 = 0.16`.
pub const DERIVATIVE_REACH: f64 = DERIVATIVE_BOUND * DEPTH_RATIO * DEPTH_RATIO;

/// The derivative numerators are stored divided by this power of two (the smallest one at
/// least [`DERIVATIVE_BOUND`]), so their fields spend no bits on leading sign copies; the
/// shading pass multiplies it back into `1/q²` once.
pub const SLOPE_SCALE: f64 = 1.0 / 64.0;

/// Where one parameter of the expanded surface comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Source {
    /// Parameter `id` of the surface before expansion, unchanged.
    Same(ParamId),
    /// The numerators `u·q` of perspective varying `id`.
    Numerator(ParamId),
    /// The shared denominator `q`.
    Denominator,
    /// The derivative numerators `∂u/∂axis · q²` of perspective varying `id`.
    Slope(ParamId, Axis),
}

/// How a surface's parameters were expanded: per parameter of the expanded surface, its
/// source.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Expansion {
    pub sources: Vec<Source>,
    /// The input layout of the surface before expansion (what the oracle's samples follow).
    pub layout: Option<InputLayout>,
    /// What the expansion proves of its products for the analysis: `num·(1/q)` is the
    /// varying, within its declared range, and `dd·(1/q²·SLOPE_SCALE)` its derivative, within
    /// `±DERIVATIVE_REACH` (intervals alone bound them by `|num|·max(1/q)`, 4 times wider).
    pub facts: Vec<Fact>,
}

impl Expansion {
    /// No perspective varying was expanded: every parameter is itself.
    pub fn identity(params: usize) -> Expansion {
        Expansion {
            sources: (0..params).map(Source::Same).collect(),
            layout: None,
            facts: Vec::new(),
        }
    }

    /// Whether some parameter was expanded.
    pub fn is_identity(&self) -> bool {
        self.sources.iter().all(|s| matches!(s, Source::Same(_)))
    }

    /// The expanded surface's varyings for one pixel drawn for the surface before expansion
    /// (by that surface's input layout), by parameter id; empty for uniforms.
    pub fn params_of(&self, expanded: &Surface, s: &PixelSample) -> Vec<Vec<f64>> {
        let q = denominator_of(s.depth);
        self.params_at(expanded, &s.varyings, &s.derivatives, q, None)
    }

    /// The expanded surface's varyings for a pixel whose varyings and screen derivatives
    /// (by the input layout before expansion) are given, at denominator `q`; derivative
    /// numerators `∂u · q²` are clamped to `±limit` when one is given (as a frame's geometry
    /// pass does), before their scaling by [`SLOPE_SCALE`].
    pub fn params_at(
        &self,
        expanded: &Surface,
        varyings: &[f64],
        derivatives: &[f64],
        q: f64,
        limit: Option<f64>,
    ) -> Vec<Vec<f64>> {
        let own;
        let layout = match &self.layout {
            Some(l) => l,
            None => {
                own = InputLayout::of(expanded);
                &own
            }
        };
        self.sources
            .iter()
            .zip(&expanded.params)
            .map(|(src, p)| {
                if p.kind != ParamKind::Varying {
                    return Vec::new();
                }
                let n = p.ty.components();
                let varying = |id: ParamId| match layout.varying_offsets.get(id).copied().flatten()
                {
                    Some(off) => varyings[off..off + n].to_vec(),
                    None => vec![0.0; n],
                };
                match *src {
                    Source::Same(id) => varying(id),
                    Source::Numerator(id) => varying(id).into_iter().map(|u| u * q).collect(),
                    Source::Denominator => vec![q],
                    Source::Slope(id, axis) => {
                        match layout.derivative_offsets.get(id).copied().flatten() {
                            Some(off) => {
                                let at = off + if axis == Axis::Y { n } else { 0 };
                                derivatives[at..at + n]
                                    .iter()
                                    .map(|d| {
                                        let num = d * q * q;
                                        limit.map_or(num, |l| num.clamp(-l, l)) / SLOPE_SCALE
                                    })
                                    .collect()
                            }
                            None => vec![0.0; n],
                        }
                    }
                }
            })
            .collect()
    }
}

/// The added parameters of one expanded varying.
struct Expanded {
    num: ParamId,
    ddx: ParamId,
    ddy: ParamId,
    lo: f64,
    hi: f64,
}

/// `surface` with its perspective varyings expanded (see the module doc), and the record of
/// where each parameter comes from. A surface without one is returned unchanged.
pub fn expand(surface: &Surface) -> (Surface, Expansion) {
    let layout = InputLayout::of(surface);
    let mut params = surface.params.clone();
    let mut sources: Vec<Source> = (0..params.len()).map(Source::Same).collect();
    let mut expanded: Vec<Option<Expanded>> = (0..params.len()).map(|_| None).collect();
    let mut q_param = None;
    for (id, p) in surface.params.iter().enumerate() {
        let Some(ParamRange::Interval { lo, hi }) = p.range else {
            continue;
        };
        if p.kind != ParamKind::Varying || !p.perspective {
            continue;
        }
        let q_lo = 1.0 / DEPTH_RATIO;
        // u·q for u in [lo, hi] and q in [q_lo, 1].
        let (n_lo, n_hi) = (lo.min(lo * q_lo), hi.max(hi * q_lo));
        let mut add = |name: String, range: (f64, f64), src: Source| {
            params.push(Param {
                name,
                span: p.span,
                kind: ParamKind::Varying,
                ty: p.ty,
                range: Some(ParamRange::Interval {
                    lo: range.0,
                    hi: range.1,
                }),
                perspective: false,
                default: None,
            });
            sources.push(src);
            params.len() - 1
        };
        let num = add(
            format!("{}/num", p.name),
            (n_lo, n_hi),
            Source::Numerator(id),
        );
        let b = (
            -DERIVATIVE_BOUND / SLOPE_SCALE,
            DERIVATIVE_BOUND / SLOPE_SCALE,
        );
        let ddx = add(format!("{}/ddx", p.name), b, Source::Slope(id, Axis::X));
        let ddy = add(format!("{}/ddy", p.name), b, Source::Slope(id, Axis::Y));
        expanded[id] = Some(Expanded {
            num,
            ddx,
            ddy,
            lo,
            hi,
        });
        if q_param.is_none() {
            params.push(Param {
                name: "persp.q".into(),
                span: p.span,
                kind: ParamKind::Varying,
                ty: Type::Float,
                range: Some(ParamRange::Interval { lo: q_lo, hi: 1.0 }),
                perspective: false,
                default: None,
            });
            sources.push(Source::Denominator);
            q_param = Some(params.len() - 1);
        }
    }
    let Some(q_param) = q_param else {
        return (surface.clone(), Expansion::identity(surface.params.len()));
    };
    // The expanded varyings are no longer read; their derivatives are not inputs any more.
    for (p, e) in params.iter_mut().zip(&expanded) {
        if e.is_some() {
            p.perspective = false;
        }
    }
    let mut rw = Rewriter {
        b: Builder::new(params),
        q_param,
        recip: None,
        recip_sq: None,
        facts: Vec::new(),
    };
    let mut map: Vec<Handle<Value>> = Vec::with_capacity(surface.values.len());
    for (h, value) in surface.values.iter() {
        let span = surface.values.span(h);
        let new = match value.expr {
            Expr::Param(p) if expanded[p].is_some() => {
                let e = expanded[p].as_ref().expect("checked");
                rw.value(e, value.ty, span)
            }
            Expr::Derivative { param, axis } if expanded[param].is_some() => {
                let e = expanded[param].as_ref().expect("checked");
                let dd = if axis == Axis::X { e.ddx } else { e.ddy };
                rw.derivative(dd, value.ty, span)
            }
            _ if fwidth_of(surface, &expanded, h).is_some() => {
                let (param, k) = fwidth_of(surface, &expanded, h).expect("checked");
                let e = expanded[param].as_ref().expect("checked");
                let k = k.map(|k| (map[k.index()], k_max(surface, k)));
                rw.fwidth(e, k, value.ty, span)
            }
            _ => rw.b.emit(remap(&value.expr, &map), span),
        };
        map.push(new);
    }
    let output = map[surface.output.index()];
    let facts = std::mem::take(&mut rw.facts);
    let out =
        rw.b.finish(surface.name.clone(), surface.span, surface.result, output);
    // Derivatives only an `fwidth` read are dead now; dead-value removal keeps the order, so
    // a live value's new index is the count of live values before it.
    let live = crate::ir::dce::live_values(&out);
    let mut index = Vec::with_capacity(live.len());
    let mut next = 0usize;
    for &l in &live {
        index.push(next);
        next += usize::from(l);
    }
    let out = crate::ir::dce::remove_dead_values(out);
    let facts = facts
        .into_iter()
        .filter(|f| live[f.value.index()])
        .map(|f| Fact {
            value: out
                .values
                .handles()
                .nth(index[f.value.index()])
                .expect("live"),
            ..f
        })
        .collect();
    (
        out,
        Expansion {
            sources,
            layout: Some(layout),
            facts,
        },
    )
}

/// Whether value `h` is `fwidth` of an expanded varying, possibly scaled by a non-negative
/// constant — `abs(ddx(u)·k) + abs(ddy(u)·k)` (either order, `k` a literal, or no `k`) — as
/// sema lowers `fwidth(u * k)`: the varying's id and `k`.
fn fwidth_of(
    surface: &Surface,
    expanded: &[Option<Expanded>],
    h: Handle<Value>,
) -> Option<(ParamId, Option<Handle<Value>>)> {
    let vals = &surface.values;
    let Expr::Binary {
        op: BinaryOp::Add,
        lhs,
        rhs,
    } = vals[h].expr
    else {
        return None;
    };
    // `abs(ddA(u)·k)`: (u, A, k).
    let side = |v: Handle<Value>| -> Option<(ParamId, Axis, Option<Handle<Value>>)> {
        let Expr::Call {
            fun: Builtin::Abs,
            args,
        } = &vals[v].expr
        else {
            return None;
        };
        let derivative = |d: Handle<Value>| match vals[d].expr {
            Expr::Derivative { param, axis } if expanded[param].is_some() => Some((param, axis)),
            _ => None,
        };
        if let Some((p, a)) = derivative(args[0]) {
            return Some((p, a, None));
        }
        let Expr::Binary {
            op: BinaryOp::Mul,
            lhs,
            rhs,
        } = vals[args[0]].expr
        else {
            return None;
        };
        let nonneg_literal = |k: Handle<Value>| match &vals[k].expr {
            Expr::Literal(c) => c.components().iter().all(|&x| x >= 0.0 && x.is_finite()),
            _ => false,
        };
        [(lhs, rhs), (rhs, lhs)].into_iter().find_map(|(d, k)| {
            let (p, a) = derivative(d)?;
            (nonneg_literal(k) && vals[k].ty == vals[d].ty).then_some((p, a, Some(k)))
        })
    };
    let (p1, a1, k1) = side(lhs)?;
    let (p2, a2, k2) = side(rhs)?;
    let same_k = match (k1, k2) {
        (None, None) => true,
        (Some(x), Some(y)) => x == y || vals[x].expr == vals[y].expr,
        _ => false,
    };
    (p1 == p2 && a1 != a2 && same_k && vals[h].ty == vals[lhs].ty).then_some((p1, k1))
}

/// The largest component of literal `k`.
fn k_max(surface: &Surface, k: Handle<Value>) -> f64 {
    match &surface.values[k].expr {
        Expr::Literal(c) => c.components().iter().copied().fold(0.0, f64::max),
        _ => f64::INFINITY,
    }
}

struct Rewriter {
    b: Builder,
    q_param: ParamId,
    /// `1/q` and `1/q²`, made on first use.
    recip: Option<Handle<Value>>,
    recip_sq: Option<Handle<Value>>,
    facts: Vec<Fact>,
}

impl Rewriter {
    fn recip(&mut self, span: Span) -> Handle<Value> {
        if let Some(r) = self.recip {
            return r;
        }
        let one = self.b.float(1.0, span);
        let q = self.b.emit(Expr::Param(self.q_param), span);
        let r = self.binary(BinaryOp::Div, one, q, span);
        self.recip = Some(r);
        r
    }

    fn recip_sq(&mut self, span: Span) -> Handle<Value> {
        if let Some(r) = self.recip_sq {
            return r;
        }
        let r = self.recip(span);
        let r2 = self.binary(BinaryOp::Mul, r, r, span);
        let scale = self.b.float(SLOPE_SCALE, span);
        let r2 = self.binary(BinaryOp::Mul, r2, scale, span);
        self.recip_sq = Some(r2);
        r2
    }

    fn binary(
        &mut self,
        op: BinaryOp,
        lhs: Handle<Value>,
        rhs: Handle<Value>,
        span: Span,
    ) -> Handle<Value> {
        self.b.emit(Expr::Binary { op, lhs, rhs }, span)
    }

    /// `f(component)` for every component of parameter `param` (of type `ty`), composed.
    fn per_component(
        &mut self,
        param: ParamId,
        ty: Type,
        span: Span,
        mut f: impl FnMut(&mut Self, Handle<Value>) -> Handle<Value>,
    ) -> Handle<Value> {
        let whole = self.b.emit(Expr::Param(param), span);
        let n = ty.components();
        if n == 1 {
            return f(self, whole);
        }
        let parts: Vec<Handle<Value>> = (0..n)
            .map(|i| {
                let c = self.b.emit(
                    Expr::Extract {
                        vector: whole,
                        index: i as u8,
                    },
                    span,
                );
                f(self, c)
            })
            .collect();
        self.b.emit(Expr::Compose(parts), span)
    }

    /// `clamp(num·(1/q), lo, hi)`, each side of the clamp only where `num·(1/q)` can pass it.
    fn value(&mut self, e: &Expanded, ty: Type, span: Span) -> Handle<Value> {
        let r = self.recip(span);
        let (lo, hi) = (e.lo, e.hi);
        let n_lo = lo.min(lo / DEPTH_RATIO);
        let n_hi = hi.max(hi / DEPTH_RATIO);
        // num·r with num in [n_lo, n_hi] and r in [1, DEPTH_RATIO].
        let ends = [n_lo, n_lo * DEPTH_RATIO, n_hi, n_hi * DEPTH_RATIO];
        let p_lo = ends.iter().copied().fold(f64::INFINITY, f64::min);
        let p_hi = ends.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        self.per_component(e.num, ty, span, |rw, n| {
            let mut u = rw.binary(BinaryOp::Mul, n, r, span);
            rw.facts.push(Fact { value: u, lo, hi });
            // Clamp to the declared range only on the sides the product can leave it.
            for (fun, bound, outside) in
                [(Builtin::Max, lo, p_lo < lo), (Builtin::Min, hi, p_hi > hi)]
            {
                if outside {
                    let k = rw.b.float(bound, span);
                    u = rw.b.emit(
                        Expr::Call {
                            fun,
                            args: vec![u, k],
                        },
                        span,
                    );
                }
            }
            u
        })
    }

    /// `|ddx·k|·r2 + |ddy·k|·r2` as `(|ddx·k| + |ddy·k|)·r2` (`r2 = SLOPE_SCALE/q² > 0`): one
    /// product per component instead of one per axis and component.
    fn fwidth(
        &mut self,
        e: &Expanded,
        k: Option<(Handle<Value>, f64)>,
        ty: Type,
        span: Span,
    ) -> Handle<Value> {
        let r2 = self.recip_sq(span);
        let side = |rw: &mut Self, dd: ParamId| {
            let d = rw.b.emit(Expr::Param(dd), span);
            let d = match k {
                Some((k, _)) => rw.binary(BinaryOp::Mul, d, k, span),
                None => d,
            };
            rw.b.emit(
                Expr::Call {
                    fun: Builtin::Abs,
                    args: vec![d],
                },
                span,
            )
        };
        let (x, y) = (side(self, e.ddx), side(self, e.ddy));
        let sum = self.binary(BinaryOp::Add, x, y, span);
        let n = ty.components();
        let hi = 2.0 * DERIVATIVE_REACH * k.map_or(1.0, |k| k.1);
        let scaled = |rw: &mut Self, c: Handle<Value>| {
            let w = rw.binary(BinaryOp::Mul, c, r2, span);
            rw.facts.push(Fact {
                value: w,
                lo: 0.0,
                hi,
            });
            w
        };
        if n == 1 {
            return scaled(self, sum);
        }
        let parts: Vec<Handle<Value>> = (0..n)
            .map(|i| {
                let c = self.b.emit(
                    Expr::Extract {
                        vector: sum,
                        index: i as u8,
                    },
                    span,
                );
                scaled(self, c)
            })
            .collect();
        self.b.emit(Expr::Compose(parts), span)
    }

    /// `dd·(1/q)²`.
    fn derivative(&mut self, dd: ParamId, ty: Type, span: Span) -> Handle<Value> {
        let r2 = self.recip_sq(span);
        self.per_component(dd, ty, span, |rw, d| {
            let du = rw.binary(BinaryOp::Mul, d, r2, span);
            rw.facts.push(Fact {
                value: du,
                lo: -DERIVATIVE_REACH,
                hi: DERIVATIVE_REACH,
            });
            du
        })
    }
}
