//! Hand-computed expectations for every built-in and operation of the f64 interpreter, at the
//! edges of their domains. Each case runs twice — operands as literals and operands as
//! varying parameters — and the two must agree bit for bit; the literal case also checks that
//! specialization folds it to the same bits.

mod common;

use common::{param, uniform, varying};
use ppsl_compiler::interp::{Interpreter, MipTexture, NoTextures, PixelInputs, TextureTable};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::builder::Builder;
use ppsl_compiler::ir::specialize::specialize;
use ppsl_compiler::ir::validate::validate;
use ppsl_compiler::ir::{
    BinaryOp, Builtin, ConstValue, Expr, ParamKind, Surface, Type, UnaryOp, View,
};
use ppsl_compiler::span::Span;

const S: Span = Span {
    file: ppsl_compiler::span::FileId(0),
    start: 0,
    end: 0,
};

fn pixel<'a>(varyings: &'a [f64]) -> PixelInputs<'a> {
    PixelInputs {
        varyings,
        screen: [640.0, 512.0],
        depth: 0.5,
        view: View::default(),
        derivatives: &[],
    }
}

fn run_surface(surface: &Surface, varyings: &[f64]) -> Vec<f64> {
    if matches!(surface.result, Type::Float | Type::Vec3) {
        validate(surface).unwrap();
    }
    let binding = Binding::new(surface, &[]).unwrap();
    Interpreter::new(surface).eval(&binding, &pixel(varyings), &NoTextures)
}

/// Evaluates `make(operands)` with the operands as literals and as varyings.
fn eval_with(
    args: &[ConstValue],
    make: impl Fn(
        &mut Builder,
        Vec<ppsl_compiler::ir::Handle<ppsl_compiler::ir::Value>>,
    ) -> ppsl_compiler::ir::Handle<ppsl_compiler::ir::Value>,
) -> Vec<f64> {
    // Literal operands.
    let mut b = Builder::new(Vec::new());
    let lits = args.iter().map(|c| b.literal(*c, S)).collect();
    let out = make(&mut b, lits);
    let ty = b.ty(out);
    let literal = b.finish("t".into(), S, ty, out);
    let from_literals = run_surface(&literal, &[]);
    let folded = specialize(&literal, &Binding::new(&literal, &[]).unwrap());
    assert_eq!(
        folded.values.len(),
        1,
        "a constant surface folds to one literal"
    );
    assert_eq!(bits(&run_surface(&folded, &[])), bits(&from_literals));

    // Varying operands (float-like ones; others stay literals).
    let params: Vec<_> = args
        .iter()
        .enumerate()
        .filter(|(_, c)| c.ty().is_float_like())
        .map(|(i, c)| varying(&format!("v{i}"), c.ty(), -1e9, 1e9))
        .collect();
    let mut b = Builder::new(params);
    let mut next_param = 0;
    let mut varyings = Vec::new();
    let ops = args
        .iter()
        .map(|c| {
            if c.ty().is_float_like() {
                next_param += 1;
                varyings.extend(c.components());
                b.emit(Expr::Param(next_param - 1), S)
            } else {
                b.literal(*c, S)
            }
        })
        .collect();
    let out = make(&mut b, ops);
    let ty = b.ty(out);
    let from_varyings = run_surface(&b.finish("t".into(), S, ty, out), &varyings);
    assert_eq!(bits(&from_varyings), bits(&from_literals));
    from_literals
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn call(fun: Builtin, args: &[ConstValue]) -> Vec<f64> {
    eval_with(args, |b, ops| b.emit(Expr::Call { fun, args: ops }, S))
}

fn binary(op: BinaryOp, a: ConstValue, c: ConstValue) -> Vec<f64> {
    eval_with(&[a, c], |b, ops| {
        b.emit(
            Expr::Binary {
                op,
                lhs: ops[0],
                rhs: ops[1],
            },
            S,
        )
    })
}

use ConstValue::{Bool, Float as F, Int, Vec2 as V2, Vec3 as V3};

#[track_caller]
fn close(got: Vec<f64>, want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g - w).abs() <= 1e-15 * w.abs().max(1.0),
            "{got:?} vs {want:?}"
        );
    }
}

#[test]
fn abs_min_max() {
    assert_eq!(call(Builtin::Abs, &[F(-2.5)]), [2.5]);
    assert_eq!(call(Builtin::Abs, &[V3([-1.0, 0.0, 2.0])]), [1.0, 0.0, 2.0]);
    assert_eq!(
        call(Builtin::Abs, &[F(-0.0)])[0].to_bits(),
        0.0f64.to_bits()
    );
    assert_eq!(call(Builtin::Min, &[F(1.0), F(2.0)]), [1.0]);
    assert_eq!(call(Builtin::Min, &[F(-3.0), F(2.0)]), [-3.0]);
    assert_eq!(
        call(Builtin::Max, &[V2([1.0, 5.0]), V2([3.0, 2.0])]),
        [3.0, 5.0]
    );
}

