//! The lexer: every token kind, the number rules, comments, strings, spans, and the lexical
//! errors with their codes and spans.

use super::FILE;
use crate::diag::{Code, Diagnostic};
use crate::syntax::lexer::lex;
use crate::syntax::token::Token;

/// The tokens of `text` with the source text each span covers; `text` must lex cleanly.
fn tokens(text: &str) -> Vec<(Token<'_>, &str)> {
    let (tokens, errors) = lex(FILE, text);
    assert!(errors.is_empty(), "lex errors for {text:?}: {errors:?}");
    tokens
        .into_iter()
        .map(|(start, token, end)| (token, &text[start..end]))
        .collect()
}

fn kinds(text: &str) -> Vec<Token<'_>> {
    tokens(text).into_iter().map(|(t, _)| t).collect()
}

fn lex_errors(text: &str) -> Vec<Diagnostic> {
    let (_, errors) = lex(FILE, text);
    errors
}

/// The one lexical error of `text`: its code and the text its span covers.
fn lex_error(text: &str) -> (Code, &str) {
    let errors = lex_errors(text);
    assert_eq!(errors.len(), 1, "one error for {text:?}: {errors:?}");
    let span = errors[0].span();
    assert_eq!(span.file, FILE);
    (errors[0].code, &text[span.range()])
}

#[test]
fn every_keyword() {
    use Token::*;
    let text = "surface fn const import uniform varying in unit length perspective let var if \
                else for return true false float int bool vec2 vec3 texture";
    assert_eq!(
        kinds(text),
        [
            Surface,
            Fn,
            Const,
            Import,
            Uniform,
            Varying,
            In,
            Unit,
            Length,
            Perspective,
            Let,
            Var,
            If,
            Else,
            For,
            Return,
            True,
            False,
            FloatType,
            IntType,
            BoolType,
            Vec2Type,
            Vec3Type,
            TextureType,
        ]
    );
}

#[test]
fn every_punctuation_token() {
    use Token::*;
    let text = "( ) [ ] { } , ; : . .. -> = += -= *= /= + - * / < <= > >= == != && || !";
    let expected = [
        LParen,
        RParen,
        LBracket,
        RBracket,
        LBrace,
        RBrace,
        Comma,
        Semicolon,
        Colon,
        Dot,
        DotDot,
        Arrow,
        Assign,
        PlusAssign,
        MinusAssign,
        StarAssign,
        SlashAssign,
        Plus,
        Minus,
        Star,
        Slash,
        Lt,
        Le,
        Gt,
        Ge,
        EqEq,
        NotEq,
        AndAnd,
        OrOr,
        Bang,
    ];
    assert_eq!(kinds(text), expected);
    // Glued together, the longest token wins.
    assert_eq!(kinds("<=>=!=!==->"), [Le, Ge, NotEq, NotEq, Assign, Arrow]);
    assert_eq!(kinds("a-=-b"), [Ident("a"), MinusAssign, Minus, Ident("b")]);
}

#[test]
fn identifiers_are_not_keywords_with_a_suffix() {
    use Token::*;
    assert_eq!(
        kinds("lengths _x x_1 A9 fnord iff vec4 float2 _"),
        [
            Ident("lengths"),
            Ident("_x"),
            Ident("x_1"),
            Ident("A9"),
            Ident("fnord"),
            Ident("iff"),
            Ident("vec4"),
            Ident("float2"),
            Ident("_"),
        ]
    );
}

#[test]
fn integers_and_floats() {
    use Token::*;
    assert_eq!(
        kinds("0 42 007 9223372036854775807"),
        [Int(0), Int(42), Int(7), Int(i64::MAX)]
    );
    assert_eq!(
        kinds("0.5 1.25 1e3 1E3 2e+2 2e-2 1.5e3 1.5E-3"),
        [
            Float(0.5),
            Float(1.25),
            Float(1000.0),
            Float(1000.0),
            Float(200.0),
            Float(0.02),
            Float(1500.0),
            Float(0.0015)
        ]
    );
}

#[test]
fn a_range_between_integers_is_three_tokens() {
    use Token::*;
    assert_eq!(
        tokens("0..5"),
        [(Int(0), "0"), (DotDot, ".."), (Int(5), "5")]
    );
    assert_eq!(kinds("1..n"), [Int(1), DotDot, Ident("n")]);
    assert_eq!(kinds("1.5..2"), [Float(1.5), DotDot, Int(2)]);
}

#[test]
fn a_number_then_a_name_is_two_tokens() {
    use Token::*;
    assert_eq!(kinds("12ab"), [Int(12), Ident("ab")]);
    assert_eq!(kinds("v.x"), [Ident("v"), Dot, Ident("x")]);
    assert_eq!(
        kinds("f(1).x"),
        [Ident("f"), LParen, Int(1), RParen, Dot, Ident("x")]
    );
}

