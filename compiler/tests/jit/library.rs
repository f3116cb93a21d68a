//! The Cranelift JIT against the f64 interpreter on every shader of the library
//! (`shaders/*.ppsl`, compiled from source by the driver), at the default binding and at
//! `--set`-style bindings, on random pixels within the declared ranges plus the corners of
//! those ranges; and the vector loop against its scalar tail for pixel counts around the
//! vector width.
//!
//! Inputs come from `interp::InputSampler`, the validator's distribution: unit varyings
//! uniform on the sphere (the circle for `vec2`), `length in [a, b]` varyings a random
//! direction times a length uniform in `[a, b]`, interval varyings uniform per component,
//! `screen` uniform over the 1280×1024 screen, `depth` uniform in [0, 1], derivatives of
//! perspective varyings small and bounded. Corners: each varying at each corner of its range
//! (interval bounds per component; the ± axes for unit and length ranges, at both lengths),
//! with the others random; and the screen's corner pixels at depth 0 and 1.
//! Every input is finite (NaN-free) and is rounded to f32 before either side sees it, so
//! both compute from the same values.
//!
//! Tolerance: for every pixel the JIT's result must lie within `f32_error_bound` of the
//! interpreter's, evaluated on that pixel's f64 trace. That bound is a first-order forward
//! error analysis of the JIT's f32 arithmetic: each operation adds its own rounding (one unit
//! roundoff `u = 2⁻²⁴` relative, times the roundings its lowering makes) to its operands'
//! errors scaled by the operation's slope at the oracle's values; `sin`/`cos` add their
//! polynomial's error; texture lookups add one rounding plus what the footprint's error does
//! to the level of detail. The only slack allowed on top is 2⁻²⁰ relative (for the
//! second-order terms the analysis drops, products of two errors of order `u`) and 2⁻¹²⁰
//! absolute: the analysis is relative, and results below f32's normal range (2⁻¹²⁶; e.g.
//! `pow(x, 128)` of a small `x`) underflow to subnormals or zero, an absolute error of at
//! most a few 2⁻¹²⁶ that no 8-bit (or 24-bit) output can see. Pixels where the analysis itself says
//! it does not hold (a comparison, `step`, `floor` or `fract` decided within its operands'
//! error: "marginal"; or an infinite bound) are counted and skipped — and the test asserts
//! that they are few and that the compared pixels are many, so that it is not vacuous.

use std::path::PathBuf;

use ppsl_compiler::back::jit::{JitFunction, f32_error_bound};
use ppsl_compiler::interp::{
    InputSampler, Interpreter, MipTexture, PixelSample, Rng, TextureSource, TextureTable,
};
use ppsl_compiler::ir::binding::{Binding, parse_set};
use ppsl_compiler::ir::print::print_surface;
use ppsl_compiler::ir::{Surface, View};

/// Random pixels per surface and binding: not a multiple of any vector iteration's width.
const RANDOM_PIXELS: usize = 1013;

/// The `--set` bindings tested besides each surface's defaults.
fn extra_bindings(surface: &str) -> &'static [&'static [&'static str]] {
    match surface {
        "phong" => &[&["spec=32", "L=0,0.6,0.8"], &["spec=0", "amb=0", "light=1"]],
        "phong_true_eye" => &[&["spec=5", "L=0.6,0,0.8"]],
        "positional" => &[&["spec=1", "light_pos=-50,50,-50"], &["spec=255"]],
        "spot" => &[&["conc=3", "spec=255"], &["conc=0", "spec=0"]],
        "toon" => &[&["bands=6", "outline=false"], &["bands=1"]],
        "checker" => &[&["fog_start=0.5", "L=0,0.6,0.8"]],
        "brushed" => &[&["rough=1", "H=0,0,1"]],
        "gardner" => &[&["base_freq=16", "contrast=1"]],
        "textured" => &[&["amb=0", "L=0,0,1"]],
        "lights" => &[&["true_eye=true", "spec=8"]],
        "landscape" => &[&["builtin_cos=true", "base_freq=12"]],
        "bump" => &[&["bumps=32", "density=1"]],
        _ => &[],
    }
}

