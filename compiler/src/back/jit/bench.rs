//! Timing the JIT, and the hand-written Rust reference it is compared with (`ppsl bench
//! jit`): LANGUAGE.md's first shader, Phong with one infinite light and ambient, as IR built
//! by hand ([`phong_surface`], the same program sema makes of the source) and as plain Rust
//! over structure-of-arrays f32 slices ([`phong_native`]: the same formulas in the same
//! order, no fast-math, no bounds checks inside the loop).

use std::time::Instant;

use super::{JitError, JitFunction};
use crate::interp::{Interpreter, NoTextures, PixelInputs};
use crate::ir::binding::Binding;
use crate::ir::builder::Builder;
use crate::ir::{
    BinaryOp, Builtin, ConstValue, Expr, Param, ParamKind, ParamRange, Surface, Type, View,
};
use crate::span::Span;

/// Phong's uniforms, as f32.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhongUniforms {
    pub light_dir: [f32; 3],
    pub eye: [f32; 3],
    pub light: f32,
    pub amb: f32,
    pub spec: u32,
}

impl Default for PhongUniforms {
    /// LANGUAGE.md's defaults.
    fn default() -> Self {
        PhongUniforms {
            light_dir: [0.0, 0.0, 1.0],
            eye: [0.0, 0.0, -1.0],
            light: 0.9,
            amb: 0.1,
            spec: 128,
        }
    }
}

/// LANGUAGE.md's Phong in Rust: `n = normalize(N)`, `r = reflect(E, n)`,
/// `diffuse = max(dot(L, n), 0)`, `highlight = pow(max(dot(L, r), 0), spec)`,
/// `out = (amb + diffuse·light)·kd + highlight·light·ks`.
pub fn phong_native(
    normal: [&[f32]; 3],
    kd: &[f32],
    ks: &[f32],
    out: &mut [f32],
    u: &PhongUniforms,
) {
    let n = out.len();
    // Re-slicing to one length lets the compiler drop the bounds checks in the loop.
    let (nx, ny, nz) = (&normal[0][..n], &normal[1][..n], &normal[2][..n]);
    let (kd, ks) = (&kd[..n], &ks[..n]);
    let [lx, ly, lz] = u.light_dir;
    let [ex, ey, ez] = u.eye;
    for i in 0..n {
        let (x, y, z) = (nx[i], ny[i], nz[i]);
        let len = (x * x + y * y + z * z).sqrt();
        let (x, y, z) = if len > 0.0 {
            (x / len, y / len, z / len)
        } else {
            (0.0, 0.0, 0.0)
        };
        let d = 2.0 * (x * ex + y * ey + z * ez);
        let (rx, ry, rz) = (ex - d * x, ey - d * y, ez - d * z);
        let diffuse = max(lx * x + ly * y + lz * z, 0.0);
        let highlight = powi(max(lx * rx + ly * ry + lz * rz, 0.0), u.spec);
        out[i] = (u.amb + diffuse * u.light) * kd[i] + highlight * u.light * ks[i];
    }
}

/// `max` as the IR means it (a NaN operand yields the other).
fn max(a: f32, b: f32) -> f32 {
    if a > b || b.is_nan() { a } else { b }
}

fn powi(x: f32, mut n: u32) -> f32 {
    let (mut result, mut base) = (1.0f32, x);
    while n > 0 {
        if n & 1 == 1 {
            result *= base;
        }
        base *= base;
        n >>= 1;
    }
    result
}

/// LANGUAGE.md's Phong as IR (parameters N, kd, ks varying; L, E, light, amb, spec uniform).
pub fn phong_surface() -> Surface {
    let s = Span::default();
    let param = |name: &str, kind, ty, range, default| Param {
        name: name.to_string(),
        span: s,
        kind,
        ty,
        range,
        perspective: false,
        default,
    };
    let unit = Some(ParamRange::Unit);
    let unit_interval = Some(ParamRange::Interval { lo: 0.0, hi: 1.0 });
    let (v, u) = (ParamKind::Varying, ParamKind::Uniform);
    let params = vec![
        param(
            "N",
            v,
            Type::Vec3,
            Some(ParamRange::Interval { lo: -1.0, hi: 1.0 }),
            None,
        ),
        param(
            "kd",
            v,
            Type::Float,
            unit_interval,
            Some(ConstValue::Float(0.8)),
        ),
        param(
            "ks",
            v,
            Type::Float,
            unit_interval,
            Some(ConstValue::Float(0.5)),
        ),
        param(
            "L",
            u,
            Type::Vec3,
            unit,
            Some(ConstValue::Vec3([0.0, 0.0, 1.0])),
        ),
        param(
            "E",
            u,
            Type::Vec3,
            unit,
            Some(ConstValue::Vec3([0.0, 0.0, -1.0])),
        ),
        param(
            "light",
            u,
            Type::Float,
            unit_interval,
            Some(ConstValue::Float(0.9)),
        ),
        param(
            "amb",
            u,
            Type::Float,
            unit_interval,
            Some(ConstValue::Float(0.1)),
        ),
        param("spec", u, Type::Int, None, Some(ConstValue::Int(128))),
    ];
    let mut b = Builder::new(params);
    let p: Vec<_> = (0..8).map(|i| b.emit(Expr::Param(i), s)).collect();
    let call = |b: &mut Builder, fun, args| b.emit(Expr::Call { fun, args }, s);
    let bin = |b: &mut Builder, op, lhs, rhs| b.emit(Expr::Binary { op, lhs, rhs }, s);
    let n = call(&mut b, Builtin::Normalize, vec![p[0]]);
    let r = call(&mut b, Builtin::Reflect, vec![p[4], n]);
    let ln = call(&mut b, Builtin::Dot, vec![p[3], n]);
    let zero = b.float(0.0, s);
    let diffuse = call(&mut b, Builtin::Max, vec![ln, zero]);
    let lr = call(&mut b, Builtin::Dot, vec![p[3], r]);
    let lr = call(&mut b, Builtin::Max, vec![lr, zero]);
    let highlight = call(&mut b, Builtin::Pow, vec![lr, p[7]]);
    let dl = bin(&mut b, BinaryOp::Mul, diffuse, p[5]);
    let lit = bin(&mut b, BinaryOp::Add, p[6], dl);
    let lit = bin(&mut b, BinaryOp::Mul, lit, p[1]);
    let hl = bin(&mut b, BinaryOp::Mul, highlight, p[5]);
    let hl = bin(&mut b, BinaryOp::Mul, hl, p[2]);
    let out = bin(&mut b, BinaryOp::Add, lit, hl);
    b.finish("phong".into(), s, Type::Float, out)
}

