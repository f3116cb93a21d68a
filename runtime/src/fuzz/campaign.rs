//! The differential campaign: one random program through every oracle with a verdict
//! ([`run`]: check, then for each surface `ppsl validate`'s own judge — the f64
//! interpreter, the JIT within its f32 bound, the machine's simulator against the exact
//! evaluator and within the stated bound — on each varying's range corners and a few random
//! pixels), and many programs on the available threads ([`campaign`]), the failures shrunk.
//!
//! A program passes when no stage panics, the judge passes, and a machine refusal is a
//! coded diagnostic with a span (and not an internal error: the backend's own bit-level
//! check failing is a compiler bug). Every eighth program also runs on a machine of small
//! memory (64, 96 or 128 bits, [`Config::small_memories`]), so that spilling and the
//! out-of-memory refusal run on random programs too.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::diag::Severity;
use ppsl_compiler::driver::{Compiler, MemoryLoader};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::span::Span;

use super::generator::{Program, ROOT_FILE, generate};
use super::shrink;
use crate::validate::{Corners, Options, validate};

/// The memories small-memory runs cycle through, in bits.
pub const SMALL_MEMORIES: [u32; 3] = [64, 96, 128];

/// How a campaign runs its programs.
#[derive(Debug, Clone)]
pub struct Config {
    /// The machine every program runs on (its array hardly matters: the program does not
    /// depend on it, and a small one makes each region cheap).
    pub machine: Machine,
    /// The output precision the machine programs are compiled for.
    pub accuracy: Accuracy,
    /// Random pixels per surface, after the range corners.
    pub random_pixels: usize,
    /// Whether every eighth program runs with a memory of [`SMALL_MEMORIES`] bits instead.
    pub small_memories: bool,
    /// Worker threads.
    pub threads: usize,
    /// Failures shrunk per campaign (the rest are reported as generated).
    pub max_shrunk: usize,
    /// Runs one shrink may spend.
    pub shrink_budget: usize,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            machine: Machine {
                array_width: 8,
                array_height: 8,
                ..Machine::pixel_planes_5()
            },
            accuracy: Accuracy::default(),
            random_pixels: 24,
            small_memories: true,
            threads: std::thread::available_parallelism().map_or(2, |n| n.get().min(8)),
            max_shrunk: 40,
            shrink_budget: shrink::DEFAULT_BUDGET,
        }
    }
}

impl Config {
    /// The machine program `seed` runs on.
    pub fn machine_for(&self, seed: u64) -> Machine {
        let mut m = self.machine.clone();
        if self.small_memories && seed % 8 == 7 {
            m.memory_bits = SMALL_MEMORIES[(seed / 8 % 3) as usize];
        }
        m
    }
}

/// How a program fared.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Passed; the machine ran every surface.
    Machine,
    /// Passed on the JIT; the machine refused a surface with this code and wording.
    Refused(String),
    /// The generator wrote a program that does not check (a generator bug).
    Invalid(String),
    /// Failed: the class (for shrinking to the same failure) and the details.
    Failed {
        /// What kind of failure: a panic, a bound violation, a mismatch, ….
        class: String,
        /// The judge's report or the panic's message.
        detail: String,
    },
}

