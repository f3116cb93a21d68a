//! `ppsl bench paper`: the paper's timing table beside the compiled programs' (logic in
//! [`ppsl_runtime::bench::paper`]), as text or one JSON document.

use ppsl_compiler::arch::Machine;

use std::fmt::Write as _;

use super::OutputFormat;
use super::error::{CliError, CliResult};
use super::output::{print, print_json};
use ppsl_runtime::bench::paper;

/// Runs the benchmark and prints it.
pub fn run(machine: &Machine, format: OutputFormat) -> CliResult {
    let mut out = String::new();
    let t = match paper::table(machine) {
        Ok(t) => t,
        Err(e) => {
            return Err(CliError::Input {
                code: None,
                message: format!("bench paper: {e}"),
            });
        }
    };
    match format {
        OutputFormat::Json => {
            return print_json(&t);
        }
        OutputFormat::Text => {
            let _ = writeln!(
                out,
                "TR92-034's Pixel-Planes 5 figures per 128×128 region against ppsl's compiled \
                 microcode at {} MHz (8-bit output)",
                machine.clock_mhz
            );
            let _ = writeln!(
                out,
                "{:<66} {:>9} {:>9} {:>6} {:>10} {:>6} {:>5} {:>9}",
                "stage", "paper µs", "ppsl µs", "ratio", "overlap µs", "ratio", "bits", "bound LSB"
            );
            for r in &t.rows {
                let _ = writeln!(
                    out,
                    "{:<66} {:>9.1} {:>9.1} {:>6.2} {:>10.1} {:>6.2} {:>5} {:>9.3}",
                    r.stage,
                    r.paper_us,
                    r.ppsl_us,
                    r.ratio,
                    r.overlapped_us,
                    r.overlapped_ratio,
                    r.bits,
                    r.error_bound_lsb
                );
            }
            let _ = writeln!(
                out,
                "    (overlap: the same stages with backing-store transfers overlapped with \
                 independent work, `overlap_transfers`; the ppsl column is this machine's)"
            );
            let _ = writeln!(
                out,
                "\nthe geometry pass on the machine (machine::raster), one Phong triangle:"
            );
            let _ = writeln!(
                out,
                "{:<66} {:>9} {:>9} {:>6} {:>6}",
                "stage", "paper µs", "ppsl µs", "clocks", "instrs"
            );
            for g in &t.geometry {
                let _ = writeln!(
                    out,
                    "{:<66} {:>9.2} {:>9.2} {:>6} {:>6}",
                    g.stage, g.paper_us, g.ppsl_us, g.clocks, g.instructions
                );
                let _ = writeln!(out, "    formats: {}", g.formats.join(", "));
            }
            let _ = writeln!(
                out,
                "    (the paper's 2.25 µs for three normals is what `qee_setup_clocks` = 6 was \
                 calibrated from: 3 × (6 + 24) clocks)"
            );
            for s in &t.skipped {
                let _ = writeln!(
                    out,
                    "{:<66} {:>9.1}   not measured: {}",
                    s.stage, s.paper_us, s.reason
                );
            }
        }
    }
    print(&out)
}
