//! Progress for the long-running commands: a spinner on stderr while `validate` works,
//! shown only on a terminal (not under `-q`, not with `--error-format json`), so that a run
//! of many seconds is not silent; piped output stays clean.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

use super::diagnostics::Reporter;

/// A spinner that clears itself when dropped.
pub struct Spinner(Option<ProgressBar>);

impl Spinner {
    /// Starts a spinner saying `message`, when stderr is a terminal and output is for people.
    pub fn start(reporter: &Reporter, message: String) -> Self {
        if reporter.quiet() || reporter.json() || !std::io::stderr().is_terminal() {
            return Spinner(None);
        }
        let bar = ProgressBar::new_spinner();
        if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
            bar.set_style(style);
        }
        bar.set_message(message);
        bar.enable_steady_tick(Duration::from_millis(120));
        Spinner(Some(bar))
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        if let Some(bar) = &self.0 {
            bar.finish_and_clear();
        }
    }
}
