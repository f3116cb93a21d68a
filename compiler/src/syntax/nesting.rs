//! A bound on how deep the AST of a token stream can be, checked before parsing.
//!
//! Every later stage walks the AST recursively (and so does dropping it), so a tree nested
//! thousands of levels deep (`((((…))))`, `-------x`, `a + a + … + a` with thousands of
//! terms, long `else if` chains) would overflow the stack. The parser itself is a table-driven
//! LR parser and cannot overflow, but it would build such a tree; this pass rejects the input
//! first (E0104) when a sound over-estimate of the depth passes [`MAX_NESTING`].
//!
//! The estimate works per delimiter level: within one comma- or statement-separated segment,
//! every operator, `.` and `else` can add a level above the segment's operands, and a closed
//! `(..)`, `[..]` or `{..}` adds one level above its own deepest segment.

use super::lexer::Spanned;
use super::token::Token;
use crate::diag::{Code, Diagnostic};
use crate::span::{FileId, Span};

/// The deepest nesting the compiler accepts, in levels of operators, parentheses, calls and
/// blocks (about the depth of the AST). Far beyond what a shader needs.
pub const MAX_NESTING: u32 = 256;

#[derive(Default, Clone, Copy)]
struct Frame {
    /// Operators in the current segment of this delimiter level.
    ops: u32,
    /// The deepest bound of a delimited group closed in the current segment.
    max_child: u32,
    /// The deepest bound of this level's finished segments.
    best: u32,
}

impl Frame {
    fn current(&self) -> u32 {
        self.ops + self.max_child
    }

    fn end_segment(&mut self) {
        self.best = self.best.max(self.current());
        self.ops = 0;
        self.max_child = 0;
    }
}

/// Checks `tokens` against [`MAX_NESTING`]; the error points at the token where the estimate
/// first passes it.
pub fn check(file: FileId, tokens: &[Spanned<'_>]) -> Result<(), Diagnostic> {
    let mut frames = vec![Frame::default()];
    // The sum of `current() + 1` over every frame but the innermost.
    let mut outer = 0u32;
    let mut previous: Option<Token<'_>> = None;
    for &(start, token, end) in tokens {
        let top = frames.len() - 1;
        match token {
            Token::LParen | Token::LBracket | Token::LBrace => {
                outer += frames[top].current() + 1;
                frames.push(Frame::default());
            }
            Token::RParen | Token::RBracket | Token::RBrace if top > 0 => {
                let mut child = frames.pop().unwrap_or_default();
                child.end_segment();
                let parent = frames
                    .last_mut()
                    .expect("the outermost frame is never popped");
                outer -= parent.current() + 1;
                parent.max_child = parent.max_child.max(child.best + 1);
            }
            Token::Comma | Token::Semicolon => frames[top].end_segment(),
            Token::Let
            | Token::Var
            | Token::For
            | Token::Return
            | Token::Surface
            | Token::Fn
            | Token::Const
            | Token::Import => frames[top].end_segment(),
            Token::If if previous != Some(Token::Else) => frames[top].end_segment(),
            Token::Else => frames[top].ops += 2,
            Token::Plus
            | Token::Minus
            | Token::Star
            | Token::Slash
            | Token::Lt
            | Token::Le
            | Token::Gt
            | Token::Ge
            | Token::EqEq
            | Token::NotEq
            | Token::AndAnd
            | Token::OrOr
            | Token::Bang
            | Token::Dot => frames[top].ops += 1,
            _ => {}
        }
        previous = Some(token);
        let top = frames.last().map_or(0, Frame::current);
        if outer + top > MAX_NESTING {
            return Err(Diagnostic::new(
                Code::TooDeeplyNested,
                Span::new(file, start, end),
                "this is nested too deeply",
            )
            .with_label(format!(
                "more than {MAX_NESTING} levels of operators, parentheses and blocks deep here"
            ))
            .with_note("split the expression into steps with `let`"));
        }
    }
    Ok(())
}