/// Pixels per second of `f` over the given planes (best of `repeats` runs).
pub fn pixels_per_second(
    f: &JitFunction,
    uniforms: &[u32],
    inputs: &[&[f32]],
    outputs: &mut [&mut [f32]],
    repeats: usize,
) -> Result<f64, JitError> {
    let n = outputs.first().map_or(0, |o| o.len());
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        f.run(uniforms, inputs, outputs, &NoTextures)?;
        best = best.min(start.elapsed().as_secs_f64());
    }
    Ok(n as f64 / best.max(1e-9))
}

/// The numbers of `ppsl bench jit` (one thread each).
#[derive(Debug, Clone, PartialEq)]
pub struct PhongBench {
    pub pixels: usize,
    pub jit_mpix_s: f64,
    pub native_rust_mpix_s: f64,
    pub interp_mpix_s: f64,
    pub ratio_jit_native: f64,
    /// A cold compile (no cache).
    pub compile_ms: f64,
    /// The largest difference between the JIT's and the Rust reference's results.
    pub max_abs_difference: f32,
}

/// Times Phong over `pixels` pseudo-random pixels: JIT, native Rust, interpreter (the
/// interpreter on at most 65,536 of them, scaled).
pub fn bench_phong(pixels: usize) -> Result<PhongBench, JitError> {
    let surface = phong_surface();
    let start = Instant::now();
    let f = JitFunction::compile(&surface)?;
    let compile_ms = start.elapsed().as_secs_f64() * 1e3;
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = |lo: f32, hi: f32| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + (hi - lo) * ((state >> 40) as f32 / (1u64 << 24) as f32)
    };
    let planes: Vec<Vec<f32>> = (0..5)
        .map(|k| {
            (0..pixels)
                .map(|_| {
                    if k < 3 {
                        next(-1.0, 1.0)
                    } else {
                        next(0.0, 1.0)
                    }
                })
                .collect()
        })
        .collect();
    let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    let binding = Binding::new(&surface, &[]).map_err(|e| JitError::Layout(format!("{e:?}")))?;
    let uniforms = f.uniforms(&binding)?;
    let mut jit_out = vec![0.0f32; pixels];
    let jit = pixels_per_second(&f, &uniforms, &inputs, &mut [&mut jit_out], 3)?;

    let u = PhongUniforms::default();
    let mut native_out = vec![0.0f32; pixels];
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let start = Instant::now();
        phong_native(
            [inputs[0], inputs[1], inputs[2]],
            inputs[3],
            inputs[4],
            &mut native_out,
            &u,
        );
        best = best.min(start.elapsed().as_secs_f64());
    }
    let native = pixels as f64 / best.max(1e-9);
    let max_abs_difference = jit_out
        .iter()
        .zip(&native_out)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);

    let interp = Interpreter::new(&surface);
    let sample = pixels.min(65_536);
    let start = Instant::now();
    let mut varyings = [0.0f64; 5];
    for i in 0..sample {
        for (v, plane) in varyings.iter_mut().zip(&planes) {
            *v = plane[i] as f64;
        }
        let px = PixelInputs {
            varyings: &varyings,
            screen: [0.5, 0.5],
            depth: 0.5,
            view: View::default(),
            derivatives: &[],
        };
        std::hint::black_box(interp.eval(&binding, &px, &NoTextures));
    }
    let interp_rate = sample as f64 / start.elapsed().as_secs_f64().max(1e-9);
    Ok(PhongBench {
        pixels,
        jit_mpix_s: jit / 1e6,
        native_rust_mpix_s: native / 1e6,
        interp_mpix_s: interp_rate / 1e6,
        ratio_jit_native: jit / native,
        compile_ms,
        max_abs_difference,
    })
}
