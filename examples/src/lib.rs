//! Helpers the example programs share: where the workspace is and where they write.

use std::path::PathBuf;

/// The workspace root (the examples read its `shaders/`).
pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_default()
}

/// `target/examples-out/NAME` under the workspace, its folder created.
pub fn output(name: &str) -> PathBuf {
    let dir = workspace().join("target").join("examples-out");
    let _ = std::fs::create_dir_all(&dir);
    dir.join(name)
}
