//! Every syntax-level error code through [`parse`]: its code, its span (as the source text it
//! covers, or its offsets at the end of the input), and its wording.

use super::{FILE, errors_of, first_error};
use crate::diag::{Code, Diagnostic};
use crate::syntax::nesting::MAX_NESTING;
use crate::syntax::parse;

/// The source text a diagnostic's primary span covers.
fn covered<'a>(text: &'a str, d: &Diagnostic) -> &'a str {
    assert_eq!(d.span().file, FILE);
    &text[d.span().range()]
}

#[test]
fn not_utf8_is_reported_at_the_first_bad_byte() {
    let bytes = b"const a = 1;\nconst \xFF = 2; \xFE";
    let (ast, diagnostics) = parse(FILE, bytes);
    assert!(ast.is_none());
    let all = diagnostics.into_vec();
    assert_eq!(all.len(), 1, "only the first bad byte");
    assert_eq!(all[0].code, Code::NotUtf8);
    assert_eq!(all[0].span().range(), 19..20);
    assert!(all[0].primary.message.contains("0xFF"));
    // A truncated multi-byte sequence at the end: the span runs to the end of the input.
    let (_, diagnostics) = parse(FILE, b"ab\xE2\x82");
    assert_eq!(diagnostics.iter().next().unwrap().span().range(), 2..4);
    // An overlong encoding is not UTF-8 either.
    let (_, diagnostics) = parse(FILE, b"\xC0\x80");
    assert_eq!(diagnostics.iter().next().unwrap().code, Code::NotUtf8);
}

#[test]
fn valid_bytes_parse_like_text() {
    let (ast, diagnostics) = parse(FILE, "const é = 1;".replace('é', "e").as_bytes());
    assert!(diagnostics.is_empty());
    assert_eq!(ast.unwrap().items.len(), 1);
}

#[test]
fn lexical_errors_stop_before_parsing() {
    // The `;` is missing too, but only the lexical errors are reported.
    let errors = errors_of("const a = 1 # 2\nconst b = .5");
    let codes: Vec<Code> = errors.iter().map(|d| d.code).collect();
    assert_eq!(codes, [Code::UnknownCharacter, Code::MalformedNumber]);
}

#[test]
fn unexpected_token_names_what_was_expected() {
    let text = "const c = );";
    let d = first_error(text);
    assert_eq!(d.code, Code::UnexpectedToken);
    assert_eq!(covered(text, &d), ")");
    assert_eq!(d.message, "expected an expression, found `)`");

    let text = "fn f() -> float { return g(1, 2; }";
    let d = first_error(text);
    assert_eq!((d.code, covered(text, &d)), (Code::UnexpectedToken, ";"));
    assert_eq!(d.message, "expected `)` or `,`, found `;`");

    let text = "fn f() -> float { let x: = 1; }";
    let d = first_error(text);
    assert_eq!((d.code, covered(text, &d)), (Code::UnexpectedToken, "="));
    assert_eq!(d.message, "expected a type, found `=`");

    let text = "x";
    assert_eq!(
        first_error(text).message,
        "expected an item (`surface`, `fn`, `const` or `import`), found `x`"
    );
    assert_eq!(
        first_error("const c = f(a b);").message,
        "expected `)`, `,` or an operator, found `b`"
    );
    assert_eq!(
        first_error("import x;").message,
        "expected a string, found `x`"
    );
    assert_eq!(
        first_error("surface s(varying a: float foo) -> float {}").message,
        "expected `in`, `unit`, `length`, `perspective`, `)`, `,` or `=`, found `foo`"
    );
    assert_eq!(
        first_error("fn f() -> float { v.x.y = 1; }").message,
        "expected `=`, `+=`, `-=`, `*=` or `/=`, found `.`"
    );
    assert_eq!(
        first_error("fn f() -> float { }}").message,
        "expected an item (`surface`, `fn`, `const` or `import`), found `}`"
    );
}