#[test]
fn clamp_with_vectors_and_broadcast_bounds() {
    assert_eq!(call(Builtin::Clamp, &[F(0.5), F(0.0), F(1.0)]), [0.5]);
    assert_eq!(call(Builtin::Clamp, &[F(-0.5), F(0.0), F(1.0)]), [0.0]);
    assert_eq!(call(Builtin::Clamp, &[F(7.0), F(0.0), F(1.0)]), [1.0]);
    assert_eq!(
        call(
            Builtin::Clamp,
            &[
                V3([-1.0, 0.5, 2.0]),
                V3([0.0, 0.0, 0.0]),
                V3([1.0, 1.0, 1.0])
            ]
        ),
        [0.0, 0.5, 1.0]
    );
    // clamp(vec3, float, float): sema splats the bounds.
    let got = eval_with(&[V3([-1.0, 0.25, 2.0]), F(0.0), F(1.0)], |b, ops| {
        let lo = b.emit(
            Expr::Splat {
                value: ops[1],
                size: 3,
            },
            S,
        );
        let hi = b.emit(
            Expr::Splat {
                value: ops[2],
                size: 3,
            },
            S,
        );
        b.emit(
            Expr::Call {
                fun: Builtin::Clamp,
                args: vec![ops[0], lo, hi],
            },
            S,
        )
    });
    assert_eq!(got, [0.0, 0.25, 1.0]);
}

#[test]
fn mix_at_its_ends_and_between() {
    assert_eq!(call(Builtin::Mix, &[F(2.0), F(6.0), F(0.0)]), [2.0]);
    assert_eq!(call(Builtin::Mix, &[F(2.0), F(6.0), F(1.0)]), [6.0]);
    assert_eq!(call(Builtin::Mix, &[F(2.0), F(6.0), F(0.25)]), [3.0]);
    assert_eq!(
        call(
            Builtin::Mix,
            &[V2([0.0, 1.0]), V2([1.0, 3.0]), V2([0.5, 2.0])]
        ),
        [0.5, 5.0]
    );
}

#[test]
fn step_is_one_at_the_edge() {
    assert_eq!(call(Builtin::Step, &[F(0.5), F(0.5)]), [1.0]);
    assert_eq!(call(Builtin::Step, &[F(0.5), F(0.4999)]), [0.0]);
    assert_eq!(call(Builtin::Step, &[F(0.5), F(3.0)]), [1.0]);
    assert_eq!(
        call(Builtin::Step, &[V3([0.0, 1.0, 2.0]), V3([1.0, 1.0, 1.0])]),
        [1.0, 1.0, 0.0]
    );
}

#[test]
fn smoothstep_at_below_and_above_its_edges() {
    let ss = |e0, e1, x| call(Builtin::Smoothstep, &[F(e0), F(e1), F(x)])[0];
    assert_eq!(ss(0.0, 1.0, -1.0), 0.0);
    assert_eq!(ss(0.0, 1.0, 0.0), 0.0);
    assert_eq!(ss(0.0, 1.0, 0.5), 0.5);
    assert_eq!(ss(0.0, 1.0, 0.25), 0.15625); // 1/16 · (3 − 1/2)
    assert_eq!(ss(0.0, 1.0, 1.0), 1.0);
    assert_eq!(ss(0.0, 1.0, 2.0), 1.0);
    assert_eq!(ss(2.0, 4.0, 3.0), 0.5);
    // e0 >= e1: a step at e0.
    assert_eq!(ss(1.0, 1.0, 0.5), 0.0);
    assert_eq!(ss(1.0, 1.0, 1.0), 1.0);
    assert_eq!(ss(2.0, 1.0, 1.5), 0.0);
    assert_eq!(ss(2.0, 1.0, 3.0), 1.0);
}

#[test]
fn floor_and_fract_of_negatives() {
    assert_eq!(call(Builtin::Floor, &[F(-1.5)]), [-2.0]);
    assert_eq!(call(Builtin::Floor, &[F(-2.0)]), [-2.0]);
    assert_eq!(call(Builtin::Floor, &[F(1.5)]), [1.0]);
    assert_eq!(
        call(Builtin::Floor, &[V3([-0.25, 0.0, 2.75])]),
        [-1.0, 0.0, 2.0]
    );
    assert_eq!(call(Builtin::Fract, &[F(-1.25)]), [0.75]);
    assert_eq!(call(Builtin::Fract, &[F(2.5)]), [0.5]);
    assert_eq!(call(Builtin::Fract, &[F(-2.0)]), [0.0]);
}

