//! Checks the IR's invariants (see the module doc of [`super`]); run after sema in debug
//! builds and in tests, so that a sema bug shows up as a clear failure, not a backend crash.
//!
//! The rules checked, per value: every operand precedes its user; operand types fit the
//! operation (binary arithmetic and componentwise built-ins on one type, comparisons on
//! scalars, `Select` on a `bool` condition with arms of the value's type, `pow` with an `int`
//! exponent that is not varying); the value's type is the one its operation gives; its
//! uniformity is the one [`super::builder`] infers (parameters by kind, inputs varying, the
//! rest the maximum of their operands); `int` values are never varying; texture values are
//! only texture parameters. Per surface: parameters are well formed, the output exists and has
//! the result type, which is `float` or `vec3`.

use std::fmt;

use super::{
    BinaryOp, Builtin, Expr, Handle, ParamKind, Surface, Type, UnaryOp, Uniformity, Value,
};
use crate::diag::{Code, Diagnostic};
use crate::span::Span;

/// The first invariant a surface breaks: where (a parameter, a value or the surface's
/// output), its span, and how. Whoever built the IR has a bug; a backend given it refuses
/// it with this error rather than crash or compute nonsense.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum InvalidIr {
    /// Parameter `index` (named `name`) is ill-formed.
    Param {
        index: usize,
        name: String,
        span: Span,
        problem: String,
    },
    /// The value `handle` breaks a rule.
    Value {
        handle: Handle<Value>,
        span: Span,
        problem: String,
    },
    /// The surface's output or result type is wrong.
    Output { span: Span, problem: String },
}

impl InvalidIr {
    /// Where the broken invariant is in the source the IR came from.
    pub fn span(&self) -> Span {
        match self {
            InvalidIr::Param { span, .. }
            | InvalidIr::Value { span, .. }
            | InvalidIr::Output { span, .. } => *span,
        }
    }

    /// The error as a diagnostic (E1300) at its span.
    pub fn to_diagnostic(&self) -> Diagnostic {
        Diagnostic::new(
            Code::InvalidIr,
            self.span(),
            format!("internal error: the compiled form of this surface is invalid: {self}"),
        )
        .with_note("a compiler bug (or a bug of the program that built the IR), not an error in the shader")
    }
}

impl fmt::Display for InvalidIr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InvalidIr::Param {
                index,
                name,
                problem,
                ..
            } => write!(f, "param {index} ({name}): {problem}"),
            InvalidIr::Value {
                handle, problem, ..
            } => write!(f, "{handle}: {problem}"),
            InvalidIr::Output { problem, .. } => f.write_str(problem),
        }
    }
}

impl std::error::Error for InvalidIr {}

impl From<InvalidIr> for Diagnostic {
    fn from(e: InvalidIr) -> Diagnostic {
        e.to_diagnostic()
    }
}

/// `Ok` when the surface satisfies every invariant, else the first one it breaks.
pub fn validate(surface: &Surface) -> Result<(), InvalidIr> {
    let output = |problem: String| InvalidIr::Output {
        span: surface.span,
        problem,
    };
    for (index, p) in surface.params.iter().enumerate() {
        check_param(p).map_err(|problem| InvalidIr::Param {
            index,
            name: p.name.clone(),
            span: p.span,
            problem,
        })?;
    }
    for (handle, value) in surface.values.iter() {
        check_value(surface, handle, value).map_err(|problem| InvalidIr::Value {
            handle,
            span: surface.values.span(handle),
            problem,
        })?;
    }
    if surface.output.index() >= surface.values.len() {
        return Err(output(format!(
            "the output {} is not a value",
            surface.output
        )));
    }
    if !matches!(surface.result, Type::Float | Type::Vec3) {
        return Err(output(format!(
            "the result type is {}, not float or vec3",
            surface.result
        )));
    }
    let out_ty = surface.values[surface.output].ty;
    if out_ty != surface.result {
        return Err(output(format!(
            "the output {} is a {out_ty}, but the surface returns {}",
            surface.output, surface.result
        )));
    }
    Ok(())
}

