//! `ppsl bench sim`: the simulator benchmark (logic in [`ppsl_runtime::bench::sim`]), printed as
//! text or as one JSON document.

use std::time::Duration;

use ppsl_compiler::arch::Machine;

use std::fmt::Write as _;

use super::OutputFormat;
use super::error::{CliError, CliResult};
use super::output::{print, print_json};
use ppsl_runtime::bench::sim as bench;

/// Runs the benchmark and prints it.
pub fn run(machine: &Machine, format: OutputFormat) -> CliResult {
    let mut out = String::new();
    let r = match bench::run(machine, Duration::from_millis(700)) {
        Ok(r) => r,
        Err(e) => {
            return Err(CliError::Input {
                code: None,
                message: format!("bench sim: {e}"),
            });
        }
    };
    match format {
        OutputFormat::Json => {
            return print_json(&r);
        }
        OutputFormat::Text => {
            let _ = writeln!(out, "program: {}", r.program);
            let _ = writeln!(
                out,
                "  {} operations, {} clocks ({:.1} µs at {} MHz)",
                r.instructions,
                r.clocks,
                machine.clocks_to_us(r.clocks),
                machine.clock_mhz
            );
            let _ = writeln!(
                out,
                "simulator, one thread:   {:>14.0} instructions/s  ({:.3e} pixel-bit ops/s)",
                r.instructions_per_s, r.pixel_bit_ops_per_s
            );
            let _ = writeln!(
                out,
                "yardstick, one thread:   {:>14.0} instructions/s  (combine two planes into a third)",
                r.bitplane_limit_per_s
            );
            let _ = writeln!(out, "ratio:                   {:>14.2}", r.ratio);
            let _ = writeln!(
                out,
                "frame ({} regions, {} threads): {:.1} ms wall (phong_frame_ms: G-buffer writes, the pass, output reads{})",
                r.regions,
                r.threads,
                r.phong_frame_ms,
                if r.phong { "" } else { "; stand-in mix" }
            );
            let _ = writeln!(
                out,
                "  of which G-buffer writes and output reads: {:.1} ms",
                r.frame_io_ms
            );
        }
    }
    print(&out)
}