/// Random pixels, then each varying at each corner of its range with the others random,
/// then the screen's corner pixels at depth 0 and 1; every input rounded to f32.
fn test_pixels(surface: &Surface, seed: u64) -> Vec<PixelSample> {
    let sampler = InputSampler::new(surface, View::default());
    let mut rng = Rng::new(seed);
    let mut pixels: Vec<PixelSample> = (0..RANDOM_PIXELS)
        .map(|_| sampler.random(&mut rng))
        .collect();
    pixels.extend(sampler.corners_one_at_a_time(&mut rng));
    pixels.iter().map(PixelSample::rounded_to_f32).collect()
}

/// Runs the JIT over `pixels`; one plane per output component.
fn run_jit(
    f: &JitFunction,
    surface: &Surface,
    binding: &Binding,
    pixels: &[PixelSample],
    textures: &dyn TextureSource,
) -> Vec<Vec<f32>> {
    let view = View::default();
    let planes = f
        .layout()
        .planes(surface, pixels.iter().map(|px| px.inputs(view)));
    let inputs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    let mut outs = vec![vec![f32::NAN; pixels.len()]; f.layout().outputs];
    let mut refs: Vec<&mut [f32]> = outs.iter_mut().map(Vec::as_mut_slice).collect();
    let uniforms = f.uniforms(binding).unwrap();
    f.run(&uniforms, &inputs, &mut refs, textures).unwrap();
    outs
}

/// A 16×8 RGB texture with texels in [0, 1] that differ between neighbors and levels.
fn test_texture() -> TextureTable {
    let (w, h) = (16, 8);
    let texels = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            [
                (x / 15.0 + 0.3 * (y % 2.0)).fract(),
                ((x * y) % 7.0) / 7.0,
                if (x + y) % 3.0 == 0.0 { 1.0 } else { 0.25 },
            ]
        })
        .collect();
    TextureTable {
        textures: vec![MipTexture::new(w, h, texels).unwrap()],
    }
}

#[derive(Debug, Default)]
struct Tally {
    pixels: usize,
    compared: usize,
    marginal: usize,
    /// The largest `error / bound` over compared components with a nonzero bound.
    worst_ratio: f64,
}

/// Compares the JIT with the interpreter on `pixels`; panics on a violation.
fn compare(
    surface: &Surface,
    binding: &Binding,
    pixels: &[PixelSample],
    textures: &dyn TextureSource,
    context: &str,
) -> Tally {
    let f = JitFunction::compile(surface).unwrap_or_else(|e| panic!("{context}: {e}"));
    let outs = run_jit(&f, surface, binding, pixels, textures);
    let interp = Interpreter::new(surface);
    let mut tally = Tally {
        pixels: pixels.len(),
        ..Tally::default()
    };
    for (i, px) in pixels.iter().enumerate() {
        let trace = interp.trace(binding, &px.inputs(View::default()), textures);
        let bound = f32_error_bound(surface, &trace);
        if bound.marginal || bound.output.iter().any(|b| !b.is_finite()) {
            tally.marginal += 1;
            continue;
        }
        tally.compared += 1;
        for (c, (&want, &b)) in trace.output().iter().zip(&bound.output).enumerate() {
            let got = outs[c][i] as f64;
            assert!(
                want.is_finite(),
                "{context}: pixel {i}: the oracle is {want}"
            );
            let allowed = b * (1.0 + 2f64.powi(-20)) + 2f64.powi(-120);
            let err = (got - want).abs();
            assert!(
                err <= allowed,
                "{context}: pixel {i} component {c}: JIT {got}, interpreter {want}, \
                 error {err:e} > bound {allowed:e}\ninputs {px:?}\n{}",
                print_surface(surface, None)
            );
            // Below f32's normal range the relative analysis does not apply (the 2⁻¹²⁰ slack
            // covers underflow); the ratio is reported for normal results only.
            if b > 0.0 && want.abs() >= f32::MIN_POSITIVE as f64 {
                tally.worst_ratio = tally.worst_ratio.max(err / b);
            }
        }
    }
    tally
}

