//! Constant folding of one IR expression whose operands are literals. Float built-ins fold
//! through [`crate::ir::builtins::eval`], so folding and the interpreter agree exactly. A fold
//! that would overflow an `int` or produce a non-finite float is left undone: sema reports the
//! former itself, and the latter stays in the IR for range analysis to name.

use crate::ir::{BinaryOp, Builtin, ConstValue, Expr, Handle, Type, UnaryOp, Value, builtins};

/// The value of `expr` when every operand is a literal (`lit` gives an operand's literal).
pub fn fold(expr: &Expr, lit: impl Fn(Handle<Value>) -> Option<ConstValue>) -> Option<ConstValue> {
    let operands: Option<Vec<ConstValue>> = expr.operands().into_iter().map(&lit).collect();
    let ops = operands?;
    match expr {
        Expr::Literal(_) | Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => None,
        Expr::Compose(_) => {
            let comps: Vec<f64> = ops.iter().map(float_of).collect::<Option<_>>()?;
            from_components(Type::float_with(comps.len())?, &comps)
        }
        Expr::Splat { size, .. } => {
            let x = float_of(&ops[0])?;
            from_components(Type::float_with(*size as usize)?, &vec![x; *size as usize])
        }
        Expr::Extract { index, .. } => {
            let comps = float_components(&ops[0])?;
            comps.get(*index as usize).map(|&x| ConstValue::Float(x))
        }
        Expr::Unary { op, .. } => unary(*op, &ops[0]),
        Expr::Binary { op, .. } => binary(*op, &ops[0], &ops[1]),
        Expr::Select { .. } => match ops[0] {
            ConstValue::Bool(true) => Some(ops[1]),
            ConstValue::Bool(false) => Some(ops[2]),
            _ => None,
        },
        Expr::Call { fun, .. } => call(*fun, &ops),
    }
}

fn unary(op: UnaryOp, a: &ConstValue) -> Option<ConstValue> {
    match (op, *a) {
        (UnaryOp::Neg, ConstValue::Int(i)) => i.checked_neg().map(ConstValue::Int),
        (UnaryOp::Neg, _) => {
            let comps: Vec<f64> = float_components(a)?.iter().map(|x| -x).collect();
            from_components(a.ty(), &comps)
        }
        (UnaryOp::Not, ConstValue::Bool(b)) => Some(ConstValue::Bool(!b)),
        (UnaryOp::IntToFloat, ConstValue::Int(i)) => Some(ConstValue::Float(i as f64)),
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

fn binary(op: BinaryOp, a: &ConstValue, b: &ConstValue) -> Option<ConstValue> {
    use ConstValue as C;
    match (op, *a, *b) {
        (BinaryOp::And, C::Bool(x), C::Bool(y)) => Some(C::Bool(x && y)),
        (BinaryOp::Or, C::Bool(x), C::Bool(y)) => Some(C::Bool(x || y)),
        (BinaryOp::Eq, C::Bool(x), C::Bool(y)) => Some(C::Bool(x == y)),
        (BinaryOp::Ne, C::Bool(x), C::Bool(y)) => Some(C::Bool(x != y)),
        (BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div, C::Int(x), C::Int(y)) => {
            int_arith(op, x, y).map(C::Int)
        }
        (op, C::Int(x), C::Int(y)) if op.is_comparison() => Some(C::Bool(compare(op, x, y))),
        (op, C::Float(x), C::Float(y)) if op.is_comparison() => Some(C::Bool(compare(op, x, y))),
        (BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div, _, _)
            if a.ty() == b.ty() && a.ty().is_float_like() =>
        {
            let (xs, ys) = (float_components(a)?, float_components(b)?);
            let comps: Vec<f64> = xs
                .iter()
                .zip(&ys)
                .map(|(&x, &y)| match op {
                    BinaryOp::Add => x + y,
                    BinaryOp::Sub => x - y,
                    BinaryOp::Mul => x * y,
                    _ => x / y,
                })
                .collect();
            from_components(a.ty(), &comps)
        }
        _ => None,
    }
}

fn compare<T: PartialOrd>(op: BinaryOp, x: T, y: T) -> bool {
    match op {
        BinaryOp::Lt => x < y,
        BinaryOp::Le => x <= y,
        BinaryOp::Gt => x > y,
        BinaryOp::Ge => x >= y,
        BinaryOp::Eq => x == y,
        _ => x != y,
    }
}

fn call(fun: Builtin, ops: &[ConstValue]) -> Option<ConstValue> {
    if fun == Builtin::Sample {
        return None;
    }
    let comps: Vec<Vec<f64>> = ops.iter().map(ConstValue::components).collect();
    let args: Vec<&[f64]> = comps.iter().map(Vec::as_slice).collect();
    let types: Vec<Type> = ops.iter().map(ConstValue::ty).collect();
    let result = builtins::eval(fun, &args);
    from_components(fun.result_type(&types), &result)
}

fn float_of(c: &ConstValue) -> Option<f64> {
    match *c {
        ConstValue::Float(x) => Some(x),
        _ => None,
    }
}

fn float_components(c: &ConstValue) -> Option<Vec<f64>> {
    c.ty().is_float_like().then(|| c.components())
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
    use crate::ir::Arena;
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
