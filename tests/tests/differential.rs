//! The differential suite: random shader *source text* ([`ppsl_runtime::fuzz`], the
//! generator `ppsl fuzz` runs too) through the whole pipeline — check, then `ppsl
//! validate`'s own judge ([`ppsl_runtime::validate::validate`]: the f64 interpreter, the JIT
//! within its f32 bound, the machine's simulator against the exact evaluator and within the
//! stated bound) on a few pixels per surface (each varying's range corners, then random
//! ones) on a small machine array; every eighth program on a small memory (64, 96 or 128
//! bits). A program passes when no stage panics, the judge passes, and a machine refusal is
//! a coded, spanned diagnostic. A failing program is shrunk and printed as source.
//!
//! CI runs [`CI_PROGRAMS`] programs; `PPSL_DIFF_SEEDS=N` runs a campaign of N
//! (`PPSL_DIFF_FIRST=S` starts it at seed S). Another [`CI_OVERLAPPED_PROGRAMS`] run on a
//! 96-bit machine whose transfers overlap ALU work (`PPSL_DIFF_OVERLAPPED_SEEDS=N`).

use std::time::Instant;

use ppsl_runtime::fuzz::{Config, Outcome, Summary, campaign, generate, run, run_files};

/// Programs in the CI run.
const CI_PROGRAMS: u64 = 1000;

fn env(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|s| s.parse().ok())
}

/// Runs a one-file program on the suite's machine with `memory_bits` of memory.
fn run_source(source: &str, seed: u64, memory_bits: u32) -> Outcome {
    let config = Config::default();
    let mut machine = config.machine.clone();
    machine.memory_bits = memory_bits;
    run_files(&[("gen.ppsl", source.to_string())], seed, &machine, &config)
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

/// Shrunk programs that failed although the machine refuses them (or ran them), each fixed at
/// its root: every one must now pass, the machine running it or refusing it with a code.
const PASSING_REGRESSIONS: &[(&str, &str)] = &[
    (
        // The JIT's `max` gives +0 for `max(-0, +0)`, `f64::max` either zero: `N / ±0` was
        // −∞ in one and +∞ in the other (8 LSB over a ~0 bound). The interpreter's min and
        // max are now the JIT's.
        "the sign of a clamped zero divided by",
        "surface gen(varying N: vec3 in [-1.0, -0.75], uniform k: float in [0, 1] = 0.0, uniform s: float = 0.0) -> float {
            var v6 = (N.xy / clamp((k - 1.0) * s, 0.0, 1.0));
            return v6.y;
        }",
    ),
    (
        // The JIT's bound: `N.zyx`'s exact 0 error times the unbounded error of
        // `screen * 0.001 / k` (k = 0) was `0 · ∞ = NaN`, which the clamp's `max` dropped: a
        // bound of ~1e-30 against an f32 rounding of 3e-8. A NaN error is now unbounded.
        "zero times an unbounded error",
        "surface gen(varying N: vec3 in [-1.0, -0.75], uniform k: float in [0.0, 0.25] = 0.0) -> vec3 {
            return clamp(N * min(N.zyx, vec3(screen * 0.001 / k, 0.5)), 0.5, 4.0);
        }",
    ),
    (
        // `fract(length(I))` is exactly 0 in reals but 0 or nearly 1 in f64: the range of
        // `fract` at an integer was a point, so the range folds dropped the clamp after it.
        "fract at an integer",
        "surface gen2(varying q: float in [0.0, 0.25]) -> vec3 {
            return clamp(reflect(fract(vec3(length(I))), I - 0.5), -4.0, 4.0);
        }",
    ),
    (
        // The derivative range: 10 LSB over the bound where a range corner moved a pixel's
        // depth (so its q) without rescaling the derivatives drawn for the old one.
        "a perspective derivative at the smallest q",
        "surface gen(varying uv: vec2 in [0.0, 0.25] perspective) -> float {
            return fwidth(uv.y);
        }",
    ),
];

#[test]
fn shrunk_bugs_of_refused_or_folded_programs_stay_fixed() {
    for (what, source) in PASSING_REGRESSIONS {
        for seed in 0..8 {
            let outcome = run_source(source, seed, 208);
            assert!(
                matches!(outcome, Outcome::Machine | Outcome::Refused(_)),
                "{what} (seed {seed}): {outcome:?}\n{source}"
            );
        }
    }
}

