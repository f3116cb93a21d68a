//! Where the commands' output goes: stdout (a closed one, as under `| head`, ends the output
//! quietly, as Unix tools do), or a file; `-o -` is stdout too.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::error::{CliError, CliResult};

/// The name that stands for standard output where an output path is expected.
pub const STDOUT: &str = "-";

/// Writes `text` to stdout. A closed pipe is not an error of ours: the reader has what it
/// wanted, so the rest is dropped and the command goes on to its own exit status.
pub fn print(text: &str) -> CliResult {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::io(Path::new("<stdout>"), "write", e))
        }
        _ => Ok(()),
    }
}

/// Prints `value` as one pretty JSON document.
pub fn print_json(value: &impl serde::Serialize) -> CliResult {
    let text = serde_json::to_string_pretty(value).map_err(|e| CliError::Input {
        code: None,
        message: format!("cannot write the JSON report: {e}"),
    })?;
    print(&format!("{text}\n"))
}

/// Writes `text` to `path`, or to stdout when there is none or it is `-`.
pub fn write_output(path: Option<&Path>, text: &str) -> CliResult {
    match path {
        Some(p) if p.as_os_str() != STDOUT => {
            std::fs::write(p, text).map_err(|e| CliError::io(p, "write", e))
        }
        _ => print(text),
    }
}

/// Whether `path` names stdout (absent or `-`).
pub fn is_stdout(path: Option<&Path>) -> bool {
    path.is_none_or(|p| p.as_os_str() == STDOUT)
}

/// The file of one kind of several under `-o PREFIX`: `PREFIX.KIND` (`-o out/phong` gives
/// `out/phong.ir`, `out/phong.microcode`), or `PREFIX/SURFACE.KIND` when the prefix is an
/// existing directory or ends in `/`.
pub fn prefixed(prefix: &Path, surface: &str, kind: &str) -> PathBuf {
    let text = prefix.as_os_str().to_string_lossy();
    if prefix.is_dir() || text.ends_with('/') {
        prefix.join(format!("{surface}.{kind}"))
    } else {
        PathBuf::from(format!("{text}.{kind}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prefix_names_one_file_per_kind() {
        assert_eq!(
            prefixed(Path::new("out/phong"), "phong", "ir"),
            PathBuf::from("out/phong.ir")
        );
        assert_eq!(
            prefixed(Path::new("out/"), "phong", "microcode"),
            PathBuf::from("out/phong.microcode")
        );
        assert!(is_stdout(None) && is_stdout(Some(Path::new("-"))));
        assert!(!is_stdout(Some(Path::new("x.txt"))));
    }
}
