//! Terminal output policy shared by the subcommands: human text goes to standard error,
//! requested data to standard output; progress bars are drawn only on a terminal, never with
//! `--quiet`, and only once a step has run long enough to need one.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar appears only after its step has run this long: a stage that ends sooner would only
/// flash.
const SHOW_AFTER: Duration = Duration::from_millis(700);

/// What every subcommand needs to know about the terminal.
#[derive(Debug, Clone, Copy)]
pub struct Context {
    /// `--quiet` was given.
    pub quiet: bool,
}

impl Context {
    /// Whether progress bars should be drawn.
    pub fn show_progress(&self) -> bool {
        !self.quiet && std::io::stderr().is_terminal()
    }

    /// Prints a warning on standard error: a result that is suspect, always shown (`--quiet`
    /// only silences what is routine).
    pub fn warn(&self, message: &str) {
        eprintln!("warning: {message}");
    }

    /// Prints a routine note on standard error, unless `--quiet`.
    pub fn note(&self, message: &str) {
        if !self.quiet {
            eprintln!("note: {message}");
        }
    }

    /// A progress bar for one step, labelled `what`; see [`Bar`].
    pub fn bar(&self, what: &str) -> Bar {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        bar.set_prefix(what.to_string());
        Bar { bar, started: Instant::now(), enabled: self.show_progress(), drawn: false }
    }
}

/// A progress bar that stays hidden off a terminal, with `--quiet`, and during its first
/// [`SHOW_AFTER`]. With a length it shows a bar and a count; without one, a spinner and its
/// message (the stylization's convergence measure has no known end).
pub struct Bar {
    bar: ProgressBar,
    started: Instant,
    enabled: bool,
    drawn: bool,
}

impl Bar {
    /// Moves the bar to `done` of `total` (`None`: no known end) with a message.
    pub fn set(&mut self, done: u64, total: Option<u64>, message: impl FnOnce() -> String) {
        if !self.enabled || self.started.elapsed() < SHOW_AFTER {
            return;
        }
        if !self.drawn {
            let template = if total.is_some() {
                "{prefix:>10} [{bar:30}] {pos}/{len} {msg} ({elapsed})"
            } else {
                "{prefix:>10} {spinner} {msg} ({elapsed})"
            };
            self.bar.set_style(
                ProgressStyle::with_template(template)
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.drawn = true;
        }
        if let Some(t) = total {
            self.bar.set_length(t.max(done));
        }
        self.bar.set_position(done);
        self.bar.set_message(message());
    }

    /// Runs `f` with the bar out of the way (for a line printed while it is drawn).
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.bar.suspend(f)
    }

    /// Removes the bar.
    pub fn finish(self) {
        self.bar.finish_and_clear();
    }
}
