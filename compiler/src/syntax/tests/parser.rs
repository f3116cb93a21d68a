//! The grammar: every construct of docs/language.md, precedence and associativity, trailing
//! commas, `else if` chains, `length` as a name and as a range, and spans on the nodes.

use super::print::expr;
use super::{FILE, parse_ok};
use crate::syntax::ast::*;

/// The expression `text`, parsed as a constant's value and printed fully parenthesized.
fn e(text: &str) -> String {
    expr(&const_value(text))
}

fn const_value(text: &str) -> Expr {
    let source = format!("const c = {text};");
    match parse_ok(&source).items.remove(0) {
        Item::Const(c) => c.value,
        other => panic!("not a const: {other:?}"),
    }
}

/// The statements of `fn f() -> float { BODY }`.
fn body(text: &str) -> Vec<Stmt> {
    let source = format!("fn f() -> float {{ {text} }}");
    match parse_ok(&source).items.remove(0) {
        Item::Function(f) => f.body.stmts,
        other => panic!("not a fn: {other:?}"),
    }
}

fn surface_params(params: &str) -> Vec<SurfaceParam> {
    let source = format!("surface s({params}) -> float {{ return 0.0; }}");
    match parse_ok(&source).items.remove(0) {
        Item::Surface(s) => s.params,
        other => panic!("not a surface: {other:?}"),
    }
}

fn text_of(source: &str, span: crate::span::Span) -> &str {
    assert_eq!(span.file, FILE);
    &source[span.range()]
}

const PHONG: &str = r#"
// Phong shading, one infinite light plus ambient (TR92-034, "Phong Shading").
surface phong(
    varying N: vec3 in [-1, 1],           // interpolated normal, not unit length
    varying kd: float in [0, 1] = 0.8,    // per-object constant or per-vertex value
    varying ks: float in [0, 1] = 0.5,
    uniform L: vec3 unit = vec3(0.0, 0.0, 1.0),   // direction to the light
    uniform E: vec3 unit = vec3(0.0, 0.0, -1.0),  // constant eye vector: the paper's approximation
    uniform light: float in [0, 1] = 0.9,
    uniform amb: float in [0, 1] = 0.1,
    uniform spec: int = 128,
) -> float {
    let n = normalize(N);
    let r = reflect(E, n);                // with the built-in I instead: the true eye vector
    let diffuse = max(dot(L, n), 0.0);
    let highlight = pow(max(dot(L, r), 0.0), spec);
    return (amb + diffuse * light) * kd + highlight * light * ks;
}
"#;

#[test]
fn the_first_shader_of_the_language_reference() {
    let file = parse_ok(PHONG);
    assert_eq!(file.items.len(), 1);
    let Item::Surface(s) = &file.items[0] else {
        panic!("a surface")
    };
    assert_eq!(s.name.name, "phong");
    assert_eq!(text_of(PHONG, s.name.span), "phong");
    assert_eq!(s.ret.name, TypeName::Float);
    let names: Vec<&str> = s.params.iter().map(|p| p.name.name.as_str()).collect();
    assert_eq!(names, ["N", "kd", "ks", "L", "E", "light", "amb", "spec"]);
    assert_eq!(s.params[0].qualifier, Qualifier::Varying);
    assert_eq!(s.params[3].qualifier, Qualifier::Uniform);
    assert_eq!(text_of(PHONG, s.params[3].qualifier_span), "uniform");
    assert_eq!(
        text_of(PHONG, s.params[1].span),
        "varying kd: float in [0, 1] = 0.8"
    );
    assert!(matches!(s.params[3].range, Some(RangeDecl::Unit { .. })));
    assert_eq!(s.params[7].ty.name, TypeName::Int);
    assert!(s.params[7].range.is_none());
    assert_eq!(s.body.stmts.len(), 5);
    let StmtKind::Return { value } = &s.body.stmts[4].kind else {
        panic!("a return")
    };
    assert_eq!(
        expr(value),
        "((paren((amb + (diffuse * light))) * kd) + ((highlight * light) * ks))"
    );
    assert!(text_of(PHONG, s.span).starts_with("surface phong("));
    assert!(text_of(PHONG, s.span).ends_with("* ks;\n}"));
}

