//! Unit tests of sema, from source text through the driver (in-memory files), with a tiny
//! evaluator of the IR so that the meaning of what sema built is checked, not just its shape.

use std::collections::HashMap;

use crate::diag::Code;
use crate::driver::{Compilation, Compiler, MemoryLoader};
use crate::ir::{
    self, BinaryOp, ConstValue, Expr, Input, Surface, Type, UnaryOp, Uniformity, View, builtins,
};

fn compile_files(files: &[(&str, &str)]) -> (Compilation, Vec<std::path::PathBuf>) {
    let mut loader = MemoryLoader::new();
    for (path, text) in files {
        loader.insert(path, text.as_bytes());
    }
    let compiler = Compiler::new(loader);
    let c = compiler.compile_path(std::path::Path::new(files[0].0));
    let reads = compiler.loader.reads();
    (c, reads)
}

fn compile(src: &str) -> Compilation {
    compile_files(&[("main.ppsl", src)]).0
}

fn render(c: &Compilation) -> String {
    c.diagnostics
        .iter()
        .map(|d| crate::diag::render::to_text(&c.sources, d))
        .collect()
}

/// The only surface of `src`, which must compile without errors.
fn surface(src: &str) -> Surface {
    let c = compile(src);
    let module = c
        .module
        .clone()
        .unwrap_or_else(|| panic!("errors:\n{}", render(&c)));
    module.surfaces.into_iter().next().expect("a surface")
}

/// The codes of every diagnostic of `src`.
fn codes(src: &str) -> Vec<Code> {
    compile(src).diagnostics.iter().map(|d| d.code).collect()
}

fn first_error(src: &str) -> crate::diag::Diagnostic {
    let c = compile(src);
    c.diagnostics
        .iter()
        .find(|d| d.is_error())
        .cloned()
        .unwrap_or_else(|| panic!("no error; diagnostics:\n{}", render(&c)))
}

/// Evaluates a surface: parameters from `set` (else their defaults), at one pixel.
fn eval_at(s: &Surface, set: &[(&str, &[f64])], screen: [f64; 2], depth: f64) -> Vec<f64> {
    let set: HashMap<&str, &[f64]> = set.iter().copied().collect();
    let view = View::default();
    let mut vals: Vec<Vec<f64>> = Vec::with_capacity(s.values.len());
    for (_, v) in s.values.iter() {
        let get = |h: ir::Handle<ir::Value>| vals[h.index()].clone();
        let x = match &v.expr {
            Expr::Literal(c) => c.components(),
            Expr::Param(p) => {
                let param = &s.params[*p];
                match set.get(param.name.as_str()) {
                    Some(x) => x.to_vec(),
                    None => param.default.expect("a value or default").components(),
                }
            }
            Expr::Input(Input::Screen) => screen.to_vec(),
            Expr::Input(Input::Depth) => vec![depth],
            Expr::Input(Input::Position) => view.eye_position(screen, depth).to_vec(),
            Expr::Input(Input::Incident) => view.incident(screen, depth).to_vec(),
            Expr::Derivative { .. } => vec![0.0; v.ty.components()],
            Expr::Compose(parts) => parts.iter().flat_map(|&h| get(h)).collect(),
            Expr::Splat { value, size } => vec![get(*value)[0]; *size as usize],
            Expr::Extract { vector, index } => vec![get(*vector)[*index as usize]],
            Expr::Unary { op, arg } => {
                let a = get(*arg);
                match op {
                    UnaryOp::Neg => a.iter().map(|x| -x).collect(),
                    UnaryOp::Not => vec![if a[0] == 0.0 { 1.0 } else { 0.0 }],
                    UnaryOp::IntToFloat => a,
                }
            }
            Expr::Binary { op, lhs, rhs } => {
                let (a, b) = (get(*lhs), get(*rhs));
                let int = s.values[*lhs].ty == Type::Int;
                let bool01 = |c: bool| if c { 1.0 } else { 0.0 };
                a.iter()
                    .zip(&b)
                    .map(|(&x, &y)| match op {
                        BinaryOp::Add => x + y,
                        BinaryOp::Sub => x - y,
                        BinaryOp::Mul => x * y,
                        BinaryOp::Div if int => (x / y).trunc(),
                        BinaryOp::Div => x / y,
                        BinaryOp::Lt => bool01(x < y),
                        BinaryOp::Le => bool01(x <= y),
                        BinaryOp::Gt => bool01(x > y),
                        BinaryOp::Ge => bool01(x >= y),
                        BinaryOp::Eq => bool01(x == y),
                        BinaryOp::Ne => bool01(x != y),
                        BinaryOp::And => bool01(x != 0.0 && y != 0.0),
                        BinaryOp::Or => bool01(x != 0.0 || y != 0.0),
                    })
                    .collect()
            }
            Expr::Select {
                cond,
                accept,
                reject,
            } => {
                if get(*cond)[0] != 0.0 {
                    get(*accept)
                } else {
                    get(*reject)
                }
            }
            Expr::Call { fun, args } => {
                let comps: Vec<Vec<f64>> = args.iter().map(|&h| get(h)).collect();
                let refs: Vec<&[f64]> = comps.iter().map(Vec::as_slice).collect();
                builtins::eval(*fun, &refs)
            }
        };
        vals.push(x);
    }
    vals[s.output.index()].clone()
}