#[test]
fn no_message_leaks_grammar_names() {
    for text in [
        "const c = ;",
        "fn f() -> float { let x = 1 let y = 2; }",
        "surface s(varying a: float foo) -> float {}",
        "fn f( -> float {}",
        "import x;",
        "fn f() -> float { if a = b { } }",
        "const",
    ] {
        for d in errors_of(text) {
            for word in [
                "Identifier",
                "IntLit",
                "FloatLit",
                "StringLit",
                "Token",
                "\"\\\"",
            ] {
                assert!(!d.message.contains(word), "{word} in {:?}", d.message);
            }
        }
    }
}

#[test]
fn a_missing_semicolon_points_back_to_the_line_it_belongs_to() {
    let text = "fn f() -> float {\n    let x = 1\n    let y = 2;\n}";
    let d = first_error(text);
    assert_eq!(d.code, Code::UnexpectedToken);
    assert_eq!(covered(text, &d), "let");
    assert_eq!(d.message, "expected `;` or an operator, found `let`");
    assert_eq!(d.secondary.len(), 1);
    let at = text.find("1\n").unwrap() + 1;
    assert_eq!(d.secondary[0].span.range(), at..at);
    // On one line, no secondary label.
    assert!(first_error("const a = 1 const b = 2;").secondary.is_empty());
}

#[test]
fn hints_for_common_mistakes() {
    let d = first_error("fn f() -> float { else { } }");
    assert_eq!(d.message, "expected a statement or `}`, found `else`");
    assert!(d.notes[0].contains("`else` must follow"));
    let d = first_error("fn f() -> float { if a = b { } }");
    assert!(d.notes.iter().any(|n| n.contains("`==`")));
    let d = first_error("surface s() { return 1.0; }");
    assert_eq!(d.message, "expected `->`, found `{`");
    assert!(d.notes[0].contains("`-> float`"));
    let d = first_error("fn f() -> float { let x; }");
    assert_eq!(d.message, "expected `:` or `=`, found `;`");
    assert!(d.notes[0].contains("initial value"));
}

#[test]
fn unexpected_end_of_input() {
    let text = "const c = 1";
    let d = first_error(text);
    assert_eq!(d.code, Code::UnexpectedEnd);
    assert_eq!(d.span().range(), text.len()..text.len());
    assert_eq!(
        d.message,
        "unexpected end of input: expected `;` or an operator"
    );
    // Trailing comments and whitespace belong to the input: the end is the very end.
    let text = "surface s() -> float // result\n  ";
    let d = first_error(text);
    assert_eq!(d.code, Code::UnexpectedEnd);
    assert_eq!(d.span().range(), text.len()..text.len());
    assert_eq!(d.message, "unexpected end of input: expected `{`");
}

#[test]
fn an_unclosed_delimiter_is_reported_at_the_end_with_the_opening_one() {
    let text = "surface s() -> float {\n    return 1.0;\n";
    let d = first_error(text);
    assert_eq!(d.code, Code::UnclosedDelimiter);
    assert_eq!(d.span().range(), text.len()..text.len());
    assert_eq!(d.secondary.len(), 1);
    assert_eq!(&text[d.secondary[0].span.range()], "{");
    assert_eq!(d.secondary[0].span.start, 21);
    assert_eq!(d.message, "unclosed `{`: the input ends before its `}`");

    // The innermost open delimiter is named.
    let text = "surface s() -> float { if a { return f(1, 2";
    let d = first_error(text);
    assert_eq!(d.code, Code::UnclosedDelimiter);
    assert_eq!(d.secondary[0].span.start as usize, text.find("(1").unwrap());
    assert_eq!(d.message, "unclosed `(`: the input ends before its `)`");

    let text = "surface s(varying a: float in [0, 1";
    let d = first_error(text);
    assert_eq!(d.code, Code::UnclosedDelimiter);
    assert_eq!(&text[d.secondary[0].span.range()], "[");
    assert_eq!(d.secondary[0].span.start as usize, text.find('[').unwrap());
}

#[test]
fn closed_delimiters_before_the_end_are_not_unclosed() {
    let d = first_error("fn f() -> float { return 1.0; } const");
    assert_eq!(d.code, Code::UnexpectedEnd);
}

