//! Helpers shared by the compiler's integration tests: parameters, one-pixel inputs, and a
//! generator of random well-formed surfaces built with the IR builder.

#![allow(dead_code)]

use ppsl_compiler::ir::builder::Builder;
use ppsl_compiler::ir::{
    BinaryOp, Builtin, ConstValue, Expr, Handle, Input, Param, ParamKind, ParamRange, Surface,
    Type, UnaryOp, Value,
};
use ppsl_compiler::span::Span;

pub fn param(name: &str, kind: ParamKind, ty: Type) -> Param {
    Param {
        name: name.into(),
        span: Span::default(),
        kind,
        ty,
        range: None,
        perspective: false,
        default: None,
    }
}

pub fn uniform(name: &str, value: ConstValue) -> Param {
    let mut p = param(name, ParamKind::Uniform, value.ty());
    p.default = Some(value);
    p
}

pub fn varying(name: &str, ty: Type, lo: f64, hi: f64) -> Param {
    let mut p = param(name, ParamKind::Varying, ty);
    p.range = Some(ParamRange::Interval { lo, hi });
    p
}

pub use ppsl_compiler::interp::Rng;

/// The parameters of random surfaces: varyings of every type (one perspective), uniforms of
/// every type.
pub fn random_params() -> Vec<Param> {
    let mut uv = varying("uv", Type::Vec2, 0.0, 1.0);
    uv.perspective = true;
    let mut light = uniform("L", ConstValue::Vec3([0.0, 0.6, 0.8]));
    light.range = Some(ParamRange::Unit);
    vec![
        varying("a", Type::Float, -1.0, 1.0),
        varying("b", Type::Float, 0.0, 2.0),
        varying("N", Type::Vec3, -1.0, 1.0),
        uv,
        uniform("k", ConstValue::Float(0.75)),
        light,
        uniform("n", ConstValue::Int(5)),
        uniform("flag", ConstValue::Bool(true)),
        uniform("m", ConstValue::Int(-7)),
    ]
}

/// Builds a random surface of `steps` operations over [`random_params`]. With `tame`, only
/// operations whose results stay bounded and well conditioned on bounded inputs are used
/// (divisions by `1 + |y|`, square roots of `|x|`, `pow` with small exponents), so that a
/// finite-precision backend can be compared against a tolerance.
pub struct SurfaceGen<'r> {
    pub rng: &'r mut Rng,
    pub b: Builder,
    pub floats: Vec<Handle<Value>>,
    pub vec2s: Vec<Handle<Value>>,
    pub vec3s: Vec<Handle<Value>>,
    pub bools: Vec<Handle<Value>>,
    pub ints: Vec<Handle<Value>>,
    pub tame: bool,
}

fn s() -> Span {
    Span::default()
}

impl<'r> SurfaceGen<'r> {
    pub fn new(rng: &'r mut Rng, tame: bool) -> Self {
        let mut g = SurfaceGen {
            rng,
            b: Builder::new(random_params()),
            floats: Vec::new(),
            vec2s: Vec::new(),
            vec3s: Vec::new(),
            bools: Vec::new(),
            ints: Vec::new(),
            tame,
        };
        for p in 0..g.b.params.len() {
            let h = g.b.emit(Expr::Param(p), s());
            g.file(h);
        }
        for input in Input::ALL {
            if g.rng.chance(0.5) {
                let h = g.b.emit(Expr::Input(input), s());
                g.file(h);
            }
        }
        for lit in [0.5, -2.0, 0.0, 1.0] {
            let h = g.b.float(lit, s());
            g.file(h);
        }
        let two = g.b.literal(ConstValue::Int(2), s());
        g.file(two);
        for axis in [ppsl_compiler::ir::Axis::X, ppsl_compiler::ir::Axis::Y] {
            let h = g.b.emit(Expr::Derivative { param: 3, axis }, s());
            g.file(h);
        }
        g
    }

    fn file(&mut self, h: Handle<Value>) {
        match self.b.ty(h) {
            Type::Float => self.floats.push(h),
            Type::Vec2 => self.vec2s.push(h),
            Type::Vec3 => self.vec3s.push(h),
            Type::Bool => self.bools.push(h),
            Type::Int => self.ints.push(h),
            Type::Texture => {}
        }
    }

