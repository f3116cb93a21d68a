//! Division by a constant becomes multiplication by its reciprocal, before analysis (see
//! [`reciprocal`] for the whole divisors that keep their division). A
//! divisor known to the controller (a literal once uniforms are folded) needs no digit
//! recurrence on the PEs: `x / c` runs as `x · (1/c)`, whose factor the lowering turns into
//! canonical-signed-digit shifted adds (about a tenth of the clocks of a divide). The
//! reciprocal is a literal of the rewritten surface, so the analysis chooses its format and
//! counts its quantization in the bound like any other constant; the f64 oracle runs the same
//! rewritten surface (it differs from `x / c` by an f64 rounding, far below any bound).
//!
//! A product of a scalar by a constant whose other factor is itself such a product folds the
//! two constants into one (`(π·y)·(1/2π)` becomes `y·0.5`, a free shift), and values nothing
//! reads any more are dropped.

use crate::ir::builder::Builder;
use crate::ir::dce;
use crate::ir::specialize::remap;
use crate::ir::{BinaryOp, ConstValue, Expr, Handle, Surface, Value};

/// The reciprocal of a nonzero float literal (per component), if `c` is one worth it.
///
/// Whole divisors other than powers of two keep their division: they go with whole-valued
/// numerators (counts, levels: toon's `(level + 1.0) / float(bands)`), whose quotient a short
/// digit recurrence gives exactly, where a product with a rounded `1/n` needs more bits.
fn reciprocal(c: &ConstValue) -> Option<ConstValue> {
    let inv = |x: f64| {
        let whole = x.fract() == 0.0 && !(x.abs() as u64).is_power_of_two();
        (x != 0.0 && !whole && (1.0 / x).is_finite()).then(|| 1.0 / x)
    };
    Some(match *c {
        ConstValue::Float(x) => ConstValue::Float(inv(x)?),
        ConstValue::Vec2(v) => ConstValue::Vec2([inv(v[0])?, inv(v[1])?]),
        ConstValue::Vec3(v) => ConstValue::Vec3([inv(v[0])?, inv(v[1])?, inv(v[2])?]),
        _ => return None,
    })
}

/// `surface` with every division by a nonzero literal made a multiplication (constant factors
/// folded, dead values dropped); unchanged (a clone) when it has none.
pub fn divisions_by_constants(surface: &Surface) -> Surface {
    let literal = |h: Handle<Value>| match &surface.values[h].expr {
        Expr::Literal(c) => reciprocal(c),
        _ => None,
    };
    let any = surface.values.iter().any(|(_, v)| {
        matches!(v.expr, Expr::Binary { op: BinaryOp::Div, rhs, .. } if literal(rhs).is_some())
    });
    if !any {
        return surface.clone();
    }
    // A float constant factor of a scalar product, and the other factor.
    fn scaled(b: &Builder, h: Handle<Value>) -> Option<(Handle<Value>, f64)> {
        let Expr::Binary {
            op: BinaryOp::Mul,
            lhs,
            rhs,
        } = b.values[h].expr
        else {
            return None;
        };
        let lit = |x: Handle<Value>| match b.values[x].expr {
            Expr::Literal(ConstValue::Float(c)) => Some(c),
            _ => None,
        };
        match (lit(lhs), lit(rhs)) {
            (_, Some(c)) if b.values[lhs].ty == crate::ir::Type::Float => Some((lhs, c)),
            (Some(c), _) if b.values[rhs].ty == crate::ir::Type::Float => Some((rhs, c)),
            _ => None,
        }
    }
    let mut b = Builder::new(surface.params.clone());
    let mut map: Vec<Handle<Value>> = Vec::with_capacity(surface.values.len());
    for (h, value) in surface.values.iter() {
        let span = surface.values.span(h);
        let new = match value.expr {
            Expr::Binary {
                op: BinaryOp::Div,
                lhs,
                rhs,
            } if literal(rhs).is_some() => {
                let inv = literal(rhs).expect("checked");
                let mut x = map[lhs.index()];
                let inv = match (inv, scaled(&b, x)) {
                    (ConstValue::Float(k), Some((y, c))) if (k * c).is_finite() => {
                        x = y;
                        ConstValue::Float(k * c)
                    }
                    (inv, _) => inv,
                };
                let inv = b.literal(inv, surface.values.span(rhs));
                b.emit(
                    Expr::Binary {
                        op: BinaryOp::Mul,
                        lhs: x,
                        rhs: inv,
                    },
                    span,
                )
            }
            _ => b.emit(remap(&value.expr, &map), span),
        };
        map.push(new);
    }
    let output = map[surface.output.index()];
    dce::remove_dead_values(b.finish(surface.name.clone(), surface.span, surface.result, output))
}
