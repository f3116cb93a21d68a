//! Delimiter balance over the token stream: which `(`, `[` or `{` is still open when the
//! input ends. The parser reports a premature end of input; when a delimiter is open there,
//! the diagnostic is the language's "unclosed delimiter" (E0102), pointing at the end of the
//! input with a secondary label at the opening delimiter.

use super::lexer::Spanned;
use super::token::Token;

/// The innermost delimiter left open at the end of `tokens`, with its start offset.
///
/// A closing delimiter that does not match the innermost open one is skipped (the parser has
/// already reported it, since it never accepts unbalanced input).
pub fn innermost_unclosed(tokens: &[Spanned<'_>]) -> Option<(usize, &'static str)> {
    let mut open: Vec<(usize, &'static str)> = Vec::new();
    for (start, token, _) in tokens {
        let text = match token {
            Token::LParen => "(",
            Token::LBracket => "[",
            Token::LBrace => "{",
            _ => "",
        };
        if !text.is_empty() {
            open.push((*start, text));
        } else if let Some(opener) = token.closes() {
            let expected = match opener {
                Token::LParen => "(",
                Token::LBracket => "[",
                _ => "{",
            };
            if open.last().is_some_and(|(_, t)| *t == expected) {
                open.pop();
            }
        }
    }
    open.pop()
}

/// The closing delimiter of an opening one.
pub fn closing(opening: &str) -> &'static str {
    match opening {
        "(" => ")",
        "[" => "]",
        _ => "}",
    }
}
