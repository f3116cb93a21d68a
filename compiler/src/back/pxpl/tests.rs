//! End-to-end tests of the backend inside the compiler crate: the exact evaluator against a
//! bit-level interpretation of the emitted program (the simulator lives in the runtime; this
//! uses the compiler's own small reference interpreter of the instruction set).

use super::*;
use crate::analysis::analyze;
use crate::analysis::fixed::{RealInputs, eval_pixel, quantize_inputs};
use crate::arch::isa::{Dst, Instr, SrcB, tt};
use crate::bench::phong_surface;
use crate::interp::random::InputSampler;
use crate::ir::{BinaryOp, ConstValue, Expr, ParamKind};

/// One pixel's machine state, for a reference run of a program.
struct Pe {
    mem: Vec<bool>,
    c: bool,
    e: bool,
}

/// Runs `p` on one pixel at screen (x, y) with memory `mem`.
fn run_pixel(
    p: &Program,
    mem: Vec<bool>,
    mut store: std::collections::HashMap<u16, Vec<bool>>,
    x: i64,
    y: i64,
) -> Vec<bool> {
    let mut pe = Pe {
        mem,
        c: false,
        e: true,
    };
    let mut qee: Option<(i128, u32)> = None;
    for instr in &p.instrs {
        match *instr {
            Instr::Alu(alu) => {
                let a = pe.mem[alu.a as usize];
                let b = match alu.b {
                    SrcB::Mem(b) => pe.mem[b as usize],
                    SrcB::Const(k) => k,
                    SrcB::Qee => {
                        let (v, k) = qee.as_mut().expect("qee loaded");
                        let bit = (*v >> *k) & 1 == 1;
                        *k += 1;
                        bit
                    }
                };
                let r = tt::eval(alu.f, a, b, pe.c);
                let g = tt::eval(alu.g, a, b, pe.c);
                let on = pe.e || alu.unmasked;
                if on {
                    match alu.d {
                        Dst::Mem(d) => pe.mem[d as usize] = r,
                        Dst::Enable => pe.e = if alu.unmasked { r } else { pe.e & r },
                        Dst::None => {}
                    }
                    pe.c = g;
                }
            }
            Instr::LoadQee(i) => qee = Some((p.qee[i as usize].value(x, y), 0)),
            // Block moves are not gated by the enable register (32-bit blocks by default).
            Instr::StoreBlock { base, block } => {
                let b = base as usize;
                store.insert(block, pe.mem[b..b + 32].to_vec());
            }
            Instr::LoadBlock { base, block } => {
                let b = base as usize;
                let data = store
                    .get(&block)
                    .cloned()
                    .unwrap_or_else(|| vec![false; 32]);
                pe.mem[b..b + 32].copy_from_slice(&data);
            }
        }
    }
    pe.mem
}

/// The validator's inputs (`interp::random`, one generator for every test): corners of the
/// declared ranges first (up to a quarter of `n`), then random pixels, with `screen` at
/// pixel centers (what the QEE delivers), in the exact evaluator's per-parameter form.
fn inputs(plan: &Plan, seed: u64, n: usize) -> Vec<RealInputs> {
    let s = &plan.surface;
    let sampler = InputSampler::new(s, plan.view);
    let mut samples = sampler.corners();
    samples.truncate(n / 4);
    samples.extend(sampler.random_many(seed, n - samples.len()));
    let offsets = &sampler.layout().varying_offsets;
    samples
        .iter()
        .map(|px| RealInputs {
            params: s
                .params
                .iter()
                .zip(offsets)
                .map(|(p, off)| match *off {
                    Some(o) => px.varyings[o..o + p.ty.components()].to_vec(),
                    None => Vec::new(),
                })
                .collect(),
            screen: px.screen.map(|c| c.floor() + 0.5),
            depth: px.depth,
            samples: Vec::new(),
        })
        .collect()
}

/// Compiles, then checks the machine's output codes against the exact evaluator's.
fn machine_matches_exact(plan: Plan, pixels: usize) -> MachineProgram {
    machine_matches_exact_on(plan, pixels, Machine::default())
}

fn machine_matches_exact_on(plan: Plan, pixels: usize, m: Machine) -> MachineProgram {
    let px = inputs(&plan, 0x5eed, pixels);
    machine_matches_exact_at(plan, px, m)
}

/// [`machine_matches_exact`] on the given pixels.
fn machine_matches_exact_at(plan: Plan, pixels: Vec<RealInputs>, m: Machine) -> MachineProgram {
    let mp = compile_plan(plan.clone(), &m).expect("compiles");
    for px in pixels {
        let raw = quantize_inputs(&plan, &px);
        let want = plan.output_codes(&eval_pixel(&plan, &raw));
        let mut mem = vec![false; m.memory_bits as usize];
        let mut store: std::collections::HashMap<u16, Vec<bool>> = Default::default();
        for e in &mp.gbuffer.entries {
            let r = raw.leaves[e.value.index()][e.component];
            let bits = match e.block {
                Some(k) => store.entry(k).or_insert_with(|| vec![false; 32]),
                None => &mut mem,
            };
            for b in 0..e.width {
                bits[(e.start + b) as usize] = (r >> b) & 1 == 1;
            }
        }
        let (x, y) = (px.screen[0].floor() as i64, px.screen[1].floor() as i64);
        let out = run_pixel(&mp.program, mem, store, x, y);
        let got: Vec<u32> = mp
            .outputs
            .iter()
            .map(|o| {
                o.bits
                    .iter()
                    .enumerate()
                    .map(|(i, &b)| (out[b as usize] as u32) << i)
                    .sum()
            })
            .collect();
        assert_eq!(got, want, "inputs {px:?}");
    }
    mp
}

/// The plan at the defaults, `P` derived where it can be and loaded otherwise (as
/// [`compile_machine`] does).
fn plan_of(surface: &crate::ir::Surface) -> Plan {
    let binding = Binding::new(surface, &[]).expect("defaults");
    let specialized = specialize(surface, &binding);
    let plan = |what| {
        let s = eye::derive(&specialized, &View::default(), what, &Default::default());
        analyze(&s, &View::default(), Accuracy::default())
    };
    plan(eye::Derive::Both)
        .or_else(|_| plan(eye::Derive::IncidentOnly))
        .expect("analysis")
}