#[test]
fn sqrt_and_inversesqrt_at_their_domain_edges() {
    assert_eq!(call(Builtin::Sqrt, &[F(-4.0)]), [0.0]);
    assert_eq!(call(Builtin::Sqrt, &[F(0.0)]), [0.0]);
    assert_eq!(call(Builtin::Sqrt, &[F(2.25)]), [1.5]);
    assert_eq!(call(Builtin::Sqrt, &[V2([9.0, -1.0])]), [3.0, 0.0]);
    assert_eq!(call(Builtin::InverseSqrt, &[F(4.0)]), [0.5]);
    assert_eq!(call(Builtin::InverseSqrt, &[F(0.0625)]), [4.0]);
    // The oracle's meaning at 0 is 1/sqrt(0) = +inf (a warning names the accuracy limit).
    assert_eq!(call(Builtin::InverseSqrt, &[F(0.0)]), [f64::INFINITY]);
}

#[test]
fn pow_by_integer_exponents() {
    assert_eq!(call(Builtin::Pow, &[F(3.0), Int(0)]), [1.0]);
    assert_eq!(call(Builtin::Pow, &[F(0.0), Int(0)]), [1.0]);
    assert_eq!(call(Builtin::Pow, &[F(-2.0), Int(3)]), [-8.0]);
    assert_eq!(call(Builtin::Pow, &[F(1.5), Int(2)]), [2.25]);
    assert_eq!(call(Builtin::Pow, &[F(0.5), Int(10)]), [1.0 / 1024.0]);
    assert_eq!(call(Builtin::Pow, &[F(0.0), Int(5)]), [0.0]);
    assert_eq!(
        call(Builtin::Pow, &[V3([2.0, -1.0, 0.5]), Int(3)]),
        [8.0, -1.0, 0.125]
    );
    // The exponent from a uniform parameter.
    let mut b = Builder::new(vec![uniform("spec", Int(7))]);
    let x = b.float(2.0, S);
    let n = b.emit(Expr::Param(0), S);
    let p = b.emit(
        Expr::Call {
            fun: Builtin::Pow,
            args: vec![x, n],
        },
        S,
    );
    let surface = b.finish("t".into(), S, Type::Float, p);
    assert_eq!(run_surface(&surface, &[]), [128.0]);
    let set = Binding::new(&surface, &[("spec".into(), Int(10))]).unwrap();
    assert_eq!(
        Interpreter::new(&surface).eval(&set, &pixel(&[]), &NoTextures),
        [1024.0]
    );
}

#[test]
fn sin_and_cos() {
    let pi2 = std::f64::consts::FRAC_PI_2;
    assert_eq!(call(Builtin::Sin, &[F(0.0)]), [0.0]);
    assert_eq!(call(Builtin::Cos, &[F(0.0)]), [1.0]);
    assert_eq!(call(Builtin::Sin, &[F(pi2)]), [1.0]);
    close(call(Builtin::Cos, &[F(pi2)]), &[6.123233995736766e-17]);
    close(
        call(Builtin::Sin, &[F(std::f64::consts::PI)]),
        &[1.2246467991473532e-16],
    );
    // Large arguments (values from an independent libm).
    close(call(Builtin::Sin, &[F(1e6)]), &[-0.34999350217129294]);
    close(call(Builtin::Cos, &[F(1e6)]), &[0.9367521275331447]);
    close(call(Builtin::Sin, &[F(-1e3)]), &[-0.8268795405320025]);
}

