//! Expressions: literals, names (locals, parameters, inputs, constants), constructors,
//! swizzles; operators are in [`super::ops`], calls in [`super::calls`].

use super::{Lowerer, Purpose};
use crate::diag::{Code, Diagnostic};
use crate::ir::{ConstValue, Expr, Type, Uniformity};
use crate::sema::items::ItemKind;
use crate::sema::names;
use crate::sema::val::Val;
use crate::span::Span;
use crate::syntax::ast::{self, ExprKind, Ident, TypeName};

impl<'p> Lowerer<'p> {
    pub fn expr(&mut self, e: &'p ast::Expr) -> Option<Val> {
        self.count_work(e.span);
        match &e.kind {
            ExprKind::Int(i) => {
                let v = self.literal(ConstValue::Int(*i), e.span);
                Some(Val { soft: true, ..v })
            }
            ExprKind::Float(x) => Some(self.literal(ConstValue::Float(*x), e.span)),
            ExprKind::Bool(b) => Some(self.literal(ConstValue::Bool(*b), e.span)),
            ExprKind::Name(id) => self.name(id),
            ExprKind::Construct { ty, args } => self.construct(ty.name, ty.span, args, e.span),
            ExprKind::Call { callee, args } => self.call(callee, args, e.span),
            ExprKind::Swizzle { base, components } => {
                let b = self.expr(base)?;
                self.swizzle(b, components, e.span)
            }
            ExprKind::Unary { op, operand } => {
                let v = self.expr(operand)?;
                self.unary(*op, v, operand.span, e.span)
            }
            ExprKind::Binary { op, lhs, rhs } => {
                let l = self.expr(lhs);
                let r = self.expr(rhs);
                self.binary(*op, (l?, lhs), (r?, rhs), e.span)
            }
            ExprKind::Paren(inner) => self.expr(inner),
        }
    }

    /// The value a name stands for.
    fn name(&mut self, id: &Ident) -> Option<Val> {
        if let Some(i) = self.find_binding(&id.name) {
            let b = &mut self.body.frame.bindings[i];
            b.used = true;
            return b.val;
        }
        if let Some(input) = names::input(&id.name) {
            if matches!(self.body.purpose, Purpose::Const { .. }) {
                let d = Diagnostic::new(
                    Code::NotConstant,
                    id.span,
                    format!("`{}` is a per-pixel input, not a constant", id.name),
                )
                .with_label("not known at compile time");
                return self.fail(d);
            }
            return Some(self.leaf(Expr::Input(input), input.ty(), Uniformity::Varying, id.span));
        }
        let file = self.body.frame.file;
        match self.items.lookup(file, &id.name) {
            [] => {
                if let Purpose::Const { params } = &self.body.purpose
                    && params.contains(&id.name)
                {
                    let d = Diagnostic::new(
                        Code::NotConstant,
                        id.span,
                        format!("`{}` is a parameter, not a constant", id.name),
                    )
                    .with_label("not known at compile time")
                    .with_note("ranges and defaults are built from literals and constants");
                    return self.fail(d);
                }
                if names::is_builtin_function(&id.name) {
                    let d = Diagnostic::new(
                        Code::NotAValue,
                        id.span,
                        format!("`{}` is a built-in function, not a value", id.name),
                    )
                    .with_note(format!("call it: `{}(..)`", id.name));
                    return self.fail(d);
                }
                let d = self.unknown_name(id);
                self.fail(d)
            }
            [item] => match self.items.get(*item) {
                ItemKind::Const(_) => {
                    let c = self.const_value(*item, Some(id.span))?;
                    Some(self.literal(c, id.span))
                }
                kind => {
                    let d = Diagnostic::new(
                        Code::NotAValue,
                        id.span,
                        format!("`{}` is {}, not a value", id.name, kind.describe()),
                    )
                    .with_secondary(self.items.name(*item).span, "defined here");
                    self.fail(d)
                }
            },
            many => {
                let d = self.items.ambiguity(&id.name, id.span, many);
                self.fail(d)
            }
        }
    }

