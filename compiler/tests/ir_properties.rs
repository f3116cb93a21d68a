//! Properties of the IR utilities on random hand-built surfaces: `validate` accepts what the
//! builder makes and rejects each kind of broken surface; `specialize` preserves every
//! result bit for bit, folds every uniform away, and its output validates; the printer is
//! deterministic and names every value.

mod common;

use common::{Rng, random_surface, varying};
use ppsl_compiler::interp::{InputSampler, Interpreter, NoTextures};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::builder::Builder;
use ppsl_compiler::ir::print::print_surface;
use ppsl_compiler::ir::specialize::specialize;
use ppsl_compiler::ir::validate::{InvalidIr, validate};
use ppsl_compiler::ir::{
    Axis, BinaryOp, Builtin, ConstValue, Expr, Handle, Surface, Type, Uniformity, View,
};
use ppsl_compiler::span::Span;

const SEEDS: u64 = 150;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn validate_accepts_builder_made_surfaces() {
    for seed in 0..SEEDS {
        for tame in [false, true] {
            let s = random_surface(seed, 30, tame);
            if let Err(e) = validate(&s) {
                panic!("seed {seed}: {e}\n{}", print_surface(&s, None));
            }
        }
    }
}

#[test]
fn specialize_preserves_results_bit_for_bit() {
    let overrides_for = |rng: &mut Rng| -> Vec<(String, ConstValue)> {
        let mut o = Vec::new();
        if rng.chance(0.5) {
            o.push(("k".into(), ConstValue::Float(rng.range(-3.0, 3.0))));
        }
        if rng.chance(0.5) {
            o.push(("n".into(), ConstValue::Int(rng.below(9) as i64)));
        }
        if rng.chance(0.5) {
            o.push(("flag".into(), ConstValue::Bool(rng.chance(0.5))));
        }
        if rng.chance(0.5) {
            o.push(("m".into(), ConstValue::Int(rng.below(20) as i64 - 10)));
        }
        o
    };
    for seed in 0..SEEDS {
        let mut rng = Rng::new(seed ^ 0xABCD);
        let surface = random_surface(seed, 40, seed % 2 == 0);
        let binding = Binding::new(&surface, &overrides_for(&mut rng)).unwrap();
        let special = specialize(&surface, &binding);
        validate(&special)
            .unwrap_or_else(|e| panic!("seed {seed}: {e}\n{}", print_surface(&special, None)));
        assert!(special.values.len() <= surface.values.len());
        // No uniform non-texture parameter survives, and nothing is left uniform: every
        // uniform-only value folded to a literal.
        for (_, v) in special.values.iter() {
            assert_ne!(v.uniformity, Uniformity::Uniform, "seed {seed}");
        }
        let (a, b) = (Interpreter::new(&surface), Interpreter::new(&special));
        let special_binding = Binding::new(&special, &[]).unwrap();
        let sampler = InputSampler::new(&surface, View::default());
        for _ in 0..8 {
            let px = sampler.random(&mut rng);
            let want = a.eval(&binding, &px.inputs(View::default()), &NoTextures);
            let got = b.eval(&special_binding, &px.inputs(View::default()), &NoTextures);
            assert_eq!(bits(&got), bits(&want), "seed {seed}");
        }
    }
}

#[test]
fn specialize_folds_selects_and_removes_dead_values() {
    let s = Span::default();
    let mut b = Builder::new(vec![
        varying("a", Type::Float, 0.0, 1.0),
        common::uniform("flag", ConstValue::Bool(true)),
        common::uniform("k", ConstValue::Float(2.0)),
    ]);
    let a = b.emit(Expr::Param(0), s);
    let flag = b.emit(Expr::Param(1), s);
    let k = b.emit(Expr::Param(2), s);
    let kk = b.emit(
        Expr::Binary {
            op: BinaryOp::Mul,
            lhs: k,
            rhs: k,
        },
        s,
    );
    let scaled = b.emit(
        Expr::Binary {
            op: BinaryOp::Mul,
            lhs: a,
            rhs: kk,
        },
        s,
    );
    let sq = b.emit(
        Expr::Call {
            fun: Builtin::Sqrt,
            args: vec![a],
        },
        s,
    );
    let out = b.emit(
        Expr::Select {
            cond: flag,
            accept: scaled,
            reject: sq,
        },
        s,
    );
    let surface = b.finish("t".into(), s, Type::Float, out);
    let special = specialize(&surface, &Binding::new(&surface, &[]).unwrap());
    assert_eq!(
        print_surface(&special, None),
        "surface t -> float\n\
         \x20 param 0: varying a: float in [0.0, 1.0]\n\
         \x20 param 1: uniform flag: bool = true\n\
         \x20 param 2: uniform k: float = 2.0\n\
         \x20 %0 = param.varying float a\n\
         \x20 %1 = literal.const float 4.0\n\
         \x20 %2 = mul.varying float %0, %1\n\
         \x20 return %2\n"
    );
    let off = Binding::new(&surface, &[("flag".into(), ConstValue::Bool(false))]).unwrap();
    let special = specialize(&surface, &off);
    assert!(print_surface(&special, None).contains("%1 = sqrt.varying float %0\n  return %1"));
}