fn eval(s: &Surface, set: &[(&str, &[f64])]) -> Vec<f64> {
    eval_at(s, set, [10.5, 20.5], 0.5)
}

fn count(s: &Surface, pred: impl Fn(&Expr) -> bool) -> usize {
    s.values.iter().filter(|(_, v)| pred(&v.expr)).count()
}

fn is_select(e: &Expr) -> bool {
    matches!(e, Expr::Select { .. })
}

// ----- Types, coercion, broadcasting -----

#[test]
fn integer_literals_become_floats_where_floats_are_expected() {
    let s = surface(
        "surface s(varying x: float in [0, 1] = 0.5, uniform k: float = 1) -> vec3 {
            let d = max(x * 2 - 1, 0);
            return vec3(0, d, k) / 2;
        }",
    );
    assert_eq!(s.params[1].default, Some(ConstValue::Float(1.0)));
    assert_eq!(eval(&s, &[("x", &[0.75])]), vec![0.0, 0.25, 0.5]);
    assert_eq!(eval(&s, &[("x", &[0.25])]), vec![0.0, 0.0, 0.5]);
}

#[test]
fn an_int_variable_does_not_mix_with_a_float() {
    let d = first_error("surface s(varying x: float) -> float { let i = 2; return x * i; }");
    assert_eq!(d.code, Code::BadOperands);
    assert!(d.message.contains("`int` and a `float`"), "{}", d.message);
    assert!(
        d.notes.iter().any(|n| n.contains("float(i)")),
        "{:?}",
        d.notes
    );
    let ok = surface("surface s(varying x: float) -> float { let i = 2; return x * float(i); }");
    assert_eq!(eval(&ok, &[("x", &[1.5])]), vec![3.0]);
}

#[test]
fn scalars_broadcast_over_vectors_in_operators_and_builtins() {
    let s = surface(
        "surface s(varying c: vec3 in [0, 1], varying two: float = 2.0) -> vec3 {
            let a = c * two + 1.0;
            let b = mix(a, vec3(0.0), 0.5);
            let m = clamp(b, 0.6, 1.0);
            return step(0.8, m) + min(c, 0.1);
        }",
    );
    // `c * two` splats the varying scalar; the splat of `1.0` folds into a vector literal.
    assert_eq!(count(&s, |e| matches!(e, Expr::Splat { .. })), 1);
    // a = (1.2, 2, 3), b = (0.6, 1, 1.5), m = (0.6, 1, 1), step = (0, 1, 1), min = (0.1, 0.1, 0.1)
    let out = eval(&s, &[("c", &[0.1, 0.5, 1.0])]);
    let want = [0.1, 1.1, 1.1];
    for (o, w) in out.iter().zip(want) {
        assert!((o - w).abs() < 1e-12, "{out:?}");
    }
}

#[test]
fn constructors_swizzles_and_component_assignment() {
    let s = surface(
        "surface s(varying v: vec2) -> vec3 {
            var w = vec3(v, 3.0);
            w.x = 7.0;
            w.zy += vec2(10.0, 20.0);
            return w.zyx + vec3(1.0).xyz * 0.0;
        }",
    );
    assert_eq!(eval(&s, &[("v", &[1.0, 2.0])]), vec![13.0, 22.0, 7.0]);
}

