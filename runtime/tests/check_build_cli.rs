//! `ppsl check` and `ppsl build --emit ir` end to end: the summary line, diagnostics on
//! stderr (human and JSON), and the exit codes of CLI.md (1 for errors in the input, 2 for a
//! file on the command line that cannot be read).

use std::path::PathBuf;
use std::process::Command;

fn ppsl(args: &[&str]) -> (i32, String, String) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(env!("CARGO_BIN_EXE_ppsl"))
        .current_dir(root)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn check_summarizes_and_sets_the_exit_code() {
    let (code, out, err) = ppsl(&[
        "check",
        "shaders/phong.ppsl",
        "tests/errors/W0003-unused-local.ppsl",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        out.trim(),
        "checked 2 files: 2 surfaces, 0 errors, 1 warning"
    );
    assert!(err.contains("warning[W0003]"), "{err}");

    let (code, out, err) = ppsl(&["check", "tests/errors/E0207-assign-to-let.ppsl"]);
    assert_eq!(code, 1);
    assert!(out.contains("1 error"), "{out}");
    assert!(err.contains("E0207-assign-to-let.ppsl:5:9"), "{err}");

    let (code, _, err) = ppsl(&["check", "shaders/phong.ppsl", "no/such/file.ppsl"]);
    assert_eq!(code, 2);
    assert!(err.contains("no/such/file.ppsl"), "{err}");
}

#[test]
fn check_writes_one_json_object_per_diagnostic() {
    let (code, _, err) = ppsl(&[
        "check",
        "--error-format",
        "json",
        "tests/errors/E0303-constructor-size.ppsl",
    ]);
    assert_eq!(code, 1);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].contains("\"code\":\"E0303\"") && lines[0].contains("\"line\":3"),
        "{err}"
    );
}

#[test]
fn build_emits_the_ir_of_the_chosen_surface() {
    let (code, out, err) = ppsl(&["build", "shaders/phong.ppsl", "--emit", "ir"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("surface phong -> float"), "{out}");
    assert!(out.contains("pow."), "{out}");
    let (code, _, err) = ppsl(&[
        "build",
        "shaders/phong.ppsl",
        "--surface",
        "nope",
        "--emit",
        "ir",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("E0208"), "{err}");
}
