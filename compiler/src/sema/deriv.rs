//! Symbolic screen-space derivatives, for `fwidth` and `sample`. A SIMD array has no neighbor
//! pixels to difference, so a derivative exists only where it follows from the value's
//! definition: `screen` (∂/∂x = (1, 0), ∂/∂y = (0, 1)), a `perspective` varying (from its plane
//! equations: [`Expr::Derivative`]), uniform and constant values (zero), and what linear,
//! uniform-coefficient arithmetic makes of them: sums, differences, negation, products with
//! and quotients by uniforms, components, swizzles, constructors, splats, and selects on a
//! uniform condition. Forward mode, computed on demand from the IR.

use std::collections::HashMap;

use super::emit::Emitter;
use crate::ir::{
    Axis, BinaryOp, ConstValue, Expr, Handle, Input, ParamKind, Type, UnaryOp, Uniformity, Value,
};
use crate::span::Span;

/// The derivative of a value along both axes; `None` when it is zero everywhere.
pub type Derivative = Option<[Handle<Value>; 2]>;

/// The derivative of `h`, or the value (an operand of `h`, or `h` itself) that has none.
pub fn derivative(em: &mut Emitter, h: Handle<Value>) -> Result<Derivative, Handle<Value>> {
    Deriver {
        em,
        memo: HashMap::new(),
    }
    .of(h)
}

/// `|∂v/∂x| + |∂v/∂y|` from a derivative of a value of type `ty`.
pub fn fwidth(em: &mut Emitter, d: Derivative, ty: Type, span: Span) -> Handle<Value> {
    match d {
        None => zero(em, ty, span),
        Some([dx, dy]) => {
            let abs = |em: &mut Emitter, v| {
                em.emit(
                    Expr::Call {
                        fun: crate::ir::Builtin::Abs,
                        args: vec![v],
                    },
                    span,
                )
            };
            let (ax, ay) = (abs(em, dx), abs(em, dy));
            em.emit(
                Expr::Binary {
                    op: BinaryOp::Add,
                    lhs: ax,
                    rhs: ay,
                },
                span,
            )
        }
    }
}

fn zero(em: &mut Emitter, ty: Type, span: Span) -> Handle<Value> {
    let c = match ty {
        Type::Vec2 => ConstValue::Vec2([0.0; 2]),
        Type::Vec3 => ConstValue::Vec3([0.0; 3]),
        _ => ConstValue::Float(0.0),
    };
    em.literal(c, span)
}

struct Deriver<'a> {
    em: &'a mut Emitter,
    memo: HashMap<Handle<Value>, Derivative>,
}

