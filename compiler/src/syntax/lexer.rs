//! Runs the logos lexer over a whole file: the tokens with their byte spans, and a coded
//! diagnostic for every lexical error (unknown character, unterminated comment or string,
//! a number too large or of a form the language does not have).

use logos::Logos;

use super::token::{LexError, Malformed, Token};
use crate::diag::{Code, Diagnostic};
use crate::span::{FileId, Span};

/// A token with its byte range `[start, end)`, as lalrpop's external-lexer interface wants it.
pub type Spanned<'s> = (usize, Token<'s>, usize);

/// Lexes all of `text`. Lexing goes on after an error, so that every lexical error is
/// reported; the tokens are only worth parsing when there is none.
pub fn lex(file: FileId, text: &str) -> (Vec<Spanned<'_>>, Vec<Diagnostic>) {
    let mut tokens = Vec::new();
    let mut errors = Vec::new();
    // A UTF-8 byte-order mark (which some editors write) starts the file, not a token:
    // skipped, with every span still an offset into the whole text.
    let skip = if text.starts_with(BYTE_ORDER_MARK) {
        BYTE_ORDER_MARK.len_utf8()
    } else {
        0
    };
    for (result, range) in Token::lexer(&text[skip..]).spanned() {
        let range = range.start + skip..range.end + skip;
        match result {
            Ok(token) => tokens.push((range.start, token, range.end)),
            Err(error) => errors.push(diagnose(file, text, error, range)),
        }
    }
    (tokens, errors)
}

/// U+FEFF, the byte-order mark.
const BYTE_ORDER_MARK: char = '\u{feff}';

fn diagnose(
    file: FileId,
    text: &str,
    error: LexError,
    range: std::ops::Range<usize>,
) -> Diagnostic {
    let span = Span::new(file, range.start, range.end);
    let slice = &text[range.clone()];
    match error {
        LexError::UnknownCharacter => unknown_character(span, slice),
        LexError::UnterminatedComment => Diagnostic::new(
            Code::UnterminatedComment,
            Span::new(file, range.start, range.start + 2),
            "unterminated block comment",
        )
        .with_label("this comment is never closed with `*/`")
        .with_note("block comments do not nest; the first `*/` closes one"),
        LexError::UnterminatedString => {
            Diagnostic::new(Code::UnterminatedString, span, "unterminated string")
                .with_label("this string has no closing `\"` on its line")
        }
        LexError::IntegerTooLarge => Diagnostic::new(
            Code::IntegerTooLarge,
            span,
            format!("the integer `{slice}` is too large"),
        )
        .with_label(format!("the largest integer is {}", i64::MAX)),
        LexError::FloatTooLarge => Diagnostic::new(
            Code::FloatTooLarge,
            span,
            format!("the number `{slice}` is too large for a float"),
        )
        .with_label("its value is infinite"),
        LexError::MalformedNumber(how) => {
            let (label, note) = match how {
                Malformed::NoFractionDigits => (
                    "a `.` in a number must be followed by digits",
                    format!("write `{}.0`", slice.trim_end_matches('.')),
                ),
                Malformed::NoIntegerDigits => (
                    "a number must start with a digit",
                    format!("write `0{slice}`"),
                ),
                Malformed::NoExponentDigits => (
                    "an exponent needs digits",
                    "write an exponent like `1e5` or `2.5e-3`".to_string(),
                ),
            };
            Diagnostic::new(
                Code::MalformedNumber,
                span,
                format!("malformed number `{slice}`"),
            )
            .with_label(label)
            .with_note(note)
        }
    }
}

fn unknown_character(span: Span, slice: &str) -> Diagnostic {
    let shown = match slice.chars().next() {
        Some(c) if c.is_control() || c.is_whitespace() => format!("U+{:04X}", c as u32),
        Some(c) => format!("`{c}`"),
        None => "end of input".to_string(),
    };
    let diagnostic = Diagnostic::new(
        Code::UnknownCharacter,
        span,
        format!("unknown character {shown}"),
    )
    .with_label("no token starts with this character");
    match slice {
        "&" => diagnostic.with_note("the logical and is `&&`"),
        "|" => diagnostic.with_note("the logical or is `||`"),
        _ => diagnostic,
    }
}