impl Outcome {
    /// The failure class, for a failed program (an invalid one is the generator's failure).
    pub fn failure_class(&self) -> Option<&str> {
        match self {
            Outcome::Failed { class, .. } => Some(class),
            Outcome::Invalid(_) => Some("invalid program"),
            _ => None,
        }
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

/// Runs a generated program on the machine its seed chooses.
pub fn run(program: &Program, config: &Config) -> Outcome {
    run_files(
        &program.files(),
        program.seed,
        &config.machine_for(program.seed),
        config,
    )
}

/// Runs the program in `files` (name, text; the root first, the others importable by
/// name) on `machine`, its random pixels drawn from `seed`.
pub fn run_files(
    files: &[(&str, String)],
    seed: u64,
    machine: &Machine,
    config: &Config,
) -> Outcome {
    let mut loader = MemoryLoader::new();
    for (name, text) in files {
        loader.insert(name, text.as_bytes());
    }
    let root = files.first().map_or(ROOT_FILE, |f| f.0);
    let compiled = match catch_unwind(AssertUnwindSafe(|| {
        Compiler::new(loader).compile_path(Path::new(root))
    })) {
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
    if module.surfaces.is_empty() {
        return Outcome::Invalid("no surface".into());
    }
    let mut overall = Outcome::Machine;
    for surface in &module.surfaces {
        let outcome = run_surface(surface, seed, machine, config);
        match outcome {
            Outcome::Machine => {}
            Outcome::Refused(_) if overall == Outcome::Machine => overall = outcome,
            Outcome::Refused(_) => {}
            failure => return failure,
        }
    }
    overall
}

/// One checked surface through the judge.
fn run_surface(
    surface: &ppsl_compiler::ir::Surface,
    seed: u64,
    machine: &Machine,
    config: &Config,
) -> Outcome {
    let binding = match Binding::new(surface, &[]) {
        Ok(b) => b,
        Err(e) => return Outcome::Invalid(format!("binding: {e:?}")),
    };
    let textures = crate::textures::table(surface, &binding, &[]);
    let options = Options {
        random: config.random_pixels,
        seed,
        corners: Corners::OneAtATime,
    };
    let report = match catch_unwind(AssertUnwindSafe(|| {
        validate(
            surface,
            &binding,
            &textures,
            machine,
            config.accuracy,
            options,
        )
    })) {
        Ok(r) => r,
        Err(e) => return failed("panic in validate", panic_text(&*e)),
    };
    let folds = catch_unwind(AssertUnwindSafe(|| {
        folds_keep_the_meaning(surface, &binding, &textures, machine, config, options)
    }));
    let folds = match folds {
        Ok(f) => f,
        Err(e) => return failed("panic in the range folds", panic_text(&*e)),
    };
    if let Some(detail) = folds {
        return failed(
            "range fold changed the result",
            format!("surface `{}`: {detail}", surface.name),
        );
    }
    if !report.passed {
        let class = if report.jit_violations > 0 {
            "jit over its bound"
        } else if report.exact_mismatches > 0 {
            "simulator/evaluator mismatch"
        } else {
            "bound violation"
        };
        return failed(
            class,
            format!("surface `{}`: {}", surface.name, report.to_text()),
        );
    }
    let Some(skip) = &report.machine_skipped else {
        return Outcome::Machine;
    };
    let errors: Vec<_> = skip
        .diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Error)
        .collect();
    let Some(first) = errors.first() else {
        return failed(
            "refusal without a diagnostic",
            format!(
                "surface `{}`: machine skipped: {}",
                surface.name, skip.reason
            ),
        );
    };
    // The backend's own check failing is a compiler bug, not a refusal of the program.
    if let Some(d) = errors
        .iter()
        .find(|d| d.message.starts_with("internal error"))
    {
        return failed(
            "internal error",
            format!(
                "surface `{}`: {}: {}",
                surface.name,
                d.code.as_str(),
                d.message
            ),
        );
    }
    if let Some(d) = errors.iter().find(|d| d.primary.span == Span::default()) {
        return failed(
            "refusal without a span",
            format!("{}: {}", d.code.as_str(), d.message),
        );
    }
    Outcome::Refused(format!(
        "{}: {}",
        first.code.as_str(),
        wording(&first.message)
    ))
}

/// The oracle for the machine backend's folds before analysis (`back::pxpl::decided`):
/// the f64 interpreter of the surface, specialized and folded by its ranges, must give the
/// original's outputs on the validation pixels (up to the interpreter's own roundings) where
/// every value of the original is finite. `None` when it does; else the first pixel that differs.
/// (The machine judge interprets the rewritten surface, so it could not see a wrong fold.)
fn folds_keep_the_meaning(
    surface: &ppsl_compiler::ir::Surface,
    binding: &Binding,
    textures: &ppsl_compiler::interp::TextureTable,
    machine: &Machine,
    config: &Config,
    options: Options,
) -> Option<String> {
    use ppsl_compiler::back::pxpl::decided;
    use ppsl_compiler::interp::Interpreter;
    use ppsl_compiler::ir::{Builtin, Expr, View};
    let view = View::default();
    let specialized = ppsl_compiler::ir::specialize::specialize(surface, binding);
    let folded = decided::fold(&specialized, &view, &config.accuracy.domain);
    let folded_binding = Binding::new(&folded, &[]).ok()?;
    let (original, rewritten) = (Interpreter::new(surface), Interpreter::new(&folded));
    for px in crate::validate::samples(surface, view, machine, options) {
        let trace = original.trace(binding, &px.inputs(view), textures);
        // A value that is not finite (`inversesqrt` of a negative, a division by zero) lies
        // outside every range: the folds, like every width, assume in-domain pixels.
        let limits = &config.accuracy.domain;
        let in_domain = surface.values.iter().all(|(h, v)| {
            let finite = trace.value(h).iter().all(|x| x.is_finite());
            // `normalize` and `inversesqrt` below their accuracy limits (`normalize(0)` is
            // 0, not unit): the judge's out of domain.
            let operand = |fun| match &v.expr {
                Expr::Call { fun: f, args } if *f == fun => Some(trace.value(args[0])),
                _ => None,
            };
            let short = operand(Builtin::Normalize).is_some_and(|x| {
                x.iter().map(|c| c * c).sum::<f64>().sqrt() < limits.normalize_min_length
            });
            let small = operand(Builtin::InverseSqrt)
                .is_some_and(|x| x.iter().any(|&c| c < limits.inversesqrt_min));
            finite && !short && !small
        });
        if !in_domain {
            continue;
        }
        let a = trace.output().to_vec();
        let b = rewritten.eval(&folded_binding, &px.inputs(view), textures);
        let differs = a
            .iter()
            .zip(&b)
            .any(|(x, y)| x.is_finite() && (x - y).abs() > 1e-9 * (1.0 + x.abs()));
        if differs {
            return Some(format!(
                "at {:?}: the original gives {a:?}, folded by its ranges {b:?}",
                px.varyings
            ));
        }
    }
    None
}

/// A message's wording without the values it names (the parts in backquotes, the numbers),
/// so that refusals of one kind count together.
fn wording(message: &str) -> String {
    let text = message
        .split('`')
        .enumerate()
        .filter(|(i, _)| i % 2 == 0)
        .map(|(_, part)| part)
        .collect::<Vec<_>>()
        .join("…");
    let mut out = String::new();
    let mut in_number = false;
    for c in text.chars() {
        let numeric = c.is_ascii_digit() || (in_number && (c == '.' || c == 'e'));
        if numeric && !in_number {
            out.push('N');
        } else if !numeric {
            out.push(c);
        }
        in_number = numeric;
    }
    out.replace("-N", "N")
}

/// A failed program: its seed, the failure, and the program shrunk to a small one.
#[derive(Debug, Clone)]
pub struct Failure {
    /// The seed of the program.
    pub seed: u64,
    /// The failure class ([`Outcome::failure_class`]).
    pub class: String,
    /// The judge's report or the panic's message, for the program as generated.
    pub detail: String,
    /// The program, shrunk when [`Failure::shrunk`].
    pub program: Program,
    /// Whether `program` was shrunk (only the first [`Config::max_shrunk`] are).
    pub shrunk: bool,
}

impl Failure {
    /// The failure as text: the class, the details and the (shrunk) program's source.
    pub fn to_text(&self) -> String {
        let how = if self.shrunk {
            "shrunk to"
        } else {
            "as generated"
        };
        format!(
            "seed {}: {}\n{}\n{how}:\n{}",
            self.seed,
            self.class,
            self.detail.trim_end(),
            self.program.listing()
        )
    }
}

/// What a campaign found.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// The first seed.
    pub first: u64,
    /// Programs run.
    pub programs: usize,
    /// Programs the machine ran every surface of.
    pub machine: usize,
    /// Programs a machine refusal left on the JIT, by code and wording.
    pub refusals: BTreeMap<String, usize>,
    /// Programs generated to exercise refusals, and how many of them were refused.
    pub wild: usize,
    /// See [`Summary::wild`].
    pub wild_refused: usize,
    /// Programs run on a small memory.
    pub small_memory: usize,
    /// The failures, by seed.
    pub failures: Vec<Failure>,
    /// Seconds the programs took (before shrinking), on [`Summary::threads`] threads.
    pub seconds: f64,
    /// Worker threads.
    pub threads: usize,
    /// The slowest programs: (seed, seconds).
    pub slowest: Vec<(u64, f64)>,
}

impl Summary {
    /// The share of programs the machine ran, in percent.
    pub fn machine_percent(&self) -> f64 {
        100.0 * self.machine as f64 / self.programs.max(1) as f64
    }