impl Deriver<'_> {
    fn of(&mut self, h: Handle<Value>) -> Result<Derivative, Handle<Value>> {
        if let Some(d) = self.memo.get(&h) {
            return Ok(*d);
        }
        let d = self.compute(h)?;
        self.memo.insert(h, d);
        Ok(d)
    }

    /// Both components of a derivative, with zeros made explicit.
    fn parts(&mut self, d: Derivative, of: Handle<Value>) -> [Handle<Value>; 2] {
        d.unwrap_or_else(|| {
            let (ty, span) = (self.em.value(of).ty, self.em.span(of));
            let z = zero(self.em, ty, span);
            [z, z]
        })
    }

    /// Applies `f` to each axis's derivative.
    fn map(
        &mut self,
        d: [Handle<Value>; 2],
        span: Span,
        f: impl Fn(Handle<Value>) -> Expr,
    ) -> Derivative {
        let [dx, dy] = d;
        Some([self.em.emit(f(dx), span), self.em.emit(f(dy), span)])
    }

    fn compute(&mut self, h: Handle<Value>) -> Result<Derivative, Handle<Value>> {
        let value = self.em.value(h).clone();
        let span = self.em.span(h);
        if value.uniformity != Uniformity::Varying {
            return Ok(None);
        }
        let uniform =
            |em: &Emitter, x: Handle<Value>| em.value(x).uniformity != Uniformity::Varying;
        match value.expr {
            Expr::Input(Input::Screen) => {
                let dx = self.em.literal(ConstValue::Vec2([1.0, 0.0]), span);
                let dy = self.em.literal(ConstValue::Vec2([0.0, 1.0]), span);
                Ok(Some([dx, dy]))
            }
            Expr::Param(p) => {
                let param = &self.em.params()[p];
                if param.kind == ParamKind::Varying && param.perspective {
                    let dx = self.em.emit(
                        Expr::Derivative {
                            param: p,
                            axis: Axis::X,
                        },
                        span,
                    );
                    let dy = self.em.emit(
                        Expr::Derivative {
                            param: p,
                            axis: Axis::Y,
                        },
                        span,
                    );
                    Ok(Some([dx, dy]))
                } else {
                    Err(h)
                }
            }
            Expr::Binary {
                op: op @ (BinaryOp::Add | BinaryOp::Sub),
                lhs,
                rhs,
            } => {
                let (a, b) = (self.of(lhs)?, self.of(rhs)?);
                match (a, b) {
                    (None, None) => Ok(None),
                    (Some(d), None) => Ok(Some(d)),
                    (None, Some(d)) if op == BinaryOp::Add => Ok(Some(d)),
                    (None, Some(d)) => Ok(self.map(d, span, |x| Expr::Unary {
                        op: UnaryOp::Neg,
                        arg: x,
                    })),
                    (Some(da), Some(db)) => {
                        let dx = self.em.emit(
                            Expr::Binary {
                                op,
                                lhs: da[0],
                                rhs: db[0],
                            },
                            span,
                        );
                        let dy = self.em.emit(
                            Expr::Binary {
                                op,
                                lhs: da[1],
                                rhs: db[1],
                            },
                            span,
                        );
                        Ok(Some([dx, dy]))
                    }
                }
            }
            Expr::Binary {
                op: BinaryOp::Mul,
                lhs,
                rhs,
            } => {
                if uniform(self.em, lhs) {
                    let d = self.of(rhs)?;
                    Ok(d.and_then(|d| {
                        self.map(d, span, |x| Expr::Binary {
                            op: BinaryOp::Mul,
                            lhs,
                            rhs: x,
                        })
                    }))
                } else if uniform(self.em, rhs) {
                    let d = self.of(lhs)?;
                    Ok(d.and_then(|d| {
                        self.map(d, span, |x| Expr::Binary {
                            op: BinaryOp::Mul,
                            lhs: x,
                            rhs,
                        })
                    }))
                } else {
                    Err(h)
                }
            }
            Expr::Binary {
                op: BinaryOp::Div,
                lhs,
                rhs,
            } if uniform(self.em, rhs) => {
                let d = self.of(lhs)?;
                Ok(d.and_then(|d| {
                    self.map(d, span, |x| Expr::Binary {
                        op: BinaryOp::Div,
                        lhs: x,
                        rhs,
                    })
                }))
            }
            Expr::Unary {
                op: UnaryOp::Neg,
                arg,
            } => {
                let d = self.of(arg)?;
                Ok(d.and_then(|d| {
                    self.map(d, span, |x| Expr::Unary {
                        op: UnaryOp::Neg,
                        arg: x,
                    })
                }))
            }
            Expr::Extract { vector, index } => {
                let d = self.of(vector)?;
                Ok(d.and_then(|d| self.map(d, span, |x| Expr::Extract { vector: x, index })))
            }
            Expr::Splat { value: v, size } => {
                let d = self.of(v)?;
                Ok(d.and_then(|d| self.map(d, span, |x| Expr::Splat { value: x, size })))
            }
            Expr::Compose(parts) => {
                let mut ds = Vec::with_capacity(parts.len());
                for &p in &parts {
                    ds.push(self.of(p)?);
                }
                if ds.iter().all(Option::is_none) {
                    return Ok(None);
                }
                let mut axes = [Vec::new(), Vec::new()];
                for (&p, d) in parts.iter().zip(ds) {
                    let [dx, dy] = self.parts(d, p);
                    axes[0].push(dx);
                    axes[1].push(dy);
                }
                let [xs, ys] = axes;
                let dx = self.em.emit(Expr::Compose(xs), span);
                let dy = self.em.emit(Expr::Compose(ys), span);
                Ok(Some([dx, dy]))
            }
            Expr::Select {
                cond,
                accept,
                reject,
            } if uniform(self.em, cond) => {
                let (a, r) = (self.of(accept)?, self.of(reject)?);
                if a.is_none() && r.is_none() {
                    return Ok(None);
                }
                let [ax, ay] = self.parts(a, accept);
                let [rx, ry] = self.parts(r, reject);
                let dx = self.em.emit(
                    Expr::Select {
                        cond,
                        accept: ax,
                        reject: rx,
                    },
                    span,
                );
                let dy = self.em.emit(
                    Expr::Select {
                        cond,
                        accept: ay,
                        reject: ry,
                    },
                    span,
                );
                Ok(Some([dx, dy]))
            }
            _ => Err(h),
        }
    }
}
