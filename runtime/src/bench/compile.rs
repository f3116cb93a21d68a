//! The compile benchmark (`ppsl bench compile`): how long making a machine program takes, per
//! library shader (goal: at most 20 ms each at the defaults, release build, since a scene
//! compiles one program per material binding). For every surface of every `shaders/*.ppsl`:
//! the front end (parse, check, lower to IR, from the file) and the microcode backend at the
//! uniforms' defaults (specialize, analyze, lower, spill, allocate, check), each the median
//! of [`RUNS`] runs, with the program's clocks or the code that refused it, and the work of
//! the fraction-bit search that chose its formats (op-rule evaluations: deterministic, where
//! the times depend on the machine and its load).

use std::path::Path;
use std::time::Instant;

use ppsl_compiler::arch::Machine;
use ppsl_compiler::ir::binding::Binding;
use serde::Serialize;

use super::jit::library_files;
use crate::bench::sim::compile_at_defaults;

/// Timed runs of each stage; the median is reported.
pub const RUNS: usize = 7;

/// One surface's compile times.
#[derive(Debug, Clone, Serialize)]
pub struct CompileRow {
    /// The file, relative to the library folder (`phong.ppsl`).
    pub shader: String,
    pub surface: String,
    /// Parse, check and lower the whole file to IR.
    pub front_end_ms: f64,
    /// Make the machine program from the IR (`None` when the backend refuses it).
    pub machine_ms: Option<f64>,
    /// The program's clocks per region, when it compiles.
    pub clocks: Option<u64>,
    /// Op-rule evaluations of the search that chose the program's formats
    /// (`Plan::search_evaluations`), when it compiles.
    pub search_evaluations: Option<u64>,
    /// The first error code when the backend refuses the surface.
    pub refused: Option<String>,
}

/// The median of `runs` timings of `f`, in milliseconds, and its last result.
fn median_ms<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::with_capacity(runs.max(1));
    let mut last = None;
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        let out = f();
        times.push(start.elapsed().as_secs_f64() * 1e3);
        last = Some(std::hint::black_box(out));
    }
    times.sort_by(f64::total_cmp);
    let last = last.expect("at least one run");
    (times[times.len() / 2], last)
}

/// Compile times of every library surface in `dir` on `machine`.
pub fn rows(dir: &Path, machine: &Machine, runs: usize) -> Result<Vec<CompileRow>, String> {
    let mut out = Vec::new();
    for file in library_files(dir) {
        let shader = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let (front_end_ms, c) = median_ms(runs, || ppsl_compiler::compile_path(&file));
        let module = match c.module {
            Some(m) if !c.has_errors() => m,
            _ => {
                return Err(format!(
                    "`{}` does not compile (see `ppsl check`)",
                    file.display()
                ));
            }
        };
        for surface in &module.surfaces {
            let Ok(binding) = Binding::new(surface, &[]) else {
                return Err(format!(
                    "{shader}: `{}` has uniforms without defaults",
                    surface.name
                ));
            };
            let (ms, program) = median_ms(runs, || compile_at_defaults(surface, &binding, machine));
            let (machine_ms, clocks, search_evaluations, refused) = match program {
                Ok(mp) => (
                    Some(ms),
                    Some(mp.stats.clocks),
                    Some(mp.plan.search_evaluations),
                    None,
                ),
                Err(d) => (
                    None,
                    None,
                    None,
                    Some(
                        d.iter()
                            .find(|d| d.is_error())
                            .map_or_else(|| "error".to_string(), |d| d.code.as_str().to_string()),
                    ),
                ),
            };
            out.push(CompileRow {
                shader: shader.clone(),
                surface: surface.name.clone(),
                front_end_ms,
                machine_ms,
                clocks,
                search_evaluations,
                refused,
            });
        }
    }
    Ok(out)
}