fn compile_text(text: &str) -> crate::ir::Surface {
    let c = crate::driver::compile_source("test.ppsl", text);
    assert!(!c.has_errors(), "{:?}", c.diagnostics);
    c.module.unwrap().surfaces.remove(0)
}

#[test]
fn products_sums_and_max_match_the_exact_evaluator() {
    let s = compile_text(
        "surface s(varying a: float in [0, 1], varying b: float in [-1, 1]) -> float {\n\
         return max(a * b, 0.0) + a * 0.25 + 0.1;\n}",
    );
    let mp = machine_matches_exact(plan_of(&s), 300);
    assert!(mp.stats.clocks > 0);
    assert_eq!(
        mp.stats.gbuffer_bits,
        mp.gbuffer
            .entries
            .iter()
            .map(|e| u32::from(e.width))
            .sum::<u32>()
    );
}

#[test]
fn selects_compares_and_vectors_match() {
    let s = compile_text(
        "surface s(varying n: vec3 in [-1, 1], varying t: float in [0, 1]) -> vec3 {\n\
         let d = dot(n, vec3(0.6, 0.0, 0.8));\n\
         let c = select(vec3(t), n * 0.5 + 0.5, d > 0.2);\n\
         return clamp(c, 0.0, 1.0);\n}",
    );
    machine_matches_exact(plan_of(&s), 300);
}

#[test]
fn varying_divisions_with_signed_numerators_match() {
    // A negative numerator goes through the sign fold `s ⊕ ⌊(n ⊕ s)/d⌋`; the divisor varies.
    let s = compile_text(
        "surface s(varying a: float in [-1, 1], varying b: float in [0.5, 2]) -> float {\n\
         return clamp(a / b * 0.25 + 0.5, 0.0, 1.0);\n}",
    );
    machine_matches_exact(plan_of(&s), 400);
}

#[test]
fn divisions_by_a_uniform_match() {
    let s = compile_text(
        "surface s(varying a: vec3 in [-1, 1], uniform n: int in [1, 6] = 3) -> vec3 {\n\
         return clamp((a + 1.0) / float(n) - a / (float(n) + 0.5), vec3(0.0), vec3(1.0));\n}",
    );
    machine_matches_exact(plan_of(&s), 300);
}

#[test]
fn a_division_by_a_negative_value_matches() {
    // A divisor below zero everywhere divides as `(−a) / (−b)` (it was refused, E0902); the
    // numerator takes both signs, so the sign fold runs on the negated one.
    let s = compile_text(
        "surface s(varying a: float in [-1, 1], varying b: float in [-2, -0.5]) -> float {\n\
         return clamp(a / b * 0.25 + 0.5, 0.0, 1.0);\n}",
    );
    machine_matches_exact(plan_of(&s), 400);
}

#[test]
fn p_and_i_are_derived_from_screen_and_depth_and_match() {
    let s = compile_text(
        "surface s(varying n: vec3 in [-1, 1]) -> float {\n\
         return clamp(dot(n, I) * 0.5 + 0.5 + P.z * 0.001, 0.0, 1.0);\n}",
    );
    let m = Machine {
        memory_bits: 512,
        ..Machine::default()
    };
    let plan = plan_of(&s);
    assert!(
        !eye::reads_eye(&plan.surface),
        "P and I are rewritten before analysis"
    );
    let mp = machine_matches_exact_on(plan, 300, m);
    // The geometry pass loads only n and depth; P and I come from the QEE's screen and depth.
    let names: Vec<&str> = mp.gbuffer.entries.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["n.x", "n.y", "n.z", "depth"]);
    assert!(mp.gbuffer.entries.iter().all(|e| !e.builtin));
    assert!(
        mp.program.qee.len() >= 2,
        "the eye-ray slopes come from the QEE"
    );
}

#[test]
fn p_too_coarse_from_depth_is_loaded_with_a_warning() {
    // A light close to the frustum, its direction written out (not a `normalize(X − P)`,
    // which needs no division): `v / length(v)` magnifies P's error, which from a 32-bit
    // depth reaches ~1e-5 near the far plane — too much for pow(·, 64) at 8 bits.
    let s = compile_text(
        "surface s(varying n: vec3 unit) -> float {\n\
         let v = vec3(2.0, 3.0, 1.0) - P;\n\
         let l = v / length(v);\n\
         return pow(max(dot(l, n), 0.0), 64);\n}",
    );
    let binding = Binding::new(&s, &[]).expect("defaults");
    let derived = eye::derive(
        &specialize(&s, &binding),
        &View::default(),
        eye::Derive::Both,
        &Default::default(),
    );
    let e = analyze(&derived, &View::default(), Accuracy::default()).expect_err("too coarse");
    assert!(e.iter().any(|d| d.code == Code::PrecisionUnreachable));
    let mp = compile_machine(
        &s,
        &binding,
        &Machine::default(),
        &View::default(),
        Accuracy::default(),
    )
    .expect("compiles with P loaded");
    let w: Vec<_> = mp.warnings.iter().map(|d| d.code).collect();
    assert_eq!(w, [Code::PositionLoaded]);
    let builtins: Vec<&str> = mp
        .gbuffer
        .entries
        .iter()
        .filter(|e| e.builtin)
        .map(|e| e.name.as_str())
        .collect();
    assert_eq!(builtins, ["P.x", "P.y", "P.z"]);
    assert!(mp.gbuffer.to_text("s").contains("P is loaded"));
}

