//! The one error type of the `ppsl` commands: what went wrong, as far as the exit status and
//! the final message need to know. Each kind maps to one documented exit code; the message
//! (if any) is written once, by [`super::run`], through the [`super::diagnostics::Reporter`]
//! so that `--error-format json` covers it too.

use std::fmt;
use std::path::{Path, PathBuf};

use ppsl_compiler::diag::Code;

use super::{EXIT_INPUT, EXIT_USAGE, EXIT_VIOLATION};

/// Why a command stopped short.
#[derive(Debug)]
pub enum CliError {
    /// The input has errors and their diagnostics have been printed (exit 1).
    Reported,
    /// An error in the input that has no source span (a bad machine file field, a
    /// compiler-internal refusal): printed as a message with its code (exit 1).
    Input { code: Option<Code>, message: String },
    /// The command line is wrong: a bad flag value, a flag this command does not take (exit 2).
    Usage { code: Code, message: String },
    /// A file named on the command line cannot be read, or an output cannot be written
    /// (exit 2).
    Io {
        path: PathBuf,
        /// What was being done: `read`, `write`.
        action: &'static str,
        message: String,
    },
    /// Validation ran and found a violation (or the machine was required and refused); the
    /// report has been printed (exit 3).
    Violation,
}

/// What the command helpers return.
pub type CliResult<T = ()> = Result<T, CliError>;

impl CliError {
    /// A usage error with its code.
    pub fn usage(code: Code, message: impl Into<String>) -> Self {
        CliError::Usage {
            code,
            message: message.into(),
        }
    }

    /// A file that cannot be read or written.
    pub fn io(path: &Path, action: &'static str, error: impl fmt::Display) -> Self {
        CliError::Io {
            path: path.to_path_buf(),
            action,
            message: error.to_string(),
        }
    }

    /// The documented exit status of this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Reported | CliError::Input { .. } => EXIT_INPUT,
            CliError::Usage { .. } | CliError::Io { .. } => EXIT_USAGE,
            CliError::Violation => EXIT_VIOLATION,
        }
    }

    /// The code the message carries, when it has one.
    pub fn code(&self) -> Option<Code> {
        match self {
            CliError::Input { code, .. } => *code,
            CliError::Usage { code, .. } => Some(*code),
            CliError::Io { .. } => Some(Code::CannotAccessFile),
            CliError::Reported | CliError::Violation => None,
        }
    }

    /// The message still to print; `None` when everything has been said.
    pub fn message(&self) -> Option<String> {
        match self {
            CliError::Reported | CliError::Violation => None,
            CliError::Input { message, .. } | CliError::Usage { message, .. } => {
                Some(message.clone())
            }
            CliError::Io {
                path,
                action,
                message,
            } => Some(format!("cannot {action} `{}`: {message}", path.display())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_has_its_documented_exit_code_and_message() {
        let io = CliError::io(Path::new("x.ppsl"), "read", "no such file");
        assert_eq!(io.exit_code(), 2);
        assert_eq!(io.code(), Some(Code::CannotAccessFile));
        assert_eq!(io.message().unwrap(), "cannot read `x.ppsl`: no such file");
        assert_eq!(CliError::usage(Code::BadOption, "bad").exit_code(), 2);
        assert_eq!(CliError::Reported.exit_code(), 1);
        assert!(CliError::Reported.message().is_none());
        assert_eq!(CliError::Violation.exit_code(), 3);
        assert!(CliError::Violation.message().is_none());
    }
}