#[test]
fn printing_is_deterministic_and_names_every_value() {
    for seed in 0..20 {
        let s = random_surface(seed, 25, false);
        let text = print_surface(&s, None);
        assert_eq!(text, print_surface(&random_surface(seed, 25, false), None));
        for (h, _) in s.values.iter() {
            assert!(text.contains(&format!("  {h} = ")), "{h} missing");
        }
        assert!(text.ends_with(&format!("  return {}\n", s.output)));
    }
}

/// A small valid surface to break: a = param, d = ddx(uv), out = a * 2 + dot(N, N).
fn small() -> Surface {
    small_with(Span::default())
}

/// [`small`] with `a * 2` (`%3`) at `span_of_m`.
fn small_with(span_of_m: Span) -> Surface {
    let s = Span::default();
    let mut uv = varying("uv", Type::Vec2, 0.0, 1.0);
    uv.perspective = true;
    let mut b = Builder::new(vec![
        varying("a", Type::Float, 0.0, 1.0),
        varying("N", Type::Vec3, -1.0, 1.0),
        uv,
        common::uniform("n", ConstValue::Int(3)),
    ]);
    let a = b.emit(Expr::Param(0), s); // %0
    let n = b.emit(Expr::Param(1), s); // %1
    let two = b.float(2.0, s); // %2
    let m = b.emit(
        Expr::Binary {
            op: BinaryOp::Mul,
            lhs: a,
            rhs: two,
        },
        span_of_m,
    ); // %3
    let d = b.emit(
        Expr::Call {
            fun: Builtin::Dot,
            args: vec![n, n],
        },
        s,
    ); // %4
    let sum = b.emit(
        Expr::Binary {
            op: BinaryOp::Add,
            lhs: m,
            rhs: d,
        },
        s,
    ); // %5
    let e = b.emit(Expr::Param(3), s); // %6
    let p = b.emit(
        Expr::Call {
            fun: Builtin::Pow,
            args: vec![sum, e],
        },
        s,
    ); // %7
    b.finish("small".into(), s, Type::Float, p)
}

fn h(i: usize) -> Handle<ppsl_compiler::ir::Value> {
    small().values.handles().nth(i).unwrap()
}

#[track_caller]
fn rejects(mutate: impl FnOnce(&mut Surface), wanted: &str) {
    let mut s = small();
    validate(&s).unwrap();
    mutate(&mut s);
    match validate(&s) {
        Ok(()) => panic!("accepted a broken surface (wanted: {wanted})"),
        Err(e) => assert!(
            e.to_string().contains(wanted),
            "`{e}` does not say `{wanted}`"
        ),
    }
}