#[test]
fn vector_geometry() {
    assert_eq!(
        call(Builtin::Dot, &[V3([1.0, 2.0, 3.0]), V3([4.0, 5.0, 6.0])]),
        [32.0]
    );
    assert_eq!(
        call(Builtin::Dot, &[V2([1.0, -1.0]), V2([1.0, 1.0])]),
        [0.0]
    );
    assert_eq!(
        call(Builtin::Cross, &[V3([1.0, 0.0, 0.0]), V3([0.0, 1.0, 0.0])]),
        [0.0, 0.0, 1.0]
    );
    assert_eq!(
        call(Builtin::Cross, &[V3([1.0, 2.0, 3.0]), V3([4.0, 5.0, 6.0])]),
        [-3.0, 6.0, -3.0]
    );
    assert_eq!(call(Builtin::Length, &[V2([3.0, 4.0])]), [5.0]);
    assert_eq!(call(Builtin::Length, &[V3([0.0, 0.0, 0.0])]), [0.0]);
    assert_eq!(call(Builtin::Length, &[V3([2.0, 3.0, 6.0])]), [7.0]);
    assert_eq!(call(Builtin::Normalize, &[V2([3.0, 4.0])]), [0.6, 0.8]);
    assert_eq!(
        call(Builtin::Normalize, &[V3([0.0, 0.0, 0.0])]),
        [0.0, 0.0, 0.0]
    );
    assert_eq!(
        call(Builtin::Normalize, &[V3([0.0, -2.0, 0.0])]),
        [0.0, -1.0, 0.0]
    );
    assert_eq!(
        call(
            Builtin::Reflect,
            &[V3([1.0, -1.0, 0.0]), V3([0.0, 1.0, 0.0])]
        ),
        [1.0, 1.0, 0.0]
    );
    // The paper's constant eye vector straight at a surface facing it.
    assert_eq!(
        call(
            Builtin::Reflect,
            &[V3([0.0, 0.0, -1.0]), V3([0.0, 0.0, 1.0])]
        ),
        [0.0, 0.0, 1.0]
    );
}

#[test]
fn selects_comparisons_and_logic() {
    let select = |c: bool| {
        eval_with(&[Bool(c), V2([1.0, 2.0]), V2([3.0, 4.0])], |b, ops| {
            b.emit(
                Expr::Select {
                    cond: ops[0],
                    accept: ops[1],
                    reject: ops[2],
                },
                S,
            )
        })
    };
    assert_eq!(select(true), [1.0, 2.0]);
    assert_eq!(select(false), [3.0, 4.0]);
    assert_eq!(binary(BinaryOp::Lt, F(1.0), F(1.0)), [0.0]);
    assert_eq!(binary(BinaryOp::Le, F(1.0), F(1.0)), [1.0]);
    assert_eq!(binary(BinaryOp::Gt, F(2.0), F(1.0)), [1.0]);
    assert_eq!(binary(BinaryOp::Ge, F(0.5), F(1.0)), [0.0]);
    assert_eq!(binary(BinaryOp::Eq, F(0.5), F(0.5)), [1.0]);
    assert_eq!(binary(BinaryOp::Ne, F(0.5), F(0.5)), [0.0]);
    assert_eq!(binary(BinaryOp::Lt, Int(-3), Int(2)), [1.0]);
    assert_eq!(binary(BinaryOp::Eq, Bool(true), Bool(false)), [0.0]);
    assert_eq!(binary(BinaryOp::And, Bool(true), Bool(false)), [0.0]);
    assert_eq!(binary(BinaryOp::Or, Bool(true), Bool(false)), [1.0]);
    let not = eval_with(&[Bool(false)], |b, ops| {
        b.emit(
            Expr::Unary {
                op: UnaryOp::Not,
                arg: ops[0],
            },
            S,
        )
    });
    assert_eq!(not, [1.0]);
}

#[test]
fn arithmetic_on_floats_vectors_and_ints() {
    assert_eq!(
        binary(BinaryOp::Mul, V3([1.0, 2.0, 3.0]), V3([2.0, 2.0, -1.0])),
        [2.0, 4.0, -3.0]
    );
    assert_eq!(binary(BinaryOp::Div, F(1.0), F(4.0)), [0.25]);
    assert_eq!(
        binary(BinaryOp::Sub, V2([1.0, 1.0]), V2([0.5, 2.0])),
        [0.5, -1.0]
    );
    // Integer division truncates toward zero.
    assert_eq!(binary(BinaryOp::Div, Int(7), Int(2)), [3.0]);
    assert_eq!(binary(BinaryOp::Div, Int(-7), Int(2)), [-3.0]);
    assert_eq!(binary(BinaryOp::Div, Int(7), Int(-2)), [-3.0]);
    assert_eq!(binary(BinaryOp::Div, Int(-7), Int(-2)), [3.0]);
    assert_eq!(binary(BinaryOp::Div, Int(5), Int(0)), [0.0]);
    assert_eq!(binary(BinaryOp::Mul, Int(-6), Int(7)), [-42.0]);
    assert_eq!(binary(BinaryOp::Sub, Int(3), Int(10)), [-7.0]);
    let neg_int = eval_with(&[Int(4)], |b, ops| {
        let n = b.emit(
            Expr::Unary {
                op: UnaryOp::Neg,
                arg: ops[0],
            },
            S,
        );
        b.emit(
            Expr::Unary {
                op: UnaryOp::IntToFloat,
                arg: n,
            },
            S,
        )
    });
    assert_eq!(neg_int, [-4.0]);
    let swizzle = eval_with(&[V3([1.0, 2.0, 3.0])], |b, ops| {
        let z = b.emit(
            Expr::Extract {
                vector: ops[0],
                index: 2,
            },
            S,
        );
        let x = b.emit(
            Expr::Extract {
                vector: ops[0],
                index: 0,
            },
            S,
        );
        b.emit(Expr::Compose(vec![z, x, z]), S)
    });
    assert_eq!(swizzle, [3.0, 1.0, 3.0]);
}

