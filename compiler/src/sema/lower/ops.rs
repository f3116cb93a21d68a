//! Operators: the implicit conversion of integer literals to `float`, broadcasting of scalars
//! over vectors, and the unary and binary operators with their type rules. Integer arithmetic
//! on constants is checked here (division by zero E0701, overflow E0702).

use super::Lowerer;
use super::expr::source_hint;
use crate::diag::{Code, Diagnostic};
use crate::ir::{self, ConstValue, Expr, Type, UnaryOp};
use crate::sema::fold::int_arith;
use crate::sema::val::Val;
use crate::span::Span;
use crate::syntax::ast::{self, BinaryOp};

impl<'p> Lowerer<'p> {
    /// `v` as a `to`: itself, or an integer literal made a `float`. `None` when it is neither.
    pub fn coerce(&mut self, v: Val, to: Type, span: Span) -> Option<Val> {
        if v.ty == to {
            return Some(v);
        }
        if v.soft && v.ty == Type::Int && to == Type::Float {
            return Some(self.mk(Type::Float, &[v], span, |h| Expr::Unary {
                op: UnaryOp::IntToFloat,
                arg: h[0],
            }));
        }
        None
    }

    /// A `float` repeated into a vector of type `to` (other values unchanged).
    pub fn broadcast(&mut self, v: Val, to: Type, span: Span) -> Val {
        if v.ty == Type::Float && matches!(to, Type::Vec2 | Type::Vec3) {
            let size = to.components() as u8;
            self.mk(to, &[v], span, |h| Expr::Splat { value: h[0], size })
        } else {
            v
        }
    }

    pub fn unary(&mut self, op: ast::UnaryOp, v: Val, operand: Span, span: Span) -> Option<Val> {
        match op {
            ast::UnaryOp::Neg => {
                if !(v.ty == Type::Int || v.ty.is_float_like()) {
                    let d = Diagnostic::new(
                        Code::BadOperands,
                        span,
                        format!("`-` negates a number or a vector, not a `{}`", v.ty),
                    )
                    .with_secondary(operand, format!("this is a `{}`", v.ty));
                    return self.fail(d);
                }
                if let Some(ConstValue::Int(i)) = self.const_of(v)
                    && i.checked_neg().is_none()
                {
                    return self.fail(overflow(span));
                }
                let r = self.mk(v.ty, &[v], span, |h| Expr::Unary {
                    op: UnaryOp::Neg,
                    arg: h[0],
                });
                Some(Val { soft: v.soft, ..r })
            }
            ast::UnaryOp::Not => {
                if v.ty != Type::Bool {
                    let d = Diagnostic::new(
                        Code::BadOperands,
                        span,
                        format!("`!` takes a `bool`, not a `{}`", v.ty),
                    )
                    .with_secondary(operand, format!("this is a `{}`", v.ty));
                    return self.fail(d);
                }
                Some(self.mk(Type::Bool, &[v], span, |h| Expr::Unary {
                    op: UnaryOp::Not,
                    arg: h[0],
                }))
            }
        }
    }

    /// A binary operator on two lowered operands (each with its source, for messages).
    pub fn binary(
        &mut self,
        op: BinaryOp,
        (l, lhs): (Val, &ast::Expr),
        (r, rhs): (Val, &ast::Expr),
        span: Span,
    ) -> Option<Val> {
        self.binary_spans(op, (l, lhs.span, Some(lhs)), (r, rhs.span, Some(rhs)), span)
    }