#[test]
fn chained_comparisons() {
    for (text, chain) in [
        ("const c = a < b < c;", "a < b < c"),
        ("const c = a == b == c;", "a == b == c"),
        ("const c = a <= b > c;", "a <= b > c"),
        ("const c = a < b == c;", "a < b == c"),
        ("const c = a != b >= c;", "a != b >= c"),
        ("const c = x && a < b < c || y;", "a < b < c"),
    ] {
        let errors = errors_of(text);
        assert_eq!(errors.len(), 1, "{text}: {errors:?}");
        assert_eq!(errors[0].code, Code::ChainedComparison, "{text}");
        assert_eq!(covered(text, &errors[0]), chain, "{text}");
        assert!(errors[0].notes[0].contains("`&&`"), "{text}");
    }
    let d = first_error("const c = a < b < c;");
    assert_eq!(d.message, "comparison operators cannot be chained");
    assert_eq!(
        d.notes[0],
        "to test both, join two comparisons with `&&`: `a < b && b < c`"
    );
}

#[test]
fn a_long_chain_is_reported_once() {
    let errors = errors_of("const c = a < b < c < d < e;");
    assert_eq!(errors.len(), 1);
    let errors = errors_of("const c = a < b == c < d;");
    assert_eq!(errors.len(), 1);
}

#[test]
fn each_chain_is_reported_and_parsing_goes_on() {
    let text = "const c = a < b < c;\nconst d = (x == y == z);\nconst e = 1";
    let errors = errors_of(text);
    let codes: Vec<Code> = errors.iter().map(|d| d.code).collect();
    assert_eq!(
        codes,
        [
            Code::ChainedComparison,
            Code::ChainedComparison,
            Code::UnexpectedEnd
        ]
    );
    assert_eq!(covered(text, &errors[1]), "x == y == z");
}

#[test]
fn parenthesized_comparisons_are_not_chains() {
    super::parse_ok("const c = (a < b) == c;");
    super::parse_ok("const c = a == (b < c);");
    super::parse_ok("const c = a < b && b < c;");
    super::parse_ok("const c = (a == b) != (c == d);");
}

#[test]
fn a_flat_sum_of_products_is_not_nested_too_deeply() {
    // 200 terms: 199 `+` deep, each term adding one `*` and one `.`, not one per term.
    let terms = vec!["a.x * -b"; 200].join(" + ");
    super::parse_ok(&format!("const c = {terms};"));
    // Past the limit in one chain is still refused.
    let terms = vec!["a.x * b"; MAX_NESTING as usize + 8].join(" + ");
    let errors = errors_of(&format!("const c = {terms};"));
    assert!(errors.iter().any(|e| e.code == Code::TooDeeplyNested));
}

#[test]
fn nesting_past_the_limit_is_an_error_not_a_crash() {
    let depth = MAX_NESTING as usize * 4;
    for text in [
        format!("const c = {}x{};", "(".repeat(depth), ")".repeat(depth)),
        format!("const c = {}x;", "-".repeat(depth)),
        format!("const c = {};", vec!["a"; depth].join(" + ")),
        format!("const c = x{};", ".x".repeat(depth)),
        format!(
            "fn f() -> float {{ {} }}",
            "{".repeat(depth) + &"}".repeat(depth)
        ),
        format!(
            "fn f() -> float {{ if a {{ }} {} }}",
            "else if a { } ".repeat(depth)
        ),
        // Unclosed too: the check runs before the parser could build the tree.
        format!("const c = f({}", vec!["a"; depth].join(" * ")),
    ] {
        let errors = errors_of(&text);
        assert_eq!(errors.len(), 1, "{}", &text[..40]);
        assert_eq!(errors[0].code, Code::TooDeeplyNested, "{}", &text[..40]);
    }
}

#[test]
fn a_huge_flat_file_is_fine() {
    let text: String = (0..5000)
        .map(|i| format!("const c{i} = {i} + 1;\n"))
        .collect();
    assert_eq!(super::parse_ok(&text).items.len(), 5000);
}