#[test]
fn type_errors_have_their_codes() {
    let body = |b: &str| format!("surface s(varying v: vec3, varying x: float) -> float {{ {b} }}");
    let cases = [
        ("return v.w;", Code::BadSwizzle),
        ("return v.xyzx.x;", Code::BadSwizzle),
        ("return x.x;", Code::BadSwizzle),
        ("return vec2(v, x).x;", Code::ConstructorSize),
        ("return clamp(x, 0.0);", Code::WrongArgumentCount),
        ("return dot(v, x);", Code::BadArgument),
        ("return v;", Code::TypeMismatch),
        ("return v.xy + v;", Code::BadOperands),
        ("if x { return 1.0; } return 0.0;", Code::TypeMismatch),
        ("return v < v;", Code::BadOperands),
        ("return int(x);", Code::TypeMismatch),
        ("return nosuch(x);", Code::UnknownFunction),
        ("return y;", Code::UnknownName),
        ("let a = 1.0; a = 2.0; return a;", Code::AssignToImmutable),
        ("x = 2.0; return x;", Code::AssignToImmutable),
        ("screen = vec2(0.0); return x;", Code::AssignToImmutable),
        ("let a = v; a.x = 1.0; return a.x;", Code::AssignToImmutable),
        ("var a = v; a.xx = vec2(1.0); return a.x;", Code::BadSwizzle),
        ("let sin = 1.0; return sin;", Code::ShadowsBuiltin),
        ("let P = 1.0; return P;", Code::ShadowsBuiltin),
        ("return 1 / 0;", Code::ConstDivisionByZero),
        (
            "return float(9223372036854775807 + 1);",
            Code::ConstOverflow,
        ),
        ("return pow(x, -1);", Code::NegativeExponent),
        ("return pow(x, 2.0);", Code::BadArgument),
        ("return fwidth(x);", Code::NoScreenDerivative),
    ];
    for (b, code) in cases {
        let d = first_error(&body(b));
        assert_eq!(d.code, code, "{b}: {}", d.message);
    }
}

#[test]
fn an_unknown_name_suggests_a_close_one() {
    let d = first_error("surface s(varying normal: vec3) -> float { return length(norml); }");
    assert_eq!(d.code, Code::UnknownName);
    assert!(
        d.notes.iter().any(|n| n.contains("`normal`")),
        "{:?}",
        d.notes
    );
}

// ----- Control flow -----

#[test]
fn if_on_a_varying_condition_merges_with_select() {
    let s = surface(
        "surface s(varying x: float in [0, 1] = 0.5) -> float {
            var c = 0.0;
            var u = 5.0;
            if x > 0.5 { c = 1.0; } else if x > 0.25 { c = 2.0; } else { c = 3.0; }
            return c + u;
        }",
    );
    assert_eq!(count(&s, is_select), 2);
    assert_eq!(s.values[s.output].uniformity, Uniformity::Varying);
    assert_eq!(eval(&s, &[("x", &[0.7])]), vec![6.0]);
    assert_eq!(eval(&s, &[("x", &[0.3])]), vec![7.0]);
    assert_eq!(eval(&s, &[("x", &[0.1])]), vec![8.0]);
}

#[test]
fn if_on_a_uniform_condition_keeps_the_var_uniform() {
    let s = surface(
        "surface s(uniform on: bool = true, varying x: float) -> float {
            var k = 1.0;
            if on { k = 2.0; }
            return k * x;
        }",
    );
    let select = s
        .values
        .iter()
        .find(|(_, v)| is_select(&v.expr))
        .expect("a select");
    assert_eq!(select.1.uniformity, Uniformity::Uniform);
    assert_eq!(eval(&s, &[("x", &[3.0])]), vec![6.0]);
    assert_eq!(eval(&s, &[("x", &[3.0]), ("on", &[0.0])]), vec![3.0]);
}

#[test]
fn a_constant_condition_emits_only_the_taken_branch_but_checks_both() {
    let s = surface(
        "const DEBUG = false;
        surface s(varying x: float) -> float {
            var k = x;
            if DEBUG { k = sin(x); } else { k = x * 2.0; }
            return k;
        }",
    );
    assert_eq!(count(&s, is_select), 0);
    assert_eq!(count(&s, |e| matches!(e, Expr::Call { .. })), 0);
    let d = first_error(
        "surface s(varying x: float) -> float {
            if false { return vec3(1.0); }
            return x;
        }",
    );
    assert_eq!(d.code, Code::TypeMismatch);
}

