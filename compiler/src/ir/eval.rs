//! The meaning of each pure IR operation on the f64 components of its operands: the one
//! definition that the interpreter runs per pixel and [`super::specialize`] uses to fold
//! constants, so that folding can never change a result.
//!
//! Representation: every value is a list of f64 components; a `float` is one, a vector two or
//! three; an `int` is its integer value (exact: ints are small compile-time or uniform counts,
//! far below 2^53) and a `bool` is 0 or 1. Integer arithmetic wraps like two's complement
//! `i64`; integer division truncates toward zero, and division by zero gives 0 (sema reports a
//! constant one as E0701; a uniform one can only come from a binding).

use super::{BinaryOp, Builtin, ConstValue, Expr, Type, UnaryOp, builtins};

/// Whether [`eval_pure`] can evaluate this operation from its operands alone (everything but
/// literals, parameters, inputs, derivatives and texture samples).
pub fn is_pure(expr: &Expr) -> bool {
    !matches!(
        expr,
        Expr::Literal(_)
            | Expr::Param(_)
            | Expr::Input(_)
            | Expr::Derivative { .. }
            | Expr::Call {
                fun: Builtin::Sample,
                ..
            }
    )
}

/// Evaluates a pure operation (see [`is_pure`]) whose value has type `ty`, given its operands'
/// components in [`Expr::operands`] order, into `out` (`ty.components()` long).
pub fn eval_pure(expr: &Expr, ty: Type, args: &[&[f64]], out: &mut [f64]) {
    match expr {
        Expr::Compose(_) => {
            for (o, a) in out.iter_mut().zip(args) {
                *o = a[0];
            }
        }
        Expr::Splat { .. } => out.fill(args[0][0]),
        Expr::Extract { index, .. } => out[0] = args[0][*index as usize],
        Expr::Unary { op, .. } => match op {
            UnaryOp::Neg if ty == Type::Int => out[0] = int(args[0][0]).wrapping_neg() as f64,
            UnaryOp::Neg => {
                for (o, &x) in out.iter_mut().zip(args[0]) {
                    *o = -x;
                }
            }
            UnaryOp::Not => out[0] = flag(args[0][0] == 0.0),
            UnaryOp::IntToFloat => out[0] = args[0][0],
        },
        Expr::Binary { op, .. } => {
            let (a, b) = (args[0], args[1]);
            match op {
                BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div
                    if ty == Type::Int =>
                {
                    out[0] = int_arith(*op, int(a[0]), int(b[0])) as f64;
                }
                BinaryOp::Add => zip(out, a, b, |x, y| x + y),
                BinaryOp::Sub => zip(out, a, b, |x, y| x - y),
                BinaryOp::Mul => zip(out, a, b, |x, y| x * y),
                BinaryOp::Div => zip(out, a, b, |x, y| x / y),
                BinaryOp::Lt => out[0] = flag(a[0] < b[0]),
                BinaryOp::Le => out[0] = flag(a[0] <= b[0]),
                BinaryOp::Gt => out[0] = flag(a[0] > b[0]),
                BinaryOp::Ge => out[0] = flag(a[0] >= b[0]),
                BinaryOp::Eq => out[0] = flag(a[0] == b[0]),
                BinaryOp::Ne => out[0] = flag(a[0] != b[0]),
                BinaryOp::And => out[0] = flag(a[0] != 0.0 && b[0] != 0.0),
                BinaryOp::Or => out[0] = flag(a[0] != 0.0 || b[0] != 0.0),
            }
        }
        Expr::Select { .. } => {
            let chosen = if args[0][0] != 0.0 { args[1] } else { args[2] };
            out.copy_from_slice(chosen);
        }
        Expr::Call { fun, .. } => builtins::eval_into(*fun, args, out),
        Expr::Literal(c) => out.copy_from_slice(&c.components()),
        Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => {
            unreachable!("not a pure operation: the interpreter evaluates it")
        }
    }
}

/// Integer `+ - * /` as the IR defines them (wrapping; `/` truncating, by zero giving 0).
pub fn int_arith(op: BinaryOp, a: i64, b: i64) -> i64 {
    match op {
        BinaryOp::Add => a.wrapping_add(b),
        BinaryOp::Sub => a.wrapping_sub(b),
        BinaryOp::Mul => a.wrapping_mul(b),
        BinaryOp::Div => {
            if b == 0 {
                0
            } else {
                a.wrapping_div(b)
            }
        }
        _ => 0,
    }
}

/// The constant of type `ty` with these components (the inverse of
/// [`ConstValue::components`]); `None` for a texture.
pub fn const_of(ty: Type, c: &[f64]) -> Option<ConstValue> {
    Some(match ty {
        Type::Bool => ConstValue::Bool(c[0] != 0.0),
        Type::Int => ConstValue::Int(int(c[0])),
        Type::Float => ConstValue::Float(c[0]),
        Type::Vec2 => ConstValue::Vec2([c[0], c[1]]),
        Type::Vec3 => ConstValue::Vec3([c[0], c[1], c[2]]),
        Type::Texture => return None,
    })
}

fn int(x: f64) -> i64 {
    x as i64
}

fn flag(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

fn zip(out: &mut [f64], a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = f(a[i], b[i]);
    }
}
