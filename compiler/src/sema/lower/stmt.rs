//! Statements, and the compile-time resolution of all control flow into straight-line SSA:
//!
//! - **if**: on a constant condition only the taken branch is emitted (the other is checked);
//!   otherwise both branches are walked from the same state and every binding they left
//!   different is merged with `select(cond, then, else)`, so a `var` assigned under a varying
//!   condition becomes varying.
//! - **return**: the frame keeps the mask of pixels that have returned and what they
//!   returned; `return e` sets `result = select(returned, result, e)` and marks all pixels as
//!   returned. Merging two branches merges masks and results the same way. A binding's value
//!   for pixels that have returned is never observed again, so later assignments need no
//!   select on the mask (the result for those pixels is already fixed), and a branch that
//!   returned everywhere contributes nothing to the merge.
//! - **for**: unrolled. Constant bounds unroll exactly; a uniform bound unrolls to the most
//!   iterations its declared range allows, each guarded by the uniform condition `i < B`
//!   (which binding the uniforms folds). The trip count is checked against the limit before
//!   anything is unrolled.

use super::calls::varying_int;
use super::expr::swizzle_indices;
use super::{BindKind, LoopInfo, Lowerer};
use crate::diag::{Code, Diagnostic};
use crate::ir::{self, ConstValue, Expr, Handle, ParamRange, Type, Uniformity, Value};
use crate::sema::names;
use crate::sema::val::{Mask, Val};
use crate::span::Span;
use crate::syntax::ast::{self, AssignOp, BinaryOp, Block, Ident, Stmt, StmtKind};

/// The state an `if` merges: the bindings open at the `if`, and the return state.
struct State {
    vals: Vec<Option<Val>>,
    returned: Mask,
    result: Option<Val>,
}

impl<'p> Lowerer<'p> {
    pub fn block(&mut self, b: &'p Block) {
        self.push_scope();
        self.stmts(&b.stmts);
        self.pop_scope();
    }

    fn stmts(&mut self, stmts: &'p [Stmt]) {
        let emit = self.body.emit;
        for s in stmts {
            // After every pixel has returned, the rest is only checked (W0002 comes from the
            // static path check when that is visible in the source).
            if self.body.frame.returned == Mask::All(true) {
                self.body.emit = false;
            }
            self.stmt(s);
        }
        self.body.emit = emit;
    }

    fn stmt(&mut self, s: &'p Stmt) {
        match &s.kind {
            StmtKind::Let { name, ty, value } => self.local(name, *ty, value, BindKind::Let),
            StmtKind::Var { name, ty, value } => self.local(name, *ty, value, BindKind::Var),
            StmtKind::Assign { place, op, value } => self.assign(place, *op, value, s.span),
            StmtKind::If {
                cond,
                then,
                otherwise,
            } => self.if_stmt(cond, then, otherwise.as_ref()),
            StmtKind::For {
                var,
                start,
                end,
                body,
            } => {
                let header = Span::new(s.span.file, s.span.start as usize, end.span.end as usize);
                self.for_stmt(var, start, end, body, header);
            }
            StmtKind::Return { value } => self.ret(value, s.span),
            StmtKind::Block(b) => self.block(b),
        }
    }

    fn local(
        &mut self,
        name: &Ident,
        ty: Option<ast::TypeExpr>,
        value: &'p ast::Expr,
        kind: BindKind,
    ) {
        self.check_name(name, "local");
        let v = self.expr(value);
        let v = match (v, ty) {
            (Some(v), Some(t)) => {
                let want = super::type_of(t.name);
                match self.coerce(v, want, value.span) {
                    Some(v) => Some(v),
                    None => {
                        let d = Diagnostic::new(
                            Code::TypeMismatch,
                            value.span,
                            format!(
                                "`{}` is declared a `{want}`, but its value is a `{}`",
                                name.name, v.ty
                            ),
                        )
                        .with_label(format!("this is a `{}`", v.ty))
                        .with_secondary(t.span, "declared here");
                        self.fail(d)
                    }
                }
            }
            (v, _) => v,
        };
        self.bind(name, kind, v.map(Val::hard));
    }