    fn pick(&mut self, ty: Type) -> Handle<Value> {
        let pool = match ty {
            Type::Float => &self.floats,
            Type::Vec2 => &self.vec2s,
            Type::Vec3 => &self.vec3s,
            Type::Bool => &self.bools,
            Type::Int => &self.ints,
            Type::Texture => unreachable!(),
        };
        // Favour recent values, so that chains get deep.
        let n = pool.len();
        let i = if self.rng.chance(0.6) {
            n - 1 - self.rng.below(n.min(4))
        } else {
            self.rng.below(n)
        };
        pool[i]
    }

    fn emit(&mut self, expr: Expr) -> Handle<Value> {
        let h = self.b.emit(expr, s());
        self.file(h);
        h
    }

    fn float_ty(&mut self) -> Type {
        [Type::Float, Type::Float, Type::Vec2, Type::Vec3][self.rng.below(4)]
    }

    fn call(&mut self, fun: Builtin, args: Vec<Handle<Value>>) -> Handle<Value> {
        self.emit(Expr::Call { fun, args })
    }

    /// A value of type `ty` that stays in [-2, 2]: a clamp of something.
    fn bounded(&mut self, ty: Type) -> Handle<Value> {
        let x = self.pick(ty);
        let lo = self.splat_of(-2.0, ty);
        let hi = self.splat_of(2.0, ty);
        self.call(Builtin::Clamp, vec![x, lo, hi])
    }

    fn splat_of(&mut self, x: f64, ty: Type) -> Handle<Value> {
        let f = self.b.float(x, s());
        if ty == Type::Float {
            f
        } else {
            self.b.emit(
                Expr::Splat {
                    value: f,
                    size: ty.components() as u8,
                },
                s(),
            )
        }
    }