#[test]
fn a_return_under_a_varying_condition_finishes_those_pixels() {
    let s = surface(
        "surface s(varying x: float in [0, 1] = 0.5) -> float {
            var y = x * 2.0;
            if x > 0.5 {
                return 1.0;
            }
            y = y + 10.0;
            if x < 0.1 { return y; }
            return y * 2.0;
        }",
    );
    assert_eq!(eval(&s, &[("x", &[0.75])]), vec![1.0]);
    assert_eq!(eval(&s, &[("x", &[0.05])]), vec![10.1]);
    assert_eq!(eval(&s, &[("x", &[0.25])]), vec![21.0]);
}

#[test]
fn returns_inside_inlined_functions_and_loops() {
    let s = surface(
        "fn first_above(x: float, t: float) -> float {
            for i in 0..4 {
                if x < float(i) * t { return float(i); }
            }
            return -1.0;
        }
        surface s(varying x: float) -> float { return first_above(x, 0.5); }",
    );
    assert_eq!(eval(&s, &[("x", &[0.7])]), vec![2.0]);
    assert_eq!(eval(&s, &[("x", &[1.2])]), vec![3.0]);
    assert_eq!(eval(&s, &[("x", &[5.0])]), vec![-1.0]);
}

#[test]
fn missing_returns_and_unreachable_code() {
    assert!(
        codes("surface s(varying x: float) -> float { if x > 0.0 { return 1.0; } }")
            .contains(&Code::MissingReturn)
    );
    let c = codes("surface s(varying x: float) -> float { return x; let y = 1.0; }");
    assert!(c.contains(&Code::UnreachableCode), "{c:?}");
    assert!(!c.iter().any(|c| c.as_str().starts_with('E')), "{c:?}");
    let c = codes(
        "surface s(varying x: float) -> float { if x > 0.0 { return 1.0; } else { return 2.0; } }",
    );
    assert!(c.is_empty(), "{c:?}");
}

#[test]
fn an_int_assigned_under_a_varying_condition_is_an_error() {
    let d = first_error(
        "surface s(varying x: float) -> float {
            var n = 2;
            if x > 0.5 { n = 4; }
            return pow(x, n);
        }",
    );
    assert_eq!(d.code, Code::VaryingInUniformPosition);
    assert!(d.message.contains("`n`"), "{}", d.message);
}

// ----- Loops -----

#[test]
fn constant_loops_unroll_with_the_constant_index() {
    let s = surface(
        "surface s(varying x: float) -> float {
            var acc = 0.0;
            for i in 0..4 { acc += x * float(i); }
            for j in 3..1 { acc = 100.0; }
            return acc;
        }",
    );
    assert_eq!(eval(&s, &[("x", &[2.0])]), vec![12.0]);
    // 0*x is folded away only if multiplication by 0 is; at least 4 products exist at most.
    assert!(
        count(&s, |e| matches!(
            e,
            Expr::Binary {
                op: BinaryOp::Mul,
                ..
            }
        )) <= 4
    );
}

#[test]
fn a_uniform_bound_with_a_range_unrolls_to_its_maximum_with_guards() {
    let s = surface(
        "surface s(uniform n: int in [0, 5] = 3, varying x: float) -> float {
            var acc = 0.0;
            for i in 0..n { acc += x; }
            return acc;
        }",
    );
    assert_eq!(count(&s, is_select), 5);
    for n in 0..=5 {
        assert_eq!(
            eval(&s, &[("n", &[n as f64]), ("x", &[1.5])]),
            vec![1.5 * n as f64]
        );
    }
}

#[test]
fn a_uniform_bound_without_a_range_is_an_error_with_a_hint() {
    let d = first_error(
        "surface s(uniform n: int = 3, varying x: float) -> float {
            var acc = 0.0;
            for i in 0..n { acc += x; }
            return acc;
        }",
    );
    assert_eq!(d.code, Code::LoopBoundUnknown);
    assert!(d.notes.iter().any(|n| n.contains("in [")), "{:?}", d.notes);
}

