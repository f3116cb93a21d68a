//! Unit tests of the syntax stage: the lexer, the grammar, and every lexical and syntax error
//! with its code and span. `print` renders expressions fully parenthesized, so that precedence
//! and associativity can be asserted as text.

mod errors;
mod lexer;
mod parser;
mod print;

use super::ast::File;
use super::parse_str;
use crate::diag::Diagnostic;
use crate::span::FileId;

const FILE: FileId = FileId(7);

/// Parses `text`, which must be free of errors.
fn parse_ok(text: &str) -> File {
    let (ast, diagnostics) = parse_str(FILE, text);
    let messages: Vec<String> = diagnostics
        .iter()
        .map(|d| format!("{} {}", d.code.as_str(), d.message))
        .collect();
    assert!(
        messages.is_empty(),
        "unexpected diagnostics for {text:?}: {messages:#?}"
    );
    ast.expect("an AST when there are no diagnostics")
}

/// The diagnostics of `text`, which must have some, and no AST.
fn errors_of(text: &str) -> Vec<Diagnostic> {
    let (ast, diagnostics) = parse_str(FILE, text);
    assert!(!diagnostics.is_empty(), "expected an error for {text:?}");
    assert!(ast.is_none(), "no AST when there are errors");
    diagnostics.into_vec()
}

/// The first diagnostic of `text`.
fn first_error(text: &str) -> Diagnostic {
    errors_of(text).remove(0)
}
