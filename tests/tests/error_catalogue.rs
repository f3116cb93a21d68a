//! The error catalogue: every `tests/errors/<CODE>-<what>.ppsl` is compiled through the
//! driver (imports included; helper files live in `tests/errors/imports/`). Its first error —
//! or, for a `W` case, its first diagnostic — must have the code its name starts with, and the
//! rendered diagnostics (plain text, as `ppsl check` prints them without color) are recorded
//! as one insta snapshot per case.

use std::io;
use std::path::{Path, PathBuf};

use ppsl_compiler::diag::render;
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
