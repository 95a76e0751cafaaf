//! Terminal output policy shared by the subcommands: progress bars are drawn only on a terminal
//! and never with `--quiet`.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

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

    /// A progress bar over `len` steps with a message, hidden when output is not a terminal or
    /// `--quiet` is set.
    pub fn bar(&self, len: u64, what: &str) -> ProgressBar {
        let bar = ProgressBar::with_draw_target(
            Some(len),
            if self.show_progress() { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() },
        );
        bar.set_style(
            ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_prefix(what.to_string());
        bar
    }
}
