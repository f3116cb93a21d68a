//! `ppsl check FILE...`: parses and checks each file; silent on success except a summary line
//! on stdout (`checked 3 files: 2 surfaces, 0 errors, 1 warning`); diagnostics on stderr.
//! Exit 1 when any file has errors, 2 when a file named on the command line cannot be read.

use super::diagnostics::{Reporter, compile_file, plural};
use super::{CheckArgs, EXIT_INPUT, EXIT_OK, EXIT_USAGE, GlobalArgs};

pub fn run(args: &CheckArgs, global: &GlobalArgs) -> u8 {
    let reporter = Reporter::new(global);
    let (mut surfaces, mut errors, mut warnings, mut unreadable) = (0, 0, 0, 0);
    for path in &args.files {
        match compile_file(path) {
            Err(message) => {
                eprintln!("{message}");
                unreadable += 1;
            }
            Ok(c) => {
                reporter.emit_all(&c);
                errors += c.diagnostics.error_count();
                warnings += c.diagnostics.warning_count();
                surfaces += c.module.as_ref().map_or(0, |m| m.surfaces.len());
            }
        }
    }
    let checked = args.files.len() - unreadable;
    let not_read = if unreadable > 0 {
        format!(" ({} could not be read)", plural(unreadable, "file"))
    } else {
        String::new()
    };
    println!(
        "checked {}{not_read}: {}, {}, {}",
        plural(checked, "file"),
        plural(surfaces, "surface"),
        plural(errors, "error"),
        plural(warnings, "warning"),
    );
    if unreadable > 0 {
        EXIT_USAGE
    } else if errors > 0 {
        EXIT_INPUT
    } else {
        EXIT_OK
    }
}
