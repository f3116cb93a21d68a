//! The [`Emitter`]: a thin layer over [`Builder`] through which sema appends every IR value.
//! It folds values whose operands are literals, simplifies the selects and masks that
//! if-conversion makes (`select(true, a, b) = a`, `select(c, a, a) = a`, `c && true = c`, …),
//! and hash-conses identical values (common subexpression elimination), which keeps unrolled
//! and inlined code small.

use std::collections::HashMap;

use super::fold;
use crate::ir::builder::Builder;
use crate::ir::{BinaryOp, ConstValue, Expr, Handle, Param, Type, UnaryOp, Value};
use crate::span::Span;

/// Appends values to one surface's arena.
#[derive(Debug, Default)]
pub struct Emitter {
    builder: Builder,
    interned: HashMap<Vec<u64>, Handle<Value>>,
}

impl Emitter {
    pub fn new(params: Vec<Param>) -> Self {
        Emitter {
            builder: Builder::new(params),
            interned: HashMap::new(),
        }
    }

    pub fn value(&self, h: Handle<Value>) -> &Value {
        &self.builder.values[h]
    }

    pub fn span(&self, h: Handle<Value>) -> Span {
        self.builder.values.span(h)
    }

    pub fn len(&self) -> usize {
        self.builder.values.len()
    }

    pub fn params(&self) -> &[Param] {
        &self.builder.params
    }

    pub fn into_builder(self) -> Builder {
        self.builder
    }

    /// The literal `h` is, if it is one.
    pub fn literal_of(&self, h: Handle<Value>) -> Option<ConstValue> {
        match self.value(h).expr {
            Expr::Literal(c) => Some(c),
            _ => None,
        }
    }

    pub fn literal(&mut self, c: ConstValue, span: Span) -> Handle<Value> {
        self.emit(Expr::Literal(c), span)
    }

    /// Appends `expr` (or finds an equal value already there).
    pub fn emit(&mut self, expr: Expr, span: Span) -> Handle<Value> {
        if let Some(h) = self.simplify(&expr, span) {
            return h;
        }
        let expr = match fold::fold(&expr, |h| self.literal_of(h)) {
            Some(c) => Expr::Literal(c),
            None => expr,
        };
        let key = key(&expr);
        if let Some(&h) = self.interned.get(&key) {
            return h;
        }
        let h = self.builder.emit(expr, span);
        self.interned.insert(key, h);
        h
    }

    /// Algebraic identities that hold for every input (so folding and the interpreter agree).
    fn simplify(&mut self, expr: &Expr, span: Span) -> Option<Handle<Value>> {
        let lit_bool = |h: Handle<Value>| match self.literal_of(h) {
            Some(ConstValue::Bool(b)) => Some(b),
            _ => None,
        };
        match *expr {
            Expr::Select {
                cond,
                accept,
                reject,
            } => {
                if accept == reject {
                    return Some(accept);
                }
                if let Some(c) = lit_bool(cond) {
                    return Some(if c { accept } else { reject });
                }
                if self.value(accept).ty == Type::Bool {
                    match (lit_bool(accept), lit_bool(reject)) {
                        (Some(true), Some(false)) => return Some(cond),
                        (Some(false), Some(true)) => {
                            return Some(self.emit(
                                Expr::Unary {
                                    op: UnaryOp::Not,
                                    arg: cond,
                                },
                                span,
                            ));
                        }
                        // c ? true : r  =  c || r;   c ? a : false  =  c && a
                        (Some(true), None) => {
                            return Some(self.emit(
                                Expr::Binary {
                                    op: BinaryOp::Or,
                                    lhs: cond,
                                    rhs: reject,
                                },
                                span,
                            ));
                        }
                        (None, Some(false)) => {
                            return Some(self.emit(
                                Expr::Binary {
                                    op: BinaryOp::And,
                                    lhs: cond,
                                    rhs: accept,
                                },
                                span,
                            ));
                        }
                        _ => {}
                    }
                }
                None
            }
            Expr::Binary {
                op: op @ (BinaryOp::And | BinaryOp::Or),
                lhs,
                rhs,
            } => {
                if lhs == rhs {
                    return Some(lhs);
                }
                let absorbing = op == BinaryOp::Or;
                for (a, b) in [(lhs, rhs), (rhs, lhs)] {
                    match lit_bool(a) {
                        Some(v) if v == absorbing => return Some(a),
                        Some(_) => return Some(b),
                        None => {}
                    }
                }
                None
            }
            Expr::Unary {
                op: UnaryOp::Not,
                arg,
            } => match self.value(arg).expr {
                Expr::Unary {
                    op: UnaryOp::Not,
                    arg: inner,
                } => Some(inner),
                _ => None,
            },
            _ => None,
        }
    }
}