    fn unknown_name(&self, id: &Ident) -> Diagnostic {
        let file = self.body.frame.file;
        let locals = self.body.frame.bindings.iter().map(|b| b.name.as_str());
        let inputs = crate::ir::Input::ALL.iter().map(|i| i.name());
        let candidates: Vec<&str> = locals
            .chain(inputs)
            .chain(self.items.visible_names(file))
            .collect();
        let mut d = Diagnostic::new(
            Code::UnknownName,
            id.span,
            format!("`{}` is not defined", id.name),
        )
        .with_label("not found in this scope");
        if let Some(s) = names::suggest(&id.name, candidates) {
            d = d.with_note(format!("did you mean `{s}`?"));
        }
        d
    }

    /// `float(..)`, `vec2(..)`, `vec3(..)`.
    fn construct(
        &mut self,
        ty: TypeName,
        ty_span: Span,
        args: &'p [ast::Expr],
        span: Span,
    ) -> Option<Val> {
        let vals: Vec<Option<Val>> = args.iter().map(|a| self.expr(a)).collect();
        let vals: Vec<Val> = vals.into_iter().collect::<Option<_>>()?;
        match ty {
            TypeName::Float => self.construct_float(&vals, args, span),
            TypeName::Vec2 | TypeName::Vec3 => {
                let size = if ty == TypeName::Vec2 { 2 } else { 3 };
                self.construct_vector(size, vals, args, span)
            }
            other => {
                let d = Diagnostic::new(
                    Code::TypeMismatch,
                    ty_span,
                    format!("there is no `{}(..)` conversion", other.as_str()),
                )
                .with_note("values are built with `float(i)`, `vec2(..)` and `vec3(..)`");
                self.fail(d)
            }
        }
    }

    fn construct_float(&mut self, vals: &[Val], args: &[ast::Expr], span: Span) -> Option<Val> {
        let [v] = vals else {
            let d = Diagnostic::new(
                Code::WrongArgumentCount,
                span,
                format!(
                    "`float(..)` takes one argument, but {} were given",
                    vals.len()
                ),
            );
            return self.fail(d);
        };
        match v.ty {
            Type::Float => Some(v.hard()),
            Type::Int => Some(self.mk(Type::Float, &[*v], span, |h| Expr::Unary {
                op: crate::ir::UnaryOp::IntToFloat,
                arg: h[0],
            })),
            other => {
                let d = Diagnostic::new(
                    Code::TypeMismatch,
                    args[0].span,
                    format!("`float(..)` converts an `int`, not a `{other}`"),
                );
                self.fail(d)
            }
        }
    }

    fn construct_vector(
        &mut self,
        size: usize,
        vals: Vec<Val>,
        args: &[ast::Expr],
        span: Span,
    ) -> Option<Val> {
        let ty = Type::float_with(size).expect("vec2 or vec3");
        let mut parts = Vec::with_capacity(vals.len());
        for (v, a) in vals.into_iter().zip(args) {
            match self.coerce(v, Type::Float, a.span) {
                Some(f) if v.ty == Type::Int => parts.push(f),
                _ if v.ty.is_float_like() => parts.push(v),
                _ => {
                    let mut d = Diagnostic::new(
                        Code::TypeMismatch,
                        a.span,
                        format!(
                            "a `{ty}` is built from `float`s and vectors, not a `{}`",
                            v.ty
                        ),
                    )
                    .with_label(format!("this is a `{}`", v.ty));
                    if v.ty == Type::Int {
                        d = d.with_note(format!("convert it: `float({})`", source_hint(a)));
                    }
                    return self.fail(d);
                }
            }
        }
        let given: usize = parts.iter().map(|v| v.ty.components()).sum();
        if let [single] = parts[..] {
            if single.ty == Type::Float {
                return Some(self.mk(ty, &[single], span, |h| Expr::Splat {
                    value: h[0],
                    size: size as u8,
                }));
            }
            if single.ty == ty {
                return Some(single.hard());
            }
        }
        if given != size {
            let d = Diagnostic::new(
                Code::ConstructorSize,
                span,
                format!(
                    "a `{ty}` has {size} components, but these arguments give {given}"
                ),
            )
            .with_note(format!(
                "give {size} components in all (`float`s and vectors), or one `float` for every component"
            ));
            return self.fail(d);
        }
        let mut scalars = Vec::with_capacity(size);
        for p in parts {
            if p.ty == Type::Float {
                scalars.push(p);
            } else {
                for i in 0..p.ty.components() {
                    scalars.push(self.extract(p, i as u8, span));
                }
            }
        }
        Some(self.mk(ty, &scalars, span, |h| Expr::Compose(h.to_vec())))
    }

