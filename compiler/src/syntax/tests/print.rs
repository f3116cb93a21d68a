//! A fully parenthesized rendering of expressions for tests: every binary and unary node and
//! every swizzle in `( )`, source parentheses as `paren( )`.

use crate::syntax::ast::{Expr, ExprKind, UnaryOp};

pub fn expr(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Int(v) => v.to_string(),
        ExprKind::Float(v) => format!("{v:?}"),
        ExprKind::Bool(v) => v.to_string(),
        ExprKind::Name(n) => n.name.clone(),
        ExprKind::Construct { ty, args } => format!("{}({})", ty.name.as_str(), list(args)),
        ExprKind::Call { callee, args } => format!("{}({})", callee.name, list(args)),
        ExprKind::Swizzle { base, components } => format!("({}.{})", expr(base), components.name),
        ExprKind::Unary { op, operand } => {
            let op = match op {
                UnaryOp::Neg => "-",
                UnaryOp::Not => "!",
            };
            format!("({op}{})", expr(operand))
        }
        ExprKind::Binary { op, lhs, rhs } => {
            format!("({} {} {})", expr(lhs), op.as_str(), expr(rhs))
        }
        ExprKind::Paren(inner) => format!("paren({})", expr(inner)),
    }
}

fn list(args: &[Expr]) -> String {
    args.iter().map(expr).collect::<Vec<_>>().join(", ")
}