    fn assign(&mut self, place: &'p ast::Place, op: AssignOp, value: &'p ast::Expr, span: Span) {
        let rhs = self.expr(value);
        let name = &place.name;
        let Some(index) = self.find_binding(&name.name) else {
            self.assign_to_non_local(name);
            return;
        };
        let binding = &self.body.frame.bindings[index];
        let what = match binding.kind {
            BindKind::Var => None,
            BindKind::Let => Some(("a `let`", "declare it with `var` to change it")),
            BindKind::LoopVar => Some(("the loop variable", "copy it into a `var` to change it")),
            BindKind::FnParam | BindKind::SurfaceParam => {
                Some(("a parameter", "copy it into a `var` to change it"))
            }
        };
        if let Some((what, hint)) = what {
            let d = Diagnostic::new(
                Code::AssignToImmutable,
                place.span,
                format!("`{}` is {what} and cannot be assigned", name.name),
            )
            .with_secondary(binding.span, "defined here")
            .with_note(hint);
            self.report(d);
            return;
        }
        let (Some(old), Some(rhs)) = (binding.val, rhs) else {
            self.body.frame.bindings[index].val = None;
            return;
        };
        let new = match &place.components {
            None => self.assign_whole(name, old, op, rhs, value, span),
            Some(comps) => self.assign_components(name, comps, old, op, rhs, value, span),
        };
        self.body.frame.bindings[index].val = new.map(Val::hard);
    }

    fn assign_to_non_local(&mut self, name: &Ident) {
        let file = self.body.frame.file;
        let what = if names::input(&name.name).is_some() {
            Some("a built-in input")
        } else {
            match self.items.lookup(file, &name.name) {
                [] => None,
                [item] => Some(self.items.get(*item).describe()),
                _ => Some("defined by several items"),
            }
        };
        let d = match what {
            Some(what) => Diagnostic::new(
                Code::AssignToImmutable,
                name.span,
                format!("`{}` is {what} and cannot be assigned", name.name),
            )
            .with_note("only a `var` can be assigned"),
            None => Diagnostic::new(
                Code::UnknownName,
                name.span,
                format!("`{}` is not defined", name.name),
            )
            .with_note(format!("declare it first: `var {} = ..;`", name.name)),
        };
        self.report(d);
    }

    /// The value `op` makes of `old` and `rhs`: `rhs` itself for `=`.
    fn combine(
        &mut self,
        op: AssignOp,
        old: Val,
        old_span: Span,
        rhs: Val,
        value: &'p ast::Expr,
        span: Span,
    ) -> Option<Val> {
        let bop = match op {
            AssignOp::Set => return Some(rhs),
            AssignOp::Add => BinaryOp::Add,
            AssignOp::Sub => BinaryOp::Sub,
            AssignOp::Mul => BinaryOp::Mul,
            AssignOp::Div => BinaryOp::Div,
        };
        self.binary_spans(
            bop,
            (old, old_span, None),
            (rhs, value.span, Some(value)),
            span,
        )
    }