#[test]
fn a_direction_to_p_takes_the_homogeneous_form() {
    // normalize(X − P) = normalize(X·w − (sx, sy, −1)): no division, no P, no warning.
    let s = compile_text(
        "surface s(varying n: vec3 unit) -> float {\n\
         let l = normalize(vec3(2.0, 3.0, 1.0) - P);\n\
         return pow(max(dot(l, n), 0.0), 64);\n}",
    );
    let binding = Binding::new(&s, &[]).expect("defaults");
    let d = eye::derive(
        &specialize(&s, &binding),
        &View::default(),
        eye::Derive::Both,
        &Default::default(),
    );
    let ops: Vec<&Expr> = d.values.iter().map(|(_, v)| &v.expr).collect();
    assert!(!ops.iter().any(|e| matches!(
        e,
        Expr::Binary {
            op: BinaryOp::Div,
            ..
        }
    )));
    assert!(
        !ops.iter()
            .any(|e| **e == Expr::Input(crate::ir::Input::Position))
    );
    let mp = machine_matches_exact(plan_of(&s), 200);
    let names: Vec<&str> = mp.gbuffer.entries.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, ["n.x", "n.y", "n.z", "depth"]);
}

#[test]
fn derived_p_and_i_follow_the_view() {
    // The rewritten surface's f64 values are the view's P and I, and the homogeneous form of
    // a direction to P is that direction.
    let s = compile_text(
        "surface s(varying k: float in [0, 1]) -> vec3 {\n\
         return P * 0.001 + I * k + normalize(vec3(2.0, 3.0, 1.0) - P) * 0.5;\n}",
    );
    let view = View::default();
    let d = eye::derive(&s, &view, eye::Derive::Both, &Default::default());
    assert!(!eye::reads_eye(&d));
    let binding = Binding::new(&s, &[]).expect("defaults");
    let (a, b) = (
        crate::interp::Interpreter::new(&s),
        crate::interp::Interpreter::new(&d),
    );
    for (screen, depth) in [
        ([0.5, 0.5], 0.0),
        ([1279.5, 1023.5], 1.0),
        ([640.5, 300.5], 0.37),
    ] {
        let px = crate::interp::PixelInputs {
            varyings: &[0.25],
            screen,
            depth,
            view,
            derivatives: &[],
        };
        let (x, y) = (
            a.eval(&binding, &px, &crate::interp::NoTextures),
            b.eval(&binding, &px, &crate::interp::NoTextures),
        );
        for (x, y) in x.iter().zip(&y) {
            assert!((x - y).abs() < 1e-12, "{screen:?} {depth}: {x} vs {y}");
        }
    }
}

#[test]
fn screen_from_the_qee_matches() {
    let s = compile_text(
        "surface s(varying k: float in [0, 1]) -> float {\n\
         return fract(screen.x * 0.01) * k;\n}",
    );
    machine_matches_exact(plan_of(&s), 200);
}

#[test]
fn phong_fits_the_machine_and_matches_the_exact_evaluator() {
    // Issue 4's goal: the docs/language.md Phong in 208 bits without spilling, a G-buffer of at
    // most the paper's 100 bits, within the paper's 18,480 clocks, bit-exact.
    let plan = plan_of(&phong_surface());
    let mp = machine_matches_exact(plan, 200);
    assert!(mp.stats.peak_bits <= 208, "{}", mp.stats.to_text());
    assert!(mp.stats.gbuffer_bits <= 100, "{}", mp.stats.to_text());
    assert!(mp.stats.clocks <= 18_480, "{}", mp.stats.to_text());
    assert_eq!(mp.stats.spill_blocks, 0);
}

#[test]
fn phong_at_another_binding_fits_and_matches() {
    // A light off the axis needs two components of n and r, a lower exponent other formats.
    let s = phong_surface();
    let sets: Vec<_> = ["spec=32", "L=0,0.6,0.8"]
        .iter()
        .map(|t| crate::ir::binding::parse_set(&s, t).expect("parses"))
        .collect();
    let binding = Binding::new(&s, &sets).expect("binds");
    let plan = analyze(
        &specialize(&s, &binding),
        &View::default(),
        Accuracy::default(),
    )
    .expect("analysis");
    let mp = machine_matches_exact(plan, 200);
    assert!(mp.stats.peak_bits <= 208, "{}", mp.stats.to_text());
    assert!(mp.stats.clocks <= 18_480, "{}", mp.stats.to_text());
}

#[test]
fn only_the_components_the_output_reads_are_computed() {
    // With L = (0, 0, 1) and E = (0, 0, −1) after specialization, Phong reads n.z and r.z.
    let plan = plan_of(&phong_surface());
    let d = lower::demand(&plan.surface);
    let of = |fun: crate::ir::Builtin| {
        let (h, _) = plan
            .surface
            .values
            .iter()
            .find(|(_, v)| matches!(v.expr, crate::ir::Expr::Call { fun: f, .. } if f == fun))
            .expect("present");
        d[h.index()]
    };
    assert_eq!(of(crate::ir::Builtin::Normalize), 0b100);
    assert_eq!(of(crate::ir::Builtin::Reflect), 0b100);
    // normalize reads every component of N for the length.
    let n = plan
        .surface
        .values
        .iter()
        .find(|(_, v)| matches!(v.expr, crate::ir::Expr::Param(_)))
        .unwrap()
        .0;
    assert_eq!(d[n.index()], 0b111);
}

#[test]
fn phong_on_too_little_memory_names_the_peak() {
    let plan = plan_of(&phong_surface());
    let m = Machine {
        memory_bits: 96,
        ..Machine::default()
    };
    let e = compile_plan(plan, &m).unwrap_err();
    let d = e.iter().next().unwrap();
    assert_eq!(d.code, Code::OutOfMemory);
    assert!(
        d.message.contains("more than the machine's 96"),
        "{}",
        d.message
    );
}