fn library() -> Vec<(String, Vec<Surface>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ppsl"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let c = ppsl_compiler::compile_path(&path);
            assert!(!c.has_errors(), "{} does not compile", path.display());
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            (name, c.module.unwrap().surfaces)
        })
        .collect()
}

fn bindings(surface: &Surface) -> Vec<(String, Binding)> {
    let mut out = vec![("defaults".to_string(), Binding::new(surface, &[]).unwrap())];
    for sets in extra_bindings(&surface.name) {
        let overrides: Vec<_> = sets
            .iter()
            .map(|s| parse_set(surface, s).unwrap_or_else(|e| panic!("{s}: {e}")))
            .collect();
        let binding = Binding::new(surface, &overrides).unwrap();
        out.push((sets.join(" "), binding));
    }
    out
}

#[test]
fn every_library_shader_matches_the_interpreter_within_the_f32_bound() {
    let textures = test_texture();
    let mut surfaces = 0;
    let mut total = Tally::default();
    for (file, module) in library() {
        for (k, surface) in module.iter().enumerate() {
            surfaces += 1;
            assert!(
                !extra_bindings(&surface.name).is_empty(),
                "{file}: `{}` has no --set bindings in this test",
                surface.name
            );
            for (b, (label, binding)) in bindings(surface).iter().enumerate() {
                let context = format!("{file}: {} [{label}]", surface.name);
                let pixels = test_pixels(surface, 1000 * k as u64 + 17 * b as u64 + 5);
                let t = compare(surface, binding, &pixels, &textures, &context);
                println!(
                    "{context}: {} pixels, {} compared, {} marginal, worst error/bound {:.3}",
                    t.pixels, t.compared, t.marginal, t.worst_ratio
                );
                // Not vacuous: nearly every pixel is compared.
                assert!(
                    t.compared >= RANDOM_PIXELS * 9 / 10,
                    "{context}: only {} of {} pixels compared ({} marginal)",
                    t.compared,
                    t.pixels,
                    t.marginal
                );
                total.pixels += t.pixels;
                total.compared += t.compared;
                total.marginal += t.marginal;
                total.worst_ratio = total.worst_ratio.max(t.worst_ratio);
            }
        }
    }
    println!("all: {total:?}");
    assert!(surfaces >= 9, "the library has {surfaces} surfaces");
    // The bound is not loose everywhere: somewhere the JIT's error comes within a factor of
    // 20 of it.
    assert!(total.worst_ratio > 0.05, "{total:?}");
}

#[test]
fn the_scalar_tail_and_the_vector_groups_agree_bit_for_bit() {
    let textures = test_texture();
    for (file, module) in library() {
        for surface in &module {
            let f = JitFunction::compile(surface).unwrap();
            let binding = Binding::new(surface, &[]).unwrap();
            let pixels = test_pixels(surface, 99);
            let pixels = &pixels[..40];
            let full = run_jit(&f, surface, &binding, pixels, &textures);
            // 0 and 1 pixels, counts around 4, 8, 12 and 16 (the widths of one vector
            // iteration for one to four groups), and odd counts.
            for n in [
                0usize, 1, 2, 3, 4, 5, 7, 8, 9, 11, 12, 13, 15, 16, 17, 23, 31, 33, 40,
            ] {
                let part = run_jit(&f, surface, &binding, &pixels[..n], &textures);
                for (c, plane) in part.iter().enumerate() {
                    let got: Vec<u32> = plane.iter().map(|x| x.to_bits()).collect();
                    let want: Vec<u32> = full[c][..n].iter().map(|x| x.to_bits()).collect();
                    assert_eq!(got, want, "{file}: {} on {n} pixels", surface.name);
                }
            }
        }
    }
}
