//! The tokens of ppsl, as a logos lexer definition, and how each is named in messages.
//!
//! Numbers are scanned by hand ([`lex_number`]) because the language's rules need one byte of
//! look-ahead that regular expressions cannot express: `0..5` is `0`, `..`, `5`, while `1.`
//! and `1.x` are malformed, and `1.5` is a float.
//!
//! `length` is a keyword token, but the grammar accepts it wherever a name is accepted (it is
//! also the built-in function `length(v)`), so it is only special after a parameter's type,
//! in `length in [a, b]`.

use logos::{Lexer, Logos};

/// What went wrong while lexing; [`super::lexer`] turns it into a diagnostic.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum LexError {
    /// A character that starts no token (logos' default error).
    #[default]
    UnknownCharacter,
    UnterminatedComment,
    UnterminatedString,
    IntegerTooLarge,
    FloatTooLarge,
    MalformedNumber(Malformed),
}

/// The ways a number can be malformed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Malformed {
    /// `1.` or `1.x`: a `.` with no digits after it.
    NoFractionDigits,
    /// `.5`: no digits before the `.`.
    NoIntegerDigits,
    /// `1e`, `1e+`: an exponent with no digits.
    NoExponentDigits,
}

#[derive(Logos, Debug, Clone, Copy, PartialEq)]
#[logos(error = LexError)]
#[logos(skip r"[ \t\r\n\f]+")]
pub enum Token<'s> {
    // Items and parameters.
    #[token("surface")]
    Surface,
    #[token("fn")]
    Fn,
    #[token("const")]
    Const,
    #[token("import")]
    Import,
    #[token("uniform")]
    Uniform,
    #[token("varying")]
    Varying,
    #[token("in")]
    In,
    #[token("unit")]
    Unit,
    #[token("length")]
    Length,
    #[token("perspective")]
    Perspective,
    // Statements.
    #[token("let")]
    Let,
    #[token("var")]
    Var,
    #[token("if")]
    If,
    #[token("else")]
    Else,
    #[token("for")]
    For,
    #[token("return")]
    Return,
    #[token("true")]
    True,
    #[token("false")]
    False,
    // Type names.
    #[token("float")]
    FloatType,
    #[token("int")]
    IntType,
    #[token("bool")]
    BoolType,
    #[token("vec2")]
    Vec2Type,
    #[token("vec3")]
    Vec3Type,
    #[token("texture")]
    TextureType,
    // Punctuation.
    #[token("(")]
    LParen,
    #[token(")")]
    RParen,
    #[token("[")]
    LBracket,
    #[token("]")]
    RBracket,
    #[token("{")]
    LBrace,
    #[token("}")]
    RBrace,
    #[token(",")]
    Comma,
    #[token(";")]
    Semicolon,
    #[token(":")]
    Colon,
    #[token(".")]
    Dot,
    #[token("..")]
    DotDot,
    #[token("->")]
    Arrow,
    #[token("=")]
    Assign,
    #[token("+=")]
    PlusAssign,
    #[token("-=")]
    MinusAssign,
    #[token("*=")]
    StarAssign,
    #[token("/=")]
    SlashAssign,
    #[token("+")]
    Plus,
    #[token("-")]
    Minus,
    #[token("*")]
    Star,
    #[token("/")]
    Slash,
    #[token("<")]
    Lt,
    #[token("<=")]
    Le,
    #[token(">")]
    Gt,
    #[token(">=")]
    Ge,
    #[token("==")]
    EqEq,
    #[token("!=")]
    NotEq,
    #[token("&&")]
    AndAnd,
    #[token("||")]
    OrOr,
    #[token("!")]
    Bang,
    // Names and literals.
    #[regex("[A-Za-z_][A-Za-z0-9_]*")]
    Ident(&'s str),
    /// Never produced: [`lex_number`] turns every digit run into [`Token::Int`] or
    /// [`Token::Float`] (or an error).
    #[regex("[0-9]+", lex_number)]
    NumberStart,
    Int(i64),
    Float(f64),
    /// A string literal's contents, without the quotes (used by `import`).
    #[regex(r#""[^"\n]*""#, |lex| { let s = lex.slice(); &s[1..s.len() - 1] })]
    Str(&'s str),
    /// A `"` with no closing `"` on its line.
    #[token("\"", unterminated_string)]
    UnterminatedStr,
    // Comments, skipped (or errors).
    #[regex("//[^\n]*", logos::skip, allow_greedy = true)]
    LineComment,
    #[token("/*", block_comment)]
    BlockComment,
    #[regex(r"\.[0-9]+", leading_dot)]
    LeadingDot,
}

/// Scans the rest of a number whose leading digits logos has matched, following docs/language.md:
/// `[0-9]+` is an integer; `[0-9]+ "." [0-9]+ ([eE] [+-]? [0-9]+)?` and
/// `[0-9]+ [eE] [+-]? [0-9]+` are floats; `..` after digits is left for the next token.
fn lex_number<'s>(lex: &mut Lexer<'s, Token<'s>>) -> Result<Token<'s>, LexError> {
    let rest = lex.remainder().as_bytes();
    let digits_at = |from: usize| {
        rest[from.min(rest.len())..]
            .iter()
            .take_while(|b| b.is_ascii_digit())
            .count()
    };
    let mut len = 0;
    let mut is_float = false;
    if rest.first() == Some(&b'.') && rest.get(1) != Some(&b'.') {
        let fraction = digits_at(1);
        if fraction == 0 {
            lex.bump(1);
            return Err(LexError::MalformedNumber(Malformed::NoFractionDigits));
        }
        len = 1 + fraction;
        is_float = true;
    }
    if matches!(rest.get(len), Some(b'e' | b'E')) {
        let mut at = len + 1;
        if matches!(rest.get(at), Some(b'+' | b'-')) {
            at += 1;
        }
        let exponent = digits_at(at);
        if exponent == 0 {
            lex.bump(at);
            return Err(LexError::MalformedNumber(Malformed::NoExponentDigits));
        }
        len = at + exponent;
        is_float = true;
    }
    lex.bump(len);
    let text = lex.slice();
    if is_float {
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Token::Float(v)),
            _ => Err(LexError::FloatTooLarge),
        }
    } else {
        text.parse::<i64>()
            .map(Token::Int)
            .map_err(|_| LexError::IntegerTooLarge)
    }
}

