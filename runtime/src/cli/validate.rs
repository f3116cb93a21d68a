//! `ppsl validate FILE [--surface NAME] [--random N] [--seed S] [--diff OUT.png]
//! [--format text|json]`: runs one surface through every oracle ([`crate::validate`]) at the
//! `--set` values on the `--machine` machine and prints the report. Exit 0 passed, 3 a
//! violation or a simulator/exact-evaluator mismatch, 1 errors in the shader, 2 bad usage
//! (including a scene file: scenes are not supported yet). A surface the machine backend
//! rejects is validated on the JIT alone; its diagnostics go to stderr as a note of why.

use ppsl_compiler::diag::Severity;

use super::build::{binding, target, textures, write_output};
use super::diagnostics::{Reporter, compile_and_choose};
use super::{EXIT_OK, EXIT_USAGE, GlobalArgs, OutputFormat, ValidateArgs};
use crate::validate::{Options, diff, validate};

pub fn run(args: &ValidateArgs, global: &GlobalArgs) -> u8 {
    if args.input.extension().is_some_and(|e| e == "toml") {
        eprintln!(
            "ppsl: `{}`: validating scenes is not supported yet; validate a shader file with `--random N`",
            args.input.display()
        );
        return EXIT_USAGE;
    }
    let reporter = Reporter::new(global);
    let chosen = match compile_and_choose(&args.input, args.surface.as_deref(), &reporter) {
        Ok(chosen) => chosen,
        Err(code) => return code,
    };
    let (c, surface) = (&chosen.compilation, chosen.surface());
    let machine = match super::machine(global) {
        Ok(m) => m,
        Err(code) => return code,
    };
    let binding = match binding(surface, c, &reporter, global) {
        Ok(b) => b,
        Err(code) => return code,
    };
    let table = match textures(surface, c, &reporter, global, &binding) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let target = match target(global) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let options = Options {
        random: args.random.unwrap_or(Options::default().random),
        seed: args.seed,
    };
    let report = validate(surface, &binding, &table, &machine, target, options);
    if let Some(skip) = &report.machine_skipped {
        eprintln!(
            "ppsl: note: the machine oracle was skipped: `{}` does not compile on the machine; validating the interpreter against the JIT only",
            surface.name
        );
        for d in skip.diagnostics.iter() {
            if d.severity == Severity::Error {
                reporter.emit(&c.sources, d);
            }
        }
        if skip.diagnostics.is_empty() {
            eprintln!("ppsl: note: {}", skip.reason);
        }
    }
    if let Some(path) = &args.diff {
        match diff::write(&report, path) {
            Ok(()) => {}
            Err(e) => eprintln!("ppsl: {e}"),
        }
    }
    let text = match args.format {
        OutputFormat::Json => format!("{}\n", report.to_json()),
        OutputFormat::Text => report.to_text(),
    };
    match write_output(None, &text) {
        EXIT_OK => report.exit_code(),
        code => code,
    }
}
