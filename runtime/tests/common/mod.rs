//! What the command-line tests share: running the built `ppsl` from the workspace root.

// Each test file is its own crate and uses only some of these.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The workspace root, where `shaders/` and `examples/` are.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Runs `ppsl ARGS…` in the workspace root: its exit code (-1 if killed), stdout, stderr.
pub fn ppsl(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ppsl"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("the ppsl binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}
