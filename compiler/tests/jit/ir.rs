//! The Cranelift JIT against the f64 interpreter: random surfaces covering every operation,
//! every built-in at the edges of its domain, pixel counts around the vector width, and the
//! buffer checks of the safe API.
//!
//! Tolerance: the interpreter runs on exactly the f32 values the JIT reads, and the JIT's
//! result must lie within `f32_error_bound` — a first-order forward error analysis of f32
//! rounding along the oracle's trace (one `u = 2⁻²⁴` per rounding, scaled by each
//! operation's slope) — times 2 for the terms a first-order analysis drops, plus 2⁻¹⁰⁰.
//! Pixels where a decision lies within its operands' error (marginal) or whose bound is
//! infinite are counted, not compared, and there must be few of them.

use crate::common::{Rng, random_surface, uniform, varying};
use ppsl_compiler::back::jit::{JitCache, JitError, JitFunction, clif_text, f32_error_bound};
use ppsl_compiler::bench::{PhongUniforms, phong_native, phong_surface};
use ppsl_compiler::interp::{
    InputSampler, Interpreter, MipTexture, NoTextures, PixelSample, TextureSource, TextureTable,
};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::builder::Builder;
use ppsl_compiler::ir::print::print_surface;
use ppsl_compiler::ir::{Axis, Builtin, ConstValue, Expr, Input, Surface, Type, View};
use ppsl_compiler::span::Span;

/// The planes of `f`'s layout for these pixels.
fn planes(f: &JitFunction, surface: &Surface, pixels: &[PixelSample]) -> Vec<Vec<f32>> {
    let view = View::default();
    f.layout()
        .planes(surface, pixels.iter().map(|px| px.inputs(view)))
}

#[derive(Debug, Default)]
struct Tally {
    compared: usize,
    marginal: usize,
    worst_ratio: f64,
}