    /// Refusals, all codes together.
    pub fn refused(&self) -> usize {
        self.refusals.values().sum()
    }

    /// A few lines for people.
    pub fn to_text(&self) -> String {
        let slowest: Vec<String> = self
            .slowest
            .iter()
            .map(|(s, t)| format!("seed {s} {t:.2} s"))
            .collect();
        let mut s = format!(
            "{} programs from seed {} in {:.1} s on {} threads: {} ran on the machine ({:.1} %), {} refused ({} of the {} wild ones among them), {} failed; {} on a small memory; slowest {}\n",
            self.programs,
            self.first,
            self.seconds,
            self.threads,
            self.machine,
            self.machine_percent(),
            self.refused(),
            self.wild_refused,
            self.wild,
            self.failures.len(),
            self.small_memory,
            slowest.join(", "),
        );
        if !self.refusals.is_empty() {
            s.push_str("refusals:\n");
            for (why, n) in &self.refusals {
                s.push_str(&format!("  {n:6} × {why}\n"));
            }
        }
        s
    }
}

/// Runs seeds `first..first + count` on `config.threads` threads, calling `progress` with
/// the number done after each; shrinks the failures (the first [`Config::max_shrunk`]).
pub fn campaign(
    first: u64,
    count: u64,
    config: &Config,
    progress: &(dyn Fn(usize) + Sync),
) -> Summary {
    let started = Instant::now();
    let next = Mutex::new(first);
    let done = AtomicUsize::new(0);
    let outcomes: Mutex<Vec<(u64, Outcome, f64)>> = Mutex::new(Vec::new());
    let threads = config.threads.max(1);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let seed = {
                        let mut n = next.lock().unwrap_or_else(|e| e.into_inner());
                        if *n >= first.saturating_add(count) {
                            break;
                        }
                        *n += 1;
                        *n - 1
                    };
                    let program = generate(seed);
                    let t = Instant::now();
                    let outcome = run(&program, config);
                    let took = t.elapsed().as_secs_f64();
                    outcomes
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push((seed, outcome, took));
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                }
            });
        }
    });
    let seconds = started.elapsed().as_secs_f64();
    let mut outcomes = outcomes.into_inner().unwrap_or_else(|e| e.into_inner());
    let mut slowest: Vec<(u64, f64)> = outcomes.iter().map(|(s, _, t)| (*s, *t)).collect();
    slowest.sort_by(|a, b| b.1.total_cmp(&a.1));
    slowest.truncate(5);
    outcomes.sort_by_key(|(s, _, _)| *s);
    let mut summary = Summary {
        first,
        programs: outcomes.len(),
        seconds,
        threads,
        slowest,
        ..Summary::default()
    };
    for (seed, outcome, _) in &outcomes {
        let program = generate(*seed);
        summary.wild += usize::from(program.wild);
        summary.small_memory +=
            usize::from(config.machine_for(*seed).memory_bits != config.machine.memory_bits);
        match outcome {
            Outcome::Machine => summary.machine += 1,
            Outcome::Refused(code) => {
                *summary.refusals.entry(code.clone()).or_default() += 1;
                summary.wild_refused += usize::from(program.wild);
            }
            Outcome::Invalid(why) => summary.failures.push(Failure {
                seed: *seed,
                class: "invalid program".into(),
                detail: format!("the generator wrote a program that does not check: {why}"),
                program,
                shrunk: false,
            }),
            Outcome::Failed { class, detail } => {
                let shrunk = summary.failures.len() < config.max_shrunk;
                let program = if shrunk {
                    shrink_failure(&program, class, config)
                } else {
                    program
                };
                summary.failures.push(Failure {
                    seed: *seed,
                    class: class.clone(),
                    detail: detail.clone(),
                    program,
                    shrunk,
                });
            }
        }
    }
    summary
}