    /// One random operation.
    pub fn step(&mut self) {
        let ty = self.float_ty();
        match self.rng.below(22) {
            0 => {
                let (x, y) = (self.pick(ty), self.pick(ty));
                let op = [BinaryOp::Add, BinaryOp::Sub, BinaryOp::Mul][self.rng.below(3)];
                let r = self.emit(Expr::Binary { op, lhs: x, rhs: y });
                if self.tame {
                    self.bounded_after(r, ty);
                }
            }
            1 => {
                let x = self.pick(ty);
                let y = self.pick(ty);
                let y = if self.tame {
                    let a = self.call(Builtin::Abs, vec![y]);
                    let one = self.splat_of(1.0, ty);
                    self.b.emit(
                        Expr::Binary {
                            op: BinaryOp::Add,
                            lhs: a,
                            rhs: one,
                        },
                        s(),
                    )
                } else {
                    y
                };
                let r = self.emit(Expr::Binary {
                    op: BinaryOp::Div,
                    lhs: x,
                    rhs: y,
                });
                if self.tame {
                    self.bounded_after(r, ty);
                }
            }
            2 => {
                let x = self.pick(ty);
                self.emit(Expr::Unary {
                    op: UnaryOp::Neg,
                    arg: x,
                });
            }
            3 => {
                let (x, y) = (self.pick(Type::Float), self.pick(Type::Float));
                let op = [
                    BinaryOp::Lt,
                    BinaryOp::Le,
                    BinaryOp::Gt,
                    BinaryOp::Ge,
                    BinaryOp::Eq,
                    BinaryOp::Ne,
                ][self.rng.below(6)];
                self.emit(Expr::Binary { op, lhs: x, rhs: y });
            }
            4 => {
                let (x, y) = (self.pick(Type::Bool), self.pick(Type::Bool));
                let op =
                    [BinaryOp::And, BinaryOp::Or, BinaryOp::Eq, BinaryOp::Ne][self.rng.below(4)];
                self.emit(Expr::Binary { op, lhs: x, rhs: y });
                let z = self.pick(Type::Bool);
                self.emit(Expr::Unary {
                    op: UnaryOp::Not,
                    arg: z,
                });
            }
            5 => {
                let c = self.pick(Type::Bool);
                let (x, y) = (self.pick(ty), self.pick(ty));
                self.emit(Expr::Select {
                    cond: c,
                    accept: x,
                    reject: y,
                });
            }
            6 => {
                // Int arithmetic and comparisons (uniform), and float(i).
                let (x, y) = (self.pick(Type::Int), self.pick(Type::Int));
                let op =
                    [BinaryOp::Add, BinaryOp::Sub, BinaryOp::Mul, BinaryOp::Div][self.rng.below(4)];
                let i = self.emit(Expr::Binary { op, lhs: x, rhs: y });
                let i = if self.tame {
                    // Keep ints small: i - (i / 8) * 8 is in (-8, 8).
                    let eight = self.b.literal(ConstValue::Int(8), s());
                    let q = self.b.emit(
                        Expr::Binary {
                            op: BinaryOp::Div,
                            lhs: i,
                            rhs: eight,
                        },
                        s(),
                    );
                    let q8 = self.b.emit(
                        Expr::Binary {
                            op: BinaryOp::Mul,
                            lhs: q,
                            rhs: eight,
                        },
                        s(),
                    );
                    self.emit(Expr::Binary {
                        op: BinaryOp::Sub,
                        lhs: i,
                        rhs: q8,
                    })
                } else {
                    i
                };
                let c = self.pick(Type::Int);
                self.emit(Expr::Binary {
                    op: BinaryOp::Lt,
                    lhs: i,
                    rhs: c,
                });
                self.emit(Expr::Unary {
                    op: UnaryOp::IntToFloat,
                    arg: i,
                });
                self.emit(Expr::Unary {
                    op: UnaryOp::Neg,
                    arg: c,
                });
            }
            7 => {
                let parts: Vec<_> = (0..2 + self.rng.below(2))
                    .map(|_| self.pick(Type::Float))
                    .collect();
                self.emit(Expr::Compose(parts));
            }
            8 => {
                let v = self.pick(Type::Float);
                let size = 2 + self.rng.below(2) as u8;
                self.emit(Expr::Splat { value: v, size });
            }
            9 => {
                let vt = [Type::Vec2, Type::Vec3][self.rng.below(2)];
                let v = self.pick(vt);
                let index = self.rng.below(vt.components()) as u8;
                self.emit(Expr::Extract { vector: v, index });
            }
            10 => {
                let fun = [
                    Builtin::Abs,
                    Builtin::Floor,
                    Builtin::Fract,
                    Builtin::Sin,
                    Builtin::Cos,
                ][self.rng.below(5)];
                let x = if self.tame {
                    self.bounded(ty)
                } else {
                    self.pick(ty)
                };
                self.call(fun, vec![x]);
            }
            11 => {
                let x = self.pick(ty);
                let x = if self.tame {
                    self.call(Builtin::Abs, vec![x])
                } else {
                    x
                };
                self.call(Builtin::Sqrt, vec![x]);
            }
            12 => {
                let x = self.pick(ty);
                let x = if self.tame {
                    let a = self.call(Builtin::Abs, vec![x]);
                    let one = self.splat_of(0.25, ty);
                    self.b.emit(
                        Expr::Binary {
                            op: BinaryOp::Add,
                            lhs: a,
                            rhs: one,
                        },
                        s(),
                    )
                } else {
                    x
                };
                let r = self.call(Builtin::InverseSqrt, vec![x]);
                let _ = r;
            }
            13 => {
                let fun = [Builtin::Min, Builtin::Max, Builtin::Step][self.rng.below(3)];
                let (x, y) = (self.pick(ty), self.pick(ty));
                self.call(fun, vec![x, y]);
            }
            14 => {
                let fun = [Builtin::Clamp, Builtin::Mix, Builtin::Smoothstep][self.rng.below(3)];
                let (x, y) = (self.pick(ty), self.pick(ty));
                let z = if fun == Builtin::Mix && self.tame {
                    self.bounded(ty)
                } else {
                    self.pick(ty)
                };
                let r = self.call(fun, vec![x, y, z]);
                if self.tame && fun == Builtin::Mix {
                    self.bounded_after(r, ty);
                }
            }
            15 => {
                let x = if self.tame {
                    self.bounded(ty)
                } else {
                    self.pick(ty)
                };
                let n = if self.tame {
                    let k = self.rng.below(6) as i64;
                    self.b.literal(ConstValue::Int(k), s())
                } else {
                    self.pick(Type::Int)
                };
                let n = if self.rng.chance(0.3) {
                    self.b.emit(Expr::Param(6), s())
                } else {
                    n
                };
                let r = self.call(Builtin::Pow, vec![x, n]);
                if self.tame {
                    self.bounded_after(r, ty);
                }
            }
            16 => {
                let vt = [Type::Vec2, Type::Vec3][self.rng.below(2)];
                let (x, y) = (self.pick(vt), self.pick(vt));
                let r = self.call(Builtin::Dot, vec![x, y]);
                if self.tame {
                    self.bounded_after(r, Type::Float);
                }
            }
            17 => {
                let (x, y) = (self.pick(Type::Vec3), self.pick(Type::Vec3));
                let r = self.call(Builtin::Cross, vec![x, y]);
                if self.tame {
                    self.bounded_after(r, Type::Vec3);
                }
            }
            18 => {
                let vt = [Type::Vec2, Type::Vec3][self.rng.below(2)];
                let x = self.pick(vt);
                let r = self.call(Builtin::Length, vec![x]);
                if self.tame {
                    self.bounded_after(r, Type::Float);
                }
            }
            19 => {
                let vt = [Type::Vec2, Type::Vec3][self.rng.below(2)];
                let x = self.pick(vt);
                let x = if self.tame {
                    // Bounded away from zero length: x + (sign-free offset) keeps
                    // normalize well conditioned.
                    let off = self.splat_of(3.0, vt);
                    let c = self.bounded_from(x, vt);
                    self.b.emit(
                        Expr::Binary {
                            op: BinaryOp::Add,
                            lhs: c,
                            rhs: off,
                        },
                        s(),
                    )
                } else {
                    x
                };
                self.call(Builtin::Normalize, vec![x]);
            }
            20 => {
                let vt = [Type::Vec2, Type::Vec3][self.rng.below(2)];
                let (x, y) = (self.pick(vt), self.pick(vt));
                let r = self.call(Builtin::Reflect, vec![x, y]);
                if self.tame {
                    self.bounded_after(r, vt);
                }
            }
            _ => {
                // Uniform-only arithmetic, which binding folds.
                let k = self.b.emit(Expr::Param(4), s());
                let l = self.b.emit(Expr::Param(5), s());
                let kk = self.b.emit(Expr::Splat { value: k, size: 3 }, s());
                let m = self.emit(Expr::Binary {
                    op: BinaryOp::Mul,
                    lhs: kk,
                    rhs: l,
                });
                let _ = m;
            }
        }
    }