#[test]
fn phong_from_source_profiles_per_line() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../shaders/phong.ppsl");
    let c = crate::driver::compile_path(path);
    assert!(!c.has_errors(), "{:?}", c.diagnostics);
    let s = c.module.as_ref().unwrap().surfaces[0].clone();
    let mp = machine_matches_exact(plan_of(&s), 60);
    let mut lines: Vec<(usize, u64, u32)> = Vec::new();
    for p in &mp.profile {
        let file = c.sources.get(p.span.file);
        let (line, _) = file.line_col(p.span.start as usize);
        match lines.iter_mut().find(|l| l.0 == line) {
            Some(l) => {
                l.1 += p.clocks;
                l.2 = l.2.max(p.peak_bits);
            }
            None => lines.push((line, p.clocks, p.peak_bits)),
        }
    }
    lines.sort();
    for (line, clocks, bits) in &lines {
        println!("line {line}: {clocks} clocks, {bits} bits");
    }
    assert_eq!(lines.iter().map(|l| l.1).sum::<u64>(), mp.stats.clocks);
    let listing = mp.listing(Some(&c.sources));
    assert!(
        listing.contains("normalize(N)"),
        "{}",
        &listing[..400.min(listing.len())]
    );
    let reparsed = crate::arch::asm::parse_program(&listing).expect("the listing assembles");
    assert_eq!(reparsed.instrs, mp.program.instrs);
}

/// The plan the machine path makes: the ranges' folds, reciprocals of constant divisors,
/// then the perspective expansion, then analysis.
fn machine_plan_of(surface: &crate::ir::Surface) -> (Plan, perspective::Expansion) {
    let binding = Binding::new(surface, &[]).expect("defaults");
    let s = decided::fold(
        &specialize(surface, &binding),
        &View::default(),
        &Default::default(),
    );
    let s = recip::divisions_by_constants(&s);
    let (s, expansion) = perspective::expand(&s);
    let plan = crate::analysis::analyze_with(
        &s,
        &View::default(),
        Accuracy::default(),
        &expansion.facts,
        &[],
    )
    .expect("analysis");
    (plan, expansion)
}

const PERSPECTIVE: &str = "surface s(varying uv: vec2 in [0, 1] perspective, varying k: float in [0, 1]) -> float {\n\
     let w = fwidth(uv);\n\
     return clamp(0.5 * uv.x + 0.25 * uv.y * k + 8.0 * (w.x + w.y), 0.0, 1.0);\n}";

#[test]
fn perspective_division_and_derivatives_match_the_exact_evaluator() {
    let s = compile_text(PERSPECTIVE);
    let (plan, expansion) = machine_plan_of(&s);
    assert!(!expansion.is_identity());
    // The G-buffer holds the numerators, the shared denominator and the derivative
    // numerators, never `uv` itself.
    let mp = machine_matches_exact(plan, 400);
    let mut names: Vec<String> = Vec::new();
    for e in &mp.gbuffer.entries {
        let base = e.name.rsplit_once('.').map_or(e.name.as_str(), |(b, _)| b);
        if !names.iter().any(|n| n == base) {
            names.push(base.to_string());
        }
    }
    names.sort();
    assert_eq!(names, ["k", "persp", "uv/ddx", "uv/ddy", "uv/num"]);
}

#[test]
fn the_expanded_surface_computes_what_the_original_does() {
    // The oracle runs the expanded surface on the G-buffer quantities `params_of` makes from
    // a pixel drawn for the original: both must agree (to f64 rounding).
    use crate::interp::{InputSampler, Interpreter, NoTextures, Rng};
    let s = compile_text(PERSPECTIVE);
    let (plan, expansion) = machine_plan_of(&s);
    let view = View::default();
    let sampler = InputSampler::new(&s, view);
    let (orig, expanded) = (Interpreter::new(&s), Interpreter::new(&plan.surface));
    let b0 = Binding::new(&s, &[]).unwrap();
    let b1 = Binding::new(&plan.surface, &[]).unwrap();
    let mut rng = Rng::new(7);
    let mut samples = sampler.corners();
    samples.extend((0..200).map(|_| sampler.random(&mut rng)));
    for px in &samples {
        let want = orig.eval(&b0, &px.inputs(view), &NoTextures);
        let params = expansion.params_of(&plan.surface, px);
        let layout = expanded.layout();
        let mut flat = vec![0.0; layout.varying_len];
        for (id, v) in params.iter().enumerate() {
            if let Some(off) = layout.varying_offsets[id] {
                flat[off..off + v.len()].copy_from_slice(v);
            }
        }
        let epx = crate::interp::PixelInputs {
            varyings: &flat,
            screen: px.screen,
            depth: px.depth,
            view,
            derivatives: &[],
        };
        let got = expanded.eval(&b1, &epx, &NoTextures);
        assert!(
            (want[0] - got[0]).abs() < 1e-12,
            "{want:?} vs {got:?} at {px:?}"
        );
    }
}

#[test]
fn a_reflection_of_a_constant_on_an_axis_multiplies_components_and_matches() {
    // `k = 2·dot(n, i)` of an `i` along one axis is that component of `n`, shifted: `k·nⱼ`
    // becomes `nₓ·nⱼ`, a square on the axis, where an oblique `i` multiplies by `k`.
    let src = |i: &str| {
        compile_text(&format!(
            "surface s(varying n: vec3 in [-1, 1]) -> vec3 {{\n\
             return reflect({i}, normalize(n)) * 0.25 + 0.5;\n}}"
        ))
    };
    let squares = |mp: &MachineProgram| {
        mp.profile
            .iter()
            .flat_map(|p| &p.ops)
            .filter(|(k, _)| matches!(k, super::floor::FloorKind::Square { .. }))
            .count()
    };
    let axis = machine_matches_exact(plan_of(&src("vec3(0.0, 0.0, -1.0)")), 300);
    let half = machine_matches_exact(plan_of(&src("vec3(0.0, 0.5, 0.0)")), 300);
    let oblique = machine_matches_exact(plan_of(&src("vec3(0.6, 0.0, 0.8)")), 300);
    // normalize's three squares, and the axis's own.
    assert_eq!(
        (squares(&axis), squares(&half), squares(&oblique)),
        (4, 4, 3)
    );
    assert!(axis.stats.clocks < oblique.stats.clocks);
}

