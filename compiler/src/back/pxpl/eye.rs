//! `P` and `I` derived per pixel, only where a shader reads them: before analysis, every
//! `Expr::Input(Position | Incident)` of a specialized surface is replaced by the IR arithmetic
//! of [`View`]'s inverse projection over `screen` (from the QEE, exact) and `depth` (a
//! G-buffer field), with the view's constants as literals:
//!
//! * the slopes `sx = screen.x·(2·t·a/w) − t·a`, `sy = screen.y·(−2·t/h) + t` (`t` the tangent
//!   of half the vertical field of view, `a` the aspect) — [`View::eye_slope`], the internal
//!   input [`Input::EyeSlope`], which the QEE delivers (affine in the pixel's position);
//! * the distance `d = near·far / (far − depth·(far − near))` — [`View::distance`];
//! * `P = vec3(sx·d, sy·d, −d)` — [`View::eye_position`];
//! * `I = normalize(vec3(sx, sy, −1))`, which is `normalize(P)` ([`View::incident`]) with the
//!   distance divided out, so `I` needs no division by depth;
//! * `normalize(X − P)` (a light or view direction) `= normalize(X·w − (sx, sy, −1))` with
//!   `w = 1/d = (far − depth·(far − near))/(near·far)`, affine in `depth`: scaling by
//!   `w > 0` leaves a direction unchanged, so it needs no division either, and the tiny
//!   error of `w` (depth's rounding times `(far − near)/(near·far)`) does not grow near the
//!   far plane as `d`'s does. `P` itself is only made for its other reads. Only where the
//!   range analysis keeps `|X − P|` above `normalize`'s accuracy limit: near the limit the
//!   direction is ill-conditioned anyway, and the limit W0800 states is for `|X − P|`, not
//!   for the scaled `|X − P|·w`.
//!
//! Being ordinary IR values, the derivation gets ranges, formats and error bounds from the
//! analysis, exact integers from [`crate::analysis::fixed`] and code from the lowering like
//! any other arithmetic, so the three agree by construction; the f64 oracle of the rewritten
//! surface is the interpreter's `P`/`I` up to f64 rounding. `I` costs one `normalize` of a
//! vector whose length lies in `[1, √(1 + sx² + sy²)]` (no accuracy limit); `P` one division
//! by a G-buffer `depth` and two products. A surface that reads neither is
//! returned unchanged (nothing is derived, nothing loaded).

use crate::analysis::range::{DomainLimits, analyze_ranges};
use crate::ir::builder::Builder;
use crate::ir::dce::remove_dead_values;
use crate::ir::specialize::remap;
use crate::ir::{
    BinaryOp, Builtin, ConstValue, Expr, Handle, Input, Surface, UnaryOp, Value, View,
};
use crate::span::Span;

/// Whether `surface` reads `P` or `I`.
pub fn reads_eye(surface: &Surface) -> bool {
    reads(surface, Input::Position) || reads(surface, Input::Incident)
}

/// Whether `surface` reads `input`.
pub fn reads(surface: &Surface, input: Input) -> bool {
    surface
        .values
        .iter()
        .any(|(_, v)| v.expr == Expr::Input(input))
}

/// Where `surface` first reads `input`.
pub fn first_read(surface: &Surface, input: Input) -> Option<Span> {
    surface
        .values
        .iter()
        .find(|(_, v)| v.expr == Expr::Input(input))
        .map(|(h, _)| surface.values.span(h))
}

/// What [`derive`] rewrites.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derive {
    /// `P` and `I`.
    Both,
    /// `I` only: `P` stays an input the geometry pass loads (when `depth`'s 32 bits cannot
    /// give the output its precision through the division).
    IncidentOnly,
}

