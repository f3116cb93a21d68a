//! `ppsl validate FILE [--surface NAME] [--random N] [--seed S] [--diff OUT.png]
//! [--require-machine] [--format text|json]`: runs one surface through every oracle
//! ([`ppsl_runtime::validate`]) at the `--set` values on the `--machine` machine and prints the
//! report. Exit 0 passed, 3 a violation, a simulator/exact-evaluator mismatch, or (with
//! `--require-machine`) a surface the machine refused; 1 errors in the shader, 2 bad usage
//! (an unwritable `--diff`). A surface the machine backend refuses is validated on the JIT
//! alone, and the verdict says so.
//!
//! `ppsl validate SCENE.toml [--geometry microcode|reference] [--diff OUT.png]`: the machine
//! frame against the JIT frame and the oracles on the machine's decoded G-buffer
//! ([`ppsl_runtime::validate::scene`]); exit 3 on any failure (a pixel whose coverage or
//! material differs, one beyond 1 LSB unexplained, an oracle failed), 1 a scene or frame error.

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
        return run_scene(args, global, reporter);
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

/// Validates a scene: the machine frame, judged, against the JIT frame.
fn run_scene(args: &ValidateArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult {
    use ppsl_runtime::api::{Backend, Renderer};
    use ppsl_runtime::frame::machine::MachineOptions;

    if !args.input.is_file() {
        return Err(CliError::io(&args.input, "read", "no such file"));
    }
    let progress = super::progress::Spinner::start(reporter, "loading the scene".to_string());
    let fail = |e: ppsl_runtime::Error| {
        super::render::report_error(reporter, &e);
        CliError::Reported
    };
    let (renderer, warnings) = Renderer::load(&args.input, &global.set).map_err(fail)?;
    for d in warnings.diagnostics.iter() {
        reporter.emit(&warnings.sources, d);
    }
    let machine = machine(global, reporter)?;
    let mut renderer = renderer
        .output_bits(super::inputs::output_bits(global)?)
        .machine(&machine)
        .machine_options(MachineOptions {
            geometry: super::render::geometry_source(args.geometry),
            judge: true,
            ..MachineOptions::default()
        });
    if let Some(n) = args.threads {
        renderer = renderer.threads(n);
    }
    progress.stage("the CPU frame (CPU geometry, the JIT)");
    let jit = renderer.render(Backend::Jit).map_err(fail)?;
    progress.stage("the machine frame, every pixel judged");
    let made = renderer.render_machine().map_err(fail)?;
    drop(progress);
    let report = ppsl_runtime::validate::scene::compare_frames(&jit.frame, &made);
    let text = match args.format {
        OutputFormat::Json => format!("{}\n", report.to_json()),
        OutputFormat::Text => report.to_text(),
    };
    print(&text)?;
    if let Some(path) = &args.diff {
        let name = args.input.file_name().map_or_else(
            || args.input.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let bound = target(global)?.max_error_lsb;
        ppsl_runtime::validate::scene_diff::sheet(&name, &jit.frame, &made, &report, bound)
            .write(path)
            .map_err(|e| CliError::io(path, "write", e))?;
    }
    if !report.passed() {
        return Err(CliError::Violation);
    }
    Ok(())
}