#[test]
fn divisions_by_constants_become_products() {
    let s = compile_text(
        "surface s(varying a: float in [0, 1]) -> float {\n\
         return fract((a * 3.14159) / 6.28318) + a / 2.5 + a / 3.0;\n}",
    );
    let (plan, _) = machine_plan_of(&s);
    let divides = plan
        .surface
        .values
        .iter()
        .filter(|(_, v)| {
            matches!(
                v.expr,
                Expr::Binary {
                    op: BinaryOp::Div,
                    ..
                }
            )
        })
        .count();
    // `a / 3.0` keeps its division (a whole divisor); the others are products.
    assert_eq!(divides, 1);
    // `(a·π)/(2π)` folded to one product by ½.
    let halves = plan
        .surface
        .values
        .iter()
        .filter(|(_, v)| matches!(v.expr, Expr::Literal(ConstValue::Float(x)) if (x - 0.5).abs() < 1e-5))
        .count();
    assert_eq!(halves, 1);
    machine_matches_exact(plan, 300);
}

/// Random pixels, then pixels whose first varying (a scalar) takes each of `values`.
fn with_values(plan: &Plan, n: usize, values: &[f64]) -> Vec<RealInputs> {
    let mut px = inputs(plan, 0x7717, n);
    let base = px[2].clone();
    for &v in values {
        let mut p = base.clone();
        let i = plan
            .surface
            .params
            .iter()
            .position(|q| q.kind == ParamKind::Varying)
            .expect("a varying");
        p.params[i][0] = v;
        px.push(p);
    }
    px
}

#[test]
fn smoothstep_with_uniform_edges_matches() {
    // The division by the constant width is a multiply by a rounded reciprocal: exact on
    // every pixel, below, inside and above the edges.
    let s = compile_text(
        "surface s(varying x: float in [0, 1], uniform e1: float in [0, 1] = 0.95) -> float {\n\
         return smoothstep(0.5, e1, x);\n}",
    );
    let plan = plan_of(&s);
    let px = with_values(&plan, 400, &[0.0, 0.5, 0.5001, 0.7, 0.9499, 0.95, 1.0]);
    machine_matches_exact_at(plan, px, Machine::default());
}

#[test]
fn smoothstep_with_varying_edges_and_a_degenerate_one_match() {
    // Varying edges divide by digit recurrence; coinciding constant edges are a step.
    let s = compile_text(
        "surface s(varying x: float in [-1, 2], varying a: float in [0, 0.2], varying b: float in [0.5, 1]) -> float {\n\
         return 0.5 * smoothstep(a, b, x) + 0.5 * smoothstep(0.3, 0.3, x);\n}",
    );
    let plan = plan_of(&s);
    let px = with_values(&plan, 400, &[-1.0, 0.0, 0.3, 0.2999, 1.0, 2.0]);
    machine_matches_exact_at(plan, px, Machine::default());
}

#[test]
fn inversesqrt_matches_at_random_and_corner_operands() {
    // Below the accuracy limit the operand is clamped to it, exactly as the evaluator does.
    let s = compile_text(
        "surface s(varying x: float in [0, 4]) -> float {\n\
         return min(inversesqrt(x) * 0.125, 1.0);\n}",
    );
    let plan = plan_of(&s);
    let px = with_values(&plan, 300, &[0.0, 1e-6, 0.015625, 0.25, 1.0, 3.9999, 4.0]);
    machine_matches_exact_at(plan, px, Machine::default());
    let s = compile_text(
        "surface s(varying x: float in [0.25, 2.25]) -> float {\n\
         return inversesqrt(x) * 0.5;\n}",
    );
    let plan = plan_of(&s);
    let px = with_values(&plan, 300, &[0.25, 1.0, 2.25]);
    machine_matches_exact_at(plan, px, Machine::default());
}

#[test]
fn sin_and_cos_match_across_the_range_reduction() {
    // Multiples of π/2 sit on the fold's quadrant edges; 0 and 2π on the turn's wrap.
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    let edges: Vec<f64> = (-8..=8)
        .map(|k| f64::from(k) * FRAC_PI_2)
        .chain([0.0, TAU, -TAU, PI, 1e-6, TAU - 1e-6, 12.0, -12.0])
        .collect();
    for src in [
        "surface s(varying a: float in [-12.6, 12.6]) -> float {\n return sin(a) * 0.5 + 0.5;\n}",
        "surface s(varying a: float in [-12.6, 12.6]) -> float {\n return cos(a) * 0.5 + 0.5;\n}",
        "surface s(varying a: float in [0, 6.2832]) -> vec3 {\n return vec3(cos(a), sin(a), 0.0) * 0.5 + 0.5;\n}",
    ] {
        let plan = plan_of(&compile_text(src));
        let px = with_values(&plan, 300, &edges);
        let mp = machine_matches_exact_at(plan, px, Machine::default());
        assert!(mp.stats.clocks > 0);
    }
}

#[test]
fn a_floored_view_shifted_up_reads_its_dropped_bits_as_zeros() {
    // `floor` at 0 fraction bits is a view of the integer bits; reading it at more fraction
    // bits again (the division's aligned numerator) must not bring the fraction back.
    let s = compile_text(
        "surface s(varying uv: vec2 in [0, 1]) -> vec3 {\n\
         let cell = floor(uv * 8.0);\n\
         return vec3(cell.x / 8.0, cell.y / 8.0, fract((cell.x + cell.y) * 0.5));\n}",
    );
    machine_matches_exact(plan_of(&s), 300);
}

#[test]
fn the_checker_shader_matches() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../shaders/checker.ppsl");
    let c = crate::driver::compile_path(path);
    assert!(!c.has_errors(), "{:?}", c.diagnostics);
    let s = c.module.as_ref().unwrap().surfaces[0].clone();
    machine_matches_exact(plan_of(&s), 300);
}