/// `.5`: a number without digits before its `.`.
fn leading_dot<'s>(_: &mut Lexer<'s, Token<'s>>) -> Result<Token<'s>, LexError> {
    Err(LexError::MalformedNumber(Malformed::NoIntegerDigits))
}

/// Skips a `/* … */` comment (not nested); without its `*/` it is an error (reported at the
/// `/*` by the lexer driver) and swallows the rest of the input.
fn block_comment<'s>(lex: &mut Lexer<'s, Token<'s>>) -> logos::FilterResult<(), LexError> {
    match lex.remainder().find("*/") {
        Some(end) => {
            lex.bump(end + 2);
            logos::FilterResult::Skip
        }
        None => {
            lex.bump(lex.remainder().len());
            logos::FilterResult::Error(LexError::UnterminatedComment)
        }
    }
}

/// A `"` that the string regex did not match: the string runs to the end of the line.
fn unterminated_string<'s>(lex: &mut Lexer<'s, Token<'s>>) -> Result<(), LexError> {
    let line = lex.remainder().find('\n').unwrap_or(lex.remainder().len());
    lex.bump(line);
    Err(LexError::UnterminatedString)
}

impl Token<'_> {
    /// The opening delimiter this token closes, if it is a closing one.
    pub fn closes(&self) -> Option<Token<'static>> {
        match self {
            Token::RParen => Some(Token::LParen),
            Token::RBracket => Some(Token::LBracket),
            Token::RBrace => Some(Token::LBrace),
            _ => None,
        }
    }

    pub fn is_opening(&self) -> bool {
        matches!(self, Token::LParen | Token::LBracket | Token::LBrace)
    }
}
