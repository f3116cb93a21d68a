//! `ppsl fuzz N [--seed S] [--out DIR] [--pixels P] [--threads T] [--format text|json]`:
//! the differential campaign of the test suite ([`ppsl_runtime::fuzz`]) from the command
//! line — N random programs (seeds S..S+N) through every oracle on the machine of
//! `--machine`/`--bits`/… at `--output-bits`, with a progress bar on a terminal. Each
//! failure is shrunk and written to `DIR/seed-S/` (`gen.ppsl`, an imported `lib.ppsl` when
//! it has one, and `failure.txt` with the judge's report), so a user can hunt bugs on a new
//! machine description. Prints a summary (programs, the share run on the machine, refusals
//! by code, failures). Exit 0 when every program passed, 3 when one failed, 2 bad usage or
//! an unwritable `--out`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ppsl_compiler::diag::Code;
use ppsl_runtime::fuzz::{Config, Failure, Summary, campaign};

use super::diagnostics::Reporter;
use super::error::{CliError, CliResult};
use super::inputs::{machine, refuse_bindings, target};
use super::output::print;
use super::{FuzzArgs, GlobalArgs, OutputFormat};

/// The most programs one run takes (a campaign of a million takes hours even in release).
pub const MAX_PROGRAMS: u64 = 10_000_000;
/// The most random pixels per surface.
pub const MAX_PIXELS: usize = 4096;

/// Runs the command.
pub fn run(args: &FuzzArgs, global: &GlobalArgs, reporter: &Reporter) -> CliResult {
    refuse_bindings(global, "fuzz")?;
    if args.count == 0 {
        return Err(CliError::usage(
            Code::BadOption,
            "`ppsl fuzz 0`: the number of random programs must be at least 1",
        ));
    }
    if args.count > MAX_PROGRAMS {
        return Err(CliError::usage(
            Code::PastLimit,
            format!(
                "`ppsl fuzz {}`: at most {MAX_PROGRAMS} programs in one run (run several with different `--seed`s)",
                args.count
            ),
        ));
    }
    if args.pixels > MAX_PIXELS {
        return Err(CliError::usage(
            Code::PastLimit,
            format!(
                "`--pixels {}`: at most {MAX_PIXELS} random pixels per surface",
                args.pixels
            ),
        ));
    }
    if args.threads == Some(0) {
        return Err(CliError::usage(
            Code::BadOption,
            "`--threads 0`: at least one thread",
        ));
    }
    let mut m = machine(global, reporter)?;
    // The machine program does not depend on the array: a small one makes each program's
    // simulated region cheap, unless the user asked for an array.
    if global.array.is_empty() && global.machine.is_none() {
        m.array_width = 8;
        m.array_height = 8;
    }
    let defaults = Config::default();
    let config = Config {
        machine: m,
        accuracy: target(global)?,
        random_pixels: args.pixels,
        // The user's memory applies to every program; without one, every eighth program
        // also tries a small memory.
        small_memories: global.bits.is_empty() && global.machine.is_none(),
        threads: args.threads.unwrap_or(defaults.threads),
        ..defaults
    };
    let bar = super::progress::Bar::start(
        reporter,
        format!("fuzzing from seed {}", args.seed),
        args.count,
    );
    // A panic in a program is a finding, reported in the summary, not on stderr.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let summary = campaign(args.seed, args.count, &config, &|done| {
        bar.set(done as u64, args.count, "programs")
    });
    std::panic::set_hook(hook);
    drop(bar);
    let written = write_failures(&args.out, &summary.failures)?;
    let text = match args.format {
        OutputFormat::Json => format!("{}\n", to_json(&summary, &written)),
        OutputFormat::Text => to_text(&summary, &written),
    };
    print(&text)?;
    verdict(&summary)
}

/// The command's outcome: exit 0 when every program passed, 3 (a violation) when one failed.
fn verdict(summary: &Summary) -> CliResult {
    if summary.failures.is_empty() {
        Ok(())
    } else {
        Err(CliError::Violation)
    }
}

/// Writes each failure to `out/seed-S/`; returns the folders.
fn write_failures(out: &Path, failures: &[Failure]) -> CliResult<Vec<PathBuf>> {
    let mut dirs = Vec::new();
    for f in failures {
        let dir = out.join(format!("seed-{}", f.seed));
        std::fs::create_dir_all(&dir).map_err(|e| CliError::io(&dir, "write", e))?;
        for (name, text) in f.program.files() {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|e| CliError::io(&path, "write", e))?;
        }
        let path = dir.join("failure.txt");
        std::fs::write(&path, format!("{}\n", f.to_text()))
            .map_err(|e| CliError::io(&path, "write", e))?;
        dirs.push(dir);
    }
    Ok(dirs)
}