#[test]
fn unrolling_limits_are_checked_before_unrolling() {
    let start = std::time::Instant::now();
    let d = first_error(
        "surface s(varying x: float) -> float {
            var acc = 0.0;
            for i in 0..1000 { for j in 0..1000 { acc += x; } }
            return acc;
        }",
    );
    assert_eq!(d.code, Code::UnrollLimit);
    assert!(d.message.contains("`j`"), "{}", d.message);
    let d = first_error(
        "surface s(varying x: float) -> float {
            var acc = x;
            for i in 0..16000 { acc = sin(acc) * 1.0001 + cos(acc); }
            return acc;
        }",
    );
    assert_eq!(d.code, Code::UnrollLimit);
    assert!(start.elapsed().as_secs() < 20);
}

// ----- Functions -----

#[test]
fn functions_are_inlined_and_their_errors_reported_once() {
    let s = surface(
        "fn sq(a: float) -> float { return a * a; }
        surface s(varying x: float) -> float { return sq(x) + sq(x + 1.0); }",
    );
    assert_eq!(eval(&s, &[("x", &[2.0])]), vec![13.0]);
    let c = compile(
        "fn bad(a: float) -> float { return a + vec3(1.0); }
        surface s(varying x: float) -> float { return bad(x) + bad(x * 2.0); }",
    );
    let errors: Vec<_> = c.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert_eq!(errors.len(), 1, "{}", render(&c));
    // An uncalled function is checked too.
    let d = first_error(
        "fn unused(a: float) -> float { return a.x; }
        surface s(varying x: float) -> float { return x; }",
    );
    assert_eq!(d.code, Code::BadSwizzle);
}

#[test]
fn a_pow_exponent_parameter_is_checked_per_call_site() {
    let s = surface(
        "fn spec(x: float, n: int) -> float { return pow(x, n); }
        surface s(varying x: float, uniform k: int = 3) -> float { return spec(x, k) + spec(x, 2); }",
    );
    assert_eq!(eval(&s, &[("x", &[2.0])]), vec![12.0]);
    assert_eq!(
        first_error(
            "fn f(x: float, n: int) -> float { return pow(x, n); }
        surface s(varying x: float) -> float { return f(x, -2); }"
        )
        .code,
        Code::NegativeExponent
    );
}

#[test]
fn recursion_names_the_cycle() {
    let d = first_error(
        "fn f(x: float) -> float { return g(x); }
        fn g(x: float) -> float { return f(x) + 1.0; }
        surface s(varying x: float) -> float { return f(x); }",
    );
    assert_eq!(d.code, Code::Recursion);
    assert_eq!(d.message, "recursion: `f` calls `g` calls `f`");
    let d = first_error(
        "fn f(x: float) -> float { return f(x); } surface s(varying x: float) -> float { return x; }",
    );
    assert_eq!(d.message, "recursion: `f` calls `f`");
}

#[test]
fn wrong_argument_counts_and_types_for_user_functions() {
    let src = "fn f(a: float, b: vec3) -> float { return a + b.x; }
        surface s(varying x: float) -> float { return f(x); }";
    assert_eq!(first_error(src).code, Code::WrongArgumentCount);
    let src = "fn f(a: float, b: vec3) -> float { return a + b.x; }
        surface s(varying x: float) -> float { return f(x, x); }";
    assert_eq!(first_error(src).code, Code::TypeMismatch);
}

// ----- Constants and parameters -----

#[test]
fn constants_fold_and_must_be_constant() {
    let s = surface(
        "const TWICE = 2.0 * 1.25;
        const HALF: float = 1 / 2;
        const N = 7 / 2;
        surface s(varying x: float) -> float { return x * TWICE + HALF + float(N); }",
    );
    // 1 / 2 is integer division (0) before it becomes a float; 7 / 2 = 3.
    let out = eval(&s, &[("x", &[1.0])]);
    assert_eq!(out, vec![2.5 + 3.0]);
    assert_eq!(
        first_error("const A = screen.x; surface s() -> float { return A; }").code,
        Code::NotConstant
    );
    assert_eq!(
        first_error("const A = B; const B = A; surface s() -> float { return 1.0; }").code,
        Code::NotConstant
    );
    let d = first_error(
        "surface s(uniform a: float = 1.0, uniform b: float = a) -> float { return a + b; }",
    );
    assert_eq!(d.code, Code::NotConstant);
    assert!(d.message.contains("parameter"), "{}", d.message);
}

