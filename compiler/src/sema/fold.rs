//! Constant folding of one IR expression whose operands are literals, through the
//! interpreter's own definition of each operation ([`crate::ir::eval`], which runs
//! [`crate::ir::builtins::eval`] for built-ins), so folding and the interpreter agree exactly. A fold
//! that would overflow an `int` or produce a non-finite float is left undone: sema reports the
//! former itself, and the latter stays in the IR for range analysis to name.

use crate::ir::{BinaryOp, ConstValue, Expr, Handle, Type, UnaryOp, Value, eval};

/// The value of `expr` when every operand is a literal (`lit` gives an operand's literal).
/// Everything but `int` arithmetic folds through [`eval::eval_pure`], the interpreter's own
/// arithmetic, so that folding never changes a result.
pub fn fold(expr: &Expr, lit: impl Fn(Handle<Value>) -> Option<ConstValue>) -> Option<ConstValue> {
    if !eval::is_pure(expr) {
        return None;
    }
    let operands: Option<Vec<ConstValue>> = expr.operands().into_iter().map(&lit).collect();
    let ops = operands?;
    let ty = result_type(expr, &ops)?;
    if ty == Type::Int {
        return int_fold(expr, &ops);
    }
    let comps: Vec<Vec<f64>> = ops.iter().map(ConstValue::components).collect();
    let args: Vec<&[f64]> = comps.iter().map(Vec::as_slice).collect();
    let mut out = vec![0.0; ty.components()];
    eval::eval_pure(expr, ty, &args, &mut out);
    match ty {
        Type::Bool => Some(ConstValue::Bool(out[0] != 0.0)),
        _ => from_components(ty, &out),
    }
}

/// The type of `expr`'s value, from its literal operands, as the builder infers it.
fn result_type(expr: &Expr, ops: &[ConstValue]) -> Option<Type> {
    let first = ops.first().map(ConstValue::ty);
    Some(match expr {
        Expr::Compose(parts) => Type::float_with(parts.len())?,
        Expr::Splat { size, .. } => Type::float_with(*size as usize)?,
        Expr::Extract { .. }
        | Expr::Unary {
            op: UnaryOp::IntToFloat,
            ..
        } => Type::Float,
        Expr::Unary {
            op: UnaryOp::Not, ..
        } => Type::Bool,
        Expr::Unary {
            op: UnaryOp::Neg, ..
        } => first?,
        Expr::Binary { op, .. } if op.is_comparison() => Type::Bool,
        Expr::Binary {
            op: BinaryOp::And | BinaryOp::Or,
            ..
        } => Type::Bool,
        Expr::Binary { .. } => first?,
        Expr::Select { .. } => ops.get(1)?.ty(),
        Expr::Call { fun, .. } => {
            let types: Vec<Type> = ops.iter().map(ConstValue::ty).collect();
            fun.result_type(&types)
        }
        Expr::Literal(_) | Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => {
            return None;
        }
    })
}

/// `int`-valued operations, checked: `None` on overflow or division by zero (sema reports
/// those itself; the interpreter's wrapping arithmetic never sees them).
fn int_fold(expr: &Expr, ops: &[ConstValue]) -> Option<ConstValue> {
    match (expr, ops) {
        (
            Expr::Unary {
                op: UnaryOp::Neg, ..
            },
            [ConstValue::Int(i)],
        ) => i.checked_neg().map(ConstValue::Int),
        (Expr::Binary { op, .. }, [ConstValue::Int(a), ConstValue::Int(b)]) => {
            int_arith(*op, *a, *b).map(ConstValue::Int)
        }
        (Expr::Select { .. }, [ConstValue::Bool(c), a, b]) => Some(if *c { *a } else { *b }),
        _ => None,
    }
}

/// Integer arithmetic as the language defines it (`/` truncates toward zero); `None` on
/// overflow or division by zero.
pub fn int_arith(op: BinaryOp, a: i64, b: i64) -> Option<i64> {
    match op {
        BinaryOp::Add => a.checked_add(b),
        BinaryOp::Sub => a.checked_sub(b),
        BinaryOp::Mul => a.checked_mul(b),
        BinaryOp::Div => a.checked_div(b),
        _ => None,
    }
}

/// A float, vec2 or vec3 constant from its components; `None` unless all are finite.
pub fn from_components(ty: Type, comps: &[f64]) -> Option<ConstValue> {
    if !comps.iter().all(|x| x.is_finite()) {
        return None;
    }
    match (ty, comps) {
        (Type::Float, [x]) => Some(ConstValue::Float(*x)),
        (Type::Vec2, [x, y]) => Some(ConstValue::Vec2([*x, *y])),
        (Type::Vec3, [x, y, z]) => Some(ConstValue::Vec3([*x, *y, *z])),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Arena, Builtin};
    use crate::span::Span;

    fn lits(values: &[ConstValue]) -> (Arena<Value>, Vec<Handle<Value>>) {
        let mut arena = Arena::new();
        let handles = values
            .iter()
            .map(|v| {
                arena.append(
                    Value {
                        expr: Expr::Literal(*v),
                        ty: v.ty(),
                        uniformity: crate::ir::Uniformity::Constant,
                    },
                    Span::default(),
                )
            })
            .collect();
        (arena, handles)
    }

    fn run(expr: Expr, arena: &Arena<Value>) -> Option<ConstValue> {
        fold(&expr, |h| match arena[h].expr {
            Expr::Literal(c) => Some(c),
            _ => None,
        })
    }

    #[test]
    fn int_division_truncates_and_overflow_stays_unfolded() {
        let (arena, h) = lits(&[ConstValue::Int(-7), ConstValue::Int(2), ConstValue::Int(0)]);
        let div = |lhs, rhs| Expr::Binary {
            op: BinaryOp::Div,
            lhs,
            rhs,
        };
        assert_eq!(run(div(h[0], h[1]), &arena), Some(ConstValue::Int(-3)));
        assert_eq!(run(div(h[0], h[2]), &arena), None);
    }

    #[test]
    fn builtins_fold_through_eval_and_infinities_do_not() {
        let (arena, h) = lits(&[ConstValue::Vec3([3.0, 0.0, 4.0]), ConstValue::Float(0.0)]);
        let len = Expr::Call {
            fun: Builtin::Length,
            args: vec![h[0]],
        };
        assert_eq!(run(len, &arena), Some(ConstValue::Float(5.0)));
        let inv = Expr::Call {
            fun: Builtin::InverseSqrt,
            args: vec![h[1]],
        };
        assert_eq!(run(inv, &arena), None);
    }
}
