//! `ppsl profile FILE [--surface NAME]`: the source of the shader file, each line with the
//! clocks of the microcode made from it and the most on-chip bits live while that code
//! runs (from the machine program's per-span profile, made for the `--set` values on the
//! `--machine` machine), then the lines of other files (imported functions) that made code,
//! and the totals. Lines that made no code show blank columns.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use ppsl_compiler::back::pxpl::MachineProgram;
use ppsl_compiler::span::{FileId, SourceMap};

use super::diagnostics::Reporter;
use super::error::CliResult;
use super::inputs::{compile_and_choose, machine_program};
use super::output::print;
use super::{GlobalArgs, ProfileArgs};

/// Runs the command.
pub fn run(args: &ProfileArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult {
    let chosen = compile_and_choose(&args.file, args.surface.as_deref(), reporter)?;
    let (c, surface) = (chosen.compilation(), chosen.surface());
    let mp = machine_program(surface, &c.sources, reporter, global)?;
    print(&profile_text(&mp, &c.sources, FileId(0)))
}

/// Clocks and peak bits per (file, 1-based line).
fn per_line(mp: &MachineProgram, sources: &SourceMap) -> BTreeMap<(u32, usize), (u64, u32)> {
    let mut lines = BTreeMap::new();
    for p in &mp.profile {
        let file = sources.get(p.span.file);
        let (line, _) = file.line_col(p.span.start as usize);
        let e = lines.entry((p.span.file.0, line)).or_insert((0u64, 0u32));
        e.0 += p.clocks;
        e.1 = e.1.max(p.peak_bits);
    }
    lines
}

/// The annotated source of `main` and the other files' lines that made code.
pub fn profile_text(mp: &MachineProgram, sources: &SourceMap, main: FileId) -> String {
    let lines = per_line(mp, sources);
    let total = mp.stats.clocks.max(1);
    let mut out = String::new();
    let file = sources.get(main);
    let _ = writeln!(
        out,
        "{}: surface `{}`, {} clocks ({:.1} µs), {} bits peak of {}",
        file.name,
        mp.stats.surface,
        mp.stats.clocks,
        mp.stats.microseconds,
        mp.stats.peak_bits,
        mp.stats.memory_bits
    );
    let _ = writeln!(out, " clocks      %  bits | line");
    let row = |out: &mut String, cost: Option<&(u64, u32)>, label: String, text: &str| {
        let _ = match cost {
            Some(&(clocks, bits)) => writeln!(
                out,
                "{clocks:>7} {:>5.1}% {bits:>5} | {label} {text}",
                100.0 * clocks as f64 / total as f64
            ),
            None => writeln!(out, "{:>20} | {label} {text}", ""),
        };
    };
    for (i, text) in file.text.lines().enumerate() {
        let line = i + 1;
        row(
            &mut out,
            lines.get(&(main.0, line)),
            format!("{line:>4}"),
            text,
        );
    }
    let others: Vec<_> = lines.iter().filter(|((f, _), _)| *f != main.0).collect();
    if !others.is_empty() {
        let _ = writeln!(out, "in other files:");
        for (&(f, line), cost) in others {
            let other = sources.get(FileId(f));
            let text = other.text.lines().nth(line - 1).unwrap_or("");
            row(
                &mut out,
                Some(cost),
                format!("{}:{line}", other.name),
                text.trim(),
            );
        }
    }
    let attributed: u64 = lines.values().map(|c| c.0).sum();
    if attributed < mp.stats.clocks {
        let _ = writeln!(
            out,
            "{:>7} {:>5.1}%       | (the pass's own setup: enables, output stores)",
            mp.stats.clocks - attributed,
            100.0 * (mp.stats.clocks - attributed) as f64 / total as f64
        );
    }
    out
}