#[test]
fn parameter_declarations_are_checked() {
    let cases = [
        ("uniform a: float in [1, 0]", Code::EmptyRange),
        ("uniform a: float in [0, 1] = 2", Code::OutOfRange),
        (
            "uniform a: vec3 length in [1, 2] = vec3(0.1)",
            Code::OutOfRange,
        ),
        ("uniform a: bool in [0, 1]", Code::RangeOnWrongType),
        ("uniform a: float unit", Code::RangeOnWrongType),
        ("uniform t: texture = 1", Code::BadParameter),
        ("varying n: int", Code::BadParameter),
        ("uniform u: vec2 perspective", Code::BadParameter),
        ("uniform a: int = 1.5", Code::TypeMismatch),
        (
            "uniform a: float, uniform a: float",
            Code::DuplicateDefinition,
        ),
    ];
    for (params, code) in cases {
        let src = format!("surface s({params}) -> float {{ return 0.0; }}");
        assert_eq!(first_error(&src).code, code, "{params}");
    }
}

#[test]
fn unit_defaults_are_normalized_with_a_warning_when_far_from_unit() {
    let c = compile("surface s(uniform l: vec3 unit = vec3(0, 0, 2)) -> float { return l.z; }");
    assert!(c.module.is_some());
    assert_eq!(
        c.diagnostics.iter().map(|d| d.code).collect::<Vec<_>>(),
        vec![Code::UnitDefaultNotUnit]
    );
    let s = &c.module.unwrap().surfaces[0];
    assert_eq!(s.params[0].default, Some(ConstValue::Vec3([0.0, 0.0, 1.0])));
    assert_eq!(s.params[0].range, Some(ir::ParamRange::Unit));
    assert!(
        codes("surface s(uniform l: vec3 unit = vec3(0, 0, 1.005)) -> float { return l.z; }")
            .is_empty()
    );
}

// ----- Derivatives -----

#[test]
fn fwidth_of_screen_and_of_uniform_scalings() {
    let s = surface(
        "surface s(uniform k: float = 3.0) -> vec3 {
            let w = fwidth(screen * k + vec2(1.0));
            return vec3(w, fwidth(screen.y / k));
        }",
    );
    assert_eq!(eval(&s, &[]), vec![3.0, 3.0, 1.0 / 3.0]);
}

#[test]
fn fwidth_needs_derivatives() {
    let d = first_error("surface s(varying uv: vec2) -> float { return fwidth(uv).x; }");
    assert_eq!(d.code, Code::NoScreenDerivative);
    let d = first_error("surface s() -> float { return fwidth(screen.x * screen.y); }");
    assert_eq!(d.code, Code::NoScreenDerivative);
    let s = surface(
        "surface s(varying uv: vec2 in [0, 1] perspective) -> float { return fwidth(uv * 2.0).x; }",
    );
    assert_eq!(count(&s, |e| matches!(e, Expr::Derivative { .. })), 2);
}

#[test]
fn sample_passes_the_footprint_or_warns() {
    let s = surface(
        "surface s(uniform tex: texture, varying uv: vec2 in [0, 1] perspective) -> vec3 { return sample(tex, uv); }",
    );
    let call = s.values.iter().find_map(|(_, v)| match &v.expr {
        Expr::Call {
            fun: ir::Builtin::Sample,
            args,
        } => Some(args.len()),
        _ => None,
    });
    assert_eq!(call, Some(3));
    let c = codes(
        "surface s(uniform tex: texture, varying uv: vec2) -> vec3 { return sample(tex, uv); }",
    );
    assert_eq!(c, vec![Code::NoDerivatives]);
}

// ----- Names and imports -----

