//! Helpers for the grammar's actions: building spanned expression nodes, and the check that
//! comparisons do not chain (`a < b < c`, `a == b == c`, `a < b == c`: E0103), which is
//! reported without stopping the parse.

use super::ast::{BinaryOp, Expr, ExprKind};
use crate::diag::{Code, Diagnostic};
use crate::span::{FileId, Span};

/// A binary expression spanning `[start, end)`.
pub fn binary(file: FileId, start: usize, end: usize, op: BinaryOp, lhs: Expr, rhs: Expr) -> Expr {
    Expr {
        kind: ExprKind::Binary {
            op,
            lhs: Box::new(lhs),
            rhs: Box::new(rhs),
        },
        span: Span::new(file, start, end),
    }
}

/// A comparison; when one of its operands is itself an unparenthesized comparison, an E0103
/// goes to `diagnostics` (once per chain) and the node is built all the same.
pub fn comparison(
    file: FileId,
    diagnostics: &mut Vec<Diagnostic>,
    start: usize,
    end: usize,
    op: BinaryOp,
    lhs: Expr,
    rhs: Expr,
) -> Expr {
    let chained = [&lhs, &rhs]
        .into_iter()
        .find_map(|operand| comparison_op(operand).map(|inner| (operand, inner)));
    if let Some((operand, inner)) = chained {
        // A longer chain (`a < b < c < d`) is reported at its first link only.
        if !has_comparison_operand(operand) {
            let note = if inner == op || (is_ordering(inner) && is_ordering(op)) {
                format!(
                    "to test both, join two comparisons with `&&`: `a {} b && b {} c`",
                    inner.as_str(),
                    op.as_str()
                )
            } else {
                "to compare the result of a comparison, put it in parentheses; to test both, \
                 join them with `&&`"
                    .to_string()
            };
            diagnostics.push(
                Diagnostic::new(
                    Code::ChainedComparison,
                    Span::new(file, start, end),
                    "comparison operators cannot be chained",
                )
                .with_label(format!(
                    "`{}` compares the result of a `{}`",
                    op.as_str(),
                    inner.as_str()
                ))
                .with_note(note),
            );
        }
    }
    binary(file, start, end, op, lhs, rhs)
}

fn comparison_op(expr: &Expr) -> Option<BinaryOp> {
    match &expr.kind {
        ExprKind::Binary { op, .. } if op.is_comparison() => Some(*op),
        _ => None,
    }
}

fn has_comparison_operand(expr: &Expr) -> bool {
    match &expr.kind {
        ExprKind::Binary { lhs, rhs, .. } => {
            comparison_op(lhs).is_some() || comparison_op(rhs).is_some()
        }
        _ => false,
    }
}

fn is_ordering(op: BinaryOp) -> bool {
    matches!(
        op,
        BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge
    )
}
