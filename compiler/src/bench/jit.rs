//! Timing the JIT (`ppsl bench jit`) on the Phong fixture of [`super::phong`], against its
//! hand-written Rust reference and the interpreter.

use std::time::Instant;

use super::phong::{PhongUniforms, phong_native, phong_surface};
use crate::back::jit::{JitError, JitFunction};
use crate::interp::{Interpreter, NoTextures, PixelInputs};
use crate::ir::binding::Binding;
use crate::ir::{ConstValue, Surface, View};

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
    /// Best of the timed runs.
    pub jit_mpix_s: f64,
    pub native_rust_mpix_s: f64,
    pub interp_mpix_s: f64,
    /// `jit_mpix_s / native_rust_mpix_s`.
    pub ratio_jit_native: f64,
    /// The medians of the same runs (the machine is shared: the best is the least disturbed
    /// run, the median says how typical it is).
    pub jit_median_mpix_s: f64,
    pub native_rust_median_mpix_s: f64,
    /// How many times each of the JIT and the Rust reference ran (alternately).
    pub runs: usize,
    /// Cold compiles (no cache): the median of [`COMPILE_RUNS`].
    pub compile_ms: f64,
    /// The first of them.
    pub first_compile_ms: f64,
    /// The largest difference between the JIT's and the Rust reference's results.
    pub max_abs_difference: f32,
}

/// A pseudo-random Phong G-buffer of `pixels` pixels in the declared ranges: planes `N.x`,
/// `N.y`, `N.z` uniform in [-1, 1], `kd`, `ks` uniform in [0, 1] (the JIT's plane order).
pub fn phong_gbuffer(pixels: usize, seed: u64) -> Vec<Vec<f32>> {
    let mut state = seed | 1;
    let mut next = |lo: f32, hi: f32| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + (hi - lo) * ((state >> 40) as f32 / (1u64 << 24) as f32)
    };
    (0..5)
        .map(|k| {
            let (lo, hi) = if k < 3 { (-1.0, 1.0) } else { (0.0, 1.0) };
            (0..pixels).map(|_| next(lo, hi)).collect()
        })
        .collect()
}

/// The hand-written Rust's uniforms from a binding of a Phong surface (`L`, `E`, `light`,
/// `amb`, `spec` by name).
pub fn phong_uniforms(surface: &Surface, binding: &Binding) -> Result<PhongUniforms, JitError> {
    let value = |name: &str| {
        surface
            .param_index(name)
            .and_then(|p| binding.value(p))
            .ok_or_else(|| JitError::Mismatch(format!("the surface has no bound uniform `{name}`")))
    };
    let vec3 = |name: &str| match value(name)? {
        ConstValue::Vec3(v) => Ok(v.map(|c| c as f32)),
        _ => Err(JitError::Mismatch(format!("`{name}` is not a vec3"))),
    };
    let float = |name: &str| match value(name)? {
        ConstValue::Float(x) => Ok(x as f32),
        _ => Err(JitError::Mismatch(format!("`{name}` is not a float"))),
    };
    let spec = match value("spec")? {
        ConstValue::Int(i) => u32::try_from(i)
            .map_err(|_| JitError::Mismatch(format!("`spec` = {i} is not a u32")))?,
        _ => return Err(JitError::Mismatch("`spec` is not an int".into())),
    };
    Ok(PhongUniforms {
        light_dir: vec3("L")?,
        eye: vec3("E")?,
        light: float("light")?,
        amb: float("amb")?,
        spec,
    })
}

/// Checks that `surface` reads Phong's planes (`N.x N.y N.z kd ks`) and writes one.
fn check_phong_layout(f: &JitFunction) -> Result<(), JitError> {
    let names: Vec<String> = f
        .layout()
        .inputs
        .iter()
        .map(|p| p.name(f.surface()))
        .collect();
    if names != ["N.x", "N.y", "N.z", "kd", "ks"] || f.layout().outputs != 1 {
        return Err(JitError::Mismatch(format!(
            "`{}` does not read Phong's planes N, kd, ks (it reads {})",
            f.surface().name,
            names.join(", ")
        )));
    }
    Ok(())
}

