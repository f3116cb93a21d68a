//! `ppsl bench paper`: the paper's timing table beside the compiled programs' (logic in
//! [`crate::bench::paper`]), as text or one JSON document.

use ppsl_compiler::arch::Machine;

use super::{EXIT_INPUT, EXIT_OK, OutputFormat, print_json};
use crate::bench::paper;

pub fn run(machine: &Machine, format: OutputFormat) -> u8 {
    let t = match paper::table(machine) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("ppsl: bench paper: {e}");
            return EXIT_INPUT;
        }
    };
    match format {
        OutputFormat::Json => {
            if let Err(code) = print_json(&t) {
                return code;
            }
        }
        OutputFormat::Text => {
            println!(
                "TR92-034's Pixel-Planes 5 figures per 128×128 region against ppsl's compiled \
                 microcode at {} MHz (8-bit output)",
                machine.clock_mhz
            );
            println!(
                "{:<66} {:>9} {:>9} {:>6} {:>5} {:>9}",
                "stage", "paper µs", "ppsl µs", "ratio", "bits", "bound LSB"
            );
            for r in &t.rows {
                println!(
                    "{:<66} {:>9.1} {:>9.1} {:>6.2} {:>5} {:>9.3}",
                    r.stage, r.paper_us, r.ppsl_us, r.ratio, r.bits, r.error_bound_lsb
                );
            }
            for s in &t.skipped {
                println!(
                    "{:<66} {:>9.1}   not measured: {}",
                    s.stage, s.paper_us, s.reason
                );
            }
        }
    }
    EXIT_OK
}
