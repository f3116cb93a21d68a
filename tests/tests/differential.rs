//! The differential suite: random shader *source text* ([`ppsl_tests::shadergen`]) through
//! the whole pipeline — check, then `ppsl validate`'s own judge
//! ([`ppsl_runtime::validate::validate`]: the f64 interpreter, the JIT within its f32 bound,
//! the machine's simulator against the exact evaluator and within the stated bound) on a
//! few pixels per program (each varying's range corners, then random ones) on a small
//! machine array. A program passes when no stage panics, the judge passes, and a machine
//! refusal is a coded, spanned diagnostic. A failing program is shrunk and printed as
//! source.
//!
//! CI runs [`CI_PROGRAMS`] programs; `PPSL_DIFF_SEEDS=N` runs a campaign of N
//! (`PPSL_DIFF_FIRST=S` starts it at seed S).

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use std::time::Instant;

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::compile_source;
use ppsl_compiler::diag::Severity;
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::span::Span;
use ppsl_runtime::validate::{Corners, Options, validate};
use ppsl_tests::shadergen::{Program, generate};

/// Programs in the CI run.
const CI_PROGRAMS: u64 = 1000;

/// Failures shrunk per campaign (the rest are printed as generated).
const MAX_SHRUNK: usize = 40;

/// Random pixels per program, after the corners.
const RANDOM_PIXELS: usize = 24;

/// How a program fared.
#[derive(Debug, Clone, PartialEq)]
enum Outcome {
    /// Passed, the machine ran it.
    Machine,
    /// Passed on the JIT; the machine refused it with this code and wording.
    Refused(String),
    /// The generator wrote a program that does not check (a generator bug).
    Invalid(String),
    /// Failed: the class (for shrinking to the same failure) and the details.
    Failed { class: String, detail: String },
}

/// A small array: the machine program does not depend on it, and each region costs little.
fn machine() -> Machine {
    Machine {
        array_width: 8,
        array_height: 8,
        ..Machine::pixel_planes_5()
    }
}

fn panic_text(e: &(dyn std::any::Any + Send)) -> String {
    e.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| e.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}

fn failed(class: &str, detail: impl Into<String>) -> Outcome {
    Outcome::Failed {
        class: class.into(),
        detail: detail.into(),
    }
}

/// Runs one program's source through every stage.
fn run(source: &str, seed: u64) -> Outcome {
    let compiled = match catch_unwind(|| compile_source("gen.ppsl", source)) {
        Ok(c) => c,
        Err(e) => return failed("panic in check", panic_text(&*e)),
    };
    let Some(module) = compiled.module.as_ref().filter(|_| !compiled.has_errors()) else {
        let first = compiled
            .diagnostics
            .iter()
            .find(|d| d.severity == Severity::Error)
            .map(|d| format!("{}: {}", d.code.as_str(), d.message))
            .unwrap_or_default();
        return Outcome::Invalid(first);
    };
    let Some(surface) = module.surfaces.first() else {
        return Outcome::Invalid("no surface".into());
    };
    let binding = match Binding::new(surface, &[]) {
        Ok(b) => b,
        Err(e) => return Outcome::Invalid(format!("binding: {e:?}")),
    };
    let textures = ppsl_runtime::textures::table(surface, &binding, &[]);
    let options = Options {
        random: RANDOM_PIXELS,
        seed,
        corners: Corners::OneAtATime,
    };
    let m = machine();
    let report = match catch_unwind(AssertUnwindSafe(|| {
        validate(
            surface,
            &binding,
            &textures,
            &m,
            Accuracy::default(),
            options,
        )
    })) {
        Ok(r) => r,
        Err(e) => return failed("panic in validate", panic_text(&*e)),
    };
    if !report.passed {
        let class = if report.jit_violations > 0 {
            "jit over its bound"
        } else if report.exact_mismatches > 0 {
            "simulator/evaluator mismatch"
        } else {
            "bound violation"
        };
        return failed(class, report.to_text());
    }
    match &report.machine_skipped {
        None => Outcome::Machine,
        Some(skip) => {
            let errors: Vec<_> = skip
                .diagnostics
                .iter()
                .filter(|d| d.severity == Severity::Error)
                .collect();
            let Some(first) = errors.first() else {
                return failed(
                    "refusal without a diagnostic",
                    format!("machine skipped: {}", skip.reason),
                );
            };
            if let Some(d) = errors.iter().find(|d| d.primary.span == Span::default()) {
                return failed(
                    "refusal without a span",
                    format!("{}: {}", d.code.as_str(), d.message),
                );
            }
            // The code and the message's wording, without the value it names.
            let wording: String = first
                .message
                .split('`')
                .enumerate()
                .filter(|(i, _)| i % 2 == 0)
                .map(|(_, part)| part)
                .collect::<Vec<_>>()
                .join("…");
            Outcome::Refused(format!("{}: {}", first.code.as_str(), wording))
        }
    }
}

