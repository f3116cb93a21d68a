//! Specializing a surface for one [`Binding`]: every bound uniform parameter becomes a
//! literal, every operation whose operands are then all literals is folded (with
//! [`super::eval::eval_pure`], the interpreter's own arithmetic, so results do not change by a
//! bit), a `Select` on a constant condition becomes the arm it picks, and values nothing uses
//! any more are removed (handles renumbered). The machine backend compiles one specialized
//! surface per binding. Parameters keep their ids; texture parameters stay symbolic.

use super::binding::Binding;
use super::builder::Builder;
use super::eval::{const_of, eval_pure, is_pure};
use super::{ConstValue, Expr, Handle, Surface, Value};

/// The surface with `binding` substituted, constants folded and dead values removed.
pub fn specialize(surface: &Surface, binding: &Binding) -> Surface {
    let mut b = Builder::new(surface.params.clone());
    let mut map: Vec<Handle<Value>> = Vec::with_capacity(surface.values.len());
    for (handle, value) in surface.values.iter() {
        let span = surface.values.span(handle);
        let new = match &value.expr {
            Expr::Param(p) => match binding.value(*p) {
                Some(c) => b.literal(c, span),
                None => b.emit(value.expr.clone(), span),
            },
            expr => {
                let expr = remap(expr, &map);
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

/// `expr` with every operand replaced by its image under `map`.
pub(crate) fn remap(expr: &Expr, map: &[Handle<Value>]) -> Expr {
    expr.map_operands(|h| map[h.index()])
}
