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
//!   distance divided out, so `I` needs no division by depth.
//!
//! Being ordinary IR values, the derivation gets ranges, formats and error bounds from the
//! analysis, exact integers from [`crate::analysis::fixed`] and code from the lowering like
//! any other arithmetic, so the three agree by construction; the f64 oracle of the rewritten
//! surface is the interpreter's `P`/`I` up to f64 rounding. `I` costs one `normalize` of a
//! vector whose length lies in `[1, √(1 + sx² + sy²)]` (no accuracy limit); `P` one division
//! by a G-buffer `depth` and two products. A surface that reads neither is
//! returned unchanged (nothing is derived, nothing loaded).

use crate::ir::builder::Builder;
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
pub fn derive(surface: &Surface, view: &View, what: Derive) -> Surface {
    if !reads(surface, Input::Incident) && (what == Derive::IncidentOnly || !reads_eye(surface)) {
        return surface.clone();
    }
    let mut b = Builder::new(surface.params.clone());
    let mut map: Vec<Handle<Value>> = Vec::with_capacity(surface.values.len());
    // The shared pieces, made at the first read of P or I.
    let mut slopes: Option<[Handle<Value>; 2]> = None;
    let mut distance: Option<Handle<Value>> = None;
    for (h, v) in surface.values.iter() {
        let span = surface.values.span(h);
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
    b.finish(surface.name.clone(), surface.span, surface.result, output)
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
