//! Division by a constant becomes multiplication by its reciprocal, before analysis. A
//! divisor known to the controller (a literal once uniforms are folded) needs no digit
//! recurrence on the PEs: `x / c` runs as `x · (1/c)`, whose factor the lowering turns into
//! canonical-signed-digit shifted adds (about a tenth of the clocks of a divide). The
//! reciprocal is a literal of the rewritten surface, so the analysis chooses its format and
//! counts its quantization in the bound like any other constant; the f64 oracle runs the same
//! rewritten surface (it differs from `x / c` by an f64 rounding, far below any bound).

use crate::ir::builder::Builder;
use crate::ir::specialize::remap;
use crate::ir::{BinaryOp, ConstValue, Expr, Handle, Surface, Value};

/// The reciprocal of a nonzero float literal (per component), if `c` is one.
fn reciprocal(c: &ConstValue) -> Option<ConstValue> {
    let inv = |x: f64| (x != 0.0 && (1.0 / x).is_finite()).then(|| 1.0 / x);
    Some(match *c {
        ConstValue::Float(x) => ConstValue::Float(inv(x)?),
        ConstValue::Vec2(v) => ConstValue::Vec2([inv(v[0])?, inv(v[1])?]),
        ConstValue::Vec3(v) => ConstValue::Vec3([inv(v[0])?, inv(v[1])?, inv(v[2])?]),
        _ => return None,
    })
}

/// `surface` with every division by a nonzero literal made a multiplication; unchanged (a
/// clone) when it has none.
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
                let inv = b.literal(literal(rhs).expect("checked"), surface.values.span(rhs));
                b.emit(
                    Expr::Binary {
                        op: BinaryOp::Mul,
                        lhs: map[lhs.index()],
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
    b.finish(surface.name.clone(), surface.span, surface.result, output)
}
