//! Rendering diagnostics: human text through codespan-reporting (with or without color), and
//! the one-object-per-line JSON of docs/cli.md (`code`, `message`, `file`, `line`, `column`,
//! `end_line`, `end_column`, `severity`; lines and columns 1-based).

use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::{Error as FilesError, Files};
use codespan_reporting::term;

use super::{Diagnostic, Severity};
use crate::span::{FileId, SourceMap};

impl<'a> Files<'a> for SourceMap {
    type FileId = FileId;
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, id: FileId) -> Result<&'a str, FilesError> {
        Ok(&self.get(id).name)
    }

    fn source(&'a self, id: FileId) -> Result<&'a str, FilesError> {
        Ok(&self.get(id).text)
    }

    fn line_index(&'a self, id: FileId, byte_index: usize) -> Result<usize, FilesError> {
        let starts = self.get(id).line_starts();
        Ok(match starts.binary_search(&byte_index) {
            Ok(i) => i,
            Err(i) => i - 1,
        })
    }

    fn line_range(
        &'a self,
        id: FileId,
        line_index: usize,
    ) -> Result<std::ops::Range<usize>, FilesError> {
        let file = self.get(id);
        let starts = file.line_starts();
        let start = *starts.get(line_index).ok_or(FilesError::LineTooLarge {
            given: line_index,
            max: starts.len() - 1,
        })?;
        let end = starts
            .get(line_index + 1)
            .copied()
            .unwrap_or(file.text.len());
        Ok(start..end)
    }
}

fn to_codespan(d: &Diagnostic) -> cs::Diagnostic<FileId> {
    let severity = match d.severity {
        Severity::Error => cs::Severity::Error,
        Severity::Warning => cs::Severity::Warning,
    };
    let mut labels = vec![
        cs::Label::primary(d.primary.span.file, d.primary.span.range())
            .with_message(d.primary.message.clone()),
    ];
    labels.extend(d.secondary.iter().map(|l| {
        cs::Label::secondary(l.span.file, l.span.range()).with_message(l.message.clone())
    }));
    cs::Diagnostic::new(severity)
        .with_code(d.code.as_str())
        .with_message(d.message.clone())
        .with_labels(labels)
        .with_notes(d.notes.iter().map(|n| format!("help: {n}")).collect())
}

/// The diagnostic as plain text (no color), as the snapshot tests record it.
pub fn to_text(sources: &SourceMap, d: &Diagnostic) -> String {
    let config = term::Config::default();
    term::emit_into_string(&config, sources, &to_codespan(d))
        .unwrap_or_else(|_| format!("{}[{}]: {}\n", severity_word(d), d.code.as_str(), d.message))
}

/// Writes the diagnostic to stderr, in color when `color` is set.
pub fn emit_human(sources: &SourceMap, d: &Diagnostic, color: bool) {
    use term::termcolor::{ColorChoice, StandardStream};
    let choice = if color {
        ColorChoice::Always
    } else {
        ColorChoice::Never
    };
    let mut stream = StandardStream::stderr(choice);
    let config = term::Config::default();
    if term::emit_to_write_style(&mut stream, &config, sources, &to_codespan(d)).is_err() {
        eprint!("{}", to_text(sources, d));
    }
}

fn severity_word(d: &Diagnostic) -> &'static str {
    match d.severity {
        Severity::Error => "error",
        Severity::Warning => "warning",
    }
}

/// The diagnostic as one JSON object (docs/cli.md `--error-format json`).
pub fn to_json(sources: &SourceMap, d: &Diagnostic) -> serde_json::Value {
    let span = d.primary.span;
    let file = sources.get(span.file);
    let (line, column) = file.line_col(span.start as usize);
    let (end_line, end_column) = file.line_col(span.end as usize);
    serde_json::json!({
        "code": d.code.as_str(),
        "severity": severity_word(d),
        "message": d.message,
        "file": file.name,
        "line": line,
        "column": column,
        "end_line": end_line,
        "end_column": end_column,
        "label": d.primary.message,
        "notes": d.notes,
    })
}