/// `surface` with `P` (unless `what` is [`Derive::IncidentOnly`]) and `I` replaced by their
/// derivation from `screen` and `depth`.
pub fn derive(surface: &Surface, view: &View, what: Derive, domain: &DomainLimits) -> Surface {
    if !reads(surface, Input::Incident) && (what == Derive::IncidentOnly || !reads_eye(surface)) {
        return surface.clone();
    }
    // Which `X − P` stay longer than `normalize`'s accuracy limit: only their directions
    // take the homogeneous form, whose limit would apply to `|X − P|·w` instead.
    let well_conditioned: Vec<bool> = match analyze_ranges(surface, view, domain) {
        Ok(r) => r
            .ranges
            .iter()
            .map(|x| {
                x.length
                    .is_some_and(|(lo, _)| lo >= domain.normalize_min_length)
            })
            .collect(),
        Err(_) => vec![false; surface.values.len()],
    };
    let mut b = Builder::new(surface.params.clone());
    let mut map: Vec<Handle<Value>> = Vec::with_capacity(surface.values.len());
    // The shared pieces, made at the first read of P or I.
    let mut slopes: Option<[Handle<Value>; 2]> = None;
    let mut distance: Option<Handle<Value>> = None;
    let mut reciprocal: Option<Handle<Value>> = None;
    for (h, v) in surface.values.iter() {
        let span = surface.values.span(h);
        if what == Derive::Both
            && let Some((x, position_first, diff)) =
                normalize_of_difference_with_p(surface, &v.expr)
            && well_conditioned[diff.index()]
        {
            // normalize(X − P) = normalize(X·w − r) with r = (sx, sy, −1) and w = 1/d > 0:
            // the direction needs no division by depth (the module doc).
            let [sx, sy] = *slopes.get_or_insert_with(|| eye_slopes(&mut b, span));
            let w = *reciprocal.get_or_insert_with(|| reciprocal_distance(&mut b, view, span));
            let minus_one = b.float(-1.0, span);
            let ray = b.emit(Expr::Compose(vec![sx, sy, minus_one]), span);
            let w3 = b.emit(Expr::Splat { value: w, size: 3 }, span);
            let xw = bin(&mut b, BinaryOp::Mul, map[x.index()], w3, span);
            let (lhs, rhs) = if position_first { (ray, xw) } else { (xw, ray) };
            let dir = bin(&mut b, BinaryOp::Sub, lhs, rhs, span);
            map.push(b.emit(
                Expr::Call {
                    fun: Builtin::Normalize,
                    args: vec![dir],
                },
                span,
            ));
            continue;
        }
        let new = match v.expr {
            Expr::Input(Input::Position) if what == Derive::Both => {
                let [sx, sy] = *slopes.get_or_insert_with(|| eye_slopes(&mut b, span));
                let d = *distance.get_or_insert_with(|| eye_distance(&mut b, view, span));
                let px = bin(&mut b, BinaryOp::Mul, sx, d, span);
                let py = bin(&mut b, BinaryOp::Mul, sy, d, span);
                let pz = b.emit(
                    Expr::Unary {
                        op: UnaryOp::Neg,
                        arg: d,
                    },
                    span,
                );
                b.emit(Expr::Compose(vec![px, py, pz]), span)
            }
            Expr::Input(Input::Incident) => {
                let [sx, sy] = *slopes.get_or_insert_with(|| eye_slopes(&mut b, span));
                let minus_one = b.float(-1.0, span);
                let dir = b.emit(Expr::Compose(vec![sx, sy, minus_one]), span);
                b.emit(
                    Expr::Call {
                        fun: Builtin::Normalize,
                        args: vec![dir],
                    },
                    span,
                )
            }
            ref e => b.emit(remap(e, &map), span),
        };
        map.push(new);
    }
    let output = map[surface.output.index()];
    // A `P` read only inside such directions is not needed at all.
    remove_dead_values(b.finish(surface.name.clone(), surface.span, surface.result, output))
}

/// `normalize(X − P)` or `normalize(P − X)` (with `X` not `P`): `X`, whether `P` comes
/// first, and the difference.
fn normalize_of_difference_with_p(
    surface: &Surface,
    expr: &Expr,
) -> Option<(Handle<Value>, bool, Handle<Value>)> {
    let Expr::Call {
        fun: Builtin::Normalize,
        args,
    } = expr
    else {
        return None;
    };
    let Expr::Binary {
        op: BinaryOp::Sub,
        lhs,
        rhs,
    } = surface.values[*args.first()?].expr
    else {
        return None;
    };
    let diff = *args.first()?;
    let is_p = |h: Handle<Value>| surface.values[h].expr == Expr::Input(Input::Position);
    match (is_p(lhs), is_p(rhs)) {
        (false, true) => Some((lhs, false, diff)),
        (true, false) => Some((rhs, true, diff)),
        _ => None,
    }
}

/// `w = 1/d = (far − depth·(far − near)) / (near·far)`: affine in `depth`, in `[1/far, 1/near]`.
fn reciprocal_distance(b: &mut Builder, view: &View, span: Span) -> Handle<Value> {
    let depth = b.emit(Expr::Input(Input::Depth), span);
    let nf = view.near * view.far;
    affine(b, depth, -(view.far - view.near) / nf, view.far / nf, span)
}

fn bin(
    b: &mut Builder,
    op: BinaryOp,
    lhs: Handle<Value>,
    rhs: Handle<Value>,
    span: Span,
) -> Handle<Value> {
    b.emit(Expr::Binary { op, lhs, rhs }, span)
}

/// `x·k + c` with literal `k` and `c`.
fn affine(b: &mut Builder, x: Handle<Value>, k: f64, c: f64, span: Span) -> Handle<Value> {
    let k = b.float(k, span);
    let c = b.float(c, span);
    let m = bin(b, BinaryOp::Mul, x, k, span);
    bin(b, BinaryOp::Add, m, c, span)
}

/// The eye-space slopes `(sx, sy)` through the pixel center ([`View::eye_slope`]): affine in
/// the pixel's position, so the QEE delivers them ([`crate::analysis::qee`]) at no more cost
/// than their bits.
fn eye_slopes(b: &mut Builder, span: Span) -> [Handle<Value>; 2] {
    let slopes = b.emit(Expr::Input(Input::EyeSlope), span);
    [0, 1].map(|index| {
        b.emit(
            Expr::Extract {
                vector: slopes,
                index,
            },
            span,
        )
    })
}

/// The eye-space distance `near·far / (far − depth·(far − near))` ([`View::distance`]).
fn eye_distance(b: &mut Builder, view: &View, span: Span) -> Handle<Value> {
    let depth = b.emit(Expr::Input(Input::Depth), span);
    let den = affine(b, depth, -(view.far - view.near), view.far, span);
    let num = b.literal(ConstValue::Float(view.near * view.far), span);
    bin(b, BinaryOp::Div, num, den, span)
}