#[test]
fn imports_are_loaded_once_and_not_reexported() {
    let files = [
        (
            "main.ppsl",
            "import \"a.ppsl\"; import \"lib/b.ppsl\";
            surface s(varying x: float) -> float { return fa(x) + fb(x); }",
        ),
        (
            "a.ppsl",
            "import \"lib/c.ppsl\"; fn fa(x: float) -> float { return fc(x); }",
        ),
        (
            "lib/b.ppsl",
            "import \"./c.ppsl\"; fn fb(x: float) -> float { return fc(x) * 2.0; }",
        ),
        ("lib/c.ppsl", "fn fc(x: float) -> float { return x + 1.0; }"),
    ];
    let (c, reads) = compile_files(&files);
    assert!(c.module.is_some(), "{}", render(&c));
    assert_eq!(
        reads.iter().filter(|p| p.ends_with("c.ppsl")).count(),
        1,
        "{reads:?}"
    );
    assert_eq!(reads.len(), 4);
    let s = &c.module.unwrap().surfaces[0];
    assert_eq!(eval(s, &[("x", &[1.0])]), vec![6.0]);
    // fc is visible in a.ppsl and b.ppsl, not in main.
    let files = [
        (
            "main.ppsl",
            "import \"a.ppsl\"; surface s(varying x: float) -> float { return fc(x); }",
        ),
        (
            "a.ppsl",
            "import \"c.ppsl\"; fn fa(x: float) -> float { return fc(x); }",
        ),
        ("c.ppsl", "fn fc(x: float) -> float { return x; }"),
    ];
    let (c, _) = compile_files(&files);
    assert_eq!(
        c.diagnostics.iter().next().map(|d| d.code),
        Some(Code::UnknownFunction)
    );
}

#[test]
fn import_errors_point_at_the_import() {
    let files = [
        (
            "main.ppsl",
            "import \"a.ppsl\"; surface s() -> float { return 1.0; }",
        ),
        ("a.ppsl", "import \"b.ppsl\"; const A = 1;"),
        ("b.ppsl", "import \"a.ppsl\"; const B = 1;"),
    ];
    let (c, _) = compile_files(&files);
    let d = c.diagnostics.iter().next().expect("a diagnostic");
    assert_eq!(d.code, Code::ImportCycle);
    assert_eq!(c.sources.get(d.span().file).name, "b.ppsl");
    assert_eq!(
        d.message,
        "import cycle: `a.ppsl` imports `b.ppsl` imports `a.ppsl`"
    );
    let (c, _) = compile_files(&[(
        "main.ppsl",
        "import \"nope.ppsl\"; surface s() -> float { return 1.0; }",
    )]);
    let d = c.diagnostics.iter().next().expect("a diagnostic");
    assert_eq!(d.code, Code::ImportNotFound);
    assert_eq!(
        &c.sources.get(d.span().file).text[d.span().range()],
        "\"nope.ppsl\""
    );
}

#[test]
fn two_visible_items_of_one_name_are_ambiguous_where_used() {
    let files = [
        (
            "main.ppsl",
            "import \"a.ppsl\"; import \"b.ppsl\";
            surface s(varying x: float) -> float { return f(x); }",
        ),
        ("a.ppsl", "fn f(x: float) -> float { return x; }"),
        ("b.ppsl", "fn f(x: float) -> float { return x * 2.0; }"),
    ];
    let (c, _) = compile_files(&files);
    let d = c.diagnostics.iter().next().expect("a diagnostic");
    assert_eq!(d.code, Code::AmbiguousName);
    assert_eq!(c.sources.get(d.span().file).name, "main.ppsl");
    assert_eq!(d.secondary.len(), 2);
    let d = first_error(
        "fn f() -> float { return 1.0; } const f = 2.0; surface s() -> float { return 1.0; }",
    );
    assert_eq!(d.code, Code::DuplicateDefinition);
}

#[test]
fn non_utf8_imports_are_labelled_at_the_import() {
    let mut loader = MemoryLoader::new();
    loader.insert(
        "main.ppsl",
        "import \"bad.ppsl\"; surface s() -> float { return 1.0; }".as_bytes(),
    );
    loader.insert("bad.ppsl", b"const A = 1; \xff".to_vec());
    let c = Compiler::new(loader).compile_path(std::path::Path::new("main.ppsl"));
    let d = c.diagnostics.iter().next().expect("a diagnostic");
    assert_eq!(d.code, Code::NotUtf8);
    assert_eq!(d.secondary.len(), 1);
    assert_eq!(c.sources.get(d.secondary[0].span.file).name, "main.ppsl");
}

// ----- Cleanup: dead values, sharing, warnings -----

#[test]
fn dead_values_are_removed_and_identical_ones_shared() {
    let s = surface(
        "surface s(varying x: float) -> float {
            let unused_but_read = sin(x) * 3.0;
            let a = x * 2.0 + 1.0;
            let b = x * 2.0 + 1.0;
            let _c = unused_but_read;
            return a * b;
        }",
    );
    assert_eq!(count(&s, |e| matches!(e, Expr::Call { .. })), 0);
    assert_eq!(
        count(&s, |e| matches!(
            e,
            Expr::Binary {
                op: BinaryOp::Add,
                ..
            }
        )),
        1
    );
    // x, 2.0, x*2, 1.0, +, * : six values.
    assert_eq!(s.values.len(), 6);
}

