//! The error catalogue: every `tests/errors/<CODE>-<what>.ppsl` is compiled through the
//! driver (imports included; helper files live in `tests/errors/imports/`). Its first error —
//! or, for a `W` case, its first diagnostic — must have the code its name starts with, and the
//! rendered diagnostics (plain text, as `ppsl check` prints them without color) are recorded
//! as one insta snapshot per case. The lexical and syntax cases must also be reported first by
//! `syntax::parse` alone, with the span the case is about.

use std::io;
use std::path::{Path, PathBuf};

use ppsl_compiler::diag::{Code, render};
use ppsl_compiler::span::FileId;
use ppsl_compiler::syntax::parse;
use ppsl_compiler::{Compiler, FileLoader, FsLoader};

/// Files relative to the catalogue folder, so that diagnostics name them as the snapshots do
/// wherever the repository is checked out.
struct CatalogueLoader(PathBuf);

impl FileLoader for CatalogueLoader {
    fn canonicalize(&self, path: &Path) -> io::Result<PathBuf> {
        FsLoader.canonicalize(&self.0.join(path))
    }

    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        FsLoader.read(path)
    }
}

fn catalogue_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("errors")
}

fn cases() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(catalogue_dir())
        .expect("the catalogue folder")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "ppsl"))
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn every_case_reports_its_code_first_and_renders_as_recorded() {
    let names = cases();
    let later_stages = names
        .iter()
        .filter(|n| !n.starts_with("E00") && !n.starts_with("E01"))
        .count();
    assert!(later_stages >= 30, "only {later_stages} semantic cases");
    let compiler = Compiler::new(CatalogueLoader(catalogue_dir()));
    for name in &names {
        let c = compiler.compile_path(Path::new(name));
        let stem = name.trim_end_matches(".ppsl");
        let code = stem.split('-').next().unwrap();
        let first = if code.starts_with('W') {
            assert!(!c.has_errors(), "{name}: a warning case has errors");
            c.diagnostics.iter().next()
        } else {
            c.diagnostics.iter().find(|d| d.is_error())
        };
        let first = first.unwrap_or_else(|| panic!("{name}: no diagnostic"));
        assert_eq!(
            first.code.as_str(),
            code,
            "{name}: first is {:?}",
            first.message
        );
        assert_eq!(c.module.is_some(), !c.has_errors(), "{name}");
        let text: String = c
            .diagnostics
            .iter()
            .map(|d| render::to_text(&c.sources, d))
            .collect();
        insta::assert_snapshot!(stem, text);
    }
}

/// The lexical and syntax cases (E00xx, E01xx), as paths.
fn syntax_cases() -> Vec<PathBuf> {
    let dir = catalogue_dir();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
        .map(|entry| entry.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "ppsl"))
        // Lexical and syntax cases: `syntax::parse` alone must report them.
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("E00") || n.starts_with("E01"))
        })
        .collect();
    files.sort();
    files
}

/// What the first diagnostic's primary span covers, for the cases where that is the point.
/// `None`: an empty span at the end of the input.
fn expected_span(name: &str) -> Option<Option<&'static [u8]>> {
    Some(match name {
        "E0001-not-utf8" => Some(b"\xe9"),
        "E0002-unknown-character" => Some(b"%"),
        "E0003-unterminated-comment" => Some(b"/*"),
        "E0004-integer-too-large" => Some(b"9223372036854775808"),
        "E0005-trailing-dot" => Some(b"1."),
        "E0005-leading-dot" => Some(b".5"),
        "E0005-exponent-without-digits" => Some(b"1e"),
        "E0006-unterminated-string" => Some(b"\"lib/noise.ppsl;"),
        "E0007-float-too-large" => Some(b"1e400"),
        "E0100-missing-semicolon" => Some(b"return"),
        "E0100-missing-close-paren" => Some(b";"),
        "E0100-stray-else" => Some(b"else"),
        "E0100-missing-type" => Some(b"="),
        "E0100-let-without-value" => Some(b";"),
        "E0100-surface-without-arrow" => Some(b"{"),
        "E0100-assignment-as-condition" => Some(b"="),
        "E0101-unexpected-end" => None,
        "E0102-unclosed-brace" => None,
        "E0102-unclosed-paren" => None,
        "E0102-unclosed-bracket" => None,
        "E0103-chained-less-than" => Some(b"0.25 < x < 0.75"),
        "E0103-chained-equals" => Some(b"a == b == c"),
        "E0104-too-deeply-nested" => Some(b"("),
        _ => return None,
    })
}

#[test]
fn every_syntax_case_is_reported_first_by_the_parser_at_its_place() {
    let files = syntax_cases();
    assert!(files.len() >= 14, "only {} cases", files.len());
    for path in &files {
        let name = path.file_stem().unwrap().to_str().unwrap();
        let code_text = name.split('-').next().unwrap();
        let code = Code::ALL
            .iter()
            .copied()
            .find(|c| c.as_str() == code_text)
            .unwrap_or_else(|| panic!("{name}: `{code_text}` is not a diagnostic code"));
        let bytes = std::fs::read(path).unwrap();
        let (ast, diagnostics) = parse(FileId(0), &bytes);
        assert!(ast.is_none(), "{name}: no AST for a bad input");
        let first = diagnostics
            .iter()
            .next()
            .unwrap_or_else(|| panic!("{name}: no diagnostic"));
        assert_eq!(
            first.code, code,
            "{name}: first diagnostic is {:?}",
            first.message
        );
        let range = first.span().range();
        assert!(range.end <= bytes.len(), "{name}: span past the end");
        match expected_span(name) {
            Some(Some(text)) => assert_eq!(
                &bytes[range.clone()],
                text,
                "{name}: the span covers {:?}",
                String::from_utf8_lossy(&bytes[range])
            ),
            Some(None) => assert_eq!(range, bytes.len()..bytes.len(), "{name}: at the end"),
            None => panic!("{name}: add its expected span to this test"),
        }
    }
}

#[test]
fn unclosed_delimiter_cases_point_at_the_opening_one() {
    for (name, opening) in [
        ("E0102-unclosed-brace", "{"),
        ("E0102-unclosed-paren", "("),
        ("E0102-unclosed-bracket", "["),
    ] {
        let path = catalogue_dir().join(format!("{name}.ppsl"));
        let bytes = std::fs::read(path).unwrap();
        let (_, diagnostics) = parse(FileId(0), &bytes);
        let first = diagnostics.iter().next().unwrap();
        assert_eq!(first.secondary.len(), 1, "{name}");
        assert_eq!(
            &bytes[first.secondary[0].span.range()],
            opening.as_bytes(),
            "{name}"
        );
    }
}
