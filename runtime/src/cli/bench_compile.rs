//! `ppsl bench compile`: how long making a machine program takes, per library shader (issue
//! goal: under 100 ms each, release build). For every surface of every `shaders/*.ppsl`: the
//! front end (parse, check, lower to IR, from the file) and the microcode backend at the
//! uniforms' defaults (specialize, analyze, lower, spill, allocate, check), each the median
//! of [`RUNS`] runs, with the program's clocks or the code that refused it.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use ppsl_compiler::arch::Machine;
use ppsl_compiler::ir::binding::Binding;
use serde::Serialize;

use super::OutputFormat;
use super::bench_jit::{find_library, library_files};
use super::error::{CliError, CliResult};
use super::output::{print, print_json};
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
            let (machine_ms, clocks, refused) = match program {
                Ok(mp) => (Some(ms), Some(mp.stats.clocks), None),
                Err(d) => (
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
                refused,
            });
        }
    }
    Ok(out)
}

/// Runs the benchmark and prints it.
pub fn run(machine: &Machine, format: OutputFormat) -> CliResult {
    let mut out = String::new();
    let Some(dir) = find_library() else {
        return Err(CliError::Input {
            code: None,
            message: "bench compile: no `shaders/phong.ppsl` here or near the executable".into(),
        });
    };
    let rows = match rows(&dir, machine, RUNS) {
        Ok(r) => r,
        Err(e) => {
            return Err(CliError::Input {
                code: None,
                message: format!("bench compile: {e}"),
            });
        }
    };
    match format {
        OutputFormat::Json => {
            return print_json(&rows);
        }
        OutputFormat::Text => {
            let _ = writeln!(
                out,
                "making machine programs from {} (median of {RUNS} runs; defaults of every uniform)",
                dir.display()
            );
            let _ = writeln!(
                out,
                "{:<18} {:<16} {:>14} {:>12} {:>9}",
                "file", "surface", "front end ms", "machine ms", "clocks"
            );
            for r in &rows {
                let machine = match (r.machine_ms, &r.refused) {
                    (Some(ms), _) => format!("{ms:>12.2} {:>9}", r.clocks.unwrap_or(0)),
                    (None, Some(code)) => format!("{:>12} {:>9}", "refused", code),
                    (None, None) => format!("{:>12}", "refused"),
                };
                let _ = writeln!(
                    out,
                    "{:<18} {:<16} {:>14.2} {machine}",
                    r.shader, r.surface, r.front_end_ms
                );
            }
        }
    }
    print(&out)
}