#[test]
fn items_in_any_order() {
    let source = r#"
        fn sq(x: float) -> float { return x * x; }
        const K = 3;
        surface a() -> vec3 { return vec3(sq(0.5)); }
        import "lib/util.ppsl";
        const J: float = 0.25;
        import "other.ppsl";
    "#;
    let file = parse_ok(source);
    let kinds: Vec<&str> = file
        .items
        .iter()
        .map(|i| match i {
            Item::Surface(_) => "surface",
            Item::Function(_) => "fn",
            Item::Const(_) => "const",
            Item::Import(_) => "import",
        })
        .collect();
    assert_eq!(
        kinds,
        ["fn", "const", "surface", "import", "const", "import"]
    );
    let Item::Import(import) = &file.items[3] else {
        panic!()
    };
    assert_eq!(import.path, "lib/util.ppsl");
    assert_eq!(text_of(source, import.path_span), "\"lib/util.ppsl\"");
    assert_eq!(text_of(source, import.span), "import \"lib/util.ppsl\";");
    let Item::Const(k) = &file.items[1] else {
        panic!()
    };
    assert!(k.ty.is_none());
    let Item::Const(j) = &file.items[4] else {
        panic!()
    };
    assert_eq!(j.ty.map(|t| t.name), Some(TypeName::Float));
    assert_eq!(text_of(source, j.span), "const J: float = 0.25;");
    assert_eq!(file.items[0].span(), {
        let Item::Function(f) = &file.items[0] else {
            panic!()
        };
        f.span
    });
}

#[test]
fn an_empty_file_has_no_items() {
    assert!(parse_ok("").items.is_empty());
    assert!(parse_ok("  // nothing\n/* at all */ ").items.is_empty());
}

#[test]
fn functions_and_their_parameters() {
    let source = "fn mixc(a: vec3, b: vec3, t: float,) -> vec3 { return mix(a, b, t); }";
    let Item::Function(f) = parse_ok(source).items.remove(0) else {
        panic!()
    };
    assert_eq!(f.name.name, "mixc");
    let params: Vec<(&str, TypeName)> = f
        .params
        .iter()
        .map(|p| (p.name.name.as_str(), p.ty.name))
        .collect();
    assert_eq!(
        params,
        [
            ("a", TypeName::Vec3),
            ("b", TypeName::Vec3),
            ("t", TypeName::Float)
        ]
    );
    assert_eq!(text_of(source, f.params[2].span), "t: float");
    assert_eq!(f.ret.name, TypeName::Vec3);
    assert_eq!(text_of(source, f.body.span), "{ return mix(a, b, t); }");
    let Item::Function(g) = parse_ok("fn g() -> int { return 1; }").items.remove(0) else {
        panic!()
    };
    assert!(g.params.is_empty());
}

#[test]
fn every_type_name() {
    let params = surface_params(
        "uniform a: float, uniform b: int, uniform c: bool, varying d: vec2, varying e: vec3, \
         uniform f: texture",
    );
    let types: Vec<TypeName> = params.iter().map(|p| p.ty.name).collect();
    assert_eq!(
        types,
        [
            TypeName::Float,
            TypeName::Int,
            TypeName::Bool,
            TypeName::Vec2,
            TypeName::Vec3,
            TypeName::Texture
        ]
    );
}

#[test]
fn parameter_ranges_perspective_and_defaults() {
    let source = "varying uv: vec2 in [0, 1] perspective = vec2(0.5, 0.5), \
                  varying n: vec3 length in [0.5, -lo,], uniform u: vec3 unit, \
                  varying w: float perspective, uniform k: float in [K, 2 * K]";
    let params = surface_params(source);
    assert_eq!(params.len(), 5);

    let uv = &params[0];
    let Some(RangeDecl::Interval { lo, hi, .. }) = &uv.range else {
        panic!("an interval: {:?}", uv.range)
    };
    assert_eq!((expr(lo), expr(hi)), ("0".into(), "1".into()));
    assert!(uv.perspective.is_some());
    assert_eq!(expr(uv.default.as_ref().unwrap()), "vec2(0.5, 0.5)");

    let Some(RangeDecl::Length { lo, hi, .. }) = &params[1].range else {
        panic!("a length range")
    };
    assert_eq!((expr(lo), expr(hi)), ("0.5".into(), "(-lo)".into()));
    assert!(params[1].perspective.is_none() && params[1].default.is_none());

    assert!(matches!(params[2].range, Some(RangeDecl::Unit { .. })));
    assert!(params[3].range.is_none() && params[3].perspective.is_some());
    let Some(RangeDecl::Interval { lo, hi, .. }) = &params[4].range else {
        panic!()
    };
    assert_eq!((expr(lo), expr(hi)), ("K".into(), "(2 * K)".into()));
}

