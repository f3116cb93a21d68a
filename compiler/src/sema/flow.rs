//! The static path check of every body: each path through a surface or function must end in a
//! `return` (E0500, at the end of the body), and statements after a `return` that every path
//! reaches are never run (W0002). Like Rust's, the check is structural: an `if` returns when
//! both its branches do, a `for` never counts (its trip count may be zero), and conditions are
//! not evaluated, so the verdict does not depend on constant values.

use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::span::Span;
use crate::syntax::ast::{self, Block, StmtKind};

pub fn check_file(file: &ast::File, diags: &mut Diagnostics) {
    for item in &file.items {
        let (body, ret) = match item {
            ast::Item::Function(f) => (&f.body, f.ret),
            ast::Item::Surface(s) => (&s.body, s.ret),
            ast::Item::Const(_) | ast::Item::Import(_) => continue,
        };
        if !block_returns(body, diags) {
            let end = body.span.end as usize;
            let closing = Span::new(body.span.file, end.saturating_sub(1), end);
            diags.push(
                Diagnostic::new(
                    Code::MissingReturn,
                    closing,
                    "not every path returns a value",
                )
                .with_label(format!(
                    "the body can reach its end without returning a `{}`",
                    ret.name.as_str()
                ))
                .with_note("end every path with `return EXPR;`"),
            );
        }
    }
}

/// Whether every path through `block` returns; reports unreachable statements on the way.
pub fn block_returns(block: &Block, diags: &mut Diagnostics) -> bool {
    let mut returned_at: Option<Span> = None;
    for stmt in &block.stmts {
        if let Some(ret) = returned_at {
            let last = block.stmts.last().map_or(stmt.span, |s| s.span);
            diags.push(
                Diagnostic::new(
                    Code::UnreachableCode,
                    stmt.span.to(last),
                    "unreachable code",
                )
                .with_label("this is never run")
                .with_secondary(ret, "every path returns before this"),
            );
            return true;
        }
        if stmt_returns(&stmt.kind, diags) {
            returned_at = Some(stmt.span);
        }
    }
    returned_at.is_some()
}

fn stmt_returns(kind: &StmtKind, diags: &mut Diagnostics) -> bool {
    match kind {
        StmtKind::Return { .. } => true,
        StmtKind::Block(b) => block_returns(b, diags),
        StmtKind::If {
            then, otherwise, ..
        } => {
            let t = block_returns(then, diags);
            let e = otherwise.as_ref().is_some_and(|b| block_returns(b, diags));
            t && e
        }
        StmtKind::For { body, .. } => {
            block_returns(body, diags);
            false
        }
        StmtKind::Let { .. } | StmtKind::Var { .. } | StmtKind::Assign { .. } => false,
    }
}
