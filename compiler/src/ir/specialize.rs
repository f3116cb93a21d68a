//! Specializing a surface for one [`Binding`]: every bound uniform parameter becomes a
//! literal, every operation whose operands are then all literals is folded (with
//! [`super::eval::eval_pure`], the interpreter's own arithmetic, so results do not change by a
//! bit), a `Select` on a constant condition becomes the arm it picks, and values nothing uses
//! any more are removed (handles renumbered). The machine backend compiles one specialized surface per
//! binding. Parameters keep their ids; texture parameters stay symbolic.
//!
//! [`rebuild`] is the one folding walk: the backend's range-decided folds
//! (`back::pxpl::decided`) run through it with a rule of their own.

use super::binding::Binding;
use super::builder::Builder;
use super::eval::{const_of, eval_pure, is_pure};
use super::{ConstValue, Expr, Handle, ParamId, Surface, Type, Value};

/// The surface with `binding` substituted, constants folded and dead values removed.
pub fn specialize(surface: &Surface, binding: &Binding) -> Surface {
    rebuild(surface, |p| binding.value(p), |_, _, _| None)
}

/// What a folding rule makes of one value.
pub enum Rewrite {
    /// An already rebuilt value of the same type.
    Value(Handle<Value>),
    /// A literal.
    Literal(ConstValue),
}

/// `surface` rebuilt value by value: parameters that `param` gives a literal become it; then
/// `rule` (given the original value's handle, its expression with operands already rebuilt,
/// and the builder) may replace a value; otherwise the built-in folds apply (a `Select` on a
/// literal condition, an operation on literals). Dead values are removed.
pub fn rebuild(
    surface: &Surface,
    param: impl Fn(ParamId) -> Option<ConstValue>,
    rule: impl Fn(&Builder, Handle<Value>, &Expr) -> Option<Rewrite>,
) -> Surface {
    let mut b = Builder::new(surface.params.clone());
    let mut map: Vec<Handle<Value>> = Vec::with_capacity(surface.values.len());
    for (handle, value) in surface.values.iter() {
        let span = surface.values.span(handle);
        let new = match &value.expr {
            Expr::Param(p) => match param(*p) {
                Some(c) => b.literal(c, span),
                None => b.emit(value.expr.clone(), span),
            },
            expr => {
                let expr = remap(expr, &map);
                let rewrite = rule(&b, handle, &expr);
                match rewrite {
                    Some(Rewrite::Value(h)) if b.ty(h) == value.ty => {
                        map.push(h);
                        continue;
                    }
                    Some(Rewrite::Literal(c)) if c.ty() == value.ty => {
                        map.push(b.literal(c, span));
                        continue;
                    }
                    _ => {}
                }
                let literal_of = |h: Handle<Value>| match &b.values[h].expr {
                    Expr::Literal(c) => Some(*c),
                    _ => None,
                };
                if let Expr::Select {
                    cond,
                    accept,
                    reject,
                } = expr
                    && let Some(ConstValue::Bool(c)) = literal_of(cond)
                {
                    map.push(if c { accept } else { reject });
                    continue;
                }
                let constants: Option<Vec<ConstValue>> =
                    expr.operands().into_iter().map(literal_of).collect();
                match constants {
                    Some(constants) if is_pure(&expr) => {
                        let comps: Vec<Vec<f64>> =
                            constants.iter().map(ConstValue::components).collect();
                        let args: Vec<&[f64]> = comps.iter().map(Vec::as_slice).collect();
                        let mut out = vec![0.0; value.ty.components()];
                        eval_pure(&expr, value.ty, &args, &mut out);
                        match const_of(value.ty, &out) {
                            Some(c) => b.literal(c, span),
                            None => b.emit(expr, span),
                        }
                    }
                    _ => b.emit(expr, span),
                }
            }
        };
        map.push(new);
    }
    let output = map[surface.output.index()];
    super::dce::remove_dead_values(b.finish(
        surface.name.clone(),
        surface.span,
        surface.result,
        output,
    ))
}

/// A literal of type `ty` (float or vector) with every component `x`.
pub fn splat_literal(ty: Type, x: f64) -> Option<ConstValue> {
    const_of(ty, &[x; 3]).filter(|_| matches!(ty, Type::Float | Type::Vec2 | Type::Vec3))
}

/// `expr` with every operand replaced by its image under `map`.
pub(crate) fn remap(expr: &Expr, map: &[Handle<Value>]) -> Expr {
    expr.map_operands(|h| map[h.index()])
}
