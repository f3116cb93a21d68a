//! Progress for the commands that can run long (`validate`, the machine compile): a spinner
//! on stderr that appears once the work has taken a second, shown only on a terminal (not
//! under `-q`, not with `--error-format json`), so that a run of many seconds is not silent
//! while short runs and piped output stay clean; and a bar of items done for work that
//! counts them (`ppsl fuzz`).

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

/// A bar of `done / total` for work counted in items (`ppsl fuzz`'s programs), with the
/// spinner's rules: on a terminal, for people, cleared when dropped. Updates come from any
/// thread.
pub struct Bar(Option<ProgressBar>);

impl Bar {
    /// Starts a bar of `total` items saying `message`.
    pub fn start(reporter: &Reporter, total: u64, message: String) -> Self {
        if reporter.quiet() || reporter.json() || !std::io::stderr().is_terminal() {
            return Bar(None);
        }
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        if let Ok(style) =
            ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({elapsed}, {eta} left)")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(message);
        Bar(Some(bar))
    }

    /// Sets how many items are done.
    pub fn set(&self, done: u64) {
        if let Some(bar) = &self.0 {
            bar.set_position(done);
        }
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        if let Some(bar) = self.0.take() {
            bar.finish_and_clear();
        }
    }
}
