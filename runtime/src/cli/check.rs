//! `ppsl check FILE... [--compile] [--list]`: parses and checks each file (`-` is standard
//! input); silent on success except a summary line on stdout (`checked 3 files: 2 surfaces,
//! 0 errors, 1 warning (the language only; --compile …)`); diagnostics on stderr. `--set`
//! values are checked against every surface that has a uniform of that name, and a name no
//! surface of any file has is an error. `--compile` also compiles every surface for the
//! machine, which finds what only that compile can (E08xx, E09xx, W0800); `--list` prints
//! each file's surfaces and their parameters instead of the summary. Exit 1 when any file
//! has errors, 2 when a file named on the command line cannot be read.

use std::fmt::Write as _;

use ppsl_compiler::diag::{Code, Severity};
use ppsl_compiler::ir::print::{const_text, range_text};
use ppsl_compiler::ir::{ParamKind, Surface};

use super::diagnostics::{Reporter, plural};
use super::error::{CliError, CliResult};
use super::inputs::{check_set, compile_file, compile_for_machine};
use super::output::print;
use super::{CheckArgs, GlobalArgs};

/// Runs the command.
pub fn run(args: &CheckArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult {
    let (mut surfaces, mut errors, mut warnings, mut unreadable) = (0, 0, 0, 0);
    let mut known_sets: Vec<String> = Vec::new();
    let mut failed = false;
    let mut listing = String::new();
    for path in &args.files {
        let c = match compile_file(path) {
            Err(e) => {
                reporter.error(&e);
                unreadable += 1;
                continue;
            }
            Ok(c) => c,
        };
        failed |= reporter.emit_all(&c.sources, &c.diagnostics).is_err();
        errors += c.diagnostics.error_count();
        warnings += c.diagnostics.warning_count();
        let Some(module) = &c.module else { continue };
        surfaces += module.surfaces.len();
        let (known, bound) = check_set(&module.surfaces, &c.sources, reporter, &global.set);
        known_sets.extend(known);
        if bound.is_err() {
            failed = true;
            errors += 1;
        }
        if args.compile && bound.is_ok() {
            for surface in &module.surfaces {
                let diags = match compile_for_machine(surface, &c.sources, reporter, global)? {
                    Ok(mp) => mp.warnings,
                    Err(diags) => diags,
                };
                failed |= reporter.emit_all(&c.sources, &diags).is_err();
                errors += diags.error_count();
                warnings += diags.warning_count();
            }
        }
        if args.list {
            list(
                &mut listing,
                &c.sources.get(Default::default()).name,
                &module.surfaces,
            );
        }
    }
    for text in &global.set {
        let name = text
            .split_once('=')
            .map_or(text.as_str(), |(n, _)| n)
            .trim();
        if text.contains('=') && !known_sets.iter().any(|k| k == name) && unreadable == 0 {
            reporter.message(
                Severity::Error,
                Some(Code::BadBinding),
                &format!("--set {text}: no surface of the checked files has a parameter `{name}`"),
            );
            failed = true;
            errors += 1;
        }
    }
    if args.list {
        print(&listing)?;
    } else if !reporter.quiet() {
        let checked = args.files.len() - unreadable;
        let not_read = if unreadable > 0 {
            format!(" ({} could not be read)", plural(unreadable, "file"))
        } else {
            String::new()
        };
        let scope = if args.compile {
            "the language and the machine compile"
        } else {
            "the language only; --compile also compiles for the machine"
        };
        print(&format!(
            "checked {}{not_read}: {}, {}, {} ({scope})\n",
            plural(checked, "file"),
            plural(surfaces, "surface"),
            plural(errors, "error"),
            plural(warnings, "warning"),
        ))?;
    }
    if unreadable > 0 {
        // Each unreadable file has been reported; the status is that of bad usage.
        Err(CliError::Usage {
            code: Code::CannotAccessFile,
            message: format!("{} could not be read", plural(unreadable, "file")),
        })
    } else if failed {
        Err(CliError::Reported)
    } else {
        Ok(())
    }
}

/// `check --list`: a file's surfaces, each parameter with its kind, type, range and default.
fn list(out: &mut String, file: &str, surfaces: &[Surface]) {
    for s in surfaces {
        let _ = writeln!(out, "{file}: surface {} -> {}", s.name, s.result);
        for p in &s.params {
            let kind = match p.kind {
                ParamKind::Uniform => "uniform",
                ParamKind::Varying => "varying",
            };
            let mut line = format!("  {kind} {}: {}", p.name, p.ty);
            if let Some(r) = &p.range {
                let _ = write!(line, " {}", range_text(r));
            }
            if p.perspective {
                line.push_str(" perspective");
            }
            if let Some(d) = &p.default {
                let _ = write!(line, " = {}", const_text(d));
            }
            let _ = writeln!(out, "{line}");
        }
    }
}