/// Phong on a machine too small for it: spilled to the backing store, still bit-exact.
#[test]
fn a_program_forced_to_spill_matches_the_exact_evaluator() {
    let plan = plan_of(&phong_surface());
    let roomy = compile_plan(plan.clone(), &Machine::default()).expect("fits");
    assert_eq!(roomy.stats.spill_blocks, 0);
    let bits = roomy.stats.peak_bits - 8;
    let m = Machine {
        memory_bits: bits,
        ..Machine::default()
    };
    let mp = machine_matches_exact_on(plan, 200, m.clone());
    assert!(mp.stats.spill_blocks > 0, "{}", mp.stats.to_text());
    assert!(mp.stats.peak_bits <= bits, "{}", mp.stats.to_text());
    let moves = mp
        .program
        .instrs
        .iter()
        .filter(|i| matches!(i, Instr::StoreBlock { .. } | Instr::LoadBlock { .. }))
        .count() as u64;
    // Phong's G-buffer fits: every block is stored and loaded by the program.
    assert_eq!(moves, 2 * u64::from(mp.stats.spill_blocks));
    // Every transfer's clocks are in the count, beside the copies through the window.
    assert!(
        mp.stats.clocks >= roomy.stats.clocks + moves * u64::from(m.block_transfer_clocks),
        "{} vs {}",
        mp.stats.clocks,
        roomy.stats.clocks
    );
}

/// Spilled values narrower than a block share one: on a machine a little too small for
/// Phong some block carries two values (copies from two fields before one store, and out into
/// two after its reload), and the program stays bit-exact.
#[test]
fn narrow_spilled_values_share_a_block() {
    let plan = plan_of(&phong_surface());
    let lowered = lower::lower(&plan).expect("lowers");
    let peak = compile_plan(plan.clone(), &Machine::default())
        .expect("fits")
        .stats
        .peak_bits;
    let shared = |bits: u32| -> bool {
        let m = Machine {
            memory_bits: bits,
            ..Machine::default()
        };
        let mut v = lowered.vprog.clone();
        if allocate_spilling(&mut v, &m).is_err() {
            return false;
        }
        let owner = v.field_of_addr();
        let field = |a: u16| owner.get(a as usize).copied().unwrap_or(u32::MAX);
        let instrs = &v.program.instrs;
        instrs.iter().enumerate().any(|(k, i)| {
            let Instr::StoreBlock { base, .. } = *i else {
                return false;
            };
            let window = field(base);
            let sources: std::collections::BTreeSet<u32> = instrs[..k]
                .iter()
                .rev()
                .map_while(|x| match x {
                    Instr::Alu(alu) if matches!(alu.d, Dst::Mem(d) if field(d) == window) => {
                        Some(field(alu.a))
                    }
                    _ => None,
                })
                .collect();
            sources.len() >= 2
        })
    };
    let bits = (peak - 40..peak)
        .rev()
        .find(|&b| shared(b))
        .expect("some memory size packs two values into a block");
    let m = Machine {
        memory_bits: bits,
        ..Machine::default()
    };
    let mp = machine_matches_exact_on(plan, 200, m);
    assert!(mp.stats.spill_blocks > 0, "{}", mp.stats.to_text());
}

#[test]
fn the_checker_rejects_a_corrupted_spill() {
    let plan = plan_of(&phong_surface());
    let m = Machine {
        memory_bits: 124,
        ..Machine::default()
    };
    let lowered = lower::lower(&plan).expect("lowers");
    let mut v = lowered.vprog;
    let a = allocate_spilling(&mut v, &m).expect("fits by spilling");
    check::check(&v, &a, &m).expect("the spilled program is right");
    // Drop the first copy into a store window (in both programs): the block then stores a
    // stale bit, and the copy out of the reload window reads nothing written.
    let window: Vec<u16> = v
        .fields
        .iter()
        .filter(|f| f.role == vprog::Role::Window)
        .map(|f| f.start)
        .collect();
    let at = v
        .program
        .instrs
        .iter()
        .position(
            |i| matches!(i, Instr::Alu(alu) if matches!(alu.d, Dst::Mem(d) if window.contains(&d))),
        )
        .expect("a copy into a window");
    let (mut v2, mut a2) = (v.clone(), a.clone());
    for p in [&mut v2.program, &mut a2.program] {
        if let Instr::Alu(alu) = &mut p.instrs[at] {
            alu.d = Dst::None;
        }
    }
    let e = check::check(&v2, &a2, &m).unwrap_err();
    assert!(e.message.contains("nothing was written"), "{e}");
    // A load at the wrong place of memory is caught too.
    let mut a3 = a.clone();
    for i in &mut a3.program.instrs {
        if let Instr::LoadBlock { base, .. } = i {
            *base -= 1;
            break;
        }
    }
    let e = check::check(&v, &a3, &m).unwrap_err();
    assert!(e.message.contains("not where its window"), "{e}");
}

#[test]
fn too_little_memory_even_with_the_backing_store_names_the_peak() {
    let plan = plan_of(&phong_surface());
    let m = Machine {
        memory_bits: 40,
        ..Machine::default()
    };
    let e = compile_plan(plan, &m).unwrap_err();
    let d = e.iter().next().expect("a diagnostic");
    assert_eq!(d.code, crate::diag::Code::OutOfMemory);
    assert!(
        d.message.contains("more than the machine's 40"),
        "{}",
        d.message
    );
}

/// The library's P/I shaders need more than 208 bits live at once: they spill to the backing
/// store and stay bit-exact.
#[test]
fn the_p_and_i_shaders_match_the_exact_evaluator_and_the_positional_ones_spill() {
    for file in ["true_eye", "positional", "spot"] {
        let path = format!("../shaders/{file}.ppsl");
        let c = crate::compile_path(std::path::Path::new(&path));
        let s = c.module.expect("compiles").surfaces.remove(0);
        let mp = machine_matches_exact(plan_of(&s), 100);
        // true_eye fits in memory since its highlight is bounded through the angle
        // (narrower inputs); the positional lights still spill.
        if file != "true_eye" {
            assert!(mp.stats.spill_blocks > 0, "{file}: {}", mp.stats.to_text());
        }
        assert!(mp.stats.peak_bits <= 208, "{file}: {}", mp.stats.to_text());
    }
}

