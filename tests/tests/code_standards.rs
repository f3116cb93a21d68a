//! Checks of the code base's own standards: every Rust module opens with a `//!` doc saying
//! its role, and every source folder appears in its crate's module map (`src/README.md`).

use std::fs;
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_module_opens_with_a_doc_comment() {
    let mut files = Vec::new();
    for krate in ["compiler/src", "runtime/src", "tests/src", "examples/src"] {
        let dir = workspace().join(krate);
        if dir.exists() {
            rust_files(&dir, &mut files);
        }
    }
    assert!(files.len() > 10, "found only {} files", files.len());
    let missing: Vec<_> = files
        .iter()
        .filter(|f| {
            let text = fs::read_to_string(f).unwrap();
            !text.trim_start().starts_with("//!")
        })
        .map(|f| f.strip_prefix(workspace()).unwrap().display().to_string())
        .collect();
    assert!(
        missing.is_empty(),
        "modules without a `//!` doc: {missing:?}"
    );
}

#[test]
fn every_source_folder_is_in_the_module_map() {
    for krate in ["compiler", "runtime"] {
        let src = workspace().join(krate).join("src");
        let map = fs::read_to_string(src.join("README.md"))
            .unwrap_or_else(|_| panic!("{krate}/src/README.md is missing"));
        let mut dirs = Vec::new();
        collect_dirs(&src, &src, &mut dirs);
        let missing: Vec<_> = dirs
            .iter()
            .filter(|d| !map.contains(&format!("`{d}/`")))
            .cloned()
            .collect();
        assert!(
            missing.is_empty(),
            "{krate}/src/README.md does not map {missing:?}"
        );
    }
}

fn collect_dirs(root: &Path, dir: &Path, out: &mut Vec<String>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            let rel = path.strip_prefix(root).unwrap().display().to_string();
            // Unit-test folders belong to the module they test.
            if !rel.ends_with("tests") {
                out.push(rel);
                collect_dirs(root, &path, out);
            }
        }
    }
}
