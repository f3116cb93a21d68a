//! Lowering bodies to IR: the walker shared by surfaces, inlined functions, the stand-alone
//! check of every function, and constant evaluation. Its state is one [`Body`] (the values
//! emitted so far and the mode) holding one [`Frame`] per function being walked (bindings and
//! the return state); inlining swaps frames, constant evaluation swaps whole bodies.
//!
//! Values are [`Val`]s: an IR handle, or an opaque stand-in when the body is only checked
//! (`emit == false`: an uncalled function, the branch that a constant condition skips, code
//! after a `return`). A failed expression is `None`: its error is reported once, and everything
//! computed from it is quietly `None` too, so one mistake draws one diagnostic.

mod calls;
mod expr;
mod ops;
mod stmt;

use std::collections::{HashMap, HashSet};

use super::emit::Emitter;
use super::items::{ItemId, Items};
use super::limits::Limits;
use super::names;
use super::val::{Mask, Repr, Val};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::ir::dce;
use crate::ir::{self, ConstValue, Expr, Handle, Type, Uniformity, Value};
use crate::span::Span;
use crate::syntax::ast::{self, Ident};

/// What a body is walked for.
#[derive(Debug, Clone, Default)]
pub(super) enum Purpose {
    /// A surface: the IR is the result.
    Surface,
    /// A constant, a range bound or a default: must fold to a literal. `params` are the names
    /// of the surface's parameters, so that a reference to one gets a clear message.
    Const { params: Vec<String> },
    /// A function checked on its own; nothing is kept.
    #[default]
    CheckFunction,
}

/// How a name was bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum BindKind {
    Let,
    Var,
    LoopVar,
    FnParam,
    SurfaceParam,
}

#[derive(Debug, Clone)]
pub(super) struct Binding {
    pub name: String,
    pub span: Span,
    pub kind: BindKind,
    /// `None` once an error made the value unknown.
    pub val: Option<Val>,
    pub used: bool,
}

/// The walk of one function (or surface) body.
#[derive(Debug, Clone)]
pub(super) struct Frame {
    /// Index of the file whose names the body sees.
    pub file: usize,
    pub bindings: Vec<Binding>,
    /// Start of each open scope in `bindings`.
    pub scopes: Vec<usize>,
    /// The pixels that have returned so far.
    pub returned: Mask,
    /// What they returned (meaningless for the others).
    pub result: Option<Val>,
    /// The declared result type.
    pub ret: Type,
    /// "the surface `phong`", "`shade`": what returns, for messages.
    pub owner: String,
}

impl Default for Frame {
    fn default() -> Self {
        Frame::new(0, Type::Float, String::new())
    }
}

impl Frame {
    pub fn new(file: usize, ret: Type, owner: String) -> Self {
        Frame {
            file,
            bindings: Vec::new(),
            scopes: Vec::new(),
            returned: Mask::All(false),
            result: None,
            ret,
            owner,
        }
    }
}

/// An enclosing loop being unrolled.
#[derive(Debug, Clone)]
pub(super) struct LoopInfo {
    pub var: String,
    pub header: Span,
}

#[derive(Debug, Default)]
pub(super) struct Body {
    pub em: Emitter,
    pub purpose: Purpose,
    pub frame: Frame,
    /// Whether values are emitted (else only checked).
    pub emit: bool,
    pub loops: Vec<LoopInfo>,
    /// The product of the trip counts of the loops being unrolled.
    pub unrolled: u64,
    /// The functions being inlined, outermost first.
    pub inlining: Vec<ItemId>,
    /// Set once a size limit was hit: nothing more is emitted.
    pub aborted: bool,
    /// The error count when the body started: unused-value warnings are left out of a body
    /// with errors, where they are mostly consequences.
    pub errors_at_start: usize,
    /// Expression nodes walked.
    pub work: u64,
}

impl Body {
    pub fn new(em: Emitter, purpose: Purpose, frame: Frame, emit: bool) -> Self {
        Body {
            em,
            purpose,
            frame,
            emit,
            loops: Vec::new(),
            unrolled: 1,
            inlining: Vec::new(),
            aborted: false,
            errors_at_start: 0,
            work: 0,
        }
    }
}

enum ConstSlot {
    InProgress,
    Done(Option<ConstValue>),
}

pub(super) struct Lowerer<'p> {
    pub items: Items<'p>,
    pub recursive: HashSet<ItemId>,
    pub limits: Limits,
    diags: Diagnostics,
    /// Errors reported so far, counting repeats that `Diagnostics` folds into one (so that a
    /// surface knows whether anything went wrong while it was built).
    errors_seen: usize,
    consts: HashMap<ItemId, ConstSlot>,
    pub body: Body,
}