/// The smallest program that still fails in `class`.
fn shrink(program: &Program, class: &str) -> Program {
    program.shrink(
        |p| matches!(run(&p.source(), p.seed), Outcome::Failed { class: c, .. } if c == class),
    )
}

/// Runs seeds `first..first + count` on the available threads; returns the summary text and
/// the failures (shrunk sources with their details).
fn campaign(first: u64, count: u64) -> (String, Vec<String>) {
    let started = Instant::now();
    let next = Mutex::new(first);
    let outcomes: Mutex<Vec<(u64, Outcome, f64)>> = Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get().min(4));
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let seed = {
                        let mut n = next.lock().unwrap_or_else(|e| e.into_inner());
                        if *n >= first + count {
                            break;
                        }
                        *n += 1;
                        *n - 1
                    };
                    let program = generate(seed);
                    let t = Instant::now();
                    let outcome = run(&program.source(), seed);
                    let took = t.elapsed().as_secs_f64();
                    outcomes
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push((seed, outcome, took));
                }
            });
        }
    });
    let elapsed = started.elapsed().as_secs_f64();
    let mut outcomes = outcomes.into_inner().unwrap_or_else(|e| e.into_inner());
    let mut slowest: Vec<(f64, u64)> = outcomes.iter().map(|(s, _, t)| (*t, *s)).collect();
    slowest.sort_by(|a, b| b.0.total_cmp(&a.0));
    let slowest: Vec<String> = slowest
        .iter()
        .take(5)
        .map(|(t, s)| format!("seed {s} {t:.2} s"))
        .collect();
    outcomes.sort_by_key(|(s, _, _)| *s);
    let mut machine = 0usize;
    let mut refusals: BTreeMap<String, usize> = BTreeMap::new();
    let mut failures = Vec::new();
    let mut wild_refused = 0usize;
    let mut wild = 0usize;
    for (seed, outcome, _) in &outcomes {
        let program = generate(*seed);
        if program.wild {
            wild += 1;
        }
        match outcome {
            Outcome::Machine => machine += 1,
            Outcome::Refused(code) => {
                *refusals.entry(code.clone()).or_default() += 1;
                if program.wild {
                    wild_refused += 1;
                }
            }
            Outcome::Invalid(why) => failures.push(format!(
                "seed {seed}: the generator wrote a program that does not check ({why}):\n{}",
                program.source()
            )),
            Outcome::Failed { class, detail } => {
                // Shrinking reruns the program many times: the first few failures only.
                let shown = if failures.len() < MAX_SHRUNK {
                    shrink(&program, class)
                } else {
                    program
                };
                failures.push(format!(
                    "seed {seed}: {class}\n{detail}\nshrunk to:\n{}",
                    shown.source()
                ));
            }
        }
    }
    let refused: String = refusals
        .iter()
        .map(|(why, n)| format!("\n  {n:5} × {why}"))
        .collect();
    let summary = format!(
        "{} programs from seed {first} in {:.1} s on {threads} threads (before shrinking): {machine} ran on the machine ({:.1} %), {} failed; slowest {}; refused ({wild_refused} of the {wild} wild ones among them):{refused}",
        outcomes.len(),
        elapsed,
        100.0 * machine as f64 / outcomes.len().max(1) as f64,
        failures.len(),
        slowest.join(", "),
    );
    (summary, failures)
}

