//! Writing to stderr as `--error-format`, `--color`/`NO_COLOR` and `-q` say: the compiler's
//! diagnostics, and the messages of the command itself (`ppsl: …` lines: a bad option, an
//! unreadable file, a note), so that `--error-format json` gives one JSON object per line for
//! every one of them. A closed stderr is not an error of ours: what cannot be written is
//! dropped.

use std::io::{IsTerminal, Write as _};

use ppsl_compiler::diag::{Code, Diagnostic, Severity, render};
use ppsl_compiler::span::SourceMap;

use super::error::CliError;
use super::{ColorChoice, ErrorFormat, GlobalArgs};

/// Writes diagnostics and messages to stderr.
#[derive(Debug, Clone, Copy)]
pub struct Reporter {
    format: ErrorFormat,
    color: bool,
    quiet: bool,
    deny_warnings: bool,
}

impl Reporter {
    /// The reporter of the global options.
    pub fn new(global: &GlobalArgs) -> Self {
        // NO_COLOR (any non-empty value) turns `auto` off, as no-color.org asks; `always` wins.
        let no_color = std::env::var_os("NO_COLOR").is_some_and(|v| !v.is_empty());
        let color = match global.color {
            ColorChoice::Always => true,
            ColorChoice::Never => false,
            ColorChoice::Auto => !no_color && std::io::stderr().is_terminal(),
        };
        Reporter {
            format: global.error_format,
            color,
            quiet: global.quiet,
            deny_warnings: global.deny_warnings,
        }
    }

    /// Whether `--error-format json` is in force.
    pub fn json(&self) -> bool {
        self.format == ErrorFormat::Json
    }

    /// Whether `-q` is in force (warnings, notes and summaries are not printed).
    pub fn quiet(&self) -> bool {
        self.quiet
    }

    /// Writes every diagnostic; errors in them (or, with `--deny-warnings`, warnings) are
    /// [`CliError::Reported`].
    pub fn emit_all<'d>(
        &self,
        sources: &SourceMap,
        diagnostics: impl IntoIterator<Item = &'d Diagnostic>,
    ) -> Result<(), CliError> {
        let mut failed = false;
        for d in diagnostics {
            failed |= self.is_failure(d);
            self.emit(sources, d);
        }
        if failed {
            Err(CliError::Reported)
        } else {
            Ok(())
        }
    }

    /// Whether `d` makes the command fail: an error, or a warning under `--deny-warnings`.
    pub fn is_failure(&self, d: &Diagnostic) -> bool {
        d.is_error() || self.deny_warnings
    }

    /// Writes one diagnostic (a warning not at all under `-q`).
    pub fn emit(&self, sources: &SourceMap, d: &Diagnostic) {
        if self.quiet && d.severity == Severity::Warning && !self.deny_warnings {
            return;
        }
        match self.format {
            ErrorFormat::Human => render::emit_human(sources, d, self.color),
            ErrorFormat::Json => write_line(&render::to_json(sources, d).to_string()),
        }
    }

    /// Writes a message of the command itself: `ppsl: error[CODE]: …` in text, an object
    /// with `file` null in JSON.
    pub fn message(&self, severity: Severity, code: Option<Code>, message: &str) {
        if self.quiet && severity == Severity::Warning {
            return;
        }
        let word = match severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        match self.format {
            ErrorFormat::Human => {
                let code = code.map_or(String::new(), |c| format!("[{}]", c.as_str()));
                write_line(&format!("ppsl: {word}{code}: {message}"));
            }
            ErrorFormat::Json => write_line(&message_json(word, code, message).to_string()),
        }
    }

    /// Writes a note (what the command did instead, why a part was skipped); none under `-q`.
    pub fn note(&self, message: &str) {
        if self.quiet {
            return;
        }
        match self.format {
            ErrorFormat::Human => write_line(&format!("ppsl: note: {message}")),
            ErrorFormat::Json => write_line(&message_json("note", None, message).to_string()),
        }
    }

    /// Writes what is left to say about a command's failure.
    pub fn error(&self, e: &CliError) {
        if let Some(message) = e.message() {
            self.message(Severity::Error, e.code(), &message);
        }
    }
}

/// A message without a source place, in the shape of a diagnostic's JSON object.
fn message_json(severity: &str, code: Option<Code>, message: &str) -> serde_json::Value {
    serde_json::json!({
        "code": code.map(Code::as_str),
        "severity": severity,
        "message": message,
        "file": null,
        "line": null,
        "column": null,
        "end_line": null,
        "end_column": null,
        "label": "",
        "secondary": [],
        "notes": [],
    })
}

fn write_line(text: &str) {
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{text}");
}

/// `n thing` or `n things`.
pub fn plural(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("{n} {thing}")
    } else {
        format!("{n} {thing}s")
    }
}
