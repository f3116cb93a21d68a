//! Shading passes on the real bit-plane simulator (`ppsl_runtime::machine::Simulator`):
//! for every library shader that compiles on the machine, one whole 128×128 region of random
//! inputs within the declared ranges (the range corners first) runs through the compiled
//! program, and
//!
//! * the stored codes equal the exact fixed-point evaluator's at every pixel (a mismatch is a
//!   lowering bug), and
//! * at every pixel that is neither marginal nor out of domain, `|q − 255·clamp(v, 0, 1)|` is
//!   within the compiler's stated bound, `v` the f64 interpreter's value (marginal pixels are
//!   re-evaluated with the machine's comparison outcomes and must meet it too).
//!
//! The observed maximum error next to the stated bound, and the bound over it, are
//! snapshotted, so slack is visible.
//! The bit-level allocation checker runs inside every compile. The judging is
//! `ppsl_runtime::validate::machine::MachineJudge`, the one `ppsl validate` uses.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use ppsl_compiler::analysis::{Accuracy, Plan, RawInputs, RealInputs, quantize_inputs};
use ppsl_compiler::arch::Machine;
use ppsl_compiler::back::pxpl::{MachineProgram, compile_machine, compile_machine_textured};
use ppsl_compiler::diag::Code;
use ppsl_compiler::interp::InputSampler;
use ppsl_compiler::ir::binding::{Binding, parse_set};
use ppsl_compiler::ir::{ParamKind, ParamRange, Surface, View};
use ppsl_runtime::machine::Simulator;
use ppsl_runtime::machine::pass::shade_region;
use ppsl_runtime::validate::machine::MachineJudge;

fn shaders_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders")
}

fn xorshift(s: &mut u64) -> f64 {
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    (*s >> 11) as f64 / (1u64 << 53) as f64
}

/// A value of one varying: uniform in its box (`in [lo, hi]`), on the sphere (`unit`), or a
/// direction times a length (`length in [a, b]`); `corner` picks the box's low/high corner.
fn varying_value(
    range: Option<ParamRange>,
    k: usize,
    corner: Option<bool>,
    s: &mut u64,
) -> Vec<f64> {
    let direction = |s: &mut u64| loop {
        let v: Vec<f64> = (0..k).map(|_| 2.0 * xorshift(s) - 1.0).collect();
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n > 0.1 && n <= 1.0 {
            return v.iter().map(|x| x / n).collect::<Vec<_>>();
        }
    };
    match range {
        Some(ParamRange::Interval { lo, hi }) => (0..k)
            .map(|_| match corner {
                Some(false) => lo,
                Some(true) => hi,
                None => lo + (hi - lo) * xorshift(s),
            })
            .collect(),
        Some(ParamRange::Unit) => direction(s),
        Some(ParamRange::Length { lo, hi }) => {
            let len = lo + (hi - lo) * xorshift(s);
            direction(s).iter().map(|x| x * len).collect()
        }
        None => (0..k).map(|_| xorshift(s)).collect(),
    }
}

/// One pixel's inputs for the exact evaluator (by parameter) and the interpreter (flat).
fn pixel_inputs(plan: &Plan, p: usize, origin: (i64, i64), s: &mut u64) -> RealInputs {
    let corner = match p {
        0 => Some(false),
        1 => Some(true),
        _ => None,
    };
    let params = plan
        .surface
        .params
        .iter()
        .map(|q| {
            if q.kind == ParamKind::Varying {
                varying_value(q.range, q.ty.components(), corner, s)
            } else {
                Vec::new()
            }
        })
        .collect();
    let (x, y) = ((p % 128) as i64 + origin.0, (p / 128) as i64 + origin.1);
    RealInputs {
        params,
        screen: [x as f64 + 0.5, y as f64 + 0.5],
        depth: xorshift(s),
        samples: Vec::new(),
    }
}

/// What one region showed.
struct Tally {
    max_error: Vec<f64>,
    marginal: usize,
    out_of_domain: usize,
}

