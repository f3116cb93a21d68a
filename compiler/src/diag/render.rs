//! Rendering diagnostics: human text through codespan-reporting (with or without color), and
//! the one-object-per-line JSON of docs/cli.md (`code`, `message`, `file`, `line`, `column`,
//! `end_line`, `end_column`, `severity`, `label`, `secondary`, `notes`; lines and columns
//! 1-based). A source line longer than [`MAX_LINE`] bytes is shown as a window around the
//! labels, not whole: a one-line file of megabytes would otherwise be echoed entire.

use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::{Error as FilesError, Files};
use codespan_reporting::term;

use super::{Diagnostic, Severity};
use crate::span::{FileId, SourceFile, SourceMap, Span};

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

/// Whether a diagnostic points nowhere: an empty span in an empty source (an error of a
/// frame or a machine, not of any text), which is rendered without a source snippet.
fn nowhere(sources: &SourceMap, d: &Diagnostic) -> bool {
    let span = d.primary.span;
    (span.file.0 as usize) < sources.len()
        && sources.get(span.file).text.is_empty()
        && span.range().is_empty()
        && d.secondary.is_empty()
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

/// The codespan form of `d`, without a snippet when it points nowhere.
fn codespan_for(sources: &SourceMap, d: &Diagnostic) -> cs::Diagnostic<FileId> {
    let mut c = to_codespan(d);
    if nowhere(sources, d) {
        c.labels.clear();
    }
    c
}

/// The diagnostic as plain text (no color), as the snapshot tests record it.
pub fn to_text(sources: &SourceMap, d: &Diagnostic) -> String {
    let config = term::Config::default();
    let fallback = || format!("{}[{}]: {}\n", severity_word(d), d.code.as_str(), d.message);
    match windowed(sources, d) {
        Some((w, wd)) => term::emit_into_string(&config, &w, &to_codespan(&wd)),
        None => term::emit_into_string(&config, sources, &codespan_for(sources, d)),
    }
    .unwrap_or_else(|_| fallback())
}

/// Writes the diagnostic to stderr, in color when `color` is set. A closed stderr is not
/// an error: what cannot be written is dropped.
pub fn emit_human(sources: &SourceMap, d: &Diagnostic, color: bool) {
    use std::io::Write as _;
    use term::termcolor::{ColorChoice, StandardStream};
    let choice = if color {
        ColorChoice::Always
    } else {
        ColorChoice::Never
    };
    let mut stream = StandardStream::stderr(choice);
    let config = term::Config::default();
    let written = match windowed(sources, d) {
        Some((w, wd)) => term::emit_to_write_style(&mut stream, &config, &w, &to_codespan(&wd)),
        None => term::emit_to_write_style(&mut stream, &config, sources, &codespan_for(sources, d)),
    };
    if written.is_err() {
        let _ = write!(std::io::stderr(), "{}", to_text(sources, d));
    }
}

/// Sources with long lines cut to windows, which still report each label's true line and
/// column (the cut moves columns, not lines).
struct Windowed<'s> {
    cut: SourceMap,
    original: &'s SourceMap,
    /// Per label: its file, its start in `cut` and in `original`.
    starts: Vec<(FileId, usize, usize)>,
}

impl<'a> Files<'a> for Windowed<'_> {
    type FileId = FileId;
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, id: FileId) -> Result<&'a str, FilesError> {
        self.cut.name(id)
    }

    fn source(&'a self, id: FileId) -> Result<&'a str, FilesError> {
        self.cut.source(id)
    }

    fn line_index(&'a self, id: FileId, byte_index: usize) -> Result<usize, FilesError> {
        self.cut.line_index(id, byte_index)
    }

    fn line_range(
        &'a self,
        id: FileId,
        line_index: usize,
    ) -> Result<std::ops::Range<usize>, FilesError> {
        self.cut.line_range(id, line_index)
    }

    fn location(
        &'a self,
        id: FileId,
        byte_index: usize,
    ) -> Result<codespan_reporting::files::Location, FilesError> {
        let original = self
            .starts
            .iter()
            .find(|&&(f, cut, _)| f == id && cut == byte_index)
            .map(|&(_, _, original)| original);
        match original {
            Some(offset) => {
                let (line_number, column_number) = self.original.get(id).line_col(offset);
                Ok(codespan_reporting::files::Location {
                    line_number,
                    column_number,
                })
            }
            None => self.cut.location(id, byte_index),
        }
    }
}

/// The longest source line shown whole, in bytes.
pub const MAX_LINE: usize = 240;
/// Bytes of a long line kept on each side of its labels.
const CONTEXT: usize = 60;

