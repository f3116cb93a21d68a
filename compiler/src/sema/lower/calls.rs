//! Calls: the built-in functions with their signatures (scalar arguments broadcasting over
//! vectors for the componentwise ones), `select`, `fwidth` and `sample` (through symbolic
//! derivatives), and the inlining of user functions, whose parameters are bound to the
//! argument values so that each call site is checked on its own (a `pow` exponent parameter
//! must then receive a uniform).

use super::{BindKind, Frame, Lowerer, type_of};
use crate::diag::{Code, Diagnostic};
use crate::ir::{Builtin, ConstValue, Expr, Type, Uniformity};
use crate::sema::deriv;
use crate::sema::items::{ItemId, ItemKind};
use crate::sema::names;
use crate::sema::val::{Repr, Val};
use crate::span::Span;
use crate::syntax::ast::{self, Ident};

/// The built-ins sema expands itself, beside [`Builtin`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Callee {
    Builtin(Builtin),
    Select,
    Fwidth,
}

impl Callee {
    fn from_name(name: &str) -> Option<Callee> {
        match name {
            "select" => Some(Callee::Select),
            "fwidth" => Some(Callee::Fwidth),
            _ => Builtin::from_name(name).map(Callee::Builtin),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Callee::Builtin(b) => b.name(),
            Callee::Select => "select",
            Callee::Fwidth => "fwidth",
        }
    }

    fn arity(self) -> usize {
        use Builtin::*;
        match self {
            Callee::Select => 3,
            Callee::Fwidth => 1,
            Callee::Builtin(b) => match b {
                Abs | Floor | Fract | Sqrt | InverseSqrt | Sin | Cos | Length | Normalize => 1,
                Min | Max | Step | Pow | Dot | Cross | Reflect | Sample => 2,
                Clamp | Mix | Smoothstep => 3,
            },
        }
    }

    /// The forms it takes, in the language's words.
    fn signature(self) -> String {
        use Builtin::*;
        let name = self.name();
        match self {
            Callee::Select => "`select(a, b, cond)`: `a` and `b` of one type, `cond` a `bool`".into(),
            Callee::Fwidth => "`fwidth(v)`: `v` a `float`, `vec2` or `vec3`".into(),
            Callee::Builtin(b) => match b {
                Abs | Floor | Fract | Sqrt | InverseSqrt | Sin | Cos | Length | Normalize => {
                    format!("`{name}(x)`: `x` a `float`, `vec2` or `vec3`")
                }
                Min | Max => format!(
                    "`{name}(a, b)`: `float`s or vectors of one size; a `float` beside a vector applies to every component"
                ),
                Clamp => "`clamp(x, lo, hi)`: `float`s or vectors of one size, e.g. `clamp(vec3, float, float)`".into(),
                Mix => "`mix(a, b, t)`: `float`s or vectors of one size, e.g. `mix(vec3, vec3, float)`".into(),
                Step => "`step(edge, x)`: `float`s or vectors of one size, e.g. `step(float, vec3)`".into(),
                Smoothstep => "`smoothstep(e0, e1, x)`: `float`s or vectors of one size, e.g. `smoothstep(float, float, vec3)`".into(),
                Pow => "`pow(x, n)`: `x` a `float`, `vec2` or `vec3`; `n` a constant or uniform `int` ≥ 0".into(),
                Dot => "`dot(a, b)`: two vectors of one size (or two `float`s)".into(),
                Cross => "`cross(a, b)`: two `vec3`s".into(),
                Reflect => "`reflect(i, n)`: two values of one type (`float`, `vec2` or `vec3`)".into(),
                Sample => "`sample(tex, uv)`: `tex` a `texture` parameter, `uv` a `vec2`".into(),
            },
        }
    }
}