    fn bounded_from(&mut self, x: Handle<Value>, ty: Type) -> Handle<Value> {
        let lo = self.splat_of(-2.0, ty);
        let hi = self.splat_of(2.0, ty);
        self.b.emit(
            Expr::Call {
                fun: Builtin::Clamp,
                args: vec![x, lo, hi],
            },
            s(),
        )
    }

    /// Replaces the newest value of its pool by a clamp of it, so values stay bounded.
    fn bounded_after(&mut self, r: Handle<Value>, ty: Type) {
        let c = self.bounded_from(r, ty);
        self.file(c);
    }

    /// Finishes with a float or vec3 output made from the newest values.
    pub fn finish(mut self) -> Surface {
        let out = if self.rng.chance(0.5) {
            let x = self.pick(Type::Float);
            let y = self.pick(Type::Float);
            self.emit(Expr::Binary {
                op: BinaryOp::Add,
                lhs: x,
                rhs: y,
            })
        } else {
            self.pick(Type::Vec3)
        };
        let ty = self.b.ty(out);
        self.b.finish("random".into(), s(), ty, out)
    }
}

/// A random surface of `steps` operations.
pub fn random_surface(seed: u64, steps: usize, tame: bool) -> Surface {
    let mut rng = Rng::new(seed);
    let mut g = SurfaceGen::new(&mut rng, tame);
    for _ in 0..steps {
        g.step();
    }
    g.finish()
}