#[test]
fn unused_locals_and_parameters_warn() {
    let c =
        codes("surface s(varying x: float, varying y: float) -> float { let z = 1.0; return x; }");
    assert_eq!(c, vec![Code::UnusedVariable, Code::UnusedParameter]);
}

#[test]
fn inputs_are_varying_and_p_i_follow_the_view() {
    let s =
        surface("surface s() -> vec3 { return I * depth + P * 0.0 + vec3(screen, 0.0) * 0.0; }");
    assert_eq!(s.values[s.output].uniformity, Uniformity::Varying);
    let want = View::default().incident([10.5, 20.5], 0.5);
    let out = eval(&s, &[]);
    for (o, w) in out.iter().zip(want) {
        assert!((o - w * 0.5).abs() < 1e-12);
    }
}

#[test]
fn the_phong_shader_of_the_language_reference_compiles() {
    let s = surface(
        "surface phong(
            varying N: vec3 in [-1, 1],
            varying kd: float in [0, 1] = 0.8,
            varying ks: float in [0, 1] = 0.5,
            uniform L: vec3 unit = vec3(0.0, 0.0, 1.0),
            uniform E: vec3 unit = vec3(0.0, 0.0, -1.0),
            uniform light: float in [0, 1] = 0.9,
            uniform amb: float in [0, 1] = 0.1,
            uniform spec: int = 128,
        ) -> float {
            let n = normalize(N);
            let r = reflect(E, n);
            let diffuse = max(dot(L, n), 0.0);
            let highlight = pow(max(dot(L, r), 0.0), spec);
            return (amb + diffuse * light) * kd + highlight * light * ks;
        }",
    );
    let out = eval(&s, &[("N", &[0.0, 0.0, 2.0])]);
    // n = (0,0,1): diffuse 1, r = (0,0,1), highlight 1: (0.1 + 0.9) * 0.8 + 0.9 * 0.5
    assert!((out[0] - 1.25).abs() < 1e-12, "{out:?}");
}

#[test]
fn binding_a_uniform_bound_folds_the_loop_guards() {
    let s = surface(
        "surface s(uniform n: int in [1, 6] = 2, varying x: float) -> float {
            var acc = x;
            for i in 0..n { acc = acc * x; }
            return acc;
        }",
    );
    assert_eq!(count(&s, is_select), 6);
    let binding = ir::binding::Binding::new(&s, &[("n".to_string(), ConstValue::Int(4))])
        .expect("a valid binding");
    let bound = ir::specialize::specialize(&s, &binding);
    assert_eq!(count(&bound, is_select), 0);
    let muls = count(&bound, |e| {
        matches!(
            e,
            Expr::Binary {
                op: BinaryOp::Mul,
                ..
            }
        )
    });
    assert_eq!(muls, 4);
    assert_eq!(eval(&bound, &[("x", &[2.0])]), vec![32.0]);
}

#[test]
fn a_texture_cannot_be_chosen_by_a_condition() {
    let d = first_error(
        "surface s(uniform a: texture, uniform b: texture, uniform pick: bool = true, varying uv: vec2) -> vec3 {
            var t = a;
            if pick { t = b; }
            return sample(t, uv);
        }",
    );
    assert_eq!(d.code, Code::TypeMismatch);
    assert!(d.message.contains("texture"), "{}", d.message);
}

#[test]
fn in_memory_sources_import_relative_to_their_base_directory() {
    let mut loader = MemoryLoader::new();
    loader.insert(
        "/shaders/lib/light.ppsl",
        "fn lit(x: float) -> float { return x * 0.5; }".as_bytes(),
    );
    let compiler = Compiler::new(loader);
    let c = compiler.compile_source_in(
        "<editor>",
        "import \"lib/light.ppsl\"; surface s(varying x: float) -> float { return lit(x); }",
        std::path::Path::new("/shaders"),
    );
    assert!(c.module.is_some(), "{}", render(&c));
    assert_eq!(c.sources.get(crate::span::FileId(1)).name, "lib/light.ppsl");
    assert_eq!(compiler.loader.reads().len(), 1);
}
