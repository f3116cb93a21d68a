//! `ppsl bench compile`: runs the compile benchmark ([`ppsl_runtime::bench::compile`]) over the
//! shader library and prints its rows, as text or JSON.

use std::fmt::Write as _;

use ppsl_compiler::arch::Machine;

use super::OutputFormat;
use super::error::{CliError, CliResult};
use super::output::{print, print_json};
use ppsl_runtime::bench::compile::{RUNS, rows};
use ppsl_runtime::bench::jit::find_library;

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
                "{:<18} {:<16} {:>14} {:>12} {:>9} {:>14}",
                "file", "surface", "front end ms", "machine ms", "clocks", "search evals"
            );
            for r in &rows {
                let machine = match (r.machine_ms, &r.refused) {
                    (Some(ms), _) => format!(
                        "{ms:>12.2} {:>9} {:>14}",
                        r.clocks.unwrap_or(0),
                        r.search_evaluations.unwrap_or(0)
                    ),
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