/// Runs `surface` on `pixels` through the JIT and the interpreter and checks every compared
/// pixel against the bound.
fn compare(
    surface: &Surface,
    binding: &Binding,
    pixels: &[PixelSample],
    textures: &dyn TextureSource,
    tally: &mut Tally,
) {
    let f = JitFunction::compile(surface)
        .unwrap_or_else(|e| panic!("{e}\n{}", print_surface(surface, None)));
    let planes = planes(&f, surface, pixels);
    let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    let mut outs = vec![vec![f32::NAN; pixels.len()]; f.layout().outputs];
    let mut out_refs: Vec<&mut [f32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
    let uniforms = f.uniforms(binding).unwrap();
    f.run(&uniforms, &inputs, &mut out_refs, textures).unwrap();
    let interp = Interpreter::new(surface);
    for (i, px) in pixels.iter().enumerate() {
        let inputs = px.inputs(View::default());
        let trace = interp.trace(binding, &inputs, textures);
        let bound = f32_error_bound(surface, &trace);
        let want = trace.output();
        if bound.marginal || bound.output.iter().any(|b| !b.is_finite()) {
            tally.marginal += 1;
            continue;
        }
        tally.compared += 1;
        for (c, (&w, &b)) in want.iter().zip(&bound.output).enumerate() {
            let got = outs[c][i] as f64;
            let allowed = 2.0 * b + 2f64.powi(-100);
            let err = (got - w).abs();
            if w.is_nan() && got.is_nan() {
                continue;
            }
            assert!(
                err <= allowed,
                "pixel {i} component {c}: jit {got}, oracle {w}, error {err:e} > bound {allowed:e}\n{}",
                print_surface(surface, None)
            );
            if allowed > 0.0 {
                tally.worst_ratio = tally.worst_ratio.max(err / allowed);
            }
        }
    }
}

fn random_pixels(surface: &Surface, rng: &mut Rng, n: usize) -> Vec<PixelSample> {
    let sampler = InputSampler::new(surface, View::default());
    (0..n)
        .map(|_| sampler.random(rng).rounded_to_f32())
        .collect()
}

#[test]
fn random_surfaces_match_the_interpreter_within_the_f32_bound() {
    let mut tally = Tally::default();
    for seed in 0..60 {
        let surface = random_surface(seed, 25, true);
        let mut rng = Rng::new(seed + 1000);
        let binding = Binding::new(&surface, &[]).unwrap();
        // 37 pixels: nine vector iterations and a tail of one.
        let pixels = random_pixels(&surface, &mut rng, 37);
        compare(&surface, &binding, &pixels, &NoTextures, &mut tally);
    }
    // Random programs often compare values that are equal in exact arithmetic (computed
    // two ways), which is marginal on every pixel; most pixels must still be compared.
    assert!(tally.compared > 3 * tally.marginal, "{tally:?}");
    // The bound is not vacuous: some pixel comes within a factor of 10 of it.
    assert!(tally.worst_ratio > 0.1, "{tally:?}");
}

#[test]
fn random_untamed_surfaces_agree_where_bounded() {
    let mut tally = Tally::default();
    for seed in 0..40 {
        let surface = random_surface(seed, 15, false);
        let mut rng = Rng::new(seed + 7);
        let binding = Binding::new(&surface, &[]).unwrap();
        let pixels = random_pixels(&surface, &mut rng, 13);
        compare(&surface, &binding, &pixels, &NoTextures, &mut tally);
    }
    assert!(tally.compared > 0, "{tally:?}");
}

fn s() -> Span {
    Span::default()
}

/// A surface `fun(args...)` over varying operands, returned as a vec3 (padded) or float.
fn builtin_surface(fun: Builtin, tys: &[Type], int_arg: Option<i64>) -> Surface {
    let params = tys
        .iter()
        .enumerate()
        .map(|(i, &t)| varying(&format!("v{i}"), t, -1e30, 1e30))
        .collect();
    let mut b = Builder::new(params);
    let mut args: Vec<_> = (0..tys.len())
        .map(|i| b.emit(Expr::Param(i), s()))
        .collect();
    if let Some(n) = int_arg {
        args.push(b.literal(ConstValue::Int(n), s()));
    }
    let r = b.emit(Expr::Call { fun, args }, s());
    let out = match b.ty(r) {
        Type::Vec2 => {
            let x = b.emit(
                Expr::Extract {
                    vector: r,
                    index: 0,
                },
                s(),
            );
            let y = b.emit(
                Expr::Extract {
                    vector: r,
                    index: 1,
                },
                s(),
            );
            b.emit(Expr::Compose(vec![x, y, x]), s())
        }
        _ => r,
    };
    let ty = b.ty(out);
    b.finish(fun.name().into(), s(), ty, out)
}

/// Runs a built-in on explicit varying operand values (one pixel per case, all in one run).
fn run_cases(
    fun: Builtin,
    tys: &[Type],
    int_arg: Option<i64>,
    cases: &[Vec<f64>],
) -> Vec<Vec<f32>> {
    let surface = builtin_surface(fun, tys, int_arg);
    let f = JitFunction::compile(&surface).unwrap();
    let pixels: Vec<PixelSample> = cases
        .iter()
        .map(|c| PixelSample {
            varyings: c.clone(),
            derivatives: vec![],
            screen: [0.5, 0.5],
            depth: 0.5,
        })
        .collect();
    let planes = planes(&f, &surface, &pixels);
    let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    let mut outs = vec![vec![0.0f32; cases.len()]; f.layout().outputs];
    let mut refs: Vec<&mut [f32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
    f.run(&[], &inputs, &mut refs, &NoTextures).unwrap();
    // Also check against the interpreter within the bound.
    let binding = Binding::new(&surface, &[]).unwrap();
    let mut tally = Tally::default();
    let rounded_pixels: Vec<PixelSample> = pixels.iter().map(PixelSample::rounded_to_f32).collect();
    compare(&surface, &binding, &rounded_pixels, &NoTextures, &mut tally);
    (0..cases.len())
        .map(|i| outs.iter().map(|o| o[i]).collect())
        .collect()
}

fn scalar_cases(fun: Builtin, n_args: usize, cases: &[&[f64]]) -> Vec<f32> {
    let tys = vec![Type::Float; n_args];
    let cases: Vec<Vec<f64>> = cases.iter().map(|c| c.to_vec()).collect();
    run_cases(fun, &tys, None, &cases)
        .into_iter()
        .map(|v| v[0])
        .collect()
}

#[test]
fn builtins_at_the_edges_of_their_domains() {
    use Builtin::*;
    assert_eq!(
        scalar_cases(Sqrt, 1, &[&[-4.0], &[0.0], &[2.25], &[-0.0], &[1e-30]]),
        [0.0, 0.0, 1.5, 0.0, 1e-15]
    );
    assert_eq!(
        scalar_cases(InverseSqrt, 1, &[&[4.0], &[0.0625], &[0.0]]),
        [0.5, 4.0, f32::INFINITY]
    );
    assert_eq!(
        scalar_cases(Floor, 1, &[&[-1.5], &[-2.0], &[1.5], &[0.0], &[-0.25]]),
        [-2.0, -2.0, 1.0, 0.0, -1.0]
    );
    assert_eq!(
        scalar_cases(Fract, 1, &[&[-1.25], &[2.5], &[-2.0]]),
        [0.75, 0.5, 0.0]
    );
    assert_eq!(
        scalar_cases(Abs, 1, &[&[-2.5], &[0.0], &[3.0]]),
        [2.5, 0.0, 3.0]
    );
    assert_eq!(
        scalar_cases(Step, 2, &[&[0.5, 0.5], &[0.5, 0.4999], &[0.5, 3.0]]),
        [1.0, 0.0, 1.0]
    );
    assert_eq!(
        scalar_cases(
            Smoothstep,
            3,
            &[
                &[0.0, 1.0, -1.0],
                &[0.0, 1.0, 0.0],
                &[0.0, 1.0, 0.5],
                &[0.0, 1.0, 0.25],
                &[0.0, 1.0, 1.0],
                &[0.0, 1.0, 2.0],
                &[1.0, 1.0, 0.5],
                &[1.0, 1.0, 1.0],
                &[2.0, 1.0, 1.5],
                &[2.0, 1.0, 3.0],
            ]
        ),
        [0.0, 0.0, 0.5, 0.15625, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0]
    );
    assert_eq!(
        scalar_cases(
            Mix,
            3,
            &[&[2.0, 6.0, 0.0], &[2.0, 6.0, 1.0], &[2.0, 6.0, 0.25]]
        ),
        [2.0, 6.0, 3.0]
    );
    assert_eq!(
        scalar_cases(
            Clamp,
            3,
            &[&[0.5, 0.0, 1.0], &[-0.5, 0.0, 1.0], &[7.0, 0.0, 1.0]]
        ),
        [0.5, 0.0, 1.0]
    );
    assert_eq!(
        scalar_cases(
            Min,
            2,
            &[
                &[1.0, 2.0],
                &[-3.0, 2.0],
                &[f64::NAN, 2.0],
                &[2.0, f64::NAN]
            ]
        ),
        [1.0, -3.0, 2.0, 2.0]
    );
    assert_eq!(
        scalar_cases(
            Max,
            2,
            &[
                &[1.0, 2.0],
                &[-3.0, 2.0],
                &[f64::NAN, 2.0],
                &[2.0, f64::NAN]
            ]
        ),
        [2.0, 2.0, 2.0, 2.0]
    );
}

#[test]
fn sin_and_cos_are_accurate_over_a_wide_range() {
    let mut rng = Rng::new(99);
    let mut cases: Vec<Vec<f64>> = vec![
        vec![0.0],
        vec![std::f64::consts::FRAC_PI_2],
        vec![std::f64::consts::PI],
        vec![-std::f64::consts::FRAC_PI_4],
        vec![1e3],
        vec![-1e4],
    ];
    for _ in 0..200 {
        cases.push(vec![rng.range(-1e4, 1e4)]);
    }
    for _ in 0..200 {
        cases.push(vec![rng.range(-10.0, 10.0)]);
    }
    for fun in [Builtin::Sin, Builtin::Cos] {
        let got = run_cases(fun, &[Type::Float], None, &cases);
        let mut worst: f64 = 0.0;
        for (c, g) in cases.iter().zip(&got) {
            let x = c[0] as f32 as f64;
            let want = if fun == Builtin::Sin {
                x.sin()
            } else {
                x.cos()
            };
            worst = worst.max((g[0] as f64 - want).abs());
        }
        // A few f32 ulps of 1.
        assert!(
            worst < 4e-7,
            "{}: worst absolute error {worst:e}",
            fun.name()
        );
    }
    let exact = run_cases(Builtin::Sin, &[Type::Float], None, &[vec![0.0]]);
    assert_eq!(exact[0][0], 0.0);
    let exact = run_cases(Builtin::Cos, &[Type::Float], None, &[vec![0.0]]);
    assert_eq!(exact[0][0], 1.0);
}

#[test]
fn pow_with_constant_and_uniform_exponents() {
    for n in [0, 1, 2, 3, 5, 8, 13] {
        let got = run_cases(
            Builtin::Pow,
            &[Type::Float],
            Some(n),
            &[vec![0.0], vec![-2.0], vec![1.5], vec![0.5]],
        );
        for (x, g) in [0.0f64, -2.0, 1.5, 0.5].iter().zip(&got) {
            assert_eq!(g[0], (*x as f32).powi(n as i32), "pow({x}, {n})");
        }
    }
    // Uniform exponent (a runtime loop), including negative values (treated as 0).
    let mut b = Builder::new(vec![
        varying("x", Type::Vec3, -2.0, 2.0),
        uniform("n", ConstValue::Int(7)),
    ]);
    let x = b.emit(Expr::Param(0), s());
    let n = b.emit(Expr::Param(1), s());
    let p = b.emit(
        Expr::Call {
            fun: Builtin::Pow,
            args: vec![x, n],
        },
        s(),
    );
    let surface = b.finish("p".into(), s(), Type::Vec3, p);
    let f = JitFunction::compile(&surface).unwrap();
    let xs: Vec<Vec<f32>> = vec![vec![0.5, -2.0, 1.1, 0.0, 1.0], vec![2.0; 5], vec![-1.0; 5]];
    for (n, want) in [
        (7, [0.0078125f32, -128.0]),
        (0, [1.0, 1.0]),
        (-3, [1.0, 1.0]),
        (2, [0.25, 4.0]),
    ] {
        let binding = Binding::new(&surface, &[("n".into(), ConstValue::Int(n))]).unwrap();
        let u = f.uniforms(&binding).unwrap();
        let inputs: Vec<&[f32]> = xs.iter().map(Vec::as_slice).collect();
        let mut outs = vec![vec![0.0f32; 5]; 3];
        let mut refs: Vec<&mut [f32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
        f.run(&u, &inputs, &mut refs, &NoTextures).unwrap();
        assert_eq!([outs[0][0], outs[0][1]], want, "n = {n}");
        assert_eq!(outs[0][2], powi32(1.1, n.max(0) as u32), "n = {n}");
    }
}

#[test]
fn vector_builtins() {
    let v3 = [Type::Vec3, Type::Vec3];
    let got = run_cases(
        Builtin::Cross,
        &v3,
        None,
        &[
            vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        ],
    );
    assert_eq!(got, [vec![0.0, 0.0, 1.0], vec![-3.0, 6.0, -3.0]]);
    let got = run_cases(
        Builtin::Dot,
        &v3,
        None,
        &[vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]],
    );
    assert_eq!(got, [vec![32.0]]);
    let got = run_cases(
        Builtin::Normalize,
        &[Type::Vec3],
        None,
        &[
            vec![0.0, 0.0, 0.0],
            vec![0.0, -2.0, 0.0],
            vec![3.0, 0.0, 4.0],
        ],
    );
    assert_eq!(
        got,
        [
            vec![0.0, 0.0, 0.0],
            vec![0.0, -1.0, 0.0],
            vec![0.6, 0.0, 0.8]
        ]
    );
    let got = run_cases(
        Builtin::Length,
        &[Type::Vec2],
        None,
        &[vec![3.0, 4.0], vec![0.0, 0.0]],
    );
    assert_eq!(got, [vec![5.0], vec![0.0]]);
    let got = run_cases(
        Builtin::Reflect,
        &v3,
        None,
        &[vec![1.0, -1.0, 0.0, 0.0, 1.0, 0.0]],
    );
    assert_eq!(got, [vec![1.0, 1.0, 0.0]]);
}

#[test]
fn phong_matches_the_rust_reference_and_the_interpreter() {
    let surface = phong_surface();
    let f = JitFunction::compile(&surface).unwrap();
    let binding = Binding::new(&surface, &[("spec".into(), ConstValue::Int(32))]).unwrap();
    let u = f.uniforms(&binding).unwrap();
    let mut rng = Rng::new(5);
    for count in [0usize, 1, 3, 4, 5, 7, 8, 9, 17, 100] {
        let pixels = random_pixels(&surface, &mut rng, count);
        let planes = planes(&f, &surface, &pixels);
        let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
        let mut jit = vec![f32::NAN; count];
        f.run(&u, &inputs, &mut [&mut jit], &NoTextures).unwrap();
        let mut native = vec![f32::NAN; count];
        let reference = PhongUniforms {
            spec: 32,
            ..PhongUniforms::default()
        };
        phong_native(
            [inputs[0], inputs[1], inputs[2]],
            inputs[3],
            inputs[4],
            &mut native,
            &reference,
        );
        // Same formulas in the same order: the same bits.
        assert_eq!(
            jit.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            native.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            "{count} pixels"
        );
        let mut tally = Tally::default();
        compare(&surface, &binding, &pixels, &NoTextures, &mut tally);
    }
}

#[test]
fn inputs_derivatives_and_textures() {
    let tex = crate::common::param("tex", ppsl_compiler::ir::ParamKind::Uniform, Type::Texture);
    let mut uv = varying("uv", Type::Vec2, 0.0, 1.0);
    uv.perspective = true;
    let mut b = Builder::new(vec![tex, uv]);
    let t = b.emit(Expr::Param(0), s());
    let coords = b.emit(Expr::Param(1), s());
    let dx = b.emit(
        Expr::Derivative {
            param: 1,
            axis: Axis::X,
        },
        s(),
    );
    let color = b.emit(
        Expr::Call {
            fun: Builtin::Sample,
            args: vec![t, coords, dx],
        },
        s(),
    );
    let p = b.emit(Expr::Input(Input::Position), s());
    let i = b.emit(Expr::Input(Input::Incident), s());
    let sc = b.emit(Expr::Input(Input::Screen), s());
    let d = b.emit(Expr::Input(Input::Depth), s());
    let sx = b.emit(
        Expr::Extract {
            vector: sc,
            index: 0,
        },
        s(),
    );
    let sxd = b.emit(
        Expr::Binary {
            op: ppsl_compiler::ir::BinaryOp::Mul,
            lhs: sx,
            rhs: d,
        },
        s(),
    );
    let sxd3 = b.emit(
        Expr::Splat {
            value: sxd,
            size: 3,
        },
        s(),
    );
    let pi = b.emit(
        Expr::Binary {
            op: ppsl_compiler::ir::BinaryOp::Add,
            lhs: p,
            rhs: i,
        },
        s(),
    );
    let tiny = b.float(1e-3, s());
    let tiny3 = b.emit(
        Expr::Splat {
            value: tiny,
            size: 3,
        },
        s(),
    );
    let pi = b.emit(
        Expr::Binary {
            op: ppsl_compiler::ir::BinaryOp::Mul,
            lhs: pi,
            rhs: tiny3,
        },
        s(),
    );
    let pis = b.emit(
        Expr::Binary {
            op: ppsl_compiler::ir::BinaryOp::Add,
            lhs: pi,
            rhs: sxd3,
        },
        s(),
    );
    let out = b.emit(
        Expr::Binary {
            op: ppsl_compiler::ir::BinaryOp::Add,
            lhs: color,
            rhs: pis,
        },
        s(),
    );
    let surface = b.finish("t".into(), s(), Type::Vec3, out);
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
    let mut rng = Rng::new(3);
    let mut pixels = random_pixels(&surface, &mut rng, 11);
    // Texel centers and a coarse footprint.
    pixels[0].varyings = vec![0.25, 0.25];
    pixels[1].varyings = vec![0.75, 0.75];
    pixels[2].derivatives = vec![1.0, 1.0, 0.0, 0.0];
    let mut tally = Tally::default();
    compare(&surface, &binding, &pixels, &table, &mut tally);
    assert_eq!(tally.marginal, 0, "{tally:?}");
    assert_eq!(tally.compared, 11);
}

#[test]
fn mismatched_buffers_are_errors_not_undefined_behaviour() {
    let surface = phong_surface();
    let f = JitFunction::compile(&surface).unwrap();
    let u = f.uniforms(&Binding::new(&surface, &[]).unwrap()).unwrap();
    let plane = vec![0.5f32; 8];
    let short = vec![0.5f32; 7];
    let five: Vec<&[f32]> = vec![&plane; 5];
    let mut out = vec![0.0f32; 8];
    let err = |r: Result<(), JitError>| match r {
        Err(JitError::Mismatch(m)) => m,
        other => panic!("{other:?}"),
    };
    // Too few input planes.
    let m = err(f.run(&u, &five[..4], &mut [&mut out], &NoTextures));
    assert!(m.contains("4 input planes"), "{m}");
    // One input plane too short.
    let mut bad = five.clone();
    bad[3] = &short;
    let m = err(f.run(&u, &bad, &mut [&mut out], &NoTextures));
    assert!(m.contains("kd"), "{m}");
    // Output too long.
    let mut long = vec![0.0f32; 9];
    err(f.run(&u, &five, &mut [&mut long], &NoTextures));
    // Wrong number of outputs, wrong uniform block.
    let mut second = vec![0.0f32; 8];
    err(f.run(&u, &five, &mut [&mut out, &mut second], &NoTextures));
    err(f.run(&u[..3], &five, &mut [&mut out], &NoTextures));
    // And the right shapes work.
    f.run(&u, &five, &mut [&mut out], &NoTextures).unwrap();
    assert!(out.iter().all(|x| x.is_finite()));
}

#[test]
fn clif_text_and_the_cache() {
    let surface = phong_surface();
    let text = clif_text(&surface).unwrap();
    assert!(text.contains("function"), "{text}");
    assert!(text.contains("; input plane 0: N.x"), "{text}");
    assert!(text.contains("f32x4"), "{text}");
    let mut cache = JitCache::new();
    let a = cache.get_or_compile(&surface).unwrap();
    let b = cache.get_or_compile(&phong_surface()).unwrap();
    assert!(std::sync::Arc::ptr_eq(&a, &b));
    assert_eq!((cache.hits(), cache.misses(), cache.len()), (1, 1, 1));
    cache.get_or_compile(&random_surface(1, 5, true)).unwrap();
    assert_eq!(cache.len(), 2);
}

#[test]
fn compiled_code_is_shareable_across_threads() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<JitFunction>();
}

/// Repeated squaring in f32, the order the JIT multiplies in.
fn powi32(x: f32, mut n: u32) -> f32 {
    let (mut r, mut b) = (1.0f32, x);
    while n > 0 {
        if n & 1 == 1 {
            r *= b;
        }
        b *= b;
        n >>= 1;
    }
    r
}