    /// [`Self::binary`] for operands that may have no expression of their own (`x += e`).
    pub fn binary_spans(
        &mut self,
        op: BinaryOp,
        (l, lspan, lhs): (Val, Span, Option<&ast::Expr>),
        (r, rspan, rhs): (Val, Span, Option<&ast::Expr>),
        span: Span,
    ) -> Option<Val> {
        let sym = op.as_str();
        let bad = |message: String| {
            Diagnostic::new(Code::BadOperands, span, message)
                .with_secondary(lspan, format!("this is a `{}`", l.ty))
                .with_secondary(rspan, format!("this is a `{}`", r.ty))
        };
        if matches!(op, BinaryOp::And | BinaryOp::Or) {
            if l.ty != Type::Bool || r.ty != Type::Bool {
                let d = bad(format!(
                    "`{sym}` takes two `bool`s, not `{}` and `{}`",
                    l.ty, r.ty
                ));
                return self.fail(d);
            }
            let ir_op = ir_binary(op);
            return Some(self.mk(Type::Bool, &[l, r], span, |h| Expr::Binary {
                op: ir_op,
                lhs: h[0],
                rhs: h[1],
            }));
        }
        if matches!(op, BinaryOp::Eq | BinaryOp::Ne) && l.ty == Type::Bool && r.ty == Type::Bool {
            let ir_op = ir_binary(op);
            return Some(self.mk(Type::Bool, &[l, r], span, |h| Expr::Binary {
                op: ir_op,
                lhs: h[0],
                rhs: h[1],
            }));
        }
        let numeric = |t: Type| t == Type::Int || t.is_float_like();
        if !numeric(l.ty) || !numeric(r.ty) {
            let what = if op.is_comparison() {
                "compares"
            } else {
                "takes"
            };
            let d = bad(format!(
                "`{sym}` {what} numbers and vectors, not `{}` and `{}`",
                l.ty, r.ty
            ));
            return self.fail(d);
        }
        // An integer literal beside a float is a float; an int variable is not.
        let (l, r) = match (l.ty, r.ty) {
            (Type::Int, t) if t != Type::Int => match self.coerce(l, Type::Float, lspan) {
                Some(f) => (f, r),
                None => return self.fail(int_float_mix(sym, lspan, lhs, r.ty)),
            },
            (t, Type::Int) if t != Type::Int => match self.coerce(r, Type::Float, rspan) {
                Some(f) => (l, f),
                None => return self.fail(int_float_mix(sym, rspan, rhs, l.ty)),
            },
            _ => (l, r),
        };
        if op.is_comparison() {
            if l.ty.components() > 1 || r.ty.components() > 1 {
                let d = bad(format!(
                    "`{sym}` compares scalars, not `{}` and `{}`",
                    l.ty, r.ty
                ))
                .with_note("compare components, e.g. `a.x < b.x`");
                return self.fail(d);
            }
            let ir_op = ir_binary(op);
            return Some(self.mk(Type::Bool, &[l, r], span, |h| Expr::Binary {
                op: ir_op,
                lhs: h[0],
                rhs: h[1],
            }));
        }
        if l.ty == Type::Int {
            return self.int_arith(op, l, r, rspan, span);
        }
        let ty = match (l.ty, r.ty) {
            (a, b) if a == b => a,
            (Type::Float, v) | (v, Type::Float) => v,
            _ => {
                let d = bad(format!(
                    "`{sym}` cannot combine a `{}` and a `{}`",
                    l.ty, r.ty
                ))
                .with_note(
                    "vectors of different sizes do not mix; select components with a swizzle",
                );
                return self.fail(d);
            }
        };
        let l = self.broadcast(l, ty, lspan);
        let r = self.broadcast(r, ty, rspan);
        let ir_op = ir_binary(op);
        Some(self.mk(ty, &[l, r], span, |h| Expr::Binary {
            op: ir_op,
            lhs: h[0],
            rhs: h[1],
        }))
    }

    fn int_arith(&mut self, op: BinaryOp, l: Val, r: Val, rspan: Span, span: Span) -> Option<Val> {
        let ir_op = ir_binary(op);
        if let (Some(ConstValue::Int(a)), Some(ConstValue::Int(b))) =
            (self.const_of(l), self.const_of(r))
            && int_arith(ir_op, a, b).is_none()
        {
            let d = if op == BinaryOp::Div && b == 0 {
                Diagnostic::new(Code::ConstDivisionByZero, rspan, "integer division by zero")
                    .with_label("this is 0")
            } else {
                overflow(span)
            };
            return self.fail(d);
        }
        if let Some(ConstValue::Int(0)) = self.const_of(r)
            && op == BinaryOp::Div
        {
            let d = Diagnostic::new(Code::ConstDivisionByZero, rspan, "integer division by zero")
                .with_label("this is 0");
            return self.fail(d);
        }
        let v = self.mk(Type::Int, &[l, r], span, |h| Expr::Binary {
            op: ir_op,
            lhs: h[0],
            rhs: h[1],
        });
        Some(Val {
            soft: l.soft && r.soft,
            ..v
        })
    }
}

fn overflow(span: Span) -> Diagnostic {
    Diagnostic::new(
        Code::ConstOverflow,
        span,
        "this integer arithmetic overflows",
    )
    .with_label("the result does not fit in an `int` (64 bits)")
}

fn int_float_mix(
    sym: &str,
    int_span: Span,
    int_expr: Option<&ast::Expr>,
    other: Type,
) -> Diagnostic {
    let hint = int_expr.map_or_else(|| "..".to_string(), source_hint);
    Diagnostic::new(
        Code::BadOperands,
        int_span,
        format!("`{sym}` cannot mix an `int` and a `{other}`"),
    )
    .with_label("this is an `int`")
    .with_note(format!("convert it: `float({hint})`"))
}

pub fn ir_binary(op: BinaryOp) -> ir::BinaryOp {
    match op {
        BinaryOp::Mul => ir::BinaryOp::Mul,
        BinaryOp::Div => ir::BinaryOp::Div,
        BinaryOp::Add => ir::BinaryOp::Add,
        BinaryOp::Sub => ir::BinaryOp::Sub,
        BinaryOp::Lt => ir::BinaryOp::Lt,
        BinaryOp::Le => ir::BinaryOp::Le,
        BinaryOp::Gt => ir::BinaryOp::Gt,
        BinaryOp::Ge => ir::BinaryOp::Ge,
        BinaryOp::Eq => ir::BinaryOp::Eq,
        BinaryOp::Ne => ir::BinaryOp::Ne,
        BinaryOp::And => ir::BinaryOp::And,
        BinaryOp::Or => ir::BinaryOp::Or,
    }
}
