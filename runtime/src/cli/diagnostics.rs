//! What the commands that compile share: compiling a file named on the command line (an
//! unreadable one is a usage error, exit 2, not a diagnostic) and writing a compilation's
//! diagnostics to stderr as `--error-format` and `--color` say.

use std::io::IsTerminal;
use std::path::Path;

use ppsl_compiler::Compilation;
use ppsl_compiler::diag::{Diagnostic, render};
use ppsl_compiler::span::SourceMap;

use super::{ColorChoice, ErrorFormat, GlobalArgs};

/// Writes diagnostics to stderr.
#[derive(Debug, Clone, Copy)]
pub struct Reporter {
    format: ErrorFormat,
    color: bool,
}

impl Reporter {
    pub fn new(global: &GlobalArgs) -> Self {
        let color = match global.color {
            ColorChoice::Always => true,
            ColorChoice::Never => false,
            ColorChoice::Auto => std::io::stderr().is_terminal(),
        };
        Reporter {
            format: global.error_format,
            color,
        }
    }

    pub fn emit_all(&self, c: &Compilation) {
        for d in &c.diagnostics {
            self.emit(&c.sources, d);
        }
    }

    pub fn emit(&self, sources: &SourceMap, d: &Diagnostic) {
        match self.format {
            ErrorFormat::Human => render::emit_human(sources, d, self.color),
            ErrorFormat::Json => eprintln!("{}", render::to_json(sources, d)),
        }
    }
}

/// Compiles the file at `path`; `Err` with a message when it cannot be read at all.
pub fn compile_file(path: &Path) -> Result<Compilation, String> {
    if let Err(e) = std::fs::File::open(path) {
        return Err(format!("ppsl: cannot read `{}`: {e}", path.display()));
    }
    Ok(ppsl_compiler::compile_path(path))
}

/// `n thing` or `n things`.
pub fn plural(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("{n} {thing}")
    } else {
        format!("{n} {thing}s")
    }
}