/// The smallest program found that still fails in `class` (on the machine of its seed).
pub fn shrink_failure(program: &Program, class: &str, config: &Config) -> Program {
    let machine = config.machine_for(program.seed);
    shrink::shrink(
        program,
        |p| run_files(&p.files(), program.seed, &machine, config).failure_class() == Some(class),
        config.shrink_budget,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_of_one_kind_have_one_wording() {
        assert_eq!(
            wording("the shader needs 185 bits of pixel memory here, more than the machine's 64"),
            "the shader needs N bits of pixel memory here, more than the machine's N"
        );
        assert_eq!(
            wording("its denominator `q` lies in [-2.25, 2.25], which includes 0"),
            "its denominator … lies in [N, N], which includes N"
        );
    }

    #[test]
    fn every_eighth_seed_runs_on_a_small_memory() {
        let config = Config::default();
        let bits: Vec<u32> = (0..32).map(|s| config.machine_for(s).memory_bits).collect();
        assert_eq!(bits[7], 64);
        assert_eq!(bits[15], 96);
        assert_eq!(bits[23], 128);
        assert_eq!(bits[31], 64);
        assert_eq!(bits.iter().filter(|&&b| b == 208).count(), 28);
        let off = Config {
            small_memories: false,
            ..Config::default()
        };
        assert_eq!(off.machine_for(7).memory_bits, 208);
    }

    #[test]
    fn a_program_with_an_import_and_two_surfaces_runs_every_surface() {
        let files = [
            (
                "gen.ppsl",
                "import \"lib.ppsl\";\nsurface a(varying q: float in [0, 1]) -> float { return h0(q); }\nsurface b(varying q: float in [0, 1]) -> float { return 1.0 / q; }\n".to_string(),
            ),
            ("lib.ppsl", "fn h0(p0: float) -> float { return p0 * 0.5; }\n".to_string()),
        ];
        let config = Config::default();
        let outcome = run_files(&files, 1, &config.machine, &config);
        // `b`'s unbounded division is refused with a spanned E0800; `a` ran.
        assert!(
            matches!(&outcome, Outcome::Refused(why) if why.starts_with("E0800")),
            "{outcome:?}"
        );
        let only_a = [
            (files[0].0, files[0].1.replace("1.0 / q", "q")),
            files[1].clone(),
        ];
        assert_eq!(
            run_files(&only_a, 1, &config.machine, &config),
            Outcome::Machine
        );
    }
}
