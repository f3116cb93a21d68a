//! `ppsl profile FILE [--surface NAME]`: the source of the shader file, each line with the
//! clocks of the microcode made from it, the cost floor of its operations and the ratio, the
//! most on-chip bits live while that code runs and its costliest operation (from the machine
//! program's per-span profile, made for the `--set` values on the `--machine` machine,
//! printed by `MachineProgram::profile_text`), then the lines of other files (imported
//! functions) that made code, and the totals. Lines that made no code show blank columns.

use ppsl_compiler::span::FileId;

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
    print(&mp.profile_text(&c.sources, FileId(0)))
}
