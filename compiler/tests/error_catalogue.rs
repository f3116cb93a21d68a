//! The catalogue of bad inputs in `tests/errors/` (shared with the snapshot tests): each
//! file is named `<code>-<what>.ppsl` and must make `syntax::parse` report that code first,
//! at the place the case is about.

use std::path::{Path, PathBuf};

use ppsl_compiler::diag::Code;
use ppsl_compiler::span::FileId;
use ppsl_compiler::syntax::parse;

fn catalogue() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/errors");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
        .map(|entry| entry.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "ppsl"))
        // Lexical and syntax cases only: the later stages' cases are checked by ppsl-tests.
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
fn every_catalogue_file_reports_its_code_first() {
    let files = catalogue();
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
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../tests/errors/{name}.ppsl"));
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