/// When a label lies on a line longer than [`MAX_LINE`]: a copy of the sources with each
/// such line cut to a window around its labels (`…` marking the cuts) and the diagnostic
/// with its spans moved to match (a label longer than the limit is shortened).
fn windowed<'s>(sources: &'s SourceMap, d: &Diagnostic) -> Option<(Windowed<'s>, Diagnostic)> {
    let labels = || std::iter::once(&d.primary).chain(&d.secondary);
    let on_long_line = |span: Span| {
        let (start, end) = line_bounds(sources.get(span.file), span.start as usize);
        end - start > MAX_LINE
    };
    if !labels().any(|l| on_long_line(l.span)) {
        return None;
    }
    let original = d;
    let mut d = d.clone();
    let mut out = SourceMap::new();
    for (id, file) in sources.files() {
        let mut text = file.text.clone();
        // The labels of this file: (start, end) to move, by index into the label list.
        let mut spans: Vec<(usize, usize)> = labels()
            .map(|l| (l.span.start as usize, l.span.end as usize))
            .collect();
        let in_file: Vec<bool> = labels().map(|l| l.span.file == id).collect();
        let mut long_lines: Vec<(usize, usize)> = labels()
            .filter(|l| l.span.file == id && on_long_line(l.span))
            .map(|l| line_bounds(file, l.span.start as usize))
            .collect();
        long_lines.sort_unstable();
        long_lines.dedup();
        // From the last line up, so that the cuts made so far lie after the one being made.
        for &(line_start, line_end) in long_lines.iter().rev() {
            let on_line: Vec<usize> = (0..spans.len())
                .filter(|&i| in_file[i] && (line_start..=line_end).contains(&spans[i].0))
                .collect();
            for &i in &on_line {
                let (s, e) = spans[i];
                spans[i].1 = e.min(line_end).min(s + MAX_LINE).max(s);
            }
            let first = on_line
                .iter()
                .map(|&i| spans[i].0)
                .min()
                .unwrap_or(line_start);
            let last = on_line
                .iter()
                .map(|&i| spans[i].1)
                .max()
                .unwrap_or(line_start);
            let from = floor_char(&text, first.saturating_sub(CONTEXT).max(line_start));
            let to = ceil_char(&text, (last + CONTEXT).min(line_end));
            let head = if from > line_start { "…" } else { "" };
            let tail = if to < line_end { "…" } else { "" };
            let window = format!("{head}{}{tail}", &text[from..to]);
            let shift_in = line_start + head.len();
            let old_len = line_end - line_start;
            let new_len = window.len();
            text.replace_range(line_start..line_end, &window);
            for i in 0..spans.len() {
                if !in_file[i] {
                    continue;
                }
                let (s, e) = spans[i];
                if on_line.contains(&i) {
                    spans[i] = (shift_in + (s - from), shift_in + (e.min(to) - from));
                } else if s >= line_end {
                    spans[i] = (s + new_len - old_len, e + new_len - old_len);
                }
            }
        }
        let mut labels_mut = std::iter::once(&mut d.primary).chain(d.secondary.iter_mut());
        for (i, label) in labels_mut.by_ref().enumerate() {
            if in_file[i] {
                label.span = Span::new(id, spans[i].0, spans[i].1);
            }
        }
        out.add(SourceFile::new(file.name.clone(), file.path.clone(), text));
    }
    let old = std::iter::once(&original.primary).chain(&original.secondary);
    let new = std::iter::once(&d.primary).chain(&d.secondary);
    let starts = old
        .zip(new)
        .map(|(o, n)| (o.span.file, n.span.start as usize, o.span.start as usize))
        .collect();
    let w = Windowed {
        cut: out,
        original: sources,
        starts,
    };
    Some((w, d))
}

/// The byte range of the line holding `offset`, without its newline.
fn line_bounds(file: &SourceFile, offset: usize) -> (usize, usize) {
    let starts = file.line_starts();
    let line = match starts.binary_search(&offset) {
        Ok(i) => i,
        Err(i) => i.saturating_sub(1),
    };
    let start = starts.get(line).copied().unwrap_or(0);
    let end = starts
        .get(line + 1)
        .map_or(file.text.len(), |&next| next.saturating_sub(1).max(start));
    (start, end.min(file.text.len()))
}

fn floor_char(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn ceil_char(text: &str, mut i: usize) -> usize {
    while i < text.len() && !text.is_char_boundary(i) {
        i += 1;
    }
    i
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
        "secondary": d
            .secondary
            .iter()
            .map(|l| label_json(sources, l))
            .collect::<Vec<_>>(),
        "notes": d.notes,
    })
}

/// A secondary label as JSON: where it is and its message.
fn label_json(sources: &SourceMap, l: &super::Label) -> serde_json::Value {
    let file = sources.get(l.span.file);
    let (line, column) = file.line_col(l.span.start as usize);
    let (end_line, end_column) = file.line_col(l.span.end as usize);
    serde_json::json!({
        "file": file.name,
        "line": line,
        "column": column,
        "end_line": end_line,
        "end_column": end_column,
        "message": l.message,
    })
}