impl<'p> Lowerer<'p> {
    pub fn new(
        items: Items<'p>,
        recursive: HashSet<ItemId>,
        limits: Limits,
        diags: Diagnostics,
    ) -> Self {
        Lowerer {
            items,
            recursive,
            limits,
            diags,
            errors_seen: 0,
            consts: HashMap::new(),
            body: Body::default(),
        }
    }

    pub fn finish(self) -> Diagnostics {
        self.diags
    }

    pub fn report(&mut self, mut d: Diagnostic) {
        if d.is_error() {
            self.errors_seen += 1;
        }
        // Messages name types with an article ("a `{ty}`"); `int` takes "an".
        d.message = fix_articles(&d.message);
        d.primary.message = fix_articles(&d.primary.message);
        for l in &mut d.secondary {
            l.message = fix_articles(&l.message);
        }
        for n in &mut d.notes {
            *n = fix_articles(n);
        }
        self.diags.push(d);
    }

    /// Reports `d` and gives the failed value.
    pub fn fail<T>(&mut self, d: Diagnostic) -> Option<T> {
        self.report(d);
        None
    }

    /// Reports E0203 when a user name takes a built-in's.
    pub fn check_name(&mut self, ident: &Ident, what: &str) {
        if let Some(d) = names::shadowing(ident, what) {
            self.report(d);
        }
    }

    // ----- Emitting values -----

    /// A value computed from `operands` (emitted when all are IR values and the body emits;
    /// opaque otherwise). `ty` is the type the language gives it.
    pub fn mk(
        &mut self,
        ty: Type,
        operands: &[Val],
        span: Span,
        build: impl FnOnce(&[Handle<Value>]) -> Expr,
    ) -> Val {
        let uni = operands
            .iter()
            .map(|v| v.uni)
            .max()
            .unwrap_or(Uniformity::Constant);
        if self.body.emit && !self.body.aborted {
            let handles: Option<Vec<Handle<Value>>> = operands.iter().map(|v| v.handle()).collect();
            if let Some(handles) = handles {
                let h = self.body.em.emit(build(&handles), span);
                self.check_size(span);
                return self.val_of(h);
            }
        }
        Val::opaque(ty, uni)
    }

    /// A value with no operands (a literal, a parameter, an input) of the given uniformity.
    pub fn leaf(&mut self, expr: Expr, ty: Type, uni: Uniformity, span: Span) -> Val {
        if self.body.emit && !self.body.aborted {
            let h = self.body.em.emit(expr, span);
            return self.val_of(h);
        }
        Val::opaque(ty, uni)
    }

    pub fn literal(&mut self, c: ConstValue, span: Span) -> Val {
        self.leaf(Expr::Literal(c), c.ty(), Uniformity::Constant, span)
    }

    fn val_of(&self, h: Handle<Value>) -> Val {
        let v = self.body.em.value(h);
        Val {
            ty: v.ty,
            uni: v.uniformity,
            repr: Repr::Ir(h),
            soft: false,
        }
    }

    /// The compile-time value of `v`, if it has one.
    pub fn const_of(&self, v: Val) -> Option<ConstValue> {
        v.handle().and_then(|h| self.body.em.literal_of(h))
    }

    fn check_size(&mut self, span: Span) {
        if self.body.em.len() > self.limits.max_values && !self.body.aborted {
            self.body.aborted = true;
            let limit = self.limits.max_values;
            let d = match self.body.loops.last() {
                Some(l) => Diagnostic::new(
                    Code::UnrollLimit,
                    l.header,
                    format!(
                        "unrolling the loop over `{}` makes more than {limit} values",
                        l.var
                    ),
                )
                .with_label("this loop unrolls past the size limit"),
                None => Diagnostic::new(
                    Code::UnrollLimit,
                    span,
                    format!("the program grows past {limit} values after inlining"),
                )
                .with_label("while computing this"),
            };
            self.report(d.with_note("make the loop shorter or its body smaller"));
        }
    }

    /// Counts one expression node; past the work limit, stops emitting.
    pub fn count_work(&mut self, span: Span) {
        self.body.work += 1;
        if self.body.work > self.limits.max_work && !self.body.aborted {
            self.body.aborted = true;
            let d = Diagnostic::new(
                Code::UnrollLimit,
                span,
                "the program is too large after inlining and unrolling",
            )
            .with_label("the compiler stopped here")
            .with_note("make loops shorter, or call large functions fewer times");
            self.report(d);
        }
    }

    // ----- Scopes and bindings -----

    pub fn push_scope(&mut self) {
        let mark = self.body.frame.bindings.len();
        self.body.frame.scopes.push(mark);
    }