#[test]
fn inputs_p_and_i_come_from_the_view() {
    let mut b = Builder::new(Vec::new());
    let p = b.emit(Expr::Input(ppsl_compiler::ir::Input::Position), S);
    let i = b.emit(Expr::Input(ppsl_compiler::ir::Input::Incident), S);
    let sum = b.emit(
        Expr::Binary {
            op: BinaryOp::Add,
            lhs: p,
            rhs: i,
        },
        S,
    );
    let surface = b.finish("t".into(), S, Type::Vec3, sum);
    let px = PixelInputs {
        screen: [100.5, 200.5],
        depth: 0.25,
        ..pixel(&[])
    };
    let view = View::default();
    let want: Vec<f64> = (0..3)
        .map(|c| view.eye_position(px.screen, px.depth)[c] + view.incident(px.screen, px.depth)[c])
        .collect();
    let binding = Binding::new(&surface, &[]).unwrap();
    assert_eq!(
        Interpreter::new(&surface).eval(&binding, &px, &NoTextures),
        want
    );
}

#[test]
fn sample_a_two_by_two_texture() {
    let tex = param("tex", ParamKind::Uniform, Type::Texture);
    let mut uv = varying("uv", Type::Vec2, 0.0, 1.0);
    uv.perspective = true;
    let mut b = Builder::new(vec![tex, uv]);
    let t = b.emit(Expr::Param(0), S);
    let coords = b.emit(Expr::Param(1), S);
    let dx = b.emit(
        Expr::Derivative {
            param: 1,
            axis: ppsl_compiler::ir::Axis::X,
        },
        S,
    );
    let dy = b.emit(
        Expr::Derivative {
            param: 1,
            axis: ppsl_compiler::ir::Axis::Y,
        },
        S,
    );
    // fwidth(uv) = |ddx| + |ddy|, as sema builds it.
    let adx = b.emit(
        Expr::Call {
            fun: Builtin::Abs,
            args: vec![dx],
        },
        S,
    );
    let ady = b.emit(
        Expr::Call {
            fun: Builtin::Abs,
            args: vec![dy],
        },
        S,
    );
    let fw = b.emit(
        Expr::Binary {
            op: BinaryOp::Add,
            lhs: adx,
            rhs: ady,
        },
        S,
    );
    let color = b.emit(
        Expr::Call {
            fun: Builtin::Sample,
            args: vec![t, coords, fw],
        },
        S,
    );
    let surface = b.finish("t".into(), S, Type::Vec3, color);
    validate(&surface).unwrap();
    let table = TextureTable {
        textures: vec![
            MipTexture::new(
                2,
                2,
                vec![
                    [1.0, 0.0, 0.0],
                    [0.0, 1.0, 0.0],
                    [0.0, 0.0, 1.0],
                    [1.0, 1.0, 1.0],
                ],
            )
            .unwrap(),
        ],
    };
    let binding = Binding::new(&surface, &[]).unwrap();
    let interp = Interpreter::new(&surface);
    let at = |uv: [f64; 2], d: [f64; 4]| {
        let px = PixelInputs {
            derivatives: &d,
            ..pixel(&uv)
        };
        interp.eval(&binding, &px, &table)
    };
    assert_eq!(at([0.25, 0.25], [0.0; 4]), [1.0, 0.0, 0.0]);
    assert_eq!(at([0.75, 0.75], [0.0; 4]), [1.0, 1.0, 1.0]);
    assert_eq!(at([0.5, 0.25], [0.0; 4]), [0.5, 0.5, 0.0]);
    // d/dx = (0.25, 0), d/dy = (0, 0.25): fwidth 0.25 → finer than a texel: level 0.
    assert_eq!(at([0.75, 0.25], [0.25, 0.0, 0.0, 0.25]), [0.0, 1.0, 0.0]);
    // fwidth (0.5, 0.5) per component → one texel: still level 0; 1.0 → level 1, the mean.
    assert_eq!(at([0.75, 0.25], [0.5, 0.0, -0.5, 0.0]), [0.5, 0.5, 0.5]);
}
