//! `docs/errors.md` is generated from the code catalogue (`diag/codes.rs`) and the error
//! catalogue's cases (`tests/errors/`): this test fails when the page is out of date, and
//! writes it anew when run with `UPDATE_DOCS=1`.

use std::path::Path;

use ppsl_compiler::diag::{Code, Severity};

fn render() -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // Shader cases in `tests/errors/`, scene cases in `tests/scenes/errors/`.
    let mut cases: Vec<String> = Vec::new();
    for (dir, ext, prefix) in [
        ("errors", ".ppsl", ""),
        ("scenes/errors", ".toml", "scenes/"),
    ] {
        cases.extend(
            std::fs::read_dir(root.join(dir))
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(ext))
                .map(|n| format!("{prefix}{n}")),
        );
    }
    cases.sort_by(|a, b| case_name(a).cmp(case_name(b)));
    let mut out = String::from(
        "# Diagnostic codes\n\n\
         Every diagnostic ppsl prints has one of these codes; a code keeps its meaning for good.\n\
         `tests/errors/` holds at least one example input per code that the front end reports,\n\
         `tests/scenes/errors/` one per scene-file code (E10xx, W10xx), and\n\
         `tests/tests/snapshots/` the rendered diagnostic of each. This page is generated\n\
         (`UPDATE_DOCS=1 cargo test -p ppsl-tests --test error_docs`).\n\n\
         | code | severity | meaning | examples in `tests/errors/` (`scenes/`: in `tests/scenes/errors/`) |\n| --- | --- | --- | --- |\n",
    );
    for &code in Code::ALL {
        let severity = match code.severity() {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        let examples: Vec<String> = cases
            .iter()
            .filter(|c| case_name(c).starts_with(&format!("{}-", code.as_str())))
            .map(|c| format!("`{c}`"))
            .collect();
        out.push_str(&format!(
            "| {} | {} | {} | {} |\n",
            code.as_str(),
            severity,
            code.summary(),
            examples.join(", ")
        ));
    }
    out
}

/// A case's file name without its folder.
fn case_name(case: &str) -> &str {
    case.rsplit('/').next().unwrap_or(case)
}

#[test]
fn the_error_page_lists_every_code() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/errors.md");
    let page = render();
    if std::env::var_os("UPDATE_DOCS").is_some() {
        std::fs::write(&path, &page).unwrap();
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == page,
        "docs/errors.md is out of date: run UPDATE_DOCS=1 cargo test -p ppsl-tests --test error_docs"
    );
    for &code in Code::ALL {
        assert!(page.contains(code.as_str()));
    }
}