    /// Closes the innermost scope, warning about locals that were never read.
    pub fn pop_scope(&mut self) {
        let mark = self.body.frame.scopes.pop().unwrap_or(0);
        let closed = self.body.frame.bindings.split_off(mark);
        if self.errors_seen > self.body.errors_at_start {
            return;
        }
        for b in closed {
            if b.used || b.name.starts_with('_') {
                continue;
            }
            let d = match b.kind {
                BindKind::Let | BindKind::Var => Diagnostic::new(
                    Code::UnusedVariable,
                    b.span,
                    format!("`{}` is never read", b.name),
                )
                .with_note(format!(
                    "remove it, or name it `_{}` if that is intended",
                    b.name
                )),
                BindKind::SurfaceParam => Diagnostic::new(
                    Code::UnusedParameter,
                    b.span,
                    format!("the parameter `{}` is never read", b.name),
                ),
                BindKind::LoopVar | BindKind::FnParam => continue,
            };
            self.report(d);
        }
    }

    pub fn bind(&mut self, name: &Ident, kind: BindKind, val: Option<Val>) {
        let used = matches!(kind, BindKind::LoopVar | BindKind::FnParam);
        self.body.frame.bindings.push(Binding {
            name: name.name.clone(),
            span: name.span,
            kind,
            val,
            used,
        });
    }

    pub fn find_binding(&self, name: &str) -> Option<usize> {
        self.body
            .frame
            .bindings
            .iter()
            .rposition(|b| b.name == name)
    }

    /// Runs `f` with emission off, then restores every binding and the return state, so that
    /// code is checked without any effect.
    pub fn check_only(&mut self, f: impl FnOnce(&mut Self)) {
        let saved_emit = self.body.emit;
        let vals: Vec<Option<Val>> = self.body.frame.bindings.iter().map(|b| b.val).collect();
        let (returned, result) = (self.body.frame.returned, self.body.frame.result);
        self.body.emit = false;
        f(self);
        self.body.emit = saved_emit;
        for (b, v) in self.body.frame.bindings.iter_mut().zip(vals) {
            b.val = v;
        }
        self.body.frame.returned = returned;
        self.body.frame.result = result;
    }

    // ----- Entry points -----

    /// Checks a function's body on its own, with parameters of unknown uniform values, so that
    /// a function nobody calls is still checked.
    pub fn check_function(&mut self, file: usize, f: &'p ast::Function) {
        let frame = Frame::new(file, type_of(f.ret.name), format!("`{}`", f.name.name));
        self.body = Body::new(Emitter::default(), Purpose::CheckFunction, frame, false);
        self.body.errors_at_start = self.errors_seen;
        self.push_scope();
        let mut seen: Vec<&Ident> = Vec::new();
        for p in &f.params {
            self.check_name(&p.name, "parameter");
            if let Some(first) = seen.iter().find(|i| i.name == p.name.name) {
                let d = duplicate_param(&p.name, first.span);
                self.report(d);
            }
            seen.push(&p.name);
            let ty = type_of(p.ty.name);
            self.bind(
                &p.name,
                BindKind::FnParam,
                Some(Val::opaque(ty, Uniformity::Uniform)),
            );
        }
        self.block(&f.body);
        self.pop_scope();
        self.body = Body::default();
    }

    /// Lowers one surface; `None` when it has errors.
    pub fn surface(&mut self, file: usize, s: &'p ast::Surface) -> Option<ir::Surface> {
        let errors_before = self.errors_seen;
        let params = self.surface_params(file, s);
        // An invalid result type is reported once; the body is checked against it as declared.
        let result = type_of(s.ret.name);
        match s.ret.name {
            ast::TypeName::Float | ast::TypeName::Vec3 => {}
            other => {
                let d = Diagnostic::new(
                    Code::TypeMismatch,
                    s.ret.span,
                    format!("a surface cannot return a `{}`", other.as_str()),
                )
                .with_label("expected `float` or `vec3`")
                .with_note("a surface returns a `float` (an intensity) or a `vec3` (an RGB color)");
                self.report(d);
            }
        }
        let frame = Frame::new(file, result, format!("the surface `{}`", s.name.name));
        self.body = Body::new(Emitter::new(params.clone()), Purpose::Surface, frame, true);
        self.body.errors_at_start = errors_before;
        self.push_scope();
        for (id, (p, decl)) in params.iter().zip(&s.params).enumerate() {
            let uni = match p.kind {
                ir::ParamKind::Uniform => Uniformity::Uniform,
                ir::ParamKind::Varying => Uniformity::Varying,
            };
            let val = self.leaf(Expr::Param(id), p.ty, uni, decl.name.span);
            self.bind(&decl.name, BindKind::SurfaceParam, Some(val));
        }
        self.block(&s.body);
        self.pop_scope();
        let body = std::mem::take(&mut self.body);
        if self.errors_seen > errors_before || body.aborted {
            return None;
        }
        let output = body.frame.result?.handle()?;
        let surface =
            body.em
                .into_builder()
                .finish(s.name.name.clone(), s.name.span, result, output);
        let surface = dce::remove_dead_values(surface);
        // A sema bug, not a user error: fail loudly in debug builds and tests.
        #[cfg(debug_assertions)]
        if let Err(e) = ir::validate::validate(&surface) {
            panic!("sema built invalid IR for `{}`: {e}", surface.name);
        }
        Some(surface)
    }