/// The refusals by code alone (the summary's keys are code and wording).
fn by_code(summary: &Summary) -> BTreeMap<String, usize> {
    let mut codes = BTreeMap::new();
    for (why, n) in &summary.refusals {
        let code = why.split(':').next().unwrap_or_default().to_string();
        *codes.entry(code).or_default() += n;
    }
    codes
}

fn to_text(summary: &Summary, written: &[PathBuf]) -> String {
    let mut s = format!(
        "{} programs (seeds {}..{}) in {:.1} s: {} ran on the machine ({:.1} %), {} refused, {} failed\n",
        summary.programs,
        summary.first,
        summary.first + summary.programs as u64,
        summary.seconds,
        summary.machine,
        summary.machine_percent(),
        summary.refused(),
        summary.failures.len(),
    );
    let codes = by_code(summary);
    if !codes.is_empty() {
        let list: Vec<String> = codes.iter().map(|(c, n)| format!("{c} × {n}")).collect();
        s.push_str(&format!("refusals by code: {}\n", list.join(", ")));
    }
    for (f, dir) in summary.failures.iter().zip(written) {
        let how = if f.shrunk { "shrunk" } else { "as generated" };
        s.push_str(&format!(
            "FAILED seed {}: {} ({how}, {} lines) -> {}\n",
            f.seed,
            f.class,
            f.program.listing().lines().count(),
            dir.display()
        ));
    }
    s
}

fn to_json(summary: &Summary, written: &[PathBuf]) -> serde_json::Value {
    let failures: Vec<serde_json::Value> = summary
        .failures
        .iter()
        .zip(written)
        .map(|(f, dir)| {
            serde_json::json!({
                "seed": f.seed,
                "class": f.class,
                "shrunk": f.shrunk,
                "dir": dir.display().to_string(),
                "source": f.program.listing(),
            })
        })
        .collect();
    serde_json::json!({
        "programs": summary.programs,
        "first_seed": summary.first,
        "seconds": summary.seconds,
        "machine": summary.machine,
        "machine_percent": summary.machine_percent(),
        "refused": summary.refused(),
        "refusals_by_code": by_code(summary),
        "small_memory": summary.small_memory,
        "failures": failures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ppsl_runtime::fuzz::generate;

    #[test]
    fn a_failure_is_written_as_its_files_and_report() {
        let mut program = generate(3);
        program.library = vec!["fn h9(p0: float) -> float { return p0; }".into()];
        let failure = Failure {
            seed: 3,
            class: "bound violation".into(),
            detail: "FAILED: 1 violation".into(),
            program: program.clone(),
            shrunk: true,
        };
        let out = std::env::temp_dir().join(format!("ppsl-fuzz-out-{}", std::process::id()));
        let dirs = write_failures(&out, std::slice::from_ref(&failure)).unwrap();
        assert_eq!(dirs, vec![out.join("seed-3")]);
        let read = |name: &str| std::fs::read_to_string(dirs[0].join(name)).unwrap();
        assert_eq!(read("gen.ppsl"), program.source());
        assert!(read("gen.ppsl").starts_with("import \"lib.ppsl\";"));
        assert_eq!(read("lib.ppsl"), program.library_source().unwrap());
        let report = read("failure.txt");
        assert!(report.starts_with("seed 3: bound violation\nFAILED: 1 violation\nshrunk to:\n"));
        let summary = Summary {
            programs: 5,
            machine: 4,
            failures: vec![failure],
            ..Summary::default()
        };
        // A campaign with a failure exits 3; without, 0.
        assert_eq!(
            verdict(&summary).map_err(|e| e.exit_code()),
            Err(3),
            "a failure is a violation"
        );
        let passed = Summary {
            programs: 5,
            machine: 5,
            ..Summary::default()
        };
        assert!(verdict(&passed).is_ok());
        let text = to_text(&summary, &dirs);
        assert!(text.starts_with("5 programs (seeds 0..5) in 0.0 s: 4 ran on the machine (80.0 %), 0 refused, 1 failed\n"), "{text}");
        assert!(
            text.contains("FAILED seed 3: bound violation (shrunk, "),
            "{text}"
        );
        let _ = std::fs::remove_dir_all(&out);
    }
}
