//! `P` and `I` derived per pixel, only where a shader reads them: before analysis, every
//! `Expr::Input(Position | Incident)` of a specialized surface is replaced by the IR arithmetic
//! of [`View`]'s inverse projection over `screen` (from the QEE, exact) and `depth` (a
//! G-buffer field), with the view's constants as literals:
//!
//! * the slopes `sx = screen.x·(2·t·a/w) − t·a`, `sy = screen.y·(−2·t/h) + t` (`t` the tangent
//!   of half the vertical field of view, `a` the aspect) — [`View::eye_slope`];
//! * the distance `d = near·far / (far − depth·(far − near))` — [`View::distance`];
//! * `P = vec3(sx·d, sy·d, −d)` — [`View::eye_position`];
//! * `I = normalize(vec3(sx, sy, −1))`, which is `normalize(P)` ([`View::incident`]) with the
//!   distance divided out, so `I` needs no division by depth.
//!
//! Being ordinary IR values, the derivation gets ranges, formats and error bounds from the
//! analysis, exact integers from [`crate::analysis::fixed`] and code from the lowering like
//! any other arithmetic, so the three agree by construction; the f64 oracle of the rewritten
//! surface is the interpreter's `P`/`I` up to f64 rounding. A surface that reads neither is
//! returned unchanged (nothing is derived, nothing loaded).

use crate::ir::builder::Builder;
use crate::ir::specialize::remap;
use crate::ir::{BinaryOp, Builtin, ConstValue, Expr, Handle, Input, Surface, UnaryOp, Value, View};
use crate::span::Span;

/// Whether `surface` reads `P` or `I`.
pub fn reads_eye(surface: &Surface) -> bool {
    surface.values.iter().any(|(_, v)| {
        matches!(
            v.expr,
            Expr::Input(Input::Position | Input::Incident)
        )
    })
}

/// `surface` with `P` and `I` replaced by their derivation from `screen` and `depth`.
pub fn derive(surface: &Surface, view: &View) -> Surface {
    if !reads_eye(surface) {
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
            Expr::Input(Input::Position) => {
                let [sx, sy] = *slopes.get_or_insert_with(|| eye_slopes(&mut b, view, span));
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
                let [sx, sy] = *slopes.get_or_insert_with(|| eye_slopes(&mut b, view, span));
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

fn bin(b: &mut Builder, op: BinaryOp, lhs: Handle<Value>, rhs: Handle<Value>, span: Span) -> Handle<Value> {
    b.emit(Expr::Binary { op, lhs, rhs }, span)
}

/// `x·k + c` with literal `k` and `c`.
fn affine(b: &mut Builder, x: Handle<Value>, k: f64, c: f64, span: Span) -> Handle<Value> {
    let k = b.float(k, span);
    let c = b.float(c, span);
    let m = bin(b, BinaryOp::Mul, x, k, span);
    bin(b, BinaryOp::Add, m, c, span)
}

/// The eye-space slopes `(sx, sy)` through the pixel center ([`View::eye_slope`]).
fn eye_slopes(b: &mut Builder, view: &View, span: Span) -> [Handle<Value>; 2] {
    let t = (view.fov_y_deg.to_radians() * 0.5).tan();
    let aspect = f64::from(view.width) / f64::from(view.height);
    let screen = b.emit(Expr::Input(Input::Screen), span);
    let x = b.emit(
        Expr::Extract {
            vector: screen,
            index: 0,
        },
        span,
    );
    let y = b.emit(
        Expr::Extract {
            vector: screen,
            index: 1,
        },
        span,
    );
    // ndc_x·t·a with ndc_x = 2x/w − 1; ndc_y·t with ndc_y = 1 − 2y/h.
    let sx = affine(b, x, 2.0 * t * aspect / f64::from(view.width), -t * aspect, span);
    let sy = affine(b, y, -2.0 * t / f64::from(view.height), t, span);
    [sx, sy]
}

/// The eye-space distance `near·far / (far − depth·(far − near))` ([`View::distance`]).
fn eye_distance(b: &mut Builder, view: &View, span: Span) -> Handle<Value> {
    let depth = b.emit(Expr::Input(Input::Depth), span);
    let den = affine(b, depth, -(view.far - view.near), view.far, span);
    let num = b.literal(ConstValue::Float(view.near * view.far), span);
    bin(b, BinaryOp::Div, num, den, span)
}
