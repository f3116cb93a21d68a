//! End-to-end tests of the backend inside the compiler crate: the exact evaluator against a
//! bit-level interpretation of the emitted program (the simulator lives in the runtime; this
//! uses the compiler's own small reference interpreter of the instruction set).

use super::*;
use crate::analysis::fixed::{PixelInputs, eval_pixel, quantize_inputs};
use crate::interp::random::InputSampler;
use crate::target::isa::{Dst, Instr, SrcB, tt};

/// One pixel's machine state, for a reference run of a program.
struct Pe {
    mem: Vec<bool>,
    c: bool,
    e: bool,
}

/// Runs `p` on one pixel at screen (x, y) with memory `mem`.
fn run_pixel(p: &Program, mem: Vec<bool>, x: i64, y: i64) -> Vec<bool> {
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
            _ => panic!("block moves are not expected"),
        }
    }
    pe.mem
}

/// The validator's inputs (`interp::random`, one generator for every test): corners of the
/// declared ranges first (up to a quarter of `n`), then random pixels, with `screen` at
/// pixel centers (what the QEE delivers), in the exact evaluator's per-parameter form.
fn inputs(plan: &Plan, seed: u64, n: usize) -> Vec<PixelInputs> {
    let s = &plan.surface;
    let sampler = InputSampler::new(s, plan.view);
    let mut samples = sampler.corners();
    samples.truncate(n / 4);
    samples.extend(sampler.random_many(seed, n - samples.len()));
    let offsets = &sampler.layout().varying_offsets;
    samples
        .iter()
        .map(|px| PixelInputs {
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
    let mp = compile_plan(plan.clone(), &m).expect("compiles");
    for px in inputs(&plan, 0x5eed, pixels) {
        let raw = quantize_inputs(&plan, &px);
        let want = plan.output_codes(&eval_pixel(&plan, &raw));
        let mut mem = vec![false; m.memory_bits as usize];
        for e in &mp.gbuffer.entries {
            let r = raw.leaves[e.value.index()][e.component];
            for b in 0..e.width {
                mem[(e.start + b) as usize] = (r >> b) & 1 == 1;
            }
        }
        let (x, y) = (px.screen[0].floor() as i64, px.screen[1].floor() as i64);
        let out = run_pixel(&mp.program, mem, x, y);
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

fn plan_of(surface: &crate::ir::Surface) -> Plan {
    let binding = Binding::new(surface, &[]).expect("defaults");
    let s = specialize(surface, &binding);
    analyze(&s, &View::default(), Target::default()).expect("analysis")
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
fn a_division_by_a_value_that_may_be_negative_is_refused() {
    let s = compile_text(
        "surface s(varying a: float in [0, 1], varying b: float in [-2, -0.5]) -> float {\n\
         return clamp(a / b + 1.0, 0.0, 1.0);\n}",
    );
    let plan = plan_of(&s);
    let Err(d) = compile_plan(plan, &Machine::default()) else {
        panic!("a division by a negative divisor compiled");
    };
    let text = format!("{d:?}");
    assert!(text.contains("NotOnMachine"), "{text}");
    assert!(text.contains("zero or negative"), "{text}");
}

#[test]
fn p_and_i_are_g_buffer_inputs_and_match() {
    let s = compile_text(
        "surface s(varying n: vec3 in [-1, 1]) -> float {\n\
         return clamp(dot(n, I) * 0.5 + 0.5 + P.z * 0.001, 0.0, 1.0);\n}",
    );
    let m = Machine {
        memory_bits: 512,
        ..Machine::default()
    };
    let mp = machine_matches_exact_on(plan_of(&s), 300, m);
    let builtins: Vec<&str> = mp
        .gbuffer
        .entries
        .iter()
        .filter(|e| e.builtin)
        .map(|e| e.name.as_str())
        .collect();
    assert_eq!(builtins, ["P.x", "P.y", "P.z", "I.x", "I.y", "I.z"]);
    assert!(mp.gbuffer.to_text("s").contains("P and I are loaded"));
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
    // Issue 4's goal: the LANGUAGE.md Phong in 208 bits without spilling, a G-buffer of at
    // most the paper's 100 bits, within the paper's 18,480 clocks, bit-exact.
    let plan = plan_of(&fixtures::phong());
    let mp = machine_matches_exact(plan, 200);
    assert!(mp.stats.peak_bits <= 208, "{}", mp.stats.to_text());
    assert!(mp.stats.gbuffer_bits <= 100, "{}", mp.stats.to_text());
    assert!(mp.stats.clocks <= 18_480, "{}", mp.stats.to_text());
    assert_eq!(mp.stats.spill_blocks, 0);
}

#[test]
fn phong_at_another_binding_fits_and_matches() {
    // A light off the axis needs two components of n and r, a lower exponent other formats.
    let s = fixtures::phong();
    let sets: Vec<_> = ["spec=32", "L=0,0.6,0.8"]
        .iter()
        .map(|t| crate::ir::binding::parse_set(&s, t).expect("parses"))
        .collect();
    let binding = Binding::new(&s, &sets).expect("binds");
    let plan = analyze(
        &specialize(&s, &binding),
        &View::default(),
        Target::default(),
    )
    .expect("analysis");
    let mp = machine_matches_exact(plan, 200);
    assert!(mp.stats.peak_bits <= 208, "{}", mp.stats.to_text());
    assert!(mp.stats.clocks <= 18_480, "{}", mp.stats.to_text());
}

#[test]
fn only_the_components_the_output_reads_are_computed() {
    // With L = (0, 0, 1) and E = (0, 0, −1) after specialization, Phong reads n.z and r.z.
    let plan = plan_of(&fixtures::phong());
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
    let plan = plan_of(&fixtures::phong());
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
    let reparsed = crate::target::asm::parse_program(&listing).expect("the listing assembles");
    assert_eq!(reparsed.instrs, mp.program.instrs);
}
