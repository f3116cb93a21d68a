//! The front end's first stage: source bytes → UTF-8 text → tokens (logos, `token.rs`,
//! `lexer.rs`) → AST (lalrpop, `grammar.lalrpop`), with a byte span on every token and node
//! and a coded diagnostic for every lexical or syntax error.
//!
//! Call [`parse`] (bytes from a file) or [`parse_str`]. The stages, in order, each stopping
//! the parse when it finds errors:
//! 1. UTF-8 check (E0001 at the first bad byte);
//! 2. lexing (E0002–E0007; every lexical error is reported);
//! 3. a nesting-depth bound ([`nesting::MAX_NESTING`], E0104), so that no later recursive walk
//!    of the AST can overflow the stack;
//! 4. parsing: the first syntax error (E0100, E0101, or E0102 for a delimiter still open at the
//!    end of the input), plus every chained comparison (E0103) found before it.
//!
//! `length` is lexed as a keyword, and the grammar accepts it wherever a name is: `length(v)`
//! is an ordinary call (and `let length = …` reaches sema, which rejects shadowing a built-in),
//! while after a parameter's type `length in [a, b]` is a range.
//!
//! # Fuzzing
//!
//! `fuzz/` at the repository root (not a workspace member) holds a `cargo fuzz` target that
//! feeds arbitrary bytes to [`parse`]. It needs a nightly toolchain and `cargo-fuzz`:
//!
//! ```text
//! cargo install cargo-fuzz
//! cd fuzz && cargo +nightly fuzz run parse
//! ```
//!
//! `compiler/tests/syntax_props.rs` checks the same properties (no panic, every span inside
//! the input) with proptest on stable, as part of `cargo test`.

mod actions;
pub mod ast;
mod delimiters;
mod errors;
pub mod lexer;
pub mod nesting;
pub mod token;

#[cfg(test)]
mod tests;

use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::span::{FileId, Span};

lalrpop_util::lalrpop_mod!(
    #[allow(clippy::all, clippy::pedantic, unused_qualifications, unused_parens)]
    grammar,
    "/syntax/grammar.rs"
);

/// Parses one file's bytes. The AST is returned only when there is no error.
pub fn parse(file: FileId, bytes: &[u8]) -> (Option<ast::File>, Diagnostics) {
    match std::str::from_utf8(bytes) {
        Ok(text) => parse_str(file, text),
        Err(error) => {
            let at = error.valid_up_to();
            let len = error.error_len().unwrap_or(bytes.len() - at);
            let diagnostic = Diagnostic::new(
                Code::NotUtf8,
                Span::new(file, at, at + len),
                "this file is not valid UTF-8",
            )
            .with_label(format!(
                "the byte 0x{:02X} cannot appear here in UTF-8 text",
                bytes[at]
            ))
            .with_note("ppsl source files must be UTF-8 text");
            (None, diagnostic.into())
        }
    }
}

/// Parses one file's text. The AST is returned only when there is no error.
pub fn parse_str(file: FileId, text: &str) -> (Option<ast::File>, Diagnostics) {
    let (tokens, lex_errors) = lexer::lex(file, text);
    if !lex_errors.is_empty() {
        return (None, collect(lex_errors));
    }
    if let Err(diagnostic) = nesting::check(file, &tokens) {
        return (None, diagnostic.into());
    }
    let mut diagnostics = Vec::new();
    let result = grammar::FileParser::new().parse(
        file,
        &mut diagnostics,
        tokens.iter().copied().map(Ok::<_, Diagnostic>),
    );
    match result {
        Ok(ast) if diagnostics.is_empty() => (Some(ast), Diagnostics::new()),
        Ok(_) => (None, collect(diagnostics)),
        Err(error) => {
            diagnostics.push(errors::syntax_error(file, text, &tokens, error));
            (None, collect(diagnostics))
        }
    }
}

fn collect(list: Vec<Diagnostic>) -> Diagnostics {
    let mut diagnostics = Diagnostics::new();
    for d in list {
        diagnostics.push(d);
    }
    diagnostics
}