#[test]
fn validate_rejects_broken_surfaces() {
    rejects(
        |s| {
            s.values[h(3)].expr = Expr::Binary {
                op: BinaryOp::Mul,
                lhs: h(0),
                rhs: h(5),
            }
        },
        "%5 does not precede",
    );
    rejects(
        |s| {
            s.values[h(3)].expr = Expr::Binary {
                op: BinaryOp::Mul,
                lhs: h(0),
                rhs: h(1),
            }
        },
        "one type",
    );
    rejects(
        |s| s.values[h(3)].uniformity = Uniformity::Uniform,
        "is uniform",
    );
    rejects(|s| s.values[h(3)].ty = Type::Vec3, "has type vec3");
    rejects(
        |s| {
            s.values[h(5)].expr = Expr::Select {
                cond: h(3),
                accept: h(3),
                reject: h(4),
            }
        },
        "select condition",
    );
    rejects(
        |s| {
            s.values[h(4)].expr = Expr::Binary {
                op: BinaryOp::Lt,
                lhs: h(1),
                rhs: h(1),
            };
            s.values[h(4)].ty = Type::Bool;
        },
        "not scalars",
    );
    rejects(
        |s| {
            s.values[h(4)].expr = Expr::Call {
                fun: Builtin::Min,
                args: vec![h(1), h(3)],
            }
        },
        "min of (vec3, float)",
    );
    rejects(
        |s| {
            s.values[h(7)].expr = Expr::Call {
                fun: Builtin::Pow,
                args: vec![h(5), h(2)],
            }
        },
        "pow of (float, float)",
    );
    rejects(
        |s| {
            s.values[h(6)].uniformity = Uniformity::Varying;
            s.values[h(6)].expr = Expr::Param(0);
            s.values[h(6)].ty = Type::Int;
        },
        "has type int",
    );
    rejects(
        |s| {
            s.values[h(0)].expr = Expr::Derivative {
                param: 0,
                axis: Axis::X,
            }
        },
        "not a perspective varying",
    );
    rejects(|s| s.result = Type::Vec3, "the surface returns vec3");
    rejects(|s| s.output = h(1), "is a vec3");
    rejects(
        |s| s.params[0].default = Some(ConstValue::Int(1)),
        "a default of type int",
    );
}

/// The error names the value and its span, and every public backend entry refuses the
/// surface with it (E1300) instead of compiling or panicking.
#[test]
fn invalid_ir_is_a_typed_error_every_backend_entry_returns() {
    use ppsl_compiler::analysis::{Accuracy, analyze};
    use ppsl_compiler::arch::Machine;
    use ppsl_compiler::back::jit::{JitError, JitFunction};
    use ppsl_compiler::back::pxpl::compile_machine;
    use ppsl_compiler::diag::Code;
    let span = Span::new(ppsl_compiler::span::FileId(0), 7, 9);
    let mut s = small_with(span);
    let at = h(3);
    validate(&s).unwrap();
    s.values[at].ty = Type::Vec3;
    let e = validate(&s).unwrap_err();
    assert_eq!(
        e,
        InvalidIr::Value {
            handle: at,
            span,
            problem: "has type vec3, but its operation gives float".into(),
        }
    );
    assert_eq!(
        e.to_string(),
        "%3: has type vec3, but its operation gives float"
    );
    let d = e.to_diagnostic();
    assert_eq!((d.code, d.primary.span), (Code::InvalidIr, span));
    assert!(matches!(JitFunction::compile(&s), Err(JitError::InvalidIr(ref j)) if *j == e));
    let binding = Binding::new(&s, &[]).unwrap();
    let view = View::default();
    let m = compile_machine(
        &s,
        &binding,
        &Machine::default(),
        &view,
        Accuracy::default(),
    );
    let Err(d) = m else {
        panic!("compiled invalid IR")
    };
    assert_eq!(
        d.iter().map(|d| d.code).collect::<Vec<_>>(),
        [Code::InvalidIr]
    );
    let Err(d) = analyze(&s, &view, Accuracy::default()) else {
        panic!("analyzed invalid IR")
    };
    assert_eq!(d.iter().next().map(|d| d.code), Some(Code::InvalidIr));
    // A parameter's problem names the parameter.
    let mut s = small();
    s.params[0].default = Some(ConstValue::Int(1));
    assert!(
        matches!(validate(&s), Err(InvalidIr::Param { index: 0, ref name, .. }) if name == "a")
    );
}

/// The range rules refuse what they have no rule for rather than panic.
#[test]
fn range_rules_refuse_leaves_and_wrong_operand_counts() {
    use ppsl_compiler::analysis::RangeInfo;
    use ppsl_compiler::analysis::range::apply;
    let r = RangeInfo::scalar(0.0, 1.0);
    assert!(apply(&Expr::Param(0), Type::Float, &[], None).is_err());
    assert!(
        apply(
            &Expr::Literal(ConstValue::Float(1.0)),
            Type::Float,
            &[],
            None
        )
        .is_err()
    );
    let clamp = Expr::Call {
        fun: Builtin::Clamp,
        args: vec![h(0)],
    };
    assert!(apply(&clamp, Type::Float, &[&r], None).is_err());
    let add = Expr::Binary {
        op: BinaryOp::Add,
        lhs: h(0),
        rhs: h(0),
    };
    assert!(apply(&add, Type::Float, &[&r], None).is_err());
    let sum = apply(&add, Type::Float, &[&r, &r], None).expect("a rule");
    assert_eq!((sum.lo[0], sum.hi[0]), (0.0, 2.0));
}