#[test]
fn strings_keep_their_contents_without_quotes() {
    assert_eq!(
        tokens(r#"import "lib/noise.ppsl";"#),
        [
            (Token::Import, "import"),
            (Token::Str("lib/noise.ppsl"), r#""lib/noise.ppsl""#),
            (Token::Semicolon, ";"),
        ]
    );
}

#[test]
fn comments_and_whitespace_are_skipped() {
    use Token::*;
    assert_eq!(
        tokens("a // line comment * / \nb/* block\n * comment */c\t\r\n/**/d /* / * */"),
        [
            (Ident("a"), "a"),
            (Ident("b"), "b"),
            (Ident("c"), "c"),
            (Ident("d"), "d")
        ]
    );
    // Block comments do not nest: the first `*/` closes.
    assert_eq!(kinds("/* /* */ x */"), [Ident("x"), Star, Slash]);
    // `//` inside a block comment and `/*` inside a line comment mean nothing.
    assert_eq!(kinds("/* // */ x // /* \ny"), [Ident("x"), Ident("y")]);
    assert_eq!(
        kinds("a / b /= c"),
        [Ident("a"), Slash, Ident("b"), SlashAssign, Ident("c")]
    );
}

#[test]
fn spans_are_byte_offsets() {
    let text = "let é = 1;";
    // `é` is not a character of the language, but spans elsewhere count bytes.
    let (tokens, errors) = lex(FILE, "  surface\n\tx  ");
    assert!(errors.is_empty());
    assert_eq!(
        tokens.iter().map(|(s, _, e)| (*s, *e)).collect::<Vec<_>>(),
        [(2, 9), (11, 12)]
    );
    let errors = lex_errors(text);
    assert_eq!(errors.len(), 1);
    assert_eq!(
        errors[0].span().range(),
        4..6,
        "the whole two-byte character"
    );
}

#[test]
fn unknown_characters_are_reported_each() {
    assert_eq!(lex_error("a # b"), (Code::UnknownCharacter, "#"));
    assert_eq!(lex_error("x = 3 % 2"), (Code::UnknownCharacter, "%"));
    let errors = lex_errors("a & b | c @ d");
    assert_eq!(
        errors.iter().map(|d| d.code).collect::<Vec<_>>(),
        [Code::UnknownCharacter; 3]
    );
    assert_eq!(errors[0].message, "unknown character `&`");
    assert!(errors[0].notes[0].contains("`&&`"));
    assert_eq!(errors[2].span().range(), 10..11);
    // Control characters and odd whitespace are named by their code point.
    assert_eq!(lex_errors("\u{7}")[0].message, "unknown character U+0007");
    assert_eq!(
        lex_errors("a\u{a0}b")[0].message,
        "unknown character U+00A0"
    );
}

#[test]
fn an_unterminated_comment_is_reported_at_its_start() {
    let text = "a /* never\n closed";
    let errors = lex_errors(text);
    assert_eq!(errors.len(), 1);
    assert_eq!(errors[0].code, Code::UnterminatedComment);
    assert_eq!(errors[0].span().range(), 2..4);
    assert_eq!(lex_error("/*/"), (Code::UnterminatedComment, "/*"));
}

#[test]
fn an_unterminated_string_runs_to_the_end_of_its_line() {
    assert_eq!(
        lex_error("import \"a.ppsl;\nconst x = 1;"),
        (Code::UnterminatedString, "\"a.ppsl;")
    );
}

#[test]
fn integers_too_large_for_i64() {
    assert_eq!(
        lex_error("x = 9223372036854775808;"),
        (Code::IntegerTooLarge, "9223372036854775808")
    );
    assert_eq!(
        lex_error("123456789012345678901234567890"),
        (Code::IntegerTooLarge, "123456789012345678901234567890")
    );
}

#[test]
fn floats_too_large_are_errors() {
    assert_eq!(lex_error("1e999"), (Code::FloatTooLarge, "1e999"));
    // Very small ones are fine (they round to zero or a subnormal).
    assert_eq!(kinds("1e-999"), [Token::Float(0.0)]);
}

#[test]
fn malformed_numbers() {
    assert_eq!(lex_error("x = 1.;"), (Code::MalformedNumber, "1."));
    assert_eq!(lex_error("1.x"), (Code::MalformedNumber, "1."));
    assert_eq!(lex_error("1.e5"), (Code::MalformedNumber, "1."));
    assert_eq!(lex_error("x = .5;"), (Code::MalformedNumber, ".5"));
    assert_eq!(lex_error("v.0"), (Code::MalformedNumber, ".0"));
    assert_eq!(lex_error("1e"), (Code::MalformedNumber, "1e"));
    assert_eq!(lex_error("1e+;"), (Code::MalformedNumber, "1e+"));
    assert_eq!(lex_error("2.5E-x"), (Code::MalformedNumber, "2.5E-"));
    let errors = lex_errors("1.");
    assert_eq!(errors[0].notes, ["write `1.0`"]);
    let errors = lex_errors(".5");
    assert_eq!(errors[0].notes, ["write `0.5`"]);
}

#[test]
fn lexing_goes_on_after_an_error() {
    let errors = lex_errors("1. # .5 99999999999999999999");
    assert_eq!(
        errors.iter().map(|d| d.code).collect::<Vec<_>>(),
        [
            Code::MalformedNumber,
            Code::UnknownCharacter,
            Code::MalformedNumber,
            Code::IntegerTooLarge
        ]
    );
}
