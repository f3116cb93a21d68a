//! `ppsl bench jit`: runs the JIT benchmark ([`ppsl_runtime::bench::jit`]) and prints its report,
//! as text or JSON.

use std::fmt::Write as _;

use ppsl_compiler::bench::COMPILE_RUNS;
use ppsl_compiler::diag::Severity;

use super::OutputFormat;
use super::diagnostics::Reporter;
use super::error::{CliError, CliResult};
use super::output::{print, print_json};
use ppsl_runtime::bench::jit::{BenchJitReport, PIXELS, RUNS, find_library, report};

/// Runs the benchmark and prints it.
pub fn run(format: OutputFormat, reporter: &Reporter) -> CliResult {
    let library = find_library();
    if library.is_none() {
        reporter.note(
            "bench jit: no `shaders/phong.ppsl` here or near the executable; \
             timing the built-in Phong (no library compile times)",
        );
    }
    let r = match report(library.as_deref(), PIXELS, RUNS) {
        Ok(r) => r,
        Err(e) => {
            return Err(CliError::Input {
                code: None,
                message: format!("bench jit: {e}"),
            });
        }
    };
    for failure in &r.details.failures {
        reporter.message(Severity::Warning, None, &format!("bench jit: {failure}"));
    }
    match format {
        OutputFormat::Json => print_json(&r),
        OutputFormat::Text => print(&text(&r)),
    }
}

fn text(r: &BenchJitReport) -> String {
    let mut out = String::new();
    let d = &r.details;
    match &d.source {
        Some(path) => {
            let _ = writeln!(out, "shader: {} (from {})", r.shader, path.display());
        }
        None => {
            let _ = writeln!(out, "shader: {} (built-in; shaders/ not found)", r.shader);
        }
    }
    if let Some((jit, interp)) = d.fixture_difference {
        let _ = writeln!(
            out,
            "  agrees with the hand-built Phong: JIT difference {jit:e}, interpreter {interp:e}"
        );
    }
    let _ = writeln!(
        out,
        "pixels: {} (1280x1024), one thread each, best / median of {} runs",
        r.pixels, d.runs
    );
    let _ = writeln!(
        out,
        "JIT (Cranelift, f32x4):  {:>9.1} / {:>9.1} Mpix/s",
        r.jit_mpix_s, d.jit_median_mpix_s
    );
    let _ = writeln!(
        out,
        "hand-written Rust:       {:>9.1} / {:>9.1} Mpix/s",
        r.native_rust_mpix_s, d.native_rust_median_mpix_s
    );
    let _ = writeln!(
        out,
        "f64 interpreter:         {:>9.2} Mpix/s",
        r.interp_mpix_s
    );
    let _ = writeln!(
        out,
        "JIT / Rust:              {:>9.2}   (max |JIT - Rust| = {:e})",
        r.ratio_jit_native, d.max_abs_difference
    );
    let _ = writeln!(
        out,
        "JIT / interpreter:       {:>9.1}",
        r.jit_mpix_s / r.interp_mpix_s.max(1e-12)
    );
    let _ = writeln!(
        out,
        "cold JIT compile (no cache), median / first of {COMPILE_RUNS}:"
    );
    let _ = writeln!(
        out,
        "  {:<18} {:<16} {:>7.2} / {:>5.2} ms",
        "(timed Phong)", r.shader, r.compile_ms, d.first_compile_ms
    );
    for c in &r.library_compile_ms {
        let _ = writeln!(
            out,
            "  {:<18} {:<16} {:>7.2} / {:>5.2} ms",
            c.shader, c.surface, c.ms, c.first_ms
        );
    }
    out
}