/// One region's inputs for `mp`, compiled from `source`. A surface with `perspective`
/// varyings is sampled before expansion (`ppsl validate`'s [`InputSampler`], corners first)
/// and mapped through it: its numerators, denominator and derivative numerators drawn each in
/// its own box would mostly put `uv = num/q` past its declared range (clamped to exactly 1,
/// on every `fract` of it: gardner had 9361 marginal pixels that way) and zero its slopes.
fn region_inputs(
    source: &Surface,
    mp: &MachineProgram,
    machine: &Machine,
    origin: (i64, i64),
    seed: u64,
) -> Vec<RealInputs> {
    let plan = &mp.plan;
    let n = machine.pixels();
    if mp.perspective.is_identity() {
        let mut state = seed | 1;
        return (0..n)
            .map(|p| pixel_inputs(plan, p, origin, &mut state))
            .collect();
    }
    let sampler = InputSampler::new(source, View::default());
    let mut samples = sampler.corners();
    samples.truncate(n);
    samples.extend(sampler.random_many(seed, n - samples.len()));
    samples
        .iter()
        .enumerate()
        .map(|(p, s)| {
            let (x, y) = ((p % 128) as i64 + origin.0, (p / 128) as i64 + origin.1);
            RealInputs {
                params: mp.perspective.params_of(&plan.surface, s),
                screen: [x as f64 + 0.5, y as f64 + 0.5],
                depth: s.depth,
                samples: Vec::new(),
            }
        })
        .collect()
}

/// Runs `mp` (compiled from `source`) on one region of random inputs and checks both
/// properties.
fn check_region(
    name: &str,
    source: &Surface,
    mp: &MachineProgram,
    machine: &Machine,
    seed: u64,
) -> Tally {
    let plan = &mp.plan;
    let origin = (384, 256);
    let pixels = region_inputs(source, mp, machine, origin, seed);
    let raws: Vec<RawInputs> = pixels.iter().map(|px| quantize_inputs(plan, px)).collect();
    let mut sim = Simulator::new(machine);
    sim.set_origin(origin.0, origin.1);
    let (codes, clocks) = shade_region(&mut sim, mp, &raws).expect("the pass runs");
    assert_eq!(clocks, mp.stats.clocks, "{name}: the simulator's clocks");
    let judge = MachineJudge::new(mp).expect("the specialized surface binds");
    let mut tally = Tally {
        max_error: vec![0.0; mp.outputs.len()],
        marginal: 0,
        out_of_domain: 0,
    };
    for (p, (px, raw)) in pixels.iter().zip(&raws).enumerate() {
        let v = judge.judge(px, raw, &codes, p);
        assert!(
            v.exact,
            "{name}: simulator vs exact evaluator at pixel {p}: {px:?}"
        );
        if v.out_of_domain {
            tally.out_of_domain += 1;
            continue;
        }
        if v.marginal {
            tally.marginal += 1;
        }
        for (c, &e) in v.error_lsb.iter().enumerate() {
            assert!(
                e <= plan.output.lsb[c] + 1e-9,
                "{name}: error {e} LSB above the bound {} at pixel {p}: {px:?}",
                plan.output.lsb[c]
            );
            tally.max_error[c] = tally.max_error[c].max(e);
        }
    }
    tally
}

fn compile(surface: &Surface, sets: &[&str]) -> Result<MachineProgram, Code> {
    compile_on(surface, sets, &Machine::default())
}

fn compile_on(surface: &Surface, sets: &[&str], machine: &Machine) -> Result<MachineProgram, Code> {
    let overrides: Vec<_> = sets
        .iter()
        .map(|t| parse_set(surface, t).expect("the setting parses"))
        .collect();
    let binding = Binding::new(surface, &overrides).expect("binds");
    // Texture parameters get the CLI's default test texture (64×64).
    let table = ppsl_runtime::textures::table(surface, &binding, &[]);
    compile_machine_textured(
        surface,
        &binding,
        &table,
        machine,
        &View::default(),
        Accuracy::default(),
    )
    .map_err(|d| d.iter().next().map_or(Code::NotOnMachine, |d| d.code))
}

