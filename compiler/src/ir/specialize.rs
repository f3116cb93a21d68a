//! Specializing a surface for one [`Binding`]: every bound uniform parameter becomes a
//! literal, every operation whose operands are then all literals is folded (with
//! [`super::eval::eval_pure`], the interpreter's own arithmetic, so results do not change by a
//! bit), a `Select` on a constant condition becomes the arm it picks, and values nothing uses
//! any more are removed (handles renumbered). The machine backend compiles one specialized
//! surface per binding. Parameters keep their ids; texture parameters stay symbolic.

use super::binding::Binding;
use super::builder::Builder;
use super::eval::{const_of, eval_pure, is_pure};
use super::{Arena, ConstValue, Expr, Handle, Surface, Value};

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
    let (values, output) = remove_dead(&b.values, output);
    Surface {
        name: surface.name.clone(),
        span: surface.span,
        params: surface.params.clone(),
        result: surface.result,
        values,
        output,
    }
}

/// `expr` with every operand replaced by its image under `map`.
fn remap(expr: &Expr, map: &[Handle<Value>]) -> Expr {
    let m = |h: &Handle<Value>| map[h.index()];
    match expr {
        Expr::Literal(_) | Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => {
            expr.clone()
        }
        Expr::Compose(parts) => Expr::Compose(parts.iter().map(m).collect()),
        Expr::Splat { value, size } => Expr::Splat {
            value: m(value),
            size: *size,
        },
        Expr::Extract { vector, index } => Expr::Extract {
            vector: m(vector),
            index: *index,
        },
        Expr::Unary { op, arg } => Expr::Unary {
            op: *op,
            arg: m(arg),
        },
        Expr::Binary { op, lhs, rhs } => Expr::Binary {
            op: *op,
            lhs: m(lhs),
            rhs: m(rhs),
        },
        Expr::Select {
            cond,
            accept,
            reject,
        } => Expr::Select {
            cond: m(cond),
            accept: m(accept),
            reject: m(reject),
        },
        Expr::Call { fun, args } => Expr::Call {
            fun: *fun,
            args: args.iter().map(m).collect(),
        },
    }
}

/// Keeps only the values `output` depends on, renumbered in their order.
fn remove_dead(values: &Arena<Value>, output: Handle<Value>) -> (Arena<Value>, Handle<Value>) {
    let mut live = vec![false; values.len()];
    live[output.index()] = true;
    for (handle, value) in values.iter().rev() {
        if live[handle.index()] {
            for op in value.expr.operands() {
                live[op.index()] = true;
            }
        }
    }
    let mut kept = Arena::new();
    // Dead entries keep a placeholder: no live value refers to them.
    let mut map: Vec<Handle<Value>> = vec![Handle::new(0); values.len()];
    for (handle, value) in values.iter() {
        if live[handle.index()] {
            let value = Value {
                expr: remap(&value.expr, &map),
                ty: value.ty,
                uniformity: value.uniformity,
            };
            map[handle.index()] = kept.append(value, values.span(handle));
        }
    }
    (kept, map[output.index()])
}
