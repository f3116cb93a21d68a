//! Operations whose result the declared ranges decide, replaced by it before analysis: a
//! comparison whose operands' ranges do not overlap is a constant, `min`/`max` of two values
//! whose ranges lie apart is one of them, `clamp` of a value already within its limits is the
//! value, `step` is 0 or 1, `abs` of a value of one sign is it or its negation, `sqrt` of a
//! value never positive is 0 — and then whatever that leaves constant folds
//! ([`crate::ir::specialize::rebuild`]: a `select` on a decided condition is its arm); and
//! the operations a literal makes independent of an operand ([`ignored_operand`]: `x·0`,
//! `mix(a, b, 0)`, `pow(x, 0)`).
//!
//! Why: the analysis sizes every value, including the ones a decided operation ignores. A
//! branch that can never be taken, or the operand a `min` never picks, would otherwise have
//! to meet the output's target for nothing, and near a singularity (a `sqrt` at 0, a division
//! by a value the ranges bound away from zero only by the decided `min`) it cannot: the
//! machine refused such programs (E0801) although their result is plain.
//!
//! Soundness: the ranges are enclosures of the exact values on in-range pixels, the promise
//! every width of the machine program rests on. A decision is taken only with a margin of
//! `MARGIN` (relative) between the ranges, so the f64 oracle's own roundings cannot land on
//! the other side. The f64 interpreter of the original surface is the judge: the tests run
//! random programs through both surfaces (`runtime/tests/decided_folds.rs`).

use crate::analysis::range::{DomainLimits, RangeInfo, bounded_ranges};
use crate::ir::builder::Builder;
use crate::ir::specialize::{Rewrite, rebuild, splat_literal};
use crate::ir::{BinaryOp, Builtin, ConstValue, Expr, Handle, Surface, Type, Value, View};

/// The relative gap two ranges keep for a decision: far above f64 rounding (1e-16) of the
/// interval ends, far below any machine LSB.
const MARGIN: f64 = 1e-9;

/// `surface` with the operations its ranges decide replaced (values whose range is unbounded
/// decide nothing: the analysis reports them itself).
pub fn fold(surface: &Surface, view: &View, limits: &DomainLimits) -> Surface {
    let ranges = &bounded_ranges(surface, view, limits);
    rebuild(
        surface,
        |_| None,
        |b, orig, expr| {
            // The operands' original handles, for their ranges; the rebuilt ones, to return.
            let rebuilt = expr.operands();
            let ty = surface.values[orig].ty;
            match decision(surface, ranges, orig, &surface.values[orig].expr) {
                Some(Decision::Literal(c)) => Some(Rewrite::Literal(c)),
                Some(Decision::Operand(i)) => {
                    let h = *rebuilt.get(i)?;
                    (b.ty(h) == ty).then_some(Rewrite::Value(h))
                }
                None => ignored_operand(b, expr, ty),
            }
        },
    )
}

/// The value of an operation a literal operand makes independent of another operand, as the
/// interpreter computes it on finite numbers up to a zero's sign: `x·0 = 0·x = 0`,
/// `mix(a, b, 0) = a + 0·(b − a) = a`, `pow(x, 0) = 1`, `select(c, x, x) = x`. (The ranges
/// make every operand finite, and no result depends on a zero's sign: a division by a range
/// holding zero is refused.) Left to the analysis, the ignored operand would get no fraction
/// bits at all, and a divisor in it a range reaching zero. Operands of another type than
/// the result (a broadcast scalar) are not returned. The identities that only drop an
/// operation (`x·1`, `x + 0`) are not applied: they change no result, and the fraction-bit
/// search, started elsewhere, can land on a dearer program.
fn ignored_operand(b: &Builder, expr: &Expr, ty: Type) -> Option<Rewrite> {
    let all = |h: Handle<Value>, x: f64| match &b.values[h].expr {
        Expr::Literal(c) => {
            matches!(c.ty(), Type::Float | Type::Vec2 | Type::Vec3)
                && c.components().iter().all(|&v| v == x)
        }
        _ => false,
    };
    match *expr {
        Expr::Binary {
            op: BinaryOp::Mul,
            lhs,
            rhs,
        } if all(lhs, 0.0) || all(rhs, 0.0) => splat_literal(ty, 0.0).map(Rewrite::Literal),
        Expr::Call {
            fun: Builtin::Mix,
            ref args,
        } if all(args[2], 0.0) && b.ty(args[0]) == ty => Some(Rewrite::Value(args[0])),
        Expr::Call {
            fun: Builtin::Pow,
            ref args,
        } if matches!(b.values[args[1]].expr, Expr::Literal(ConstValue::Int(0))) => {
            splat_literal(ty, 1.0).map(Rewrite::Literal)
        }
        Expr::Select { accept, reject, .. } if accept == reject => Some(Rewrite::Value(accept)),
        _ => None,
    }
}

