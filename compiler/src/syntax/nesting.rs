//! A bound on how deep the AST of a token stream can be, checked before parsing.
//!
//! Every later stage walks the AST recursively (and so does dropping it), so a tree nested
//! thousands of levels deep (`((((…))))`, `-------x`, `a + a + … + a` with thousands of
//! terms, long `else if` chains) would overflow the stack. The parser itself is a table-driven
//! LR parser and cannot overflow, but it would build such a tree; this pass rejects the input
//! first (E0104) when a sound over-estimate of the depth passes [`MAX_NESTING`].
//!
//! The estimate works per delimiter level: within one comma- or statement-separated segment,
//! the binary operators, prefix `-`/`!` and postfix `.` are followed through their
//! precedence levels as the grammar nests them (a chain `a + b + c` of one level is as deep
//! as its operators are many, but the `*` inside each term adds one level, not one per term);
//! each `else` adds two levels; and a closed `(..)`, `[..]` or `{..}` adds one level above its
//! own deepest segment, counted on top of the whole segment.

/// The grammar's precedence levels, loosest first: `||`, `&&`, `== !=`, `< <= > >=`, `+ -`,
/// `* /`, prefix `- !`, postfix `.`.
const LEVELS: usize = 8;

use super::lexer::Spanned;
use super::token::Token;
use crate::diag::{Code, Diagnostic};
use crate::span::{FileId, Span};

/// The deepest nesting the compiler accepts, in levels of operators, parentheses, calls and
/// blocks (about the depth of the AST). Far beyond what a shader needs.
pub const MAX_NESTING: u32 = 256;

#[derive(Default, Clone, Copy)]
struct Frame {
    /// Per precedence level, the operators of the chain being read at that level.
    chain: [u32; LEVELS],
    /// Per precedence level, the deepest finished operand of that level's chain.
    sub: [u32; LEVELS],
    /// Levels added whatever their place (`else`).
    extra: u32,
    /// The deepest bound of a delimited group closed in the current segment.
    max_child: u32,
    /// The deepest bound of this level's finished segments.
    best: u32,
}

impl Frame {
    fn current(&self) -> u32 {
        let mut depth = 0;
        for level in (0..LEVELS).rev() {
            depth = self.chain[level] + self.sub[level].max(depth);
        }
        depth + self.extra + self.max_child
    }

    /// An operator of `level`: the chains of tighter levels are finished operands now.
    fn operator(&mut self, level: usize) {
        for tighter in (level + 1..LEVELS).rev() {
            let depth = self.chain[tighter] + self.sub[tighter];
            self.sub[tighter - 1] = self.sub[tighter - 1].max(depth);
            self.chain[tighter] = 0;
            self.sub[tighter] = 0;
        }
        self.chain[level] += 1;
    }

    fn end_segment(&mut self) {
        self.best = self.best.max(self.current());
        self.chain = [0; LEVELS];
        self.sub = [0; LEVELS];
        self.extra = 0;
        self.max_child = 0;
    }
}

/// Whether `token` ends an operand, so that a `-` after it is binary.
fn ends_operand(token: Option<Token<'_>>) -> bool {
    matches!(
        token,
        Some(
            Token::Ident(_)
                | Token::Int(_)
                | Token::Float(_)
                | Token::True
                | Token::False
                | Token::RParen
                | Token::RBracket
        )
    )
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
            Token::Else => frames[top].extra += 2,
            Token::OrOr => frames[top].operator(0),
            Token::AndAnd => frames[top].operator(1),
            Token::EqEq | Token::NotEq => frames[top].operator(2),
            Token::Lt | Token::Le | Token::Gt | Token::Ge => frames[top].operator(3),
            Token::Minus if ends_operand(previous) => frames[top].operator(4),
            Token::Plus => frames[top].operator(4),
            Token::Star | Token::Slash => frames[top].operator(5),
            Token::Minus | Token::Bang => frames[top].operator(6),
            Token::Dot => frames[top].operator(7),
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