#[test]
fn every_machine_shader_matches_the_exact_evaluator_and_meets_its_bound() {
    let machine = Machine::default();
    let mut files: Vec<PathBuf> = std::fs::read_dir(shaders_dir())
        .expect("shaders/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ppsl"))
        .collect();
    files.sort();
    let mut report = String::new();
    let mut ran = Vec::new();
    for file in &files {
        let c = ppsl_compiler::compile_path(file);
        assert!(!c.has_errors(), "{}: {:?}", file.display(), c.diagnostics);
        let Some(module) = c.module.as_ref() else {
            continue;
        };
        for surface in &module.surfaces {
            let bindings: &[&[&str]] = match surface.name.as_str() {
                "phong" => &[&[], &["spec=32", "L=0,0.6,0.8"]],
                "checker" => &[&[], &["fog_start=0.5", "L=0,0.6,0.8"]],
                "brushed" => &[&[], &["rough=0.9", "L=0.6,0,0.8"]],
                "toon" => &[&[], &["bands=5", "outline=false"]],
                "gardner" => &[&[], &["base_freq=16", "contrast=1"]],
                "textured" => &[&[], &["amb=0", "L=0,0,1"]],
                "phong_true_eye" => &[&[], &["spec=128", "amb=0.3"]],
                "positional" => &[&[], &["light_pos=0,5,2", "spec=16"]],
                "spot" => &[&[], &["conc=32", "spec=16"]],
                "lights" => &[&[], &["true_eye=true", "spec=8"]],
                "landscape" => &[&[], &["builtin_cos=true", "base_freq=12"]],
                "bump" => &[&[], &["bumps=32", "density=1"]],
                _ => &[&[]],
            };
            for sets in bindings {
                let label = format!("{} {}", surface.name, sets.join(" "));
                match compile(surface, sets) {
                    Ok(mp) => {
                        let t = check_region(&label, surface, &mp, &machine, 0x5eed_0004);
                        let _ = writeln!(
                            report,
                            "{:<28} bound {} LSB, observed max {} LSB, bound/observed {}, marginal {}, out of domain {}",
                            label.trim(),
                            fmt_list(&mp.plan.output.lsb),
                            fmt_list(&t.max_error),
                            ratios(&mp.plan.output.lsb, &t.max_error),
                            t.marginal,
                            t.out_of_domain
                        );
                        ran.push(surface.name.clone());
                    }
                    Err(code) => {
                        let _ = writeln!(
                            report,
                            "{:<28} not on the machine ({})",
                            label.trim(),
                            code.as_str()
                        );
                    }
                }
            }
        }
    }
    // Phong, toon and checker fit in 208 bits; the others run by spilling to the backing
    // store. `textured` runs at the default 64×64 test texture.
    for name in [
        "textured",
        "phong",
        "toon",
        "checker",
        "phong_true_eye",
        "positional",
        "spot",
        "brushed",
        "gardner",
    ] {
        assert!(
            ran.iter().any(|n| n == name),
            "{name} did not run:\n{report}"
        );
    }
    insta::assert_snapshot!(report);
}