#[test]
fn spans_of_ranges_and_perspective() {
    let params = "varying uv: vec2 in [0, 1] perspective, varying n: vec3 length in [1, 2], \
                  varying m: vec3 unit";
    let source = format!("surface s({params}) -> float {{ return 0.0; }}");
    let Item::Surface(s) = parse_ok(&source).items.remove(0) else {
        panic!()
    };
    let spans: Vec<&str> = s
        .params
        .iter()
        .map(|p| text_of(&source, p.range.as_ref().unwrap().span()))
        .collect();
    assert_eq!(spans, ["in [0, 1]", "length in [1, 2]", "unit"]);
    assert_eq!(
        text_of(&source, s.params[0].perspective.unwrap()),
        "perspective"
    );
}

#[test]
fn length_is_a_callable_name() {
    assert_eq!(
        e("length(v) + length(vec3(1, 2, 3))"),
        "(length(v) + length(vec3(1, 2, 3)))"
    );
    let stmts = body("let length = 1.0; length += 2.0; return length;");
    let StmtKind::Let { name, .. } = &stmts[0].kind else {
        panic!()
    };
    assert_eq!(name.name, "length");
    // A parameter may be named `length` and have a `length` range (sema decides).
    let params = surface_params("varying length: vec3 length in [1, 2]");
    assert_eq!(params[0].name.name, "length");
    assert!(matches!(params[0].range, Some(RangeDecl::Length { .. })));
}

