//! `ppsl bench sim`: the simulator benchmark (logic in [`crate::bench::sim`]), printed as
//! text or as one JSON document.

use std::time::Duration;

use ppsl_compiler::arch::Machine;

use super::{EXIT_INPUT, EXIT_OK, OutputFormat, print_json};
use crate::bench::sim as bench;

/// Runs the benchmark and prints it; returns the exit status.
pub fn run(machine: &Machine, format: OutputFormat) -> u8 {
    let r = match bench::run(machine, Duration::from_millis(700)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("ppsl: bench sim: {e}");
            return EXIT_INPUT;
        }
    };
    match format {
        OutputFormat::Json => {
            if let Err(code) = print_json(&r) {
                return code;
            }
        }
        OutputFormat::Text => {
            println!("program: {}", r.program);
            println!(
                "  {} operations, {} clocks ({:.1} µs at {} MHz)",
                r.instructions,
                r.clocks,
                machine.clocks_to_us(r.clocks),
                machine.clock_mhz
            );
            println!(
                "simulator, one thread:   {:>14.0} instructions/s  ({:.3e} pixel-bit ops/s)",
                r.instructions_per_s, r.pixel_bit_ops_per_s
            );
            println!(
                "yardstick, one thread:   {:>14.0} instructions/s  (combine two planes into a third)",
                r.bitplane_limit_per_s
            );
            println!("ratio:                   {:>14.2}", r.ratio);
            println!(
                "frame ({} regions, {} threads): {:.1} ms wall (phong_frame_ms: G-buffer writes, the pass, output reads{})",
                r.regions,
                r.threads,
                r.phong_frame_ms,
                if r.phong { "" } else { "; stand-in mix" }
            );
            println!(
                "  of which G-buffer writes and output reads: {:.1} ms",
                r.frame_io_ms
            );
        }
    }
    EXIT_OK
}
