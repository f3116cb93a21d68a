//! Progress for the commands that can run long (`validate`, the machine compile): a spinner
//! on stderr that appears once the work has taken a second, shown only on a terminal (not
//! under `-q`, not with `--error-format json`), so that a run of many seconds is not silent
//! while short runs and piped output stay clean.

use std::io::IsTerminal;
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::diagnostics::Reporter;

/// How long work runs before the spinner shows.
const DELAY: Duration = Duration::from_secs(1);
/// How often the spinner turns.
const TICK: Duration = Duration::from_millis(120);

/// A spinner that clears itself when dropped; its message can name the stage the work is in.
pub struct Spinner(Option<(ProgressBar, Sender<()>, JoinHandle<()>)>);

impl Spinner {
    /// Starts a spinner saying `message`, when stderr is a terminal and output is for people.
    pub fn start(reporter: &Reporter, message: String) -> Self {
        if reporter.quiet() || reporter.json() || !std::io::stderr().is_terminal() {
            return Spinner(None);
        }
        // Drawn nowhere until the delay has passed, so that short work leaves no trace.
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
            bar.set_style(style);
        }
        bar.set_message(message);
        let (stop, stopped) = mpsc::channel::<()>();
        let shown = bar.clone();
        let thread = std::thread::spawn(move || {
            if !matches!(stopped.recv_timeout(DELAY), Err(RecvTimeoutError::Timeout)) {
                return;
            }
            shown.set_draw_target(ProgressDrawTarget::stderr());
            while matches!(stopped.recv_timeout(TICK), Err(RecvTimeoutError::Timeout)) {
                shown.tick();
            }
            shown.finish_and_clear();
        });
        Spinner(Some((bar, stop, thread)))
    }

    /// Names the stage the work has reached.
    pub fn stage(&self, message: &'static str) {
        if let Some((bar, ..)) = &self.0 {
            bar.set_message(message);
        }
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        if let Some((_, stop, thread)) = self.0.take() {
            let _ = stop.send(());
            let _ = thread.join();
        }
    }
}
