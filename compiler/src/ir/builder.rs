//! Building a [`Surface`]'s values: [`Builder::emit`] appends an expression and infers its
//! type and uniformity from its operands by the IR's rules, so that sema and hand-written test
//! programs cannot disagree about them. Operands must already be well typed (sema checks
//! first and reports errors in the language's words).

use super::{
    Arena, BinaryOp, ConstValue, Expr, Handle, Param, ParamKind, Surface, Type, UnaryOp,
    Uniformity, Value,
};
use crate::span::Span;

/// Accumulates values for one surface.
#[derive(Debug, Clone, Default)]
pub struct Builder {
    pub params: Vec<Param>,
    pub values: Arena<Value>,
}

impl Builder {
    pub fn new(params: Vec<Param>) -> Self {
        Builder {
            params,
            values: Arena::new(),
        }
    }

    pub fn ty(&self, h: Handle<Value>) -> Type {
        self.values[h].ty
    }

    pub fn uniformity(&self, h: Handle<Value>) -> Uniformity {
        self.values[h].uniformity
    }

    /// Appends `expr` with its inferred type and uniformity.
    pub fn emit(&mut self, expr: Expr, span: Span) -> Handle<Value> {
        let ty = self.infer_type(&expr);
        let uniformity = self.infer_uniformity(&expr);
        self.values.append(
            Value {
                expr,
                ty,
                uniformity,
            },
            span,
        )
    }

    pub fn literal(&mut self, value: ConstValue, span: Span) -> Handle<Value> {
        self.emit(Expr::Literal(value), span)
    }

    pub fn float(&mut self, x: f64, span: Span) -> Handle<Value> {
        self.literal(ConstValue::Float(x), span)
    }

    /// Finishes the surface with `output` as its result.
    pub fn finish(self, name: String, span: Span, result: Type, output: Handle<Value>) -> Surface {
        Surface {
            name,
            span,
            params: self.params,
            result,
            values: self.values,
            output,
        }
    }

    fn infer_type(&self, expr: &Expr) -> Type {
        let ty = |h: &Handle<Value>| self.values[*h].ty;
        match expr {
            Expr::Literal(c) => c.ty(),
            Expr::Param(p) | Expr::Derivative { param: p, .. } => self.params[*p].ty,
            Expr::Input(input) => input.ty(),
            Expr::Compose(parts) => Type::float_with(parts.len()).unwrap_or(Type::Float),
            Expr::Splat { size, .. } => Type::float_with(*size as usize).unwrap_or(Type::Float),
            Expr::Extract { .. } => Type::Float,
            Expr::Unary {
                op: UnaryOp::Neg,
                arg,
            } => ty(arg),
            Expr::Unary {
                op: UnaryOp::Not, ..
            } => Type::Bool,
            Expr::Unary {
                op: UnaryOp::IntToFloat,
                ..
            } => Type::Float,
            Expr::Binary { op, lhs, .. } => match op {
                BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div => ty(lhs),
                _ => Type::Bool,
            },
            Expr::Select { accept, .. } => ty(accept),
            Expr::Call { fun, args } => {
                let types: Vec<Type> = args.iter().map(ty).collect();
                fun.result_type(&types)
            }
        }
    }

    fn infer_uniformity(&self, expr: &Expr) -> Uniformity {
        match expr {
            Expr::Literal(_) => Uniformity::Constant,
            Expr::Param(p) | Expr::Derivative { param: p, .. } => match self.params[*p].kind {
                ParamKind::Uniform => Uniformity::Uniform,
                ParamKind::Varying => Uniformity::Varying,
            },
            Expr::Input(_) => Uniformity::Varying,
            other => other
                .operands()
                .iter()
                .map(|h| self.values[*h].uniformity)
                .max()
                .unwrap_or(Uniformity::Constant),
        }
    }
}