impl<'p> Lowerer<'p> {
    pub fn call(&mut self, callee: &Ident, args: &'p [ast::Expr], span: Span) -> Option<Val> {
        if let Some(builtin) = Callee::from_name(&callee.name) {
            return self.builtin_call(builtin, args, span);
        }
        if let Some(i) = self.find_binding(&callee.name) {
            // The arguments are checked (and their names counted as read) all the same.
            let _ = self.lower_args(args);
            let b = &self.body.frame.bindings[i];
            let d = Diagnostic::new(
                Code::NotAValue,
                callee.span,
                format!("`{}` is a local value, not a function", callee.name),
            )
            .with_secondary(b.span, "defined here");
            return self.fail(d);
        }
        let file = self.body.frame.file;
        let found = self.items.lookup(file, &callee.name).to_vec();
        if !matches!(found[..], [item] if matches!(self.items.get(item), ItemKind::Function(_))) {
            let _ = self.lower_args(args);
        }
        match found[..] {
            [] => {
                let fns: Vec<&str> = self
                    .items
                    .visible_names(file)
                    .chain(Builtin::ALL.iter().map(|b| b.name()))
                    .chain(["select", "fwidth"])
                    .collect();
                let mut d = Diagnostic::new(
                    Code::UnknownFunction,
                    callee.span,
                    format!("there is no function `{}`", callee.name),
                )
                .with_label("not defined");
                if let Some(s) = names::suggest(&callee.name, fns) {
                    d = d.with_note(format!("did you mean `{s}`?"));
                }
                self.fail(d)
            }
            [item] => match self.items.get(item) {
                ItemKind::Function(f) => self.inline(item, f, args, span),
                kind => {
                    let d = Diagnostic::new(
                        Code::NotAValue,
                        callee.span,
                        format!("`{}` is {}, not a function", callee.name, kind.describe()),
                    )
                    .with_secondary(self.items.name(item).span, "defined here");
                    self.fail(d)
                }
            },
            _ => {
                let d = self.items.ambiguity(&callee.name, callee.span, &found);
                self.fail(d)
            }
        }
    }

    fn lower_args(&mut self, args: &'p [ast::Expr]) -> Option<Vec<Val>> {
        let vals: Vec<Option<Val>> = args.iter().map(|a| self.expr(a)).collect();
        vals.into_iter().collect()
    }

    fn builtin_call(&mut self, callee: Callee, args: &'p [ast::Expr], span: Span) -> Option<Val> {
        let vals = self.lower_args(args);
        if args.len() != callee.arity() {
            let n = callee.arity();
            let d = Diagnostic::new(
                Code::WrongArgumentCount,
                span,
                format!(
                    "`{}` takes {n} argument{}, but {} {} given",
                    callee.name(),
                    if n == 1 { "" } else { "s" },
                    args.len(),
                    if args.len() == 1 { "was" } else { "were" }
                ),
            )
            .with_note(callee.signature());
            return self.fail(d);
        }
        let vals = vals?;
        let bad = |arg: usize, message: String| {
            Diagnostic::new(Code::BadArgument, args[arg].span, message)
                .with_label(format!("this is a `{}`", vals[arg].ty))
                .with_note(callee.signature())
        };
        use Builtin::*;
        match callee {
            Callee::Select => self.select_call(vals, args, span, callee),
            Callee::Fwidth => {
                let v = vals[0];
                let v = self.coerce(v, Type::Float, args[0].span).unwrap_or(v);
                if !v.ty.is_float_like() {
                    return self.fail(bad(
                        0,
                        format!(
                            "`fwidth` takes a `float`, `vec2` or `vec3`, not a `{}`",
                            v.ty
                        ),
                    ));
                }
                self.fwidth(v, args[0].span, span)
            }
            Callee::Builtin(Pow) => self.pow_call(vals, args, span, callee),
            Callee::Builtin(Sample) => self.sample_call(vals, args, span, callee),
            Callee::Builtin(Dot | Reflect) => {
                let [a, b] = self.same_float_types(&vals, args, callee)?[..] else {
                    return None;
                };
                let fun = if callee == Callee::Builtin(Dot) {
                    Dot
                } else {
                    Reflect
                };
                let ty = if fun == Dot { Type::Float } else { a.ty };
                Some(self.mk(ty, &[a, b], span, |h| Expr::Call {
                    fun,
                    args: h.to_vec(),
                }))
            }
            Callee::Builtin(Cross) => {
                if let Some(i) = vals.iter().position(|v| v.ty != Type::Vec3) {
                    let message = format!("`cross` takes two `vec3`s, not a `{}`", vals[i].ty);
                    return self.fail(bad(i, message));
                }
                Some(self.mk(Type::Vec3, &vals, span, |h| Expr::Call {
                    fun: Cross,
                    args: h.to_vec(),
                }))
            }
            Callee::Builtin(fun @ (Length | Normalize)) => {
                let v = self
                    .coerce(vals[0], Type::Float, args[0].span)
                    .unwrap_or(vals[0]);
                if !v.ty.is_float_like() {
                    return self.fail(bad(
                        0,
                        format!(
                            "`{}` takes a `float`, `vec2` or `vec3`, not a `{}`",
                            fun.name(),
                            v.ty
                        ),
                    ));
                }
                let ty = if fun == Length { Type::Float } else { v.ty };
                Some(self.mk(ty, &[v], span, |h| Expr::Call {
                    fun,
                    args: h.to_vec(),
                }))
            }
            Callee::Builtin(fun) => self.componentwise(fun, vals, args, span, callee),
        }
    }