/// The shrunk programs of the bugs campaigns found, each fixed at its root: every one must
/// now pass on every oracle, on the machine.
const REGRESSIONS: &[(&str, &str)] = &[
    (
        // The output clamp cut `max(raw, 0)` to F + 2 bits before comparing with 1: a
        // channel of 2 or more wrapped (the simulator stored 0 where the evaluator
        // saturated at 255).
        "unclamped signed output",
        "surface gen(varying w: vec2 in [-2, 2], uniform k: float in [0, 1] = 0.75) -> vec3 {
            return vec3(w, -k);
        }",
    ),
    (
        "unclamped signed output past 2",
        "surface gen(varying q: float in [-4, 4]) -> float { return q; }",
    ),
    (
        // The JIT computed a uniform `sample` before it had made the lookup's stack slot
        // (a panic: \"a surface that samples declares the sample function\").
        "sample at uniform coordinates",
        "surface gen(varying q: float in [0, 1], uniform tex: texture) -> vec3 {
            return sample(tex, vec2(0.5)) * q;
        }",
    ),
    (
        // The lowering refused every division whose divisor is negative (E0902), a quarter
        // of all random programs; it now divides `(−x) / (−y)`.
        "negative divisor",
        "surface gen(varying q: float in [0, 1]) -> float {
            return q / (-1.0 - q * q) + 1.0;
        }",
    ),
    (
        "divisor held below zero by min",
        "surface gen(varying q: float in [-4, 4], varying b: float in [0, 2]) -> float {
            return b / min(q, -0.5) + 0.75;
        }",
    ),
    (
        // The JIT's bound took `fract(x)` as exact in f32; for a negative x it rounds
        // (`-0.046 + 1`), 3e-8 over a zero bound.
        "fract of a negative value on the JIT",
        "surface gen(varying N: vec3 length in [0.5, 1.5]) -> vec3 { return fract(N); }",
    ),
    (
        // `sqrt` of a negative constant (a folded uniform) was not clamped at 0 like a
        // signed field: the simulator stored 255 where the exact evaluator gave 0.
        "sqrt of a negative uniform",
        "surface gen(varying q: float in [-1, 1], uniform k: float in [0, 1] = 1.0) -> vec3 {
            return sqrt(vec3(-k, k / (-1.0 - k * k), q));
        }",
    ),
    (
        // The first class: 63.5 LSB over a 0.5 bound, the simulator agreeing with
        // the exact evaluator. The precision search gave `0.5` no fraction bits, because
        // the product rule's `∞ · 0` (the quotient's unbounded error times the exact 0.25)
        // was NaN, which `f64::max` dropped: the output's error came out 0.
        "reciprocal of a max",
        "surface gen(varying q: float in [0, 1]) -> float { return 1.0 / max(q, 0.5) * 0.25; }",
    ),
];

#[test]
fn shrunk_bugs_stay_fixed() {
    for (what, source) in REGRESSIONS {
        for seed in 0..4 {
            let outcome = run(source, seed);
            assert_eq!(outcome, Outcome::Machine, "{what} (seed {seed}):\n{source}");
        }
    }
}

/// `PPSL_DIFF_SHOW=S` prints program S, its outcome and how long it took.
#[test]
fn show_one_program() {
    let Some(seed) = std::env::var("PPSL_DIFF_SHOW")
        .ok()
        .and_then(|s| s.parse().ok())
    else {
        return;
    };
    let program = generate(seed);
    let t = Instant::now();
    let outcome = run(&program.source(), seed);
    eprintln!(
        "{}\n{outcome:?} in {:.2} s",
        program.source(),
        t.elapsed().as_secs_f64()
    );
}

#[test]
fn random_programs_agree_on_every_oracle() {
    std::panic::set_hook(Box::new(|_| {}));
    let count = std::env::var("PPSL_DIFF_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(CI_PROGRAMS);
    let first = std::env::var("PPSL_DIFF_FIRST")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let (summary, failures) = campaign(first, count);
    let _ = std::panic::take_hook();
    eprintln!("{summary}");
    assert!(
        failures.is_empty(),
        "{summary}\n\n{}",
        failures.join("\n\n")
    );
}