#[test]
fn perspective_facts_bound_the_products_by_the_varyings_range() {
    // Intervals bound num·(1/q) by [0, 4] (num ≤ 1, 1/q ≤ 4); the expansion knows it is `uv`
    // itself, in [0, 1], and the derivative products `∂uv`, within ±DERIVATIVE_REACH.
    let s = compile_text(PERSPECTIVE);
    let (plan, expansion) = machine_plan_of(&s);
    // Two coordinates, and `fwidth(uv)` as `(|ddx| + |ddy|)·(1/q²)` per component, within
    // twice DERIVATIVE_REACH (one product per component, not one per axis and component).
    assert_eq!(expansion.facts.len(), 4, "{:?}", expansion.facts);
    let widths = expansion
        .facts
        .iter()
        .filter(|f| f.lo == 0.0 && f.hi == 2.0 * perspective::DERIVATIVE_REACH);
    assert_eq!(widths.count(), 2, "{:?}", expansion.facts);
    for f in &expansion.facts {
        let r = &plan.ranges[f.value.index()];
        assert!(
            matches!(
                plan.surface.values[f.value].expr,
                Expr::Binary {
                    op: BinaryOp::Mul,
                    ..
                }
            ),
            "a fact on a product"
        );
        assert!(
            r.lo[0] >= f.lo - 1e-9 && r.hi[0] <= f.hi + 1e-9,
            "{r:?} {f:?}"
        );
    }
    let widest = expansion
        .facts
        .iter()
        .map(|f| plan.ranges[f.value.index()].hi[0])
        .fold(0.0, f64::max);
    assert!(widest <= 1.0 + 1e-9, "{widest}");
    // Without the facts the same products span [0, 4].
    let binding = Binding::new(&s, &[]).expect("defaults");
    let e = perspective::expand(&recip::divisions_by_constants(&specialize(&s, &binding))).0;
    let plain = analyze(&e, &View::default(), Accuracy::default()).expect("analysis");
    let f = expansion
        .facts
        .iter()
        .find(|f| f.hi == 1.0)
        .expect("a uv fact");
    assert!(plain.ranges[f.value.index()].hi[0] >= 4.0 - 1e-9);
    machine_matches_exact(plan, 300);
}

#[test]
fn the_machine_program_is_the_cheapest_of_the_searches() {
    // compile_machine compiles every variant analyze_variants offers and keeps the fewest
    // clocks; each variant meets the target on its own.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../shaders/gardner.ppsl");
    let c = crate::driver::compile_path(path);
    let s = c.module.as_ref().unwrap().surfaces[0].clone();
    let binding = Binding::new(&s, &[]).expect("defaults");
    let m = Machine::default();
    let best =
        compile_machine(&s, &binding, &m, &View::default(), Accuracy::default()).expect("compiles");
    let folded = decided::fold(
        &specialize(&s, &binding),
        &View::default(),
        &Accuracy::default().domain,
    );
    let e = perspective::expand(&recip::divisions_by_constants(&folded));
    let plans = crate::analysis::analyze_variants(
        &e.0,
        &View::default(),
        Accuracy::default(),
        &e.1.facts,
        &[],
    )
    .expect("analysis");
    assert!(plans.len() >= 2, "the searches differ on gardner");
    let clocks: Vec<u64> = plans
        .into_iter()
        .map(|p| {
            assert!(p.output.lsb.iter().all(|&l| l <= 1.0), "{:?}", p.output);
            compile_plan(p, &m).expect("compiles").stats.clocks
        })
        .collect();
    assert_eq!(
        Some(best.stats.clocks),
        clocks.iter().copied().min(),
        "{clocks:?}"
    );
}

/// `shaders/textured.ppsl` with the test pattern of `size × size` bound.
fn textured_plan(size: usize) -> Plan {
    textured_plan_with(crate::interp::MipTexture::test_pattern(size, size))
}

/// A `w × h` texture of pseudo-random values: 8-bit codes (`codes`) or arbitrary reals.
fn noise(w: usize, h: usize, codes: bool) -> crate::interp::MipTexture {
    let mut rng = crate::interp::Rng::new(11);
    let texels = (0..w * h)
        .map(|_| {
            [0; 3].map(|_| {
                let x = rng.unit();
                if codes {
                    (x * 255.0).floor() / 255.0
                } else {
                    x
                }
            })
        })
        .collect();
    crate::interp::MipTexture::new(w, h, texels).unwrap()
}

fn textured_plan_with(texture: crate::interp::MipTexture) -> Plan {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../shaders/textured.ppsl");
    let c = crate::driver::compile_path(path);
    assert!(!c.has_errors(), "{:?}", c.diagnostics);
    let s = c.module.as_ref().unwrap().surfaces[0].clone();
    surface_plan_with(&s, texture)
}

fn surface_plan_with(s: &crate::ir::Surface, texture: crate::interp::MipTexture) -> Plan {
    let s = s.clone();
    let binding = Binding::new(&s, &[]).expect("defaults");
    let table = crate::interp::TextureTable {
        textures: vec![texture],
    };
    machine_plan(&s, &binding, &table, &View::default(), Accuracy::default())
        .expect("analysis")
        .0
}

#[test]
fn a_textured_lookup_matches_the_exact_evaluator() {
    let plan = textured_plan(8);
    println!("{}", plan.describe());
    let mp = machine_matches_exact(plan, 200);
    println!("{} clocks, {} bits", mp.stats.clocks, mp.stats.peak_bits);
}

#[test]
fn a_64_by_64_lookup_matches_the_exact_evaluator() {
    let plan = textured_plan(64);
    let t0 = std::time::Instant::now();
    let mp = machine_matches_exact(plan, 24);
    println!(
        "{} clocks, {} µs, {} bits, {} spill blocks, {} instructions ({:?})",
        mp.stats.clocks,
        mp.stats.microseconds,
        mp.stats.peak_bits,
        mp.stats.spill_blocks,
        mp.stats.instructions,
        t0.elapsed()
    );
}

/// Noise defeats the broadcast's changed-bits saving and a texture of arbitrary reals the
/// code units (`D = 1`); a non-square chain has 1-texel-wide levels: all still bit-exact.
#[test]
fn noise_and_non_square_textures_match_the_exact_evaluator() {
    for tex in [noise(16, 4, false), noise(4, 16, true), noise(1, 8, false)] {
        machine_matches_exact(textured_plan_with(tex), 120);
    }
}