    pub fn extract(&mut self, v: Val, index: u8, span: Span) -> Val {
        self.mk(Type::Float, &[v], span, |h| Expr::Extract {
            vector: h[0],
            index,
        })
    }

    /// `base.xyz`.
    pub fn swizzle(&mut self, base: Val, comps: &Ident, span: Span) -> Option<Val> {
        let indices = match swizzle_indices(base.ty, comps) {
            Ok(indices) => indices,
            Err(d) => return self.fail(d),
        };
        Some(self.select_components(base, &indices, span))
    }

    /// The components `indices` of `base`, as a float or vector.
    pub fn select_components(&mut self, base: Val, indices: &[u8], span: Span) -> Val {
        if let [i] = indices {
            return self.extract(base, *i, span);
        }
        let identity = indices.len() == base.ty.components()
            && indices.iter().enumerate().all(|(k, &i)| k == i as usize);
        if identity {
            return base.hard();
        }
        let parts: Vec<Val> = indices
            .iter()
            .map(|&i| self.extract(base, i, span))
            .collect();
        let ty = Type::float_with(parts.len()).expect("at most 3 components");
        self.mk(ty, &parts, span, |h| Expr::Compose(h.to_vec()))
    }
}

/// The component indices a swizzle names on a value of type `ty`.
pub fn swizzle_indices(ty: Type, comps: &Ident) -> Result<Vec<u8>, Diagnostic> {
    let bad = |message: String| Diagnostic::new(Code::BadSwizzle, comps.span, message);
    if !matches!(ty, Type::Vec2 | Type::Vec3) {
        return Err(bad(format!("a `{ty}` has no components"))
            .with_label(format!("`.{}` needs a vector", comps.name)));
    }
    let size = ty.components();
    let letters: Vec<char> = comps.name.chars().collect();
    if letters.len() > 3 {
        return Err(bad(format!(
            "`.{}` selects {} components; a swizzle selects 1 to 3",
            comps.name,
            letters.len()
        )));
    }
    let mut indices = Vec::with_capacity(letters.len());
    for c in letters {
        let i = match c {
            'x' => 0,
            'y' => 1,
            'z' => 2,
            _ => {
                return Err(bad(format!("`{c}` is not a component"))
                    .with_label(format!("`.{}` is not a swizzle", comps.name))
                    .with_note("components are `x`, `y` and `z`"));
            }
        };
        if i >= size {
            return Err(bad(format!("a `{ty}` has no component `{c}`"))
                .with_label(format!("a `{ty}` has components {}", component_names(size))));
        }
        indices.push(i as u8);
    }
    Ok(indices)
}

fn component_names(size: usize) -> &'static str {
    if size == 2 {
        "`x` and `y`"
    } else {
        "`x`, `y` and `z`"
    }
}

/// How to name an operand in a hint: its name when it is one, else `..`.
pub fn source_hint(e: &ast::Expr) -> String {
    match &e.kind {
        ExprKind::Name(id) => id.name.clone(),
        ExprKind::Paren(inner) => source_hint(inner),
        _ => "..".to_string(),
    }
}