/// Times `surface` (Phong, from the source or [`phong_surface`]) at its default binding over
/// `pixels` pseudo-random pixels: cold JIT compiles ([`COMPILE_RUNS`]); then JIT and the hand-written Rust,
/// alternately, `runs` times each (best and median); then the interpreter on at most 65,536
/// of the pixels, scaled. One thread each.
pub fn bench_phong_surface(
    surface: &Surface,
    pixels: usize,
    runs: usize,
) -> Result<PhongBench, JitError> {
    let compile = cold_compile_ms(surface, COMPILE_RUNS)?;
    let f = JitFunction::compile(surface)?;
    check_phong_layout(&f)?;
    let planes = phong_gbuffer(pixels, 0x2545_F491_4F6C_DD1D);
    let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    let binding = Binding::new(surface, &[]).map_err(|e| {
        JitError::Layout(
            e.iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join("; "),
        )
    })?;
    let uniforms = f.uniforms(&binding)?;
    let u = phong_uniforms(surface, &binding)?;
    let mut jit_out = vec![0.0f32; pixels];
    let mut native_out = vec![0.0f32; pixels];
    let runs = runs.max(1);
    let (mut jit_times, mut native_times) = (Vec::with_capacity(runs), Vec::with_capacity(runs));
    // One untimed run of each first: page in the outputs, warm the caches and the code.
    for timed in std::iter::once(false).chain(std::iter::repeat_n(true, runs)) {
        let start = Instant::now();
        f.run(&uniforms, &inputs, &mut [&mut jit_out], &NoTextures)?;
        let jit = start.elapsed().as_secs_f64();
        let start = Instant::now();
        phong_native(
            [inputs[0], inputs[1], inputs[2]],
            inputs[3],
            inputs[4],
            std::hint::black_box(&mut native_out),
            std::hint::black_box(&u),
        );
        let native = start.elapsed().as_secs_f64();
        if timed {
            jit_times.push(jit);
            native_times.push(native);
        }
    }
    let max_abs_difference = jit_out
        .iter()
        .zip(&native_out)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    let rate = |t: f64| pixels as f64 / t.max(1e-9) / 1e6;
    let (jit_best, jit_median) = best_and_median(&mut jit_times);
    let (native_best, native_median) = best_and_median(&mut native_times);

    let interp = Interpreter::new(surface);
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
    let interp_mpix_s = sample as f64 / start.elapsed().as_secs_f64().max(1e-9) / 1e6;
    Ok(PhongBench {
        pixels,
        jit_mpix_s: rate(jit_best),
        native_rust_mpix_s: rate(native_best),
        interp_mpix_s,
        ratio_jit_native: native_best / jit_best.max(1e-12),
        jit_median_mpix_s: rate(jit_median),
        native_rust_median_mpix_s: rate(native_median),
        runs,
        compile_ms: compile.median_ms,
        first_compile_ms: compile.first_ms,
        max_abs_difference,
    })
}

/// How many cold compiles a compile time is the median of.
pub const COMPILE_RUNS: usize = 5;

/// The smallest and the median time.
fn best_and_median(times: &mut [f64]) -> (f64, f64) {
    times.sort_by(f64::total_cmp);
    (times[0], times[times.len() / 2])
}

/// [`bench_phong_surface`] on the hand-built [`phong_surface`].
pub fn bench_phong(pixels: usize) -> Result<PhongBench, JitError> {
    bench_phong_surface(&phong_surface(), pixels, 5)
}

/// How `surface` (Phong compiled from source) and the hand-built [`phong_surface`] agree on
/// `pixels` pseudo-random pixels at their default bindings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixtureAgreement {
    pub pixels: usize,
    /// The largest difference of the two surfaces' JIT results.
    pub jit_max_abs_difference: f32,
    /// The largest difference of their interpreter results.
    pub interp_max_abs_difference: f64,
}

/// Runs `surface` and [`phong_surface`] through the JIT and the interpreter on the same
/// pixels.
pub fn agreement_with_fixture(
    surface: &Surface,
    pixels: usize,
) -> Result<FixtureAgreement, JitError> {
    let fixture = phong_surface();
    let planes = phong_gbuffer(pixels, 0x9E37_79B9_7F4A_7C15);
    let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    let mut results = Vec::new();
    for s in [surface, &fixture] {
        let f = JitFunction::compile(s)?;
        check_phong_layout(&f)?;
        let binding = Binding::new(s, &[])
            .map_err(|_| JitError::Layout(format!("`{}` has uniforms without values", s.name)))?;
        let mut out = vec![0.0f32; pixels];
        f.run(
            &f.uniforms(&binding)?,
            &inputs,
            &mut [&mut out],
            &NoTextures,
        )?;
        let interp = Interpreter::new(s);
        let oracle: Vec<f64> = (0..pixels)
            .map(|i| {
                let varyings: Vec<f64> = planes.iter().map(|p| p[i] as f64).collect();
                let px = PixelInputs {
                    varyings: &varyings,
                    screen: [0.5, 0.5],
                    depth: 0.5,
                    view: View::default(),
                    derivatives: &[],
                };
                interp.eval(&binding, &px, &NoTextures)[0]
            })
            .collect();
        results.push((out, oracle));
    }
    let (a, b) = (&results[0], &results[1]);
    Ok(FixtureAgreement {
        pixels,
        jit_max_abs_difference: a
            .0
            .iter()
            .zip(&b.0)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max),
        interp_max_abs_difference: a
            .1
            .iter()
            .zip(&b.1)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max),
    })
}

/// Cold compiles of one surface: each a fresh module, no cache.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompileTimes {
    /// The first compile, milliseconds.
    pub first_ms: f64,
    /// The median of all, milliseconds (the machine is shared: one compile can be
    /// descheduled).
    pub median_ms: f64,
}

/// Compiles `surface` `runs` times from scratch (no cache) and times each.
pub fn cold_compile_ms(surface: &Surface, runs: usize) -> Result<CompileTimes, JitError> {
    let mut times = Vec::with_capacity(runs.max(1));
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        let f = JitFunction::compile(surface)?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(&f);
    }
    let first_ms = times[0];
    times.sort_by(f64::total_cmp);
    Ok(CompileTimes {
        first_ms,
        median_ms: times[times.len() / 2],
    })
}
