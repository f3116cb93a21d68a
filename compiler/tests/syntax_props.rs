//! Properties of `syntax::parse` on arbitrary input: random bytes, and random sequences of
//! real tokens (keywords, punctuation, numbers good and bad, names, comments) glued with
//! spaces and newlines. It must never panic or hang; every diagnostic's spans lie inside the
//! input; an AST comes back exactly when there is no error, and its nodes' spans lie inside
//! the input and inside their parents'.

use ppsl_compiler::span::{FileId, Span};
use ppsl_compiler::syntax::ast::*;
use ppsl_compiler::syntax::parse;
use proptest::prelude::*;

const FILE: FileId = FileId(3);

const TOKENS: &[&str] = &[
    // Keywords and type names.
    "surface",
    "fn",
    "const",
    "import",
    "uniform",
    "varying",
    "in",
    "unit",
    "length",
    "perspective",
    "let",
    "var",
    "if",
    "else",
    "for",
    "return",
    "true",
    "false",
    "float",
    "int",
    "bool",
    "vec2",
    "vec3",
    "texture",
    // Punctuation.
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ",",
    ";",
    ":",
    ".",
    "..",
    "->",
    "=",
    "+=",
    "-=",
    "*=",
    "/=",
    "+",
    "-",
    "*",
    "/",
    "<",
    "<=",
    ">",
    ">=",
    "==",
    "!=",
    "&&",
    "||",
    "!",
    // Literals, good and bad.
    "0",
    "1",
    "42",
    "0.5",
    "1e3",
    "2.5e-2",
    "9223372036854775807",
    "9223372036854775808",
    "1.",
    ".5",
    "1e",
    "1e999",
    "0..5",
    "\"lib/a.ppsl\"",
    "\"open",
    // Names, comments, odd characters.
    "x",
    "v",
    "N",
    "normalize",
    "xyz",
    "_t1",
    "//c\n",
    "/*",
    "*/",
    "/* c */",
    "#",
    "&",
    "|",
    "é",
    "\u{0}",
];

const GLUE: &[&str] = &[" ", "\n", "", "  ", "\t"];

fn token_soup() -> impl Strategy<Value = String> {
    prop::collection::vec(
        (prop::sample::select(TOKENS), prop::sample::select(GLUE)),
        0..80,
    )
    .prop_map(|parts| {
        parts
            .into_iter()
            .flat_map(|(token, glue)| [token, glue])
            .collect()
    })
}

/// Well-formed expressions, built recursively.
fn valid_expr() -> impl Strategy<Value = String> {
    let leaf = prop::sample::select(&["a", "N", "1", "0.5", "2e3", "true", "length"][..])
        .prop_map(str::to_string);
    leaf.prop_recursive(4, 32, 3, |inner| {
        prop_oneof![
            (
                inner.clone(),
                prop::sample::select(&["+", "-", "*", "/", "&&", "||", "<", "=="][..]),
                inner.clone()
            )
                .prop_map(|(a, op, b)| format!("({a}) {op} ({b})")),
            (prop::sample::select(&["-", "!"][..]), inner.clone())
                .prop_map(|(op, a)| format!("{op}{a}")),
            inner.clone().prop_map(|a| format!("({a}).xy")),
            prop::collection::vec(inner.clone(), 0..4)
                .prop_map(|args| format!("f({})", args.join(", "))),
            prop::collection::vec(inner, 1..4)
                .prop_map(|args| format!("vec3({},)", args.join(", "))),
        ]
    })
}

/// Expressions that are mostly well formed, with a random token sometimes spliced in.
fn shaped_expr() -> impl Strategy<Value = String> {
    (
        valid_expr(),
        prop::option::weighted(
            0.3,
            (any::<prop::sample::Index>(), prop::sample::select(TOKENS)),
        ),
    )
        .prop_map(|(e, splice)| match splice {
            None => e,
            Some((at, token)) => {
                let cut = at.index(e.len() + 1);
                let cut = (0..=cut)
                    .rev()
                    .find(|&i| e.is_char_boundary(i))
                    .unwrap_or(0);
                format!("{} {token} {}", &e[..cut], &e[cut..])
            }
        })
}

/// Statement- and item-shaped programs around those expressions: many parse, and the rest
/// fail deep inside the grammar rather than at the first token.
fn shaped_program() -> impl Strategy<Value = String> {
    prop::collection::vec(shaped_expr(), 1..6).prop_map(|exprs| {
        let stmts: String = exprs
            .iter()
            .enumerate()
            .map(|(i, e)| match i % 4 {
                0 => format!("let t{i} = {e};\n"),
                1 => format!("if {e} {{ t.x += {e}; }} else if a {{ }} else {{ }}\n"),
                2 => format!("for i in 0..{e} {{ var v: vec3 = {e}; }}\n"),
                _ => format!("{{ t = {e}; }}\n"),
            })
            .collect();
        format!(
            "import \"x.ppsl\";\nconst K: int = {};\nsurface s(varying a: vec3 length in [0, {}] perspective = {},) -> float {{\n{stmts}return a;\n}}\nfn g(x: float) -> float {{ return {}; }}",
            exprs[0], exprs[0], exprs[0], exprs[0]
        )
    })
}