/// A hashable encoding of an expression, equal for equal expressions (floats by their bits).
fn key(expr: &Expr) -> Vec<u64> {
    let mut k = Vec::with_capacity(4);
    let push_const = |k: &mut Vec<u64>, c: &ConstValue| match *c {
        ConstValue::Bool(b) => k.extend([0, b as u64]),
        ConstValue::Int(i) => k.extend([1, i as u64]),
        ConstValue::Float(x) => k.extend([2, x.to_bits()]),
        ConstValue::Vec2(v) => k.extend([3, v[0].to_bits(), v[1].to_bits()]),
        ConstValue::Vec3(v) => k.extend([4, v[0].to_bits(), v[1].to_bits(), v[2].to_bits()]),
    };
    match expr {
        Expr::Literal(c) => {
            k.push(0);
            push_const(&mut k, c);
        }
        Expr::Param(p) => k.extend([1, *p as u64]),
        Expr::Input(i) => k.extend([2, *i as u64]),
        Expr::Derivative { param, axis } => k.extend([3, *param as u64, *axis as u64]),
        Expr::Compose(_) => k.push(4),
        Expr::Splat { size, .. } => k.extend([5, *size as u64]),
        Expr::Extract { index, .. } => k.extend([6, *index as u64]),
        Expr::Unary { op, .. } => k.extend([7, *op as u64]),
        Expr::Binary { op, .. } => k.extend([8, *op as u64]),
        Expr::Select { .. } => k.push(9),
        Expr::Call { fun, .. } => k.extend([10, *fun as u64]),
    }
    k.extend(expr.operands().iter().map(|h| h.index() as u64));
    k
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{ParamKind, Uniformity};

    fn param(kind: ParamKind, ty: Type) -> Param {
        Param {
            name: "p".into(),
            span: Span::default(),
            kind,
            ty,
            range: None,
            perspective: false,
            default: None,
        }
    }

    #[test]
    fn identical_values_are_shared_and_constants_fold() {
        let mut em = Emitter::new(vec![param(ParamKind::Varying, Type::Float)]);
        let s = Span::default();
        let p = em.emit(Expr::Param(0), s);
        let one = em.literal(ConstValue::Float(1.0), s);
        let a = em.emit(
            Expr::Binary {
                op: BinaryOp::Add,
                lhs: p,
                rhs: one,
            },
            s,
        );
        let b = em.emit(
            Expr::Binary {
                op: BinaryOp::Add,
                lhs: p,
                rhs: one,
            },
            s,
        );
        assert_eq!(a, b);
        let two = em.emit(
            Expr::Binary {
                op: BinaryOp::Add,
                lhs: one,
                rhs: one,
            },
            s,
        );
        assert_eq!(em.literal_of(two), Some(ConstValue::Float(2.0)));
        assert_eq!(em.len(), 4);
        assert_eq!(em.value(a).uniformity, Uniformity::Varying);
    }

    #[test]
    fn selects_on_known_conditions_disappear() {
        let mut em = Emitter::new(vec![param(ParamKind::Uniform, Type::Bool)]);
        let s = Span::default();
        let c = em.emit(Expr::Param(0), s);
        let t = em.literal(ConstValue::Bool(true), s);
        let f = em.literal(ConstValue::Bool(false), s);
        let same = em.emit(
            Expr::Select {
                cond: c,
                accept: t,
                reject: f,
            },
            s,
        );
        assert_eq!(same, c);
        let picked = em.emit(
            Expr::Select {
                cond: t,
                accept: c,
                reject: f,
            },
            s,
        );
        assert_eq!(picked, c);
        let and = em.emit(
            Expr::Binary {
                op: BinaryOp::And,
                lhs: c,
                rhs: t,
            },
            s,
        );
        assert_eq!(and, c);
    }
}
