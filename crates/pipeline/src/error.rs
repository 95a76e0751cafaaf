//! The crate's error type and the configuration [`Problem`]s it gathers.

use std::fmt;
use std::path::PathBuf;

use crate::Stage;

/// One thing wrong with a configuration: where (file position, `--set` assignment or field)
/// and what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// Where the problem is, e.g. `demo.toml:3:1`, `--set stylize.lambda=x` or
    /// `stylize.lambda`.
    pub at: String,
    /// What is wrong, lower-case.
    pub message: String,
}

impl Problem {
    /// A problem with a field's value, named by its dotted path (`stylize.lambda`).
    pub fn field(field: &str, message: impl Into<String>) -> Self {
        Self { at: field.to_owned(), message: message.into() }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.at, self.message)
    }
}

/// Everything that can stop a pipeline run.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The configuration file could not be read.
    #[error("{}: cannot read the configuration: {source}", .path.display())]
    ReadConfig {
        /// The configuration file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The configuration does not parse, an override does not apply, or values are invalid.
    /// Every problem found is listed, not only the first.
    #[error("invalid configuration {} ({} problem{}):{}", .path.display(), .problems.len(),
        if .problems.len() == 1 { "" } else { "s" }, list(.problems))]
    Config {
        /// The configuration file.
        path: PathBuf,
        /// What is wrong, in file order, then overrides, then values.
        problems: Vec<Problem>,
    },
    /// The run options contradict each other (`--from` after `--until`).
    #[error("{0}")]
    Options(String),
    /// Reading the input or writing the output failed.
    #[error(transparent)]
    Mesh(#[from] cubist_io::Error),
    /// A file or directory the pipeline needs could not be read or made.
    #[error("{}: cannot {action}: {source}", .path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// What was attempted.
        action: &'static str,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// `--from` needs a stage's cached output and the cache does not hold a valid one.
    #[error("--from {from} needs the cached output of the {stage} stage, but the cache {} holds {what}; run without --from first", .dir.display())]
    NotCached {
        /// The `--from` stage.
        from: Stage,
        /// The earlier stage that is missing.
        stage: Stage,
        /// The cache directory.
        dir: PathBuf,
        /// "no entry for its key", "a corrupted entry (...)" or "nothing (caching is off)".
        what: String,
    },
    /// A stage failed on valid parameters (its crate's error, with the stage named).
    #[error("{stage} stage: {message}")]
    Stage {
        /// The stage.
        stage: Stage,
        /// Its error, with the cause chain.
        message: String,
    },
    /// The observer asked the run to stop ([`Observer::interrupted`](crate::Observer::interrupted));
    /// `stage` computed nothing (an iterating stage stopped at an iteration's end).
    #[error("interrupted during the {stage} stage; it cached and wrote nothing")]
    Interrupted {
        /// The stage that was starting or running.
        stage: Stage,
    },
    /// `[checks] strict` is set and a stage's result is suspect.
    #[error("{stage} stage: the result is suspect and [checks] strict is set:{}", .warnings.iter().map(|w| format!("\n  {w}")).collect::<String>())]
    Suspect {
        /// The stage that warned.
        stage: Stage,
        /// Its warnings.
        warnings: Vec<String>,
    },
    /// The thread pool could not be built.
    #[error("cannot start {threads} threads: {message}")]
    Threads {
        /// Requested threads.
        threads: usize,
        /// Rayon's message.
        message: String,
    },
}

fn list(problems: &[Problem]) -> String {
    problems.iter().map(|p| format!("\n  {p}")).collect()
}