/// Each stated bound over the largest error observed (`-` where no pixel erred).
fn ratios(bounds: &[f64], observed: &[f64]) -> String {
    bounds
        .iter()
        .zip(observed)
        .map(|(&b, &o)| {
            ppsl_runtime::validate::bound_over_observed(b, o)
                .map_or("-".to_string(), |r| format!("{r:.2}"))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn fmt_list(xs: &[f64]) -> String {
    xs.iter()
        .map(|x| format!("{x:.3}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Gardner's texture (perspective `uv`: numerators, a shared denominator and derivative
/// numerators in the G-buffer, one divide in the shading pass) through `ppsl validate`'s own
/// path (samples drawn for the source surface, mapped through the perspective expansion), on
/// the 208-bit machine (where it spills to the backing store) and on one with room for it all:
/// both match the exact evaluator at every pixel and meet the stated bound. The figures are
/// snapshotted.
/// With `overlap_transfers` the spilling shaders run faster, the simulator counts what the
/// compiler counts, and the program still matches the exact evaluator within its bound. The
/// program compiled for the overlapped machine is at most the default one with its transfers
/// placed for overlap (it chooses among the same plans by overlapped clocks).
#[test]
fn overlapped_transfers_are_counted_alike_and_keep_the_programs_exact() {
    let machine = Machine {
        overlap_transfers: true,
        ..Machine::default()
    };
    let mut text = String::new();
    for name in ["spot", "gardner", "lights"] {
        let c = ppsl_compiler::compile_path(shaders_dir().join(format!("{name}.ppsl")));
        let surface = &c.module.as_ref().expect("compiles").surfaces[0];
        let serial = compile(surface, &[]).expect("compiles");
        let mp = compile_on(surface, &[], &machine).expect("compiles overlapped");
        assert!(mp.stats.spill_blocks > 0, "{name} spills");
        assert!(
            mp.stats.clocks < mp.stats.clocks_serial,
            "{}",
            mp.stats.to_text()
        );
        assert_eq!(mp.stats.clocks, mp.stats.clocks_overlapped);
        assert_eq!(serial.stats.clocks, serial.stats.clocks_serial);
        assert!(mp.stats.clocks <= serial.stats.clocks_overlapped);
        // The profile counts what the code waits for: its lines sum to at most the whole.
        let lines: u64 = mp.profile.iter().map(|p| p.clocks).sum();
        assert!(lines <= mp.stats.clocks);
        check_region(name, surface, &mp, &machine, 0x5eed_0515);
        let _ = writeln!(
            text,
            "{name}: serial {} clocks, overlapped {} clocks ({} spill blocks)",
            serial.stats.clocks, mp.stats.clocks, mp.stats.spill_blocks
        );
    }
    insta::assert_snapshot!(text);
}

#[test]
fn gardner_through_validate_meets_its_bound_spilled_and_unspilled() {
    let c = ppsl_compiler::compile_path(shaders_dir().join("gardner.ppsl"));
    let surface = &c.module.as_ref().expect("compiles").surfaces[0];
    let binding = Binding::new(surface, &[]).expect("binds");
    let mut text = String::new();
    for memory_bits in [208, 400] {
        let machine = Machine {
            memory_bits,
            ..Machine::default()
        };
        let options = ppsl_runtime::validate::Options {
            random: 2000,
            seed: 4,
            ..Default::default()
        };
        let report = ppsl_runtime::validate::validate(
            surface,
            &binding,
            &Default::default(),
            &machine,
            Accuracy::default(),
            options,
        );
        assert!(report.machine_skipped.is_none(), "{}", report.to_text());
        assert_eq!(report.exact_mismatches, 0);
        assert!(report.passed, "{}", report.to_text());
        let _ = writeln!(
            text,
            "gardner on {} bits: {} clocks per region",
            machine.memory_bits,
            report.clocks.unwrap_or(0)
        );
        for o in &report.outputs {
            let _ = writeln!(
                text,
                "{}: bound {:.3} LSB, observed max {:.3} LSB, marginal {}, out of domain {}",
                o.name, o.bound_lsb, o.max_error_lsb, o.marginal, o.out_of_domain
            );
        }
    }
    insta::assert_snapshot!(text);
}

#[test]
fn brushed_on_a_320_bit_machine_matches_and_meets_its_bound() {
    // brushed needs 258 bits at its peak (the sin/cos polynomials at 24 fraction bits, which
    // the division by max(length(t0), 0.1) asks for): on 208 bits it is refused (E0900),
    // so its lowering (inversesqrt, sin, cos, pow of a square root) is checked on a machine
    // with more memory, one whole region, bit for bit.
    let machine = Machine {
        memory_bits: 320,
        ..Machine::default()
    };
    let c = ppsl_compiler::compile_path(shaders_dir().join("brushed.ppsl"));
    let surface = &c.module.as_ref().expect("a module").surfaces[0];
    let binding = Binding::new(surface, &[]).expect("binds");
    let mp = compile_machine(
        surface,
        &binding,
        &machine,
        &View::default(),
        Accuracy::default(),
    )
    .expect("brushed compiles on 320 bits");
    assert!(mp.stats.peak_bits > 208, "{}", mp.stats.to_text());
    let t = check_region("brushed", surface, &mp, &machine, 0x5eed_0320);
    assert!(t.max_error.iter().all(|&e| e > 0.2), "{:?}", t.max_error);
}