/// 8-bit noise at 64×64 (every bit of every texel changes half the time): the broadcast's
/// worst case for its size still runs a region within the paper's 6,600 µs (33,000 µs a
/// frame of five regions per renderer), bit-exact.
#[test]
fn a_64_by_64_noise_lookup_stays_within_the_papers_time() {
    let mp = machine_matches_exact(textured_plan_with(noise(64, 64, true)), 8);
    println!(
        "noise 64×64: {} clocks, {} µs, {} spill blocks",
        mp.stats.clocks, mp.stats.microseconds, mp.stats.spill_blocks
    );
    assert!(mp.stats.microseconds < 6600.0, "{}", mp.stats.microseconds);
}

/// Coordinates without derivatives (W0005) read the finest level only: no level of detail,
/// one level broadcast; and a `sample` with no texture bound is refused at the call.
#[test]
fn a_lookup_without_a_footprint_reads_the_finest_level_and_one_without_texels_is_refused() {
    let s = compile_text(
        "surface s(varying k: float in [0, 1], uniform tex: texture) -> vec3 {\n\
         return sample(tex, vec2(k, 0.25));\n}",
    );
    let plan = surface_plan_with(&s, crate::interp::MipTexture::test_pattern(16, 16));
    let mp = machine_matches_exact(plan, 150);
    let names: Vec<&str> = mp.memmap.fields.iter().map(|f| f.0.as_str()).collect();
    assert!(
        names.iter().any(|n| n.starts_with("sample level 0 slot")),
        "{names:?}"
    );
    assert!(
        !names.iter().any(|n| n.starts_with("sample level 1")),
        "{names:?}"
    );
    let binding = Binding::new(&s, &[]).expect("defaults");
    let err = compile_machine(
        &s,
        &binding,
        &Machine::default(),
        &View::default(),
        Accuracy::default(),
    )
    .unwrap_err();
    let d = err.iter().next().unwrap();
    assert_eq!(d.code, Code::NotOnMachine);
    assert!(d.message.contains("no texture data"), "{}", d.message);
    // A texture of another size than a power of two (the CLI refuses such files; the API
    // may still pass one) is refused at the call too.
    let odd = crate::interp::TextureTable {
        textures: vec![crate::interp::MipTexture::test_pattern(12, 8)],
    };
    let err = compile_machine_textured(
        &s,
        &binding,
        &odd,
        &Machine::default(),
        &View::default(),
        Accuracy::default(),
    )
    .unwrap_err();
    let d = err.iter().next().unwrap();
    assert!(
        d.message.contains("12×8") && d.message.contains("power-of-two"),
        "{}",
        d.message
    );
}

#[test]
fn what_the_ranges_decide_is_folded_before_analysis() {
    // Found by the random programs (refused with E0801): the branch can never run (q < 0.5),
    // and `min(b, -0.5)` is always -0.5, so the division is by a constant; sized as written,
    // the cube of `screen.y` and a division by a varying `min` missed the target.
    let s = compile_text(
        "surface s(varying q: float in [-2, -1.8], varying b: float in [0, 0.25]) -> float {\n\
         var v = screen.y;\n\
         if 0.5 < q { v = v * v * v; }\n\
         return clamp(-(v / min(b, -0.5)) * 0.001, 0.0, 1.0);\n}",
    );
    let binding = Binding::new(&s, &[]).unwrap();
    let folded = decided::fold(
        &specialize(&s, &binding),
        &View::default(),
        &Default::default(),
    );
    for (_, v) in folded.values.iter() {
        assert!(
            !matches!(
                v.expr,
                Expr::Call {
                    fun: crate::ir::Builtin::Min,
                    ..
                } | Expr::Binary {
                    op: BinaryOp::Lt | BinaryOp::Gt,
                    ..
                } | Expr::Select { .. }
            ),
            "{:?} survived",
            v.expr
        );
    }
    machine_matches_exact(machine_plan_of(&s).0, 300);
}

#[test]
fn a_sqrt_of_a_value_never_positive_is_zero() {
    // sqrt(x) is 0 for x ≤ 0; the nested sqrt at 0 was refused as ill-conditioned (E0801).
    let s = compile_text(
        "surface s(varying w: vec2 in [-2, -1.75]) -> float {\n\
         return sqrt(sqrt(w.y)) + 0.25;\n}",
    );
    let mp = machine_matches_exact(machine_plan_of(&s).0, 50);
    assert!(
        mp.stats.clocks < 40,
        "a constant output: {}",
        mp.stats.clocks
    );
}

#[test]
fn an_operand_a_literal_makes_irrelevant_is_not_sized() {
    // Found by the random programs (refused with E0801, "65 bits"): `pow(x, 0)` is 1, and
    // `mix(a, b, 0)` is `a`; the analysis gave the ignored operand no fraction bits, so a
    // divisor's range reached 0. At another weight the same mix compiles as written.
    for text in [
        "surface s(varying uv: vec2 in [0, 0.25] perspective) -> vec3 {\n\
         return vec3(pow(uv.x, 0)) * 0.5;\n}",
        "surface s(varying n: vec3 unit, varying w: vec2 in [-0.75, -0.5], uniform t: float = 0.0) -> vec3 {\n\
         return mix(vec3(0.5), -n / (-w.y), t);\n}",
    ] {
        let s = compile_text(text);
        machine_matches_exact(machine_plan_of(&s).0, 100);
    }
    let s = compile_text(
        "surface s(varying n: vec3 unit, varying w: vec2 in [-0.75, -0.5], uniform t: float in [0, 1] = 0.0) -> vec3 {\n\
         return mix(vec3(0.5), -n / (-w.y), t);\n}",
    );
    let binding = Binding::new(&s, &[("t".into(), ConstValue::Float(0.25))]).unwrap();
    let plan = machine_plan(
        &s,
        &binding,
        &TextureTable::default(),
        &View::default(),
        Accuracy::default(),
    )
    .expect("compiles")
    .0;
    assert!(
        plan.surface.values.iter().any(|(_, v)| matches!(
            v.expr,
            Expr::Binary {
                op: BinaryOp::Div,
                ..
            }
        )),
        "at t = 0.25 the division stays"
    );
}
