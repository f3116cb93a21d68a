//! Syntax errors in the language's words: lalrpop's errors become diagnostics that name what
//! was expected ("an expression", "a type", "`;`" — never grammar-internal terminal names)
//! and what was found, as the source spells it. A premature end of input with a delimiter
//! still open becomes an unclosed-delimiter error (E0102).

use lalrpop_util::ParseError;

use super::delimiters;
use super::lexer::Spanned;
use super::token::Token;
use crate::diag::{Code, Diagnostic};
use crate::span::{FileId, Span};

/// Terminals that, when all expected, are named by one word. Checked in this order; a group's
/// members are then no longer listed one by one.
const GROUPS: &[(&str, &[&str])] = &[
    (
        "an item (`surface`, `fn`, `const` or `import`)",
        &["surface", "fn", "const", "import"],
    ),
    (
        "a statement",
        &["let", "var", "if", "for", "return", "{", "Identifier"],
    ),
    (
        "an expression",
        &[
            "Identifier",
            "IntLit",
            "FloatLit",
            "true",
            "false",
            "(",
            "-",
            "!",
            "float",
            "int",
            "bool",
            "vec2",
            "vec3",
            "texture",
        ],
    ),
    (
        "a type",
        &["float", "int", "bool", "vec2", "vec3", "texture"],
    ),
];

/// Binary operators: listed last, as "an operator", when all are expected (which then also
/// covers the postfix `.` and the `(` of a call).
const OPERATORS: &[&str] = &[
    "+", "-", "*", "/", "<", "<=", ">", ">=", "==", "!=", "&&", "||",
];

/// The diagnostic for a parse error. `text` and `tokens` are what was parsed.
pub fn syntax_error(
    file: FileId,
    text: &str,
    tokens: &[Spanned<'_>],
    error: ParseError<usize, Token<'_>, Diagnostic>,
) -> Diagnostic {
    match error {
        ParseError::UnrecognizedToken {
            token: (start, token, end),
            expected,
        } => unexpected_token(file, text, tokens, (start, token, end), &expected),
        ParseError::UnrecognizedEof { expected, .. } => {
            unexpected_end(file, text, tokens, &expected)
        }
        ParseError::ExtraToken {
            token: (start, _, end),
        } => Diagnostic::new(
            Code::UnexpectedToken,
            Span::new(file, start, end),
            format!("expected an item, found `{}`", &text[start..end]),
        ),
        // The lexer runs before the parser, so lalrpop never sees an invalid token.
        ParseError::InvalidToken { location } => Diagnostic::new(
            Code::UnexpectedToken,
            Span::new(file, location, location),
            "unexpected token",
        ),
        ParseError::User { error } => error,
    }
}

fn unexpected_token(
    file: FileId,
    text: &str,
    tokens: &[Spanned<'_>],
    (start, token, end): Spanned<'_>,
    expected: &[String],
) -> Diagnostic {
    let expected = terminal_names(expected);
    let words = expected_words(&expected);
    let found = &text[start..end];
    let mut diagnostic = Diagnostic::new(
        Code::UnexpectedToken,
        Span::new(file, start, end),
        format!("expected {words}, found `{found}`"),
    )
    .with_label(format!("expected {words}"));
    let expects = |name: &str| expected.iter().any(|e| e == name);

    // A `;` forgotten at the end of a line is reported at the next token; point back at
    // where it belongs too.
    let previous_end = tokens
        .iter()
        .take_while(|(s, _, _)| *s < start)
        .last()
        .map(|(_, _, e)| *e);
    if let Some(previous_end) = previous_end
        && expects(";")
        && text[previous_end..start].contains('\n')
    {
        diagnostic = diagnostic.with_secondary(
            Span::new(file, previous_end, previous_end),
            "perhaps a `;` is missing here",
        );
    }
    if token == Token::Else && !expects("else") {
        diagnostic = diagnostic.with_note("an `else` must follow the `}` of an `if` block");
    }
    if token == Token::Assign && expects("==") {
        diagnostic = diagnostic.with_note("to compare for equality, write `==`");
    }
    if expected == ["->"] {
        diagnostic = diagnostic.with_note(
            "a surface or function states its result type after its parameters: `-> float`",
        );
    }
    if expects("=") && expects(":") && expected.len() == 2 {
        diagnostic =
            diagnostic.with_note("a `let` or `var` needs an initial value: `let x = 0.0;`");
    }
    diagnostic
}

fn unexpected_end(
    file: FileId,
    text: &str,
    tokens: &[Spanned<'_>],
    expected: &[String],
) -> Diagnostic {
    let words = expected_words(&terminal_names(expected));
    let end = Span::new(file, text.len(), text.len());
    match delimiters::innermost_unclosed(tokens) {
        Some((open_at, opening)) => {
            let closing = delimiters::closing(opening);
            Diagnostic::new(
                Code::UnclosedDelimiter,
                end,
                format!("unclosed `{opening}`: the input ends before its `{closing}`"),
            )
            .with_label(format!("expected {words} before the end of the input"))
            .with_secondary(
                Span::new(file, open_at, open_at + 1),
                format!("this `{opening}` is never closed"),
            )
        }
        None => Diagnostic::new(
            Code::UnexpectedEnd,
            end,
            format!("unexpected end of input: expected {words}"),
        )
        .with_label("the input ends here"),
    }
}

/// lalrpop's terminal names as the grammar writes them, without quotes: `;`, `Identifier`.
fn terminal_names(expected: &[String]) -> Vec<String> {
    expected
        .iter()
        .map(|e| {
            e.strip_prefix('"')
                .and_then(|e| e.strip_suffix('"'))
                .unwrap_or(e)
                .to_string()
        })
        .collect()
}

/// The expected terminals in words: "an expression", "`,` or `)`".
pub fn expected_words(expected: &[String]) -> String {
    let mut left: Vec<&str> = expected.iter().map(String::as_str).collect();
    // `length` is accepted wherever a name is; a name says it.
    if left.contains(&"Identifier") {
        left.retain(|t| *t != "length");
    }
    let mut words: Vec<String> = Vec::new();
    for (word, members) in GROUPS {
        if members.iter().all(|m| left.contains(m)) {
            words.push(word.to_string());
            left.retain(|t| !members.contains(t));
        }
    }
    let operators = OPERATORS.iter().all(|m| left.contains(m));
    if operators {
        left.retain(|t| !OPERATORS.contains(t) && *t != "." && *t != "(");
    }
    words.extend(left.iter().map(|t| terminal_word(t)));
    if operators {
        words.push("an operator".to_string());
    }
    match words.as_slice() {
        [] => "nothing more".to_string(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

fn terminal_word(terminal: &str) -> String {
    match terminal {
        "Identifier" => "an identifier".to_string(),
        "IntLit" => "an integer".to_string(),
        "FloatLit" => "a number".to_string(),
        "StringLit" => "a string".to_string(),
        other => format!("`{other}`"),
    }
}
