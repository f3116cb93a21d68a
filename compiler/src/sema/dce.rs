//! Dead-code removal: keeps the values the output depends on, in their order, renumbered,
//! with their spans.

use crate::ir::{Arena, Expr, Handle, Surface, Value};

pub fn remove_dead_values(surface: Surface) -> Surface {
    let n = surface.values.len();
    let mut live = vec![false; n];
    live[surface.output.index()] = true;
    for (h, v) in surface.values.iter().rev() {
        if live[h.index()] {
            for op in v.expr.operands() {
                live[op.index()] = true;
            }
        }
    }
    let mut renumbered: Vec<Option<Handle<Value>>> = vec![None; n];
    let mut values = Arena::new();
    for (h, v) in surface.values.iter() {
        if !live[h.index()] {
            continue;
        }
        let map = |op: Handle<Value>| renumbered[op.index()].expect("operands precede users");
        let expr = remap(&v.expr, map);
        let new = values.append(
            Value {
                expr,
                ty: v.ty,
                uniformity: v.uniformity,
            },
            surface.values.span(h),
        );
        renumbered[h.index()] = Some(new);
    }
    let output = renumbered[surface.output.index()].expect("the output is live");
    Surface {
        values,
        output,
        ..surface
    }
}

/// `expr` with every operand replaced through `map`.
pub fn remap(expr: &Expr, map: impl Fn(Handle<Value>) -> Handle<Value>) -> Expr {
    match expr {
        Expr::Literal(_) | Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => {
            expr.clone()
        }
        Expr::Compose(parts) => Expr::Compose(parts.iter().map(|&h| map(h)).collect()),
        Expr::Splat { value, size } => Expr::Splat {
            value: map(*value),
            size: *size,
        },
        Expr::Extract { vector, index } => Expr::Extract {
            vector: map(*vector),
            index: *index,
        },
        Expr::Unary { op, arg } => Expr::Unary {
            op: *op,
            arg: map(*arg),
        },
        Expr::Binary { op, lhs, rhs } => Expr::Binary {
            op: *op,
            lhs: map(*lhs),
            rhs: map(*rhs),
        },
        Expr::Select {
            cond,
            accept,
            reject,
        } => Expr::Select {
            cond: map(*cond),
            accept: map(*accept),
            reject: map(*reject),
        },
        Expr::Call { fun, args } => Expr::Call {
            fun: *fun,
            args: args.iter().map(|&h| map(h)).collect(),
        },
    }
}