    /// The value of a `const` item (evaluated once); `use_span` is where it is used.
    pub fn const_value(&mut self, id: ItemId, use_span: Option<Span>) -> Option<ConstValue> {
        match self.consts.get(&id) {
            Some(ConstSlot::Done(v)) => return *v,
            Some(ConstSlot::InProgress) => {
                let name = self.items.name(id);
                let d = Diagnostic::new(
                    Code::NotConstant,
                    use_span.unwrap_or(name.span),
                    format!("the constant `{}` is defined in terms of itself", name.name),
                )
                .with_secondary(name.span, "defined here");
                self.report(d);
                self.consts.insert(id, ConstSlot::Done(None));
                return None;
            }
            None => {}
        }
        self.consts.insert(id, ConstSlot::InProgress);
        let super::items::ItemKind::Const(c) = self.items.get(id) else {
            return None;
        };
        let expected = c.ty.map(|t| type_of(t.name));
        let value = self.const_expr(id.file, &c.value, expected, Vec::new(), || {
            format!("the value of `{}`", c.name.name)
        });
        // A cycle through this constant already stored its verdict.
        if let Some(ConstSlot::Done(v)) = self.consts.get(&id) {
            return *v;
        }
        self.consts.insert(id, ConstSlot::Done(value));
        value
    }

    /// Evaluates `expr` (seen from `file`) at compile time, converted to `expected` when given.
    pub fn const_expr(
        &mut self,
        file: usize,
        expr: &'p ast::Expr,
        expected: Option<Type>,
        params: Vec<String>,
        what: impl FnOnce() -> String,
    ) -> Option<ConstValue> {
        let frame = Frame::new(file, Type::Float, String::new());
        let body = Body::new(Emitter::default(), Purpose::Const { params }, frame, true);
        let saved = std::mem::replace(&mut self.body, body);
        let result = self.const_expr_in_body(expr, expected, what);
        self.body = saved;
        result
    }

    fn const_expr_in_body(
        &mut self,
        expr: &'p ast::Expr,
        expected: Option<Type>,
        what: impl FnOnce() -> String,
    ) -> Option<ConstValue> {
        let v = self.expr(expr)?;
        let v = match expected {
            Some(ty) => match self.coerce(v, ty, expr.span) {
                Some(v) => v,
                None => {
                    let d = Diagnostic::new(
                        Code::TypeMismatch,
                        expr.span,
                        format!("{} must be a `{ty}`, not a `{}`", what(), v.ty),
                    )
                    .with_label(format!("this is a `{}`", v.ty));
                    return self.fail(d);
                }
            },
            None => v,
        };
        if v.ty == Type::Texture {
            let d = Diagnostic::new(
                Code::NotConstant,
                expr.span,
                format!("{} cannot be a `texture`", what()),
            );
            return self.fail(d);
        }
        match self.const_of(v) {
            Some(c) => Some(c),
            None => {
                let d = Diagnostic::new(
                    Code::NotConstant,
                    expr.span,
                    format!("{} must be known at compile time", what()),
                )
                .with_label("this cannot be computed at compile time")
                .with_note("a constant is built from literals, other constants and functions of them, and must be a finite number");
                self.fail(d)
            }
        }
    }
}

fn fix_articles(s: &str) -> String {
    s.replace("a `int`", "an `int`")
        .replace("A `int`", "An `int`")
}

/// The IR type of a type name.
pub(super) fn type_of(name: ast::TypeName) -> Type {
    match name {
        ast::TypeName::Float => Type::Float,
        ast::TypeName::Int => Type::Int,
        ast::TypeName::Bool => Type::Bool,
        ast::TypeName::Vec2 => Type::Vec2,
        ast::TypeName::Vec3 => Type::Vec3,
        ast::TypeName::Texture => Type::Texture,
    }
}

pub(super) fn duplicate_param(name: &Ident, first: Span) -> Diagnostic {
    Diagnostic::new(
        Code::DuplicateDefinition,
        name.span,
        format!("the parameter `{}` is declared twice", name.name),
    )
    .with_label("declared again here")
    .with_secondary(first, "first declared here")
}