#[test]
fn let_and_var_with_and_without_types() {
    let stmts = body("let a = 1.0; let b: vec3 = v; var c = 2; var d: int = 3;");
    let summary: Vec<String> = stmts
        .iter()
        .map(|s| match &s.kind {
            StmtKind::Let { name, ty, value } => {
                format!("let {} {:?} {}", name.name, ty.map(|t| t.name), expr(value))
            }
            StmtKind::Var { name, ty, value } => {
                format!("var {} {:?} {}", name.name, ty.map(|t| t.name), expr(value))
            }
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(
        summary,
        [
            "let a None 1.0",
            "let b Some(Vec3) v",
            "var c None 2",
            "var d Some(Int) 3"
        ]
    );
}

#[test]
fn assignments_and_component_assignments() {
    let source = "x = 1; x += 2; x -= 3; x *= 4; x /= 5; v.x = 6; v.xy += w;";
    let stmts = body(source);
    let summary: Vec<(AssignOp, String, Option<String>, String)> = stmts
        .iter()
        .map(|s| match &s.kind {
            StmtKind::Assign { place, op, value } => (
                *op,
                place.name.name.clone(),
                place.components.as_ref().map(|c| c.name.clone()),
                expr(value),
            ),
            other => panic!("{other:?}"),
        })
        .collect();
    use AssignOp::*;
    assert_eq!(
        summary,
        [
            (Set, "x".into(), None, "1".into()),
            (Add, "x".into(), None, "2".into()),
            (Sub, "x".into(), None, "3".into()),
            (Mul, "x".into(), None, "4".into()),
            (Div, "x".into(), None, "5".into()),
            (Set, "v".into(), Some("x".into()), "6".into()),
            (Add, "v".into(), Some("xy".into()), "w".into()),
        ]
    );
    let source = "fn f() -> float { v.xy += w; }".to_string();
    let Item::Function(f) = parse_ok(&source).items.remove(0) else {
        panic!()
    };
    let StmtKind::Assign { place, .. } = &f.body.stmts[0].kind else {
        panic!()
    };
    assert_eq!(text_of(&source, place.span), "v.xy");
    assert_eq!(
        text_of(&source, place.components.as_ref().unwrap().span),
        "xy"
    );
    assert_eq!(text_of(&source, f.body.stmts[0].span), "v.xy += w;");
}

#[test]
fn blocks_for_loops_and_returns() {
    let source = "{ let a = 1; { } } for i in 0..n + 1 { x += float(i); } return x;";
    let stmts = body(source);
    assert_eq!(stmts.len(), 3);
    let StmtKind::Block(block) = &stmts[0].kind else {
        panic!()
    };
    assert_eq!(block.stmts.len(), 2);
    assert!(matches!(&block.stmts[1].kind, StmtKind::Block(b) if b.stmts.is_empty()));
    let StmtKind::For {
        var,
        start,
        end,
        body,
    } = &stmts[1].kind
    else {
        panic!()
    };
    assert_eq!(var.name, "i");
    assert_eq!((expr(start), expr(end)), ("0".into(), "(n + 1)".into()));
    assert_eq!(body.stmts.len(), 1);
    let StmtKind::Return { value } = &stmts[2].kind else {
        panic!()
    };
    assert_eq!(expr(value), "x");
}

/// The `if` chain of `stmt` as text: `if C [..] else if C [..] else [..]` with statement
/// counts.
fn if_chain(stmt: &Stmt) -> String {
    let StmtKind::If {
        cond,
        then,
        otherwise,
    } = &stmt.kind
    else {
        panic!("an if: {stmt:?}")
    };
    let mut text = format!("if {} [{}]", expr(cond), then.stmts.len());
    match otherwise {
        None => {}
        Some(block) => match block.stmts.as_slice() {
            [inner] if block.span == inner.span && matches!(inner.kind, StmtKind::If { .. }) => {
                text += &format!(" else {}", if_chain(inner));
            }
            stmts => text += &format!(" else [{}]", stmts.len()),
        },
    }
    text
}

#[test]
fn if_else_if_else_chains() {
    let stmts = body(
        "if a { x = 1; } \
         if a { } else { x = 2; y = 3; } \
         if a < b { } else if b { x = 1; } else if c { } else { } \
         if !a { } else { if b { } }",
    );
    let chains: Vec<String> = stmts.iter().map(if_chain).collect();
    assert_eq!(
        chains,
        [
            "if a [1]",
            "if a [0] else [2]",
            "if (a < b) [0] else if b [1] else if c [0] else [0]",
            "if (!a) [0] else [1]",
        ]
    );
    let source = "fn f() -> float { if a { } else if b { } else { } }";
    let Item::Function(f) = parse_ok(source).items.remove(0) else {
        panic!()
    };
    let StmtKind::If { otherwise, .. } = &f.body.stmts[0].kind else {
        panic!()
    };
    assert_eq!(
        text_of(source, f.body.stmts[0].span),
        "if a { } else if b { } else { }"
    );
    assert_eq!(
        text_of(source, otherwise.as_ref().unwrap().span),
        "if b { } else { }",
        "an `else if` block spans its `if`"
    );
}

#[test]
fn precedence_highest_first() {
    assert_eq!(e("a || b && c"), "(a || (b && c))");
    assert_eq!(e("a && b || c"), "((a && b) || c)");
    assert_eq!(e("a && b == c"), "(a && (b == c))");
    assert_eq!(e("a != b + c"), "(a != (b + c))");
    assert_eq!(e("a < b + c"), "(a < (b + c))");
    assert_eq!(e("a >= b * c"), "(a >= (b * c))");
    assert_eq!(e("a + b * c"), "(a + (b * c))");
    assert_eq!(e("a * b + c"), "((a * b) + c)");
    assert_eq!(e("-a * b"), "((-a) * b)");
    assert_eq!(e("!a && b"), "((!a) && b)");
    assert_eq!(e("-a.x"), "(-(a.x))");
    assert_eq!(
        e("a + b <= c * d || !e && f > g"),
        "(((a + b) <= (c * d)) || ((!e) && (f > g)))"
    );
}

#[test]
fn binary_operators_associate_left() {
    assert_eq!(e("a - b - c"), "((a - b) - c)");
    assert_eq!(e("a / b / c"), "((a / b) / c)");
    assert_eq!(e("a / b * c"), "((a / b) * c)");
    assert_eq!(e("a - b + c"), "((a - b) + c)");
    assert_eq!(e("a && b && c"), "((a && b) && c)");
    assert_eq!(e("a || b || c"), "((a || b) || c)");
}

#[test]
fn unary_operators_nest() {
    assert_eq!(e("--a"), "(-(-a))");
    assert_eq!(e("!!a"), "(!(!a))");
    assert_eq!(e("-!a"), "(-(!a))");
    assert_eq!(e("a - -b"), "(a - (-b))");
    assert_eq!(e("a*-b"), "(a * (-b))");
}

#[test]
fn parentheses_are_kept() {
    assert_eq!(e("(a + b) * c"), "(paren((a + b)) * c)");
    assert_eq!(e("((a))"), "paren(paren(a))");
    assert_eq!(e("(a < b) == c"), "(paren((a < b)) == c)");
    assert_eq!(e("(v).xy"), "(paren(v).xy)");
}

#[test]
fn literals() {
    assert_eq!(const_value("42").kind, ExprKind::Int(42));
    assert_eq!(const_value("0.5").kind, ExprKind::Float(0.5));
    assert_eq!(const_value("2e3").kind, ExprKind::Float(2000.0));
    assert_eq!(const_value("true").kind, ExprKind::Bool(true));
    assert_eq!(const_value("false").kind, ExprKind::Bool(false));
    assert_eq!(e("-1"), "(-1)");
}

#[test]
fn constructors_calls_and_swizzles() {
    assert_eq!(e("vec3(1, v.xy)"), "vec3(1, (v.xy))");
    assert_eq!(e("vec2(0.5)"), "vec2(0.5)");
    assert_eq!(e("float(i) / 2"), "(float(i) / 2)");
    // The other type names construct too; sema rejects them.
    assert_eq!(e("int(x) + bool(y)"), "(int(x) + bool(y))");
    assert!(
        matches!(const_value("vec3(1)").kind, ExprKind::Construct { ty, .. } if ty.name == TypeName::Vec3)
    );
    assert!(matches!(const_value("f()").kind, ExprKind::Call { ref args, .. } if args.is_empty()));
    assert_eq!(e("max(dot(a, b), 0.0)"), "max(dot(a, b), 0.0)");
    assert_eq!(e("v.zyx.x"), "((v.zyx).x)");
    assert_eq!(e("normalize(n).x"), "(normalize(n).x)");
    assert_eq!(e("vec3(1, 2, 3).z"), "(vec3(1, 2, 3).z)");
}

#[test]
fn trailing_commas_everywhere() {
    assert_eq!(e("f(a, b,)"), "f(a, b)");
    assert_eq!(e("vec3(a, b, c,)"), "vec3(a, b, c)");
    let params = surface_params("varying a: float in [0, 1,], uniform b: int,");
    assert_eq!(params.len(), 2);
    parse_ok("fn f(a: float,) -> float { return a; }");
}

#[test]
fn expression_spans_cover_their_source() {
    let source = "const c = -a.x + f(b, (c)) * vec2(1, 2).y;";
    let Item::Const(c) = parse_ok(source).items.remove(0) else {
        panic!()
    };
    assert_eq!(
        text_of(source, c.value.span),
        "-a.x + f(b, (c)) * vec2(1, 2).y"
    );
    let ExprKind::Binary { lhs, rhs, .. } = &c.value.kind else {
        panic!()
    };
    assert_eq!(text_of(source, lhs.span), "-a.x");
    assert_eq!(text_of(source, rhs.span), "f(b, (c)) * vec2(1, 2).y");
    let ExprKind::Unary { operand, .. } = &lhs.kind else {
        panic!()
    };
    assert_eq!(text_of(source, operand.span), "a.x");
    let ExprKind::Swizzle { base, components } = &operand.kind else {
        panic!()
    };
    assert_eq!(text_of(source, base.span), "a");
    assert_eq!(text_of(source, components.span), "x");
    let ExprKind::Binary {
        lhs: call,
        rhs: swizzle,
        ..
    } = &rhs.kind
    else {
        panic!()
    };
    let ExprKind::Call { callee, args } = &call.kind else {
        panic!()
    };
    assert_eq!(text_of(source, callee.span), "f");
    assert_eq!(text_of(source, args[1].span), "(c)");
    let ExprKind::Swizzle { base, .. } = &swizzle.kind else {
        panic!()
    };
    let ExprKind::Construct { ty, .. } = &base.kind else {
        panic!()
    };
    assert_eq!(text_of(source, ty.span), "vec2");
}

#[test]
fn statement_spans_cover_their_source() {
    let source = "fn f() -> float { let a: int = 1; for i in 0..3 { } return a; }";
    let Item::Function(f) = parse_ok(source).items.remove(0) else {
        panic!()
    };
    let spans: Vec<&str> = f
        .body
        .stmts
        .iter()
        .map(|s| text_of(source, s.span))
        .collect();
    assert_eq!(spans, ["let a: int = 1;", "for i in 0..3 { }", "return a;"]);
}

#[test]
fn the_nesting_limit_is_generous() {
    // Well past anything a shader needs, but within the limit.
    let deep = format!("{}x{}", "(".repeat(100), ")".repeat(100));
    parse_ok(&format!("const c = {deep};"));
    let sum = vec!["a"; 200].join(" + ");
    parse_ok(&format!("const c = {sum};"));
    let many: String = (0..500).map(|i| format!("let a{i} = b + c * d;")).collect();
    assert_eq!(body(&many).len(), 500, "siblings do not add up");
    let args = vec!["(a + b)"; 300].join(", ");
    parse_ok(&format!("const c = f({args});"));
}