fn check_span(span: Span, len: usize, outer: Option<Span>) -> Result<(), TestCaseError> {
    prop_assert_eq!(span.file, FILE);
    prop_assert!(
        span.start <= span.end && span.end as usize <= len,
        "{:?} outside 0..{}",
        span,
        len
    );
    if let Some(outer) = outer {
        prop_assert!(
            outer.start <= span.start && span.end <= outer.end,
            "{:?} outside its parent {:?}",
            span,
            outer
        );
    }
    Ok(())
}

fn check_expr(e: &Expr, len: usize, outer: Span) -> Result<(), TestCaseError> {
    check_span(e.span, len, Some(outer))?;
    match &e.kind {
        ExprKind::Int(_) | ExprKind::Float(_) | ExprKind::Bool(_) => {}
        ExprKind::Name(n) => check_span(n.span, len, Some(e.span))?,
        ExprKind::Construct { ty, args } => {
            check_span(ty.span, len, Some(e.span))?;
            for a in args {
                check_expr(a, len, e.span)?;
            }
        }
        ExprKind::Call { callee, args } => {
            check_span(callee.span, len, Some(e.span))?;
            for a in args {
                check_expr(a, len, e.span)?;
            }
        }
        ExprKind::Swizzle { base, components } => {
            check_expr(base, len, e.span)?;
            check_span(components.span, len, Some(e.span))?;
        }
        ExprKind::Unary { operand, .. } => check_expr(operand, len, e.span)?,
        ExprKind::Binary { lhs, rhs, .. } => {
            check_expr(lhs, len, e.span)?;
            check_expr(rhs, len, e.span)?;
            prop_assert!(lhs.span.end <= rhs.span.start);
        }
        ExprKind::Paren(inner) => check_expr(inner, len, e.span)?,
    }
    Ok(())
}

fn check_block(b: &Block, len: usize, outer: Span) -> Result<(), TestCaseError> {
    check_span(b.span, len, Some(outer))?;
    for s in &b.stmts {
        check_span(s.span, len, Some(b.span))?;
        match &s.kind {
            StmtKind::Let { value, .. } | StmtKind::Var { value, .. } => {
                check_expr(value, len, s.span)?
            }
            StmtKind::Assign { place, value, .. } => {
                check_span(place.span, len, Some(s.span))?;
                check_expr(value, len, s.span)?;
            }
            StmtKind::If {
                cond,
                then,
                otherwise,
            } => {
                check_expr(cond, len, s.span)?;
                check_block(then, len, s.span)?;
                if let Some(o) = otherwise {
                    check_block(o, len, s.span)?;
                }
            }
            StmtKind::For {
                start, end, body, ..
            } => {
                check_expr(start, len, s.span)?;
                check_expr(end, len, s.span)?;
                check_block(body, len, s.span)?;
            }
            StmtKind::Return { value } => check_expr(value, len, s.span)?,
            StmtKind::Block(inner) => check_block(inner, len, s.span)?,
        }
    }
    Ok(())
}

fn check_file(file: &File, len: usize) -> Result<(), TestCaseError> {
    for item in &file.items {
        let span = item.span();
        check_span(span, len, None)?;
        match item {
            Item::Surface(s) => {
                for p in &s.params {
                    check_span(p.span, len, Some(span))?;
                    if let Some(d) = &p.default {
                        check_expr(d, len, p.span)?;
                    }
                }
                check_block(&s.body, len, span)?;
            }
            Item::Function(f) => check_block(&f.body, len, span)?,
            Item::Const(c) => check_expr(&c.value, len, span)?,
            Item::Import(i) => check_span(i.path_span, len, Some(span))?,
        }
    }
    Ok(())
}

fn check_parse(bytes: &[u8]) -> Result<(), TestCaseError> {
    let (ast, diagnostics) = parse(FILE, bytes);
    for d in &diagnostics {
        check_span(d.span(), bytes.len(), None)?;
        for label in &d.secondary {
            check_span(label.span, bytes.len(), None)?;
        }
        prop_assert!(!d.message.is_empty());
        prop_assert!(!d.message.contains("Token::"), "{}", d.message);
    }
    prop_assert_eq!(ast.is_some(), diagnostics.is_empty());
    if let Some(ast) = ast {
        check_file(&ast, bytes.len())?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        check_parse(&bytes)?;
    }

    #[test]
    fn random_ascii(text in "[ -~\n]{0,200}") {
        check_parse(text.as_bytes())?;
    }

    #[test]
    fn random_token_sequences(text in token_soup()) {
        check_parse(text.as_bytes())?;
    }

    #[test]
    fn shaped_programs(text in shaped_program()) {
        check_parse(text.as_bytes())?;
    }
}

#[test]
fn most_shaped_programs_parse() {
    // The generator above is not vacuous: most of its programs are valid, so the AST checks
    // run on them.
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = shaped_program();
    let parsed = (0..100)
        .filter(|_| {
            let text = strategy.new_tree(&mut runner).unwrap().current();
            parse(FILE, text.as_bytes()).0.is_some()
        })
        .count();
    assert!(parsed >= 30, "only {parsed} of 100 parsed");
}