/// What the ranges decide about one value.
enum Decision {
    Literal(ConstValue),
    /// The value is its `i`-th operand.
    Operand(usize),
}

/// `a` lies below `b` in every component: `strict`, by the margin (for a decision a rounding
/// must not flip); else `a.hi ≤ b.lo` (for `min`, `max`, `clamp`, whose result is the same
/// number either way at a tie, up to the oracle's rounding).
fn below(a: &RangeInfo, b: &RangeInfo, strict: bool) -> bool {
    let n = a.components().max(b.components());
    (0..n).all(|i| {
        let (x, y) = (
            a.iv(i.min(a.components() - 1)),
            b.iv(i.min(b.components() - 1)),
        );
        let gap = MARGIN * (1.0 + x.hi.abs().max(y.lo.abs()));
        if strict {
            x.hi + gap < y.lo
        } else {
            x.hi <= y.lo
        }
    })
}

fn decision(
    surface: &Surface,
    ranges: &[Option<RangeInfo>],
    h: Handle<Value>,
    expr: &Expr,
) -> Option<Decision> {
    let v = &surface.values[h];
    // Every operand's range, or no decision.
    let bounded = expr.operands().iter().all(|o| ranges[o.index()].is_some());
    if !bounded {
        return None;
    }
    let r = |x: Handle<Value>| ranges[x.index()].as_ref().expect("checked: bounded");
    let float = |x: Handle<Value>| surface.values[x].ty != Type::Bool;
    let lit = |x: f64| splat_literal(v.ty, x).map(Decision::Literal);
    match *expr {
        Expr::Literal(_) | Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => None,
        // Comparisons of floats: both sides apart by the margin.
        Expr::Binary { op, lhs, rhs } if float(lhs) && float(rhs) && v.ty == Type::Bool => {
            let (a, b) = (r(lhs), r(rhs));
            let lt = below(a, b, true);
            let gt = below(b, a, true);
            let truth = match op {
                BinaryOp::Lt | BinaryOp::Le if lt => true,
                BinaryOp::Lt | BinaryOp::Le if gt => false,
                BinaryOp::Gt | BinaryOp::Ge if gt => true,
                BinaryOp::Gt | BinaryOp::Ge if lt => false,
                BinaryOp::Eq if lt || gt => false,
                BinaryOp::Ne if lt || gt => true,
                _ => return None,
            };
            Some(Decision::Literal(ConstValue::Bool(truth)))
        }
        Expr::Call { fun, ref args } => match fun {
            Builtin::Min if below(r(args[0]), r(args[1]), false) => Some(Decision::Operand(0)),
            Builtin::Min if below(r(args[1]), r(args[0]), false) => Some(Decision::Operand(1)),
            Builtin::Max if below(r(args[0]), r(args[1]), false) => Some(Decision::Operand(1)),
            Builtin::Max if below(r(args[1]), r(args[0]), false) => Some(Decision::Operand(0)),
            Builtin::Clamp
                if below(r(args[1]), r(args[0]), false) && below(r(args[0]), r(args[2]), false) =>
            {
                Some(Decision::Operand(0))
            }
            // step(edge, x) = x < edge ? 0 : 1.
            Builtin::Step if below(r(args[1]), r(args[0]), true) => lit(0.0),
            Builtin::Step if below(r(args[0]), r(args[1]), true) => lit(1.0),
            Builtin::Abs if r(args[0]).lo.iter().all(|&x| x >= 0.0) => Some(Decision::Operand(0)),
            Builtin::Sqrt if r(args[0]).hi.iter().all(|&x| x <= 0.0) => lit(0.0),
            _ => None,
        },
        _ => None,
    }
}