    /// Arguments made floats (integer literals converted), each checked to be float-like.
    fn floats(&mut self, vals: &[Val], args: &[ast::Expr], callee: Callee) -> Option<Vec<Val>> {
        let mut out = Vec::with_capacity(vals.len());
        for (i, (&v, a)) in vals.iter().zip(args).enumerate() {
            let v = self.coerce(v, Type::Float, a.span).unwrap_or(v);
            if !v.ty.is_float_like() {
                let mut d = Diagnostic::new(
                    Code::BadArgument,
                    a.span,
                    format!(
                        "argument {} of `{}` must be a `float`, `vec2` or `vec3`, not a `{}`",
                        i + 1,
                        callee.name(),
                        v.ty
                    ),
                )
                .with_label(format!("this is a `{}`", v.ty))
                .with_note(callee.signature());
                if v.ty == Type::Int {
                    d = d.with_note(format!(
                        "convert it: `float({})`",
                        super::expr::source_hint(a)
                    ));
                }
                return self.fail(d);
            }
            out.push(v);
        }
        Some(out)
    }

    fn same_float_types(
        &mut self,
        vals: &[Val],
        args: &[ast::Expr],
        callee: Callee,
    ) -> Option<Vec<Val>> {
        let vals = self.floats(vals, args, callee)?;
        if vals.iter().any(|v| v.ty != vals[0].ty) {
            let types: Vec<&str> = vals.iter().map(|v| v.ty.as_str()).collect();
            let d = Diagnostic::new(
                Code::BadArgument,
                args[1].span,
                format!(
                    "`{}` takes two values of one type, not `{}`",
                    callee.name(),
                    types.join("` and `")
                ),
            )
            .with_note(callee.signature());
            return self.fail(d);
        }
        Some(vals)
    }

    /// A componentwise built-in: scalars broadcast over the vectors among the arguments.
    fn componentwise(
        &mut self,
        fun: Builtin,
        vals: Vec<Val>,
        args: &[ast::Expr],
        span: Span,
        callee: Callee,
    ) -> Option<Val> {
        let vals = self.floats(&vals, args, callee)?;
        let size = vals.iter().map(|v| v.ty.components()).max().unwrap_or(1);
        let ty = Type::float_with(size).expect("1 to 3 components");
        if let Some(i) = vals.iter().position(|v| v.ty != Type::Float && v.ty != ty) {
            let d = Diagnostic::new(
                Code::BadArgument,
                args[i].span,
                format!(
                    "`{}` cannot combine a `{}` and a `{ty}`",
                    fun.name(),
                    vals[i].ty
                ),
            )
            .with_label(format!("this is a `{}`", vals[i].ty))
            .with_note(callee.signature());
            return self.fail(d);
        }
        let vals: Vec<Val> = vals
            .into_iter()
            .zip(args)
            .map(|(v, a)| self.broadcast(v, ty, a.span))
            .collect();
        Some(self.mk(ty, &vals, span, |h| Expr::Call {
            fun,
            args: h.to_vec(),
        }))
    }