    fn assign_whole(
        &mut self,
        name: &Ident,
        old: Val,
        op: AssignOp,
        rhs: Val,
        value: &'p ast::Expr,
        span: Span,
    ) -> Option<Val> {
        let new = self.combine(op, old, name.span, rhs, value, span)?;
        match self.coerce(new, old.ty, value.span) {
            Some(v) => Some(v),
            None => {
                let mut d = Diagnostic::new(
                    Code::TypeMismatch,
                    value.span,
                    format!(
                        "`{}` is a `{}`; it cannot be assigned a `{}`",
                        name.name, old.ty, new.ty
                    ),
                )
                .with_label(format!("this makes a `{}`", new.ty));
                if old.ty == Type::Int && new.ty == Type::Float {
                    d = d.with_note(format!(
                        "declare it a float: `var {}: float = ..;`",
                        name.name
                    ));
                }
                self.fail(d)
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn assign_components(
        &mut self,
        name: &Ident,
        comps: &Ident,
        old: Val,
        op: AssignOp,
        rhs: Val,
        value: &'p ast::Expr,
        span: Span,
    ) -> Option<Val> {
        let indices = match swizzle_indices(old.ty, comps) {
            Ok(i) => i,
            Err(d) => return self.fail(d),
        };
        if let Some(i) = (1..indices.len()).find(|&i| indices[..i].contains(&indices[i])) {
            let c = comps.name.chars().nth(i).unwrap_or('x');
            let d = Diagnostic::new(
                Code::BadSwizzle,
                comps.span,
                format!("`.{}` assigns the component `{c}` twice", comps.name),
            );
            return self.fail(d);
        }
        let part_ty = Type::float_with(indices.len()).expect("1 to 3 components");
        let current = self.select_components(old, &indices, comps.span);
        let new_part = self.combine(op, current, comps.span, rhs, value, span)?;
        let Some(new_part) = self.coerce(new_part, part_ty, value.span) else {
            let d = Diagnostic::new(
                Code::TypeMismatch,
                value.span,
                format!(
                    "`{}.{}` is a `{part_ty}`; it cannot be assigned a `{}`",
                    name.name, comps.name, new_part.ty
                ),
            )
            .with_label(format!("this makes a `{}`", new_part.ty));
            return self.fail(d);
        };
        let mut parts = Vec::with_capacity(old.ty.components());
        for i in 0..old.ty.components() as u8 {
            let part = match indices.iter().position(|&k| k == i) {
                Some(_) if indices.len() == 1 => new_part,
                Some(k) => self.extract(new_part, k as u8, span),
                None => self.extract(old, i, span),
            };
            parts.push(part);
        }
        Some(self.mk(old.ty, &parts, span, |h| Expr::Compose(h.to_vec())))
    }

    // ----- if -----

    fn if_stmt(&mut self, cond: &'p ast::Expr, then: &'p Block, otherwise: Option<&'p Block>) {
        let c = self.expr(cond);
        let c = match c {
            Some(c) if c.ty == Type::Bool => Some(c),
            Some(c) => {
                let d = Diagnostic::new(
                    Code::TypeMismatch,
                    cond.span,
                    format!("an `if` condition must be a `bool`, not a `{}`", c.ty),
                )
                .with_label(format!("this is a `{}`", c.ty));
                self.report(d);
                None
            }
            None => None,
        };
        let walk_else = |s: &mut Self| {
            if let Some(b) = otherwise {
                s.block(b);
            }
        };
        match c.map(|c| (c, self.const_of(c))) {
            None => {
                self.check_only(|s| s.block(then));
                self.check_only(walk_else);
            }
            Some((_, Some(ConstValue::Bool(taken)))) => {
                if taken {
                    self.block(then);
                    self.check_only(walk_else);
                } else {
                    self.check_only(|s| s.block(then));
                    walk_else(self);
                }
            }
            Some((c, _)) => self.branch(c, cond.span, |s| s.block(then), walk_else),
        }
    }

    fn state(&self, n: usize) -> State {
        State {
            vals: self.body.frame.bindings[..n]
                .iter()
                .map(|b| b.val)
                .collect(),
            returned: self.body.frame.returned,
            result: self.body.frame.result,
        }
    }

    fn restore(&mut self, s: &State) {
        for (b, v) in self.body.frame.bindings.iter_mut().zip(&s.vals) {
            b.val = *v;
        }
        self.body.frame.returned = s.returned;
        self.body.frame.result = s.result;
    }

    /// Walks both sides of a condition that is not known at compile time and merges them.
    fn branch(
        &mut self,
        c: Val,
        cond_span: Span,
        then: impl FnOnce(&mut Self),
        otherwise: impl FnOnce(&mut Self),
    ) {
        let n = self.body.frame.bindings.len();
        let entry = self.state(n);
        then(self);
        let t = self.state(n);
        self.restore(&entry);
        otherwise(self);
        let e = self.state(n);
        self.merge(c, cond_span, t, e);
    }

    fn merge(&mut self, c: Val, cond_span: Span, t: State, e: State) {
        let t_done = t.returned == Mask::All(true);
        let e_done = e.returned == Mask::All(true);
        for (i, (tv, ev)) in t.vals.into_iter().zip(e.vals).enumerate() {
            let merged = match (tv, ev) {
                _ if t_done => ev,
                _ if e_done => tv,
                (Some(a), Some(b)) if a.repr == b.repr && a.ty == b.ty => Some(a),
                (Some(a), Some(b)) => {
                    let binding = &self.body.frame.bindings[i];
                    let what = format!("assigning `{}` under this condition", binding.name);
                    let decl = (binding.span, binding.name.clone());
                    self.merge_select(c, a, b, cond_span, &what, Some(decl))
                }
                _ => None,
            };
            self.body.frame.bindings[i].val = merged;
        }
        self.body.frame.returned = self.merge_mask(c, t.returned, e.returned, cond_span);
        self.body.frame.result = match (t.result, e.result) {
            (Some(a), Some(b)) if a.repr == b.repr => Some(a),
            (Some(a), Some(b)) => {
                let what = format!(
                    "returning from {} under this condition",
                    self.body.frame.owner
                );
                self.merge_select(c, a, b, cond_span, &what, None)
            }
            (a, b) => a.or(b),
        };
    }

    /// `select(c, accept, reject)` where control flow merges; `None` (reported) when that
    /// would make an `int` vary per pixel or choose a texture by a condition.
    fn merge_select(
        &mut self,
        c: Val,
        accept: Val,
        reject: Val,
        span: Span,
        what: &str,
        decl: Option<(Span, String)>,
    ) -> Option<Val> {
        let problem = if accept.ty == Type::Int && c.uni == Uniformity::Varying {
            Some(varying_int(span, what))
        } else if accept.ty == Type::Texture {
            Some(
                Diagnostic::new(
                    Code::TypeMismatch,
                    span,
                    format!("{what} would choose a `texture` by a condition"),
                )
                .with_note("a texture is what a parameter is bound to; choose between the colors `sample` returns instead"),
            )
        } else {
            None
        };
        match problem {
            Some(mut d) => {
                if let Some((at, name)) = decl {
                    d = d.with_secondary(at, format!("`{name}` is declared here"));
                }
                self.fail(d)
            }
            None => Some(self.select(c, accept, reject, span)),
        }
    }

    /// `accept` where `c` holds, `reject` elsewhere.
    fn select(&mut self, c: Val, accept: Val, reject: Val, span: Span) -> Val {
        self.mk(accept.ty, &[c, accept, reject], span, |h| Expr::Select {
            cond: h[0],
            accept: h[1],
            reject: h[2],
        })
    }

    fn mask_val(&mut self, m: Mask, span: Span) -> Val {
        match m {
            Mask::All(b) => self.literal(ConstValue::Bool(b), span),
            Mask::Some(v) => v,
        }
    }

    fn merge_mask(&mut self, c: Val, t: Mask, e: Mask, span: Span) -> Mask {
        if t == e {
            return t;
        }
        let (tv, ev) = (self.mask_val(t, span), self.mask_val(e, span));
        let m = self.select(c, tv, ev, span);
        match self.const_of(m) {
            Some(ConstValue::Bool(b)) => Mask::All(b),
            _ => Mask::Some(m),
        }
    }

    // ----- return -----

    fn ret(&mut self, value: &'p ast::Expr, span: Span) {
        let v = self.expr(value);
        let ret = self.body.frame.ret;
        let v = v.and_then(|v| match self.coerce(v, ret, value.span) {
            Some(v) => Some(v.hard()),
            None => {
                let owner = self.body.frame.owner.clone();
                let d = Diagnostic::new(
                    Code::TypeMismatch,
                    value.span,
                    format!("{owner} returns a `{ret}`, not a `{}`", v.ty),
                )
                .with_label(format!("this is a `{}`", v.ty));
                self.fail(d)
            }
        });
        let frame = &self.body.frame;
        let result = match (frame.returned, frame.result, v) {
            (Mask::All(true), old, _) => old,
            (Mask::All(false), _, v) => v,
            (Mask::Some(m), Some(old), Some(v)) => {
                let what = format!(
                    "returning from {} after a conditional `return`",
                    frame.owner
                );
                self.merge_select(m, old, v, span, &what, None)
            }
            _ => None,
        };
        self.body.frame.result = result;
        self.body.frame.returned = Mask::All(true);
    }

    // ----- for -----

    fn for_stmt(
        &mut self,
        var: &'p Ident,
        start: &'p ast::Expr,
        end: &'p ast::Expr,
        body: &'p Block,
        header: Span,
    ) {
        self.check_name(var, "loop variable");
        let a = self.loop_bound(start);
        let b = self.loop_bound(end);
        let (Some(a), Some(b)) = (a, b) else {
            self.check_loop_body(var, body, Uniformity::Uniform);
            return;
        };
        let uni = a.uni.max(b.uni);
        if !self.body.emit || self.body.aborted || a.handle().is_none() || b.handle().is_none() {
            self.check_loop_body(var, body, uni);
            return;
        }
        let (trips, constant) = match (self.const_of(a), self.const_of(b)) {
            (Some(ConstValue::Int(x)), Some(ConstValue::Int(y))) => {
                (y.saturating_sub(x).max(0), true)
            }
            _ => {
                let ranges = (self.int_range(a), self.int_range(b));
                let (Some((alo, _)), Some((_, bhi))) = ranges else {
                    let (bound, expr) = if ranges.0.is_none() {
                        (a, start)
                    } else {
                        (b, end)
                    };
                    let _ = bound;
                    let d = Diagnostic::new(
                        Code::LoopBoundUnknown,
                        expr.span,
                        "this loop bound has no known range, so the loop cannot be unrolled",
                    )
                    .with_label("a uniform `int` with no declared range")
                    .with_note("declare the uniform's range, e.g. `uniform n: int in [0, 8]`, so the loop unrolls to the most iterations it can have");
                    self.report(d);
                    self.check_loop_body(var, body, uni);
                    return;
                };
                (bhi.saturating_sub(alo).max(0), false)
            }
        };
        let nest = self.body.unrolled.saturating_mul(trips as u64);
        if nest > self.limits.max_unrolled_iterations {
            let limit = self.limits.max_unrolled_iterations;
            let inner = if self.body.loops.is_empty() {
                String::new()
            } else {
                format!(" ({nest} with the loops around it)")
            };
            let d = Diagnostic::new(
                Code::UnrollLimit,
                header,
                format!("the loop over `{}` unrolls to {trips} iterations{inner}, more than the limit of {limit}", var.name),
            )
            .with_label("this loop is too long to unroll")
            .with_note("every loop is unrolled; make it shorter");
            self.report(d);
            self.check_loop_body(var, body, uni);
            return;
        }
        if trips == 0 {
            self.check_loop_body(var, body, uni);
            return;
        }
        let saved = self.body.unrolled;
        self.body.unrolled = nest.max(1);
        self.body.loops.push(LoopInfo {
            var: var.name.clone(),
            header,
        });
        for k in 0..trips {
            if self.body.frame.returned == Mask::All(true) || self.body.aborted {
                break;
            }
            let kv = self.literal(ConstValue::Int(k), header);
            let i = self.mk(Type::Int, &[a, kv], header, |h| Expr::Binary {
                op: ir::BinaryOp::Add,
                lhs: h[0],
                rhs: h[1],
            });
            if constant {
                self.loop_iteration(var, i, body);
                continue;
            }
            let guard = self.mk(Type::Bool, &[i, b], header, |h| Expr::Binary {
                op: ir::BinaryOp::Lt,
                lhs: h[0],
                rhs: h[1],
            });
            match self.const_of(guard) {
                Some(ConstValue::Bool(false)) => break,
                Some(ConstValue::Bool(true)) => self.loop_iteration(var, i, body),
                _ => self.branch(guard, header, |s| s.loop_iteration(var, i, body), |_| {}),
            }
        }
        self.body.loops.pop();
        self.body.unrolled = saved;
    }

    fn loop_bound(&mut self, e: &'p ast::Expr) -> Option<Val> {
        let v = self.expr(e)?;
        if v.ty != Type::Int {
            let d = Diagnostic::new(
                Code::TypeMismatch,
                e.span,
                format!("a loop bound must be an `int`, not a `{}`", v.ty),
            )
            .with_label(format!("this is a `{}`", v.ty));
            return self.fail(d);
        }
        if v.uni == Uniformity::Varying {
            return self.fail(varying_int(e.span, "this loop bound"));
        }
        Some(v.hard())
    }

    fn loop_iteration(&mut self, var: &'p Ident, i: Val, body: &'p Block) {
        self.push_scope();
        self.bind(var, BindKind::LoopVar, Some(i));
        self.block(body);
        self.pop_scope();
    }

    /// Checks a loop body once, with an unknown loop variable.
    fn check_loop_body(&mut self, var: &'p Ident, body: &'p Block, uni: Uniformity) {
        self.check_only(|s| s.loop_iteration(var, Val::opaque(Type::Int, uni), body));
    }

    /// The range of an `int` value, from constants and declared parameter ranges.
    fn int_range(&self, v: Val) -> Option<(i64, i64)> {
        self.int_range_of(v.handle()?, 0)
    }

    fn int_range_of(&self, h: Handle<Value>, depth: usize) -> Option<(i64, i64)> {
        if depth > 64 {
            return None;
        }
        let em = &self.body.em;
        let range = |x| self.int_range_of(x, depth + 1);
        match &em.value(h).expr {
            Expr::Literal(ConstValue::Int(i)) => Some((*i, *i)),
            Expr::Param(p) => match em.params()[*p].range {
                Some(ParamRange::Interval { lo, hi }) if lo.is_finite() && hi.is_finite() => {
                    let (lo, hi) = (lo.ceil() as i64, hi.floor() as i64);
                    (lo <= hi).then_some((lo, hi))
                }
                _ => None,
            },
            Expr::Unary {
                op: ir::UnaryOp::Neg,
                arg,
            } => {
                let (lo, hi) = range(*arg)?;
                Some((hi.checked_neg()?, lo.checked_neg()?))
            }
            Expr::Binary { op, lhs, rhs } => {
                let ((a, b), (c, d)) = (range(*lhs)?, range(*rhs)?);
                match op {
                    ir::BinaryOp::Add => Some((a.checked_add(c)?, b.checked_add(d)?)),
                    ir::BinaryOp::Sub => Some((a.checked_sub(d)?, b.checked_sub(c)?)),
                    ir::BinaryOp::Mul => {
                        let products = [
                            a.checked_mul(c)?,
                            a.checked_mul(d)?,
                            b.checked_mul(c)?,
                            b.checked_mul(d)?,
                        ];
                        Some((*products.iter().min()?, *products.iter().max()?))
                    }
                    _ => None,
                }
            }
            Expr::Select { accept, reject, .. } => {
                let ((a, b), (c, d)) = (range(*accept)?, range(*reject)?);
                Some((a.min(c), b.max(d)))
            }
            _ => None,
        }
    }
}
