//! Progress for the commands that can run long (`validate`, the machine compile): a spinner,
//! or a bar where the work knows how far it is (`validate`'s stages, `ppsl fuzz`'s programs), on stderr, appearing
//! once the work has taken a second and shown only on a terminal (not under `-q`, not with
//! `--error-format json`), so that a run of many seconds is not silent while short runs and
//! piped output stay clean.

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

/// Whether progress is drawn at all: for people, on a terminal.
fn shown(reporter: &Reporter) -> bool {
    !(reporter.quiet() || reporter.json() || !std::io::stderr().is_terminal())
}

/// Starts `bar` (drawn nowhere yet) with a thread that shows it after [`DELAY`] and redraws
/// it every [`TICK`] until told to stop, so that short work leaves no trace.
fn reveal_later(bar: &ProgressBar) -> (Sender<()>, JoinHandle<()>) {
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
    (stop, thread)
}

impl Spinner {
    /// Starts a spinner saying `message`, when stderr is a terminal and output is for people.
    pub fn start(reporter: &Reporter, message: String) -> Self {
        if !shown(reporter) {
            return Spinner(None);
        }
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
            bar.set_style(style);
        }
        bar.set_message(message);
        let (stop, thread) = reveal_later(&bar);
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

/// A progress bar over `len` steps that clears itself when dropped: `title`, the bar, the
/// steps done, the time left, and the stage the work is in.
pub struct Bar(Option<(ProgressBar, Sender<()>, JoinHandle<()>)>);

impl Bar {
    /// Starts a bar, when stderr is a terminal and output is for people.
    pub fn start(reporter: &Reporter, title: String, len: u64) -> Self {
        if !shown(reporter) {
            return Bar(None);
        }
        let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden());
        let template = "{prefix} [{bar:32}] {percent:>3}% ({eta} left) {msg}";
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(title);
        let (stop, thread) = reveal_later(&bar);
        Bar(Some((bar, stop, thread)))
    }

    /// Moves the bar to `done` of `len` steps, in `stage`.
    pub fn set(&self, done: u64, len: u64, stage: &'static str) {
        if let Some((bar, ..)) = &self.0 {
            bar.set_length(len);
            bar.set_position(done);
            bar.set_message(stage);
        }
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        if let Some((_, stop, thread)) = self.0.take() {
            let _ = stop.send(());
            let _ = thread.join();
        }
    }
}