    fn pow_call(
        &mut self,
        vals: Vec<Val>,
        args: &[ast::Expr],
        span: Span,
        callee: Callee,
    ) -> Option<Val> {
        let x = self.floats(&vals[..1], &args[..1], callee)?[0];
        let n = vals[1];
        if n.ty != Type::Int {
            let d = Diagnostic::new(
                Code::BadArgument,
                args[1].span,
                format!("the exponent of `pow` must be an `int`, not a `{}`", n.ty),
            )
            .with_label(format!("this is a `{}`", n.ty))
            .with_note(callee.signature());
            return self.fail(d);
        }
        if n.uni == Uniformity::Varying {
            return self.fail(varying_int(args[1].span, "the exponent of `pow`"));
        }
        if let Some(ConstValue::Int(k)) = self.const_of(n)
            && k < 0
        {
            let d = Diagnostic::new(
                Code::NegativeExponent,
                args[1].span,
                format!("the exponent of `pow` is {k}, but it must be 0 or more"),
            )
            .with_note("for a negative power, divide: `1.0 / pow(x, n)`");
            return self.fail(d);
        }
        Some(self.mk(x.ty, &[x, n], span, |h| Expr::Call {
            fun: Builtin::Pow,
            args: h.to_vec(),
        }))
    }

    fn select_call(
        &mut self,
        vals: Vec<Val>,
        args: &[ast::Expr],
        span: Span,
        callee: Callee,
    ) -> Option<Val> {
        let (mut a, mut b, cond) = (vals[0], vals[1], vals[2]);
        if cond.ty != Type::Bool {
            let d = Diagnostic::new(
                Code::BadArgument,
                args[2].span,
                format!(
                    "the condition of `select` must be a `bool`, not a `{}`",
                    cond.ty
                ),
            )
            .with_note(callee.signature());
            return self.fail(d);
        }
        if a.ty != b.ty {
            if let Some(x) = self.coerce(a, b.ty, args[0].span) {
                a = x;
            } else if let Some(y) = self.coerce(b, a.ty, args[1].span) {
                b = y;
            }
        }
        if a.ty != b.ty || a.ty == Type::Texture {
            let d = Diagnostic::new(
                Code::BadArgument,
                span,
                format!(
                    "`select` chooses between two values of one type, not a `{}` and a `{}`",
                    a.ty, b.ty
                ),
            )
            .with_secondary(args[0].span, format!("this is a `{}`", a.ty))
            .with_secondary(args[1].span, format!("this is a `{}`", b.ty))
            .with_note(callee.signature());
            return self.fail(d);
        }
        if a.ty == Type::Int && cond.uni == Uniformity::Varying {
            return self.fail(varying_int(span, "this `select`"));
        }
        Some(self.mk(a.ty, &[cond, b, a], span, |h| Expr::Select {
            cond: h[0],
            accept: h[1],
            reject: h[2],
        }))
    }

    /// `fwidth(v)` through symbolic derivatives.
    fn fwidth(&mut self, v: Val, arg_span: Span, span: Span) -> Option<Val> {
        let (Repr::Ir(h), true, false) = (v.repr, self.body.emit, self.body.aborted) else {
            return Some(Val::opaque(v.ty, v.uni));
        };
        match deriv::derivative(&mut self.body.em, h) {
            Ok(d) => {
                let w = deriv::fwidth(&mut self.body.em, d, v.ty, span);
                Some(self.val_of(w))
            }
            Err(culprit) => {
                let culprit_span = self.body.em.span(culprit);
                let mut d = Diagnostic::new(
                    Code::NoScreenDerivative,
                    arg_span,
                    "fwidth needs a value with screen-space derivatives: `screen`, a `perspective` varying, or a uniform scaling/offset of one",
                )
                .with_label("this has no screen-space derivative")
                .with_note("a SIMD array has no neighbor pixels to difference: derivatives follow from a value's plane equations only");
                if culprit_span != arg_span {
                    let why = match self.body.em.value(culprit).expr {
                        Expr::Param(p) => format!(
                            "`{}` is a varying without `perspective`",
                            self.body.em.params()[p].name
                        ),
                        Expr::Input(input) => format!("`{}` has no derivative here", input.name()),
                        _ => "this has no screen-space derivative".to_string(),
                    };
                    d = d.with_secondary(culprit_span, why);
                }
                self.fail(d)
            }
        }
    }

