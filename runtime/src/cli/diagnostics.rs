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

/// A compiled file and the surface a command works on.
pub struct ChosenSurface {
    pub compilation: Compilation,
    index: usize,
}

impl ChosenSurface {
    pub fn surface(&self) -> &ppsl_compiler::ir::Surface {
        // `compile_and_choose` only builds this from a compilation that has a module.
        &self
            .compilation
            .module
            .as_ref()
            .expect("a compiled module")
            .surfaces[self.index]
    }
}

/// What `build`, `profile` and `validate` start with: compiles `path`, prints its
/// diagnostics, and picks the surface `wanted` (or the file's only one). On failure, the exit
/// status: 2 when the file cannot be read, 1 for errors in it.
pub fn compile_and_choose(
    path: &Path,
    wanted: Option<&str>,
    reporter: &Reporter,
) -> Result<ChosenSurface, u8> {
    let c = compile_file(path).map_err(|message| {
        eprintln!("{message}");
        super::EXIT_USAGE
    })?;
    reporter.emit_all(&c);
    let Some(module) = &c.module else {
        return Err(super::EXIT_INPUT);
    };
    match super::build::choose_surface(&c, &module.surfaces, wanted) {
        Ok(chosen) => {
            let index = module.surfaces.iter().position(|s| std::ptr::eq(s, chosen));
            Ok(ChosenSurface {
                index: index.unwrap_or(0),
                compilation: c,
            })
        }
        Err(d) => {
            reporter.emit(&c.sources, &d);
            Err(super::EXIT_INPUT)
        }
    }
}