fn check_param(p: &super::Param) -> Result<(), String> {
    match p.kind {
        ParamKind::Varying => {
            if !p.ty.is_float_like() {
                return Err(format!("a varying of type {}", p.ty));
            }
        }
        ParamKind::Uniform => {
            if p.perspective {
                return Err("a perspective uniform".into());
            }
        }
    }
    if let Some(default) = &p.default
        && default.ty() != p.ty
    {
        return Err(format!("a default of type {} for a {}", default.ty(), p.ty));
    }
    if p.ty == Type::Texture && p.default.is_some() {
        return Err("a texture with a default value".into());
    }
    Ok(())
}

fn check_value(surface: &Surface, handle: Handle<Value>, value: &Value) -> Result<(), String> {
    let operands = value.expr.operands();
    for op in &operands {
        if *op >= handle {
            return Err(format!("operand {op} does not precede its user"));
        }
    }
    let ty = |h: Handle<Value>| surface.values[h].ty;
    let uni = |h: Handle<Value>| surface.values[h].uniformity;
    let param = |p: usize| {
        surface
            .params
            .get(p)
            .ok_or_else(|| format!("parameter {p} does not exist"))
    };

    let expected_ty = match &value.expr {
        Expr::Literal(c) => c.ty(),
        Expr::Param(p) => param(*p)?.ty,
        Expr::Input(input) => input.ty(),
        Expr::Derivative { param: p, .. } => {
            let p = param(*p)?;
            if p.kind != ParamKind::Varying || !p.perspective {
                return Err(format!(
                    "a derivative of {}, which is not a perspective varying",
                    p.name
                ));
            }
            p.ty
        }
        Expr::Compose(parts) => {
            for part in parts {
                expect(ty(*part), Type::Float, "a compose part")?;
            }
            match parts.len() {
                2 | 3 => Type::float_with(parts.len()).unwrap_or(Type::Float),
                n => return Err(format!("a compose of {n} parts")),
            }
        }
        Expr::Splat { value: v, size } => {
            expect(ty(*v), Type::Float, "a splatted value")?;
            match size {
                2 | 3 => Type::float_with(*size as usize).unwrap_or(Type::Float),
                n => return Err(format!("a splat to {n} components")),
            }
        }
        Expr::Extract { vector, index } => {
            let vt = ty(*vector);
            if !matches!(vt, Type::Vec2 | Type::Vec3) || *index as usize >= vt.components() {
                return Err(format!("component {index} of a {vt}"));
            }
            Type::Float
        }
        Expr::Unary { op, arg } => {
            let at = ty(*arg);
            match op {
                UnaryOp::Neg => {
                    if !(at.is_float_like() || at == Type::Int) {
                        return Err(format!("negation of a {at}"));
                    }
                    at
                }
                UnaryOp::Not => {
                    expect(at, Type::Bool, "the operand of not")?;
                    Type::Bool
                }
                UnaryOp::IntToFloat => {
                    expect(at, Type::Int, "the operand of float()")?;
                    Type::Float
                }
            }
        }
        Expr::Binary { op, lhs, rhs } => {
            let (lt, rt) = (ty(*lhs), ty(*rhs));
            if lt != rt {
                return Err(format!(
                    "{} of a {lt} and a {rt} (operands must have one type)",
                    op.as_str()
                ));
            }
            match op {
                BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div => {
                    if !(lt.is_float_like() || lt == Type::Int) {
                        return Err(format!("{} of {lt} values", op.as_str()));
                    }
                    lt
                }
                BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge => {
                    if !matches!(lt, Type::Float | Type::Int) {
                        return Err(format!("{} of {lt} values (not scalars)", op.as_str()));
                    }
                    Type::Bool
                }
                BinaryOp::Eq | BinaryOp::Ne => {
                    if !matches!(lt, Type::Float | Type::Int | Type::Bool) {
                        return Err(format!("{} of {lt} values (not scalars)", op.as_str()));
                    }
                    Type::Bool
                }
                BinaryOp::And | BinaryOp::Or => {
                    expect(lt, Type::Bool, "a logical operand")?;
                    Type::Bool
                }
            }
        }
        Expr::Select {
            cond,
            accept,
            reject,
        } => {
            expect(ty(*cond), Type::Bool, "a select condition")?;
            let (at, rt) = (ty(*accept), ty(*reject));
            if at != rt {
                return Err(format!("select arms of types {at} and {rt}"));
            }
            if at == Type::Texture {
                return Err("a select between textures".into());
            }
            at
        }
        Expr::Call { fun, args } => {
            let types: Vec<Type> = args.iter().map(|h| ty(*h)).collect();
            check_call(*fun, &types)?;
            if *fun == Builtin::Pow && uni(args[1]) > Uniformity::Uniform {
                return Err("a varying pow exponent".into());
            }
            if *fun == Builtin::Sample && !matches!(surface.values[args[0]].expr, Expr::Param(_)) {
                return Err("a sample of something other than a texture parameter".into());
            }
            fun.result_type(&types)
        }
    };
    if value.ty != expected_ty {
        return Err(format!(
            "has type {}, but its operation gives {expected_ty}",
            value.ty
        ));
    }
    if value.ty == Type::Texture && !matches!(value.expr, Expr::Param(_)) {
        return Err("a texture value that is not a texture parameter".into());
    }

    let expected_uni = match &value.expr {
        Expr::Literal(_) => Uniformity::Constant,
        Expr::Param(p) | Expr::Derivative { param: p, .. } => match param(*p)?.kind {
            ParamKind::Uniform => Uniformity::Uniform,
            ParamKind::Varying => Uniformity::Varying,
        },
        Expr::Input(_) => Uniformity::Varying,
        _ => operands
            .iter()
            .map(|h| uni(*h))
            .max()
            .unwrap_or(Uniformity::Constant),
    };
    if value.uniformity != expected_uni {
        return Err(format!(
            "is {}, but its operands make it {}",
            value.uniformity.as_str(),
            expected_uni.as_str()
        ));
    }
    if value.ty == Type::Int && value.uniformity == Uniformity::Varying {
        return Err("a varying int".into());
    }
    Ok(())
}