    fn sample_call(
        &mut self,
        vals: Vec<Val>,
        args: &[ast::Expr],
        span: Span,
        callee: Callee,
    ) -> Option<Val> {
        let (tex, uv) = (vals[0], vals[1]);
        if tex.ty != Type::Texture {
            let d = Diagnostic::new(
                Code::BadArgument,
                args[0].span,
                format!(
                    "the first argument of `sample` must be a `texture`, not a `{}`",
                    tex.ty
                ),
            )
            .with_note(callee.signature());
            return self.fail(d);
        }
        if uv.ty != Type::Vec2 {
            let d = Diagnostic::new(
                Code::BadArgument,
                args[1].span,
                format!("texture coordinates must be a `vec2`, not a `{}`", uv.ty),
            )
            .with_note(callee.signature());
            return self.fail(d);
        }
        let (Repr::Ir(h), true, false) = (uv.repr, self.body.emit, self.body.aborted) else {
            return Some(Val::opaque(Type::Vec3, tex.uni.max(uv.uni)));
        };
        match deriv::derivative(&mut self.body.em, h) {
            Ok(d) => {
                let w = deriv::fwidth(&mut self.body.em, d, Type::Vec2, args[1].span);
                let footprint = self.val_of(w);
                Some(
                    self.mk(Type::Vec3, &[tex, uv, footprint], span, |h| Expr::Call {
                        fun: Builtin::Sample,
                        args: h.to_vec(),
                    }),
                )
            }
            Err(_) => {
                let d = Diagnostic::new(
                    Code::NoDerivatives,
                    args[1].span,
                    "these texture coordinates have no screen-space derivatives, so the finest MIP level is used",
                )
                .with_note("compute `uv` from `screen` or a `perspective` varying to get filtering");
                self.report(d);
                Some(self.mk(Type::Vec3, &[tex, uv], span, |h| Expr::Call {
                    fun: Builtin::Sample,
                    args: h.to_vec(),
                }))
            }
        }
    }

    /// Inlines a call of the user function `id`.
    fn inline(
        &mut self,
        id: ItemId,
        f: &'p ast::Function,
        args: &'p [ast::Expr],
        span: Span,
    ) -> Option<Val> {
        let vals = self.lower_args(args);
        if args.len() != f.params.len() {
            let n = f.params.len();
            let d = Diagnostic::new(
                Code::WrongArgumentCount,
                span,
                format!(
                    "`{}` takes {n} argument{}, but {} {} given",
                    f.name.name,
                    if n == 1 { "" } else { "s" },
                    args.len(),
                    if args.len() == 1 { "was" } else { "were" }
                ),
            )
            .with_secondary(f.name.span, "defined here");
            return self.fail(d);
        }
        let vals = vals?;
        let mut bound = Vec::with_capacity(vals.len());
        for (i, ((v, a), p)) in vals.into_iter().zip(args).zip(&f.params).enumerate() {
            let ty = type_of(p.ty.name);
            match self.coerce(v, ty, a.span) {
                Some(v) => bound.push(v.hard()),
                None => {
                    let d = Diagnostic::new(
                        Code::TypeMismatch,
                        a.span,
                        format!(
                            "argument {} of `{}` must be a `{ty}`, not a `{}`",
                            i + 1,
                            f.name.name,
                            v.ty
                        ),
                    )
                    .with_label(format!("this is a `{}`", v.ty))
                    .with_secondary(p.span, "the parameter is declared here");
                    return self.fail(d);
                }
            }
        }
        if self.recursive.contains(&id) || self.body.inlining.contains(&id) {
            return None;
        }
        let frame = Frame::new(id.file, type_of(f.ret.name), format!("`{}`", f.name.name));
        let caller = std::mem::replace(&mut self.body.frame, frame);
        self.body.inlining.push(id);
        self.push_scope();
        for (p, v) in f.params.iter().zip(bound) {
            self.bind(&p.name, BindKind::FnParam, Some(v));
        }
        self.block(&f.body);
        self.pop_scope();
        self.body.inlining.pop();
        let callee = std::mem::replace(&mut self.body.frame, caller);
        callee.result.map(Val::hard)
    }
}

/// E0400 for an `int` that would vary per pixel.
pub fn varying_int(span: Span, what: &str) -> Diagnostic {
    Diagnostic::new(
        Code::VaryingInUniformPosition,
        span,
        format!("{what} would give an `int` that varies per pixel"),
    )
    .with_label("this depends on a per-pixel value")
    .with_note("`int` values are compile-time or uniform; compute per-pixel values in `float`")
}