/// Shrunk programs that failed on a small memory (bits), each fixed at its root.
const SMALL_MEMORY_REGRESSIONS: &[(&str, &str, u32)] = &[(
    // A spill of a division's quotient, live across the spill point before its low bits
    // are written (restoring division writes from the top bit down), copied the unwritten
    // bits too: the allocation check refused the program as an internal error (seeds 359,
    // 383, 551, 599, 791, 975 of the first thousand, all on 96 or 128 bits).
    "spilled quotient before its low bits are written",
    "surface gen(varying q: float in [-1.0625, -0.875], varying N: vec3 in [0.75, 1.0]) -> float {
        let t10 = -screen;
        let t14 = (depth);
        if 0.5 >= -0.5 && max((t14 / max(depth, 1.0)), depth) > 0.0 {
            return t10.y;
        }
        return (N.x / q);
    }",
    96,
)];

#[test]
fn shrunk_small_memory_bugs_stay_fixed() {
    for (what, source, bits) in SMALL_MEMORY_REGRESSIONS {
        for seed in 0..4 {
            let outcome = run_source(source, seed, *bits);
            assert_eq!(
                outcome,
                Outcome::Machine,
                "{what} (seed {seed}, {bits} bits):\n{source}"
            );
        }
    }
}

#[test]
fn shrunk_bugs_stay_fixed() {
    for (what, source) in REGRESSIONS {
        for seed in 0..4 {
            let outcome = run_source(source, seed, 208);
            assert_eq!(outcome, Outcome::Machine, "{what} (seed {seed}):\n{source}");
        }
    }
}

/// `PPSL_DIFF_SHOW=S` prints program S, its outcome and how long it took.
#[test]
fn show_one_program() {
    let Some(seed) = env("PPSL_DIFF_SHOW") else {
        return;
    };
    let program = generate(seed);
    let t = Instant::now();
    let outcome = run(&program, &Config::default());
    eprintln!(
        "{}\n{outcome:?} in {:.2} s",
        program.listing(),
        t.elapsed().as_secs_f64()
    );
}

/// A campaign of `count` programs from seed `first` on `config` (panics silenced: each is
/// caught and reported as a failure), asserted to have no failure and to have run them all.
fn campaign_without_failures(first: u64, count: u64, config: &Config) -> Summary {
    std::panic::set_hook(Box::new(|_| {}));
    let summary = campaign(first, count, config, &|_| {});
    let _ = std::panic::take_hook();
    eprintln!("{}", summary.to_text());
    let failures: Vec<String> = summary.failures.iter().map(|f| f.to_text()).collect();
    assert!(
        failures.is_empty(),
        "{}\n\n{}",
        summary.to_text(),
        failures.join("\n\n")
    );
    assert_eq!(summary.programs as u64, count);
    summary
}

#[test]
fn random_programs_agree_on_every_oracle() {
    let count = env("PPSL_DIFF_SEEDS").unwrap_or(CI_PROGRAMS);
    let first = env("PPSL_DIFF_FIRST").unwrap_or(0);
    let summary = campaign_without_failures(first, count, &Config::default());
    if count >= 200 {
        // The generator's ranges keep most programs machine-compilable, while the wild ones
        // and the small memories reach the refusal paths.
        assert!(summary.machine_percent() > 75.0, "{}", summary.to_text());
        assert!(summary.refused() > 0 && summary.small_memory > 0);
    }
}

/// Programs of the overlapped-transfers campaign in CI.
const CI_OVERLAPPED_PROGRAMS: u64 = 200;

/// The same judge on a machine whose backing-store transfers overlap ALU work
/// (`overlap_transfers`), where the backend reorders each program's transfers: on 96 bits
/// of memory, so that programs spill and their reloads and stores are moved. A reordering
/// that let an instruction read a block before its reload placed it, or a store pass a write
/// of what it copies, gives the simulator a value the exact evaluator does not have.
#[test]
fn random_programs_agree_on_the_overlapped_machine() {
    let mut config = Config::default();
    config.machine.overlap_transfers = true;
    config.machine.memory_bits = 96;
    let count = env("PPSL_DIFF_OVERLAPPED_SEEDS").unwrap_or(CI_OVERLAPPED_PROGRAMS);
    let summary = campaign_without_failures(1 << 20, count, &config);
    assert!(summary.machine_percent() > 50.0, "{}", summary.to_text());
}