fn expect(found: Type, wanted: Type, what: &str) -> Result<(), String> {
    if found == wanted {
        Ok(())
    } else {
        Err(format!("{what} is a {found}, not a {wanted}"))
    }
}

/// Operand types of each built-in (after sema's explicit broadcasting).
fn check_call(fun: Builtin, types: &[Type]) -> Result<(), String> {
    let arity = fun.arity();
    if !arity.contains(&types.len()) {
        return Err(format!(
            "{} called with {} operands",
            fun.name(),
            types.len()
        ));
    }
    let bad = || {
        let list: Vec<&str> = types.iter().map(|t| t.as_str()).collect();
        Err(format!("{} of ({})", fun.name(), list.join(", ")))
    };
    match fun {
        Builtin::Pow => {
            if !types[0].is_float_like() || types[1] != Type::Int {
                return bad();
            }
        }
        Builtin::Cross => {
            if types != [Type::Vec3, Type::Vec3] {
                return bad();
            }
        }
        Builtin::Sample => {
            if types[0] != Type::Texture || types[1..].iter().any(|t| *t != Type::Vec2) {
                return bad();
            }
        }
        _ => {
            // Componentwise built-ins, dot, length, normalize and reflect: float-like
            // operands, all of one type.
            if !types[0].is_float_like() || types.iter().any(|t| *t != types[0]) {
                return bad();
            }
        }
    }
    Ok(())
}
