//! `ppsl validate FILE [--surface NAME] [--random N] [--seed S] [--diff OUT.png]
//! [--require-machine] [--format text|json]`: runs one surface through every oracle
//! ([`ppsl_runtime::validate`]) at the `--set` values on the `--machine` machine and prints the
//! report. Exit 0 passed, 3 a violation, a simulator/exact-evaluator mismatch, or (with
//! `--require-machine`) a surface the machine refused; 1 errors in the shader, 2 bad usage
//! (a scene file: scenes are not supported yet; an unwritable `--diff`). A surface the
//! machine backend refuses is validated on the JIT alone, and the verdict says so.

use ppsl_compiler::diag::{Code, Severity};

use super::diagnostics::Reporter;
use super::error::{CliError, CliResult};
use super::inputs::{binding, compile_and_choose, machine, target, textures};
use super::output::print;
use super::{GlobalArgs, OutputFormat, ValidateArgs};
use ppsl_runtime::validate::{Options, Stage, picture, validate_with};

/// The most random pixels `--random` takes: each pixel's trace, codes and verdict are held
/// at once (about 1 KB a pixel), so ten million took 12 GB.
pub const MAX_RANDOM: usize = 1_000_000;

/// Runs the command.
pub fn run(args: &ValidateArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult {
    if args.input.extension().is_some_and(|e| e == "toml") {
        return Err(CliError::usage(
            Code::BadOption,
            format!(
                "`{}`: validating scenes is not supported yet; validate a shader file with `--random N`",
                args.input.display()
            ),
        ));
    }
    let random = args.random.unwrap_or(Options::default().random);
    if random > MAX_RANDOM {
        return Err(CliError::usage(
            Code::PastLimit,
            format!(
                "`--random {random}`: at most {MAX_RANDOM} random pixels (validate with several seeds for more)"
            ),
        ));
    }
    let chosen = compile_and_choose(&args.input, args.surface.as_deref(), reporter)?;
    let (c, surface) = (chosen.compilation(), chosen.surface());
    let machine = machine(global, reporter)?;
    let binding = binding(surface, &c.sources, reporter, &global.set)?;
    let table = textures(surface, &c.sources, reporter, global, &binding)?;
    let target = target(global)?;
    let options = Options {
        random,
        seed: args.seed,
        ..Default::default()
    };
    let progress = super::progress::Bar::start(
        reporter,
        format!("validating `{}` on {} pixels", surface.name, random),
        random as u64,
    );
    let report = validate_with(
        surface,
        &binding,
        &table,
        &machine,
        target,
        options,
        // One bar over the three stages, each the same number of pixels.
        &|stage, done, total| {
            let at = Stage::ALL.iter().position(|&s| s == stage).unwrap_or(0);
            let (at, done, total) = (at as u64, done as u64, total as u64);
            progress.set(at * total + done, 3 * total, stage.name());
        },
    );
    drop(progress);
    if let Some(skip) = &report.machine_skipped {
        reporter.note(&format!(
            "the machine oracle was skipped: `{}` does not compile on the machine; validating the interpreter against the JIT only",
            surface.name
        ));
        for d in skip.diagnostics.iter() {
            if d.severity == Severity::Error {
                reporter.emit(&c.sources, d);
            }
        }
        if skip.diagnostics.is_empty() {
            reporter.note(&skip.reason);
        }
    }
    let text = match args.format {
        OutputFormat::Json => format!("{}\n", report.to_json()),
        OutputFormat::Text => report.to_text(),
    };
    print(&text)?;
    if let Some(path) = &args.diff {
        let drawing = super::progress::Spinner::start(
            reporter,
            format!("drawing the difference picture `{}`", path.display()),
        );
        let sheet = picture::sheet(surface, &binding, &table, &machine, target, &report);
        drop(drawing);
        match sheet {
            Some(sheet) => ppsl_runtime::picture::save_png(&sheet.render(), path)
                .map_err(|e| CliError::io(path, "write", e))?,
            None => reporter.note(&format!(
                "no difference image written to `{}`: the machine did not run",
                path.display()
            )),
        }
    }
    if !report.passed {
        return Err(CliError::Violation);
    }
    if args.require_machine && report.machine_skipped.is_some() {
        reporter.message(
            Severity::Error,
            None,
            "--require-machine: the machine cannot run this surface",
        );
        return Err(CliError::Violation);
    }
    Ok(())
}
