//! [`RunReport`]: what a run did, stage by stage. Libraries return it; the CLI prints it.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::Stage;

/// Where a stage's output came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CacheStatus {
    /// Read from a valid cache entry.
    Hit,
    /// Computed: there was no entry.
    Miss,
    /// Computed although an entry may exist (`--force`, or at or after `--from`).
    Forced,
    /// Computed because the entry was corrupt (a warning says why).
    Recovered,
    /// Computed; the stage is never cached (write) or caching is off.
    Uncached,
    /// Not needed: a later stage came from the cache, or the stage is past `--until`.
    Skipped,
}

impl CacheStatus {
    /// Whether the stage was computed in this run.
    pub fn computed(self) -> bool {
        matches!(self, Self::Miss | Self::Forced | Self::Recovered | Self::Uncached)
    }

    /// Short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Hit => "hit",
            Self::Miss => "miss",
            Self::Forced => "forced",
            Self::Recovered => "recovered",
            Self::Uncached => "-",
            Self::Skipped => "skipped",
        }
    }
}

/// A stage's counts (whichever apply).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Counts {
    /// Faces of the stage's input mesh.
    pub faces_in: Option<usize>,
    /// Faces of its output mesh.
    pub faces_out: Option<usize>,
    /// Vertices of its output mesh.
    pub vertices_out: Option<usize>,
    /// Iterations (stylization) or collapses/splits.
    pub iterations: Option<usize>,
    /// Final energy (stylization).
    pub energy: Option<f64>,
}

/// One stage of a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StageReport {
    /// The stage.
    pub stage: Stage,
    /// Its cache key (hex), when it has one.
    pub key: Option<String>,
    /// Where its output came from.
    pub cache: CacheStatus,
    /// Wall time of computing it or reading it from the cache, seconds (0 when skipped).
    pub wall_s: f64,
    /// CPU time of the whole process over the same span, seconds.
    pub cpu_s: Option<f64>,
    /// Peak resident memory of the process during the stage, bytes (see `measure`).
    pub peak_rss_bytes: Option<u64>,
    /// Counts.
    pub counts: Counts,
    /// The stage crate's own report (as computed, also on a hit).
    pub detail: serde_json::Value,
}

impl StageReport {
    /// A stage that did not run.
    pub fn skipped(stage: Stage) -> Self {
        Self {
            stage,
            key: None,
            cache: CacheStatus::Skipped,
            wall_s: 0.0,
            cpu_s: None,
            peak_rss_bytes: None,
            counts: Counts::default(),
            detail: serde_json::Value::Null,
        }
    }
}

/// A whole run.
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// The configuration file.
    pub config: PathBuf,
    /// The input file.
    pub input: PathBuf,
    /// blake3 of the input's bytes (hex).
    pub input_hash: String,
    /// The output file, when the write stage ran.
    pub output: Option<PathBuf>,
    /// The before/after preview image, when the write stage ran and `[report] preview` is set.
    pub preview: Option<PathBuf>,
    /// The cache directory.
    pub cache_dir: PathBuf,
    /// Worker threads available to the stages.
    pub threads: usize,
    /// Time to hash the input file and check the config against it, seconds.
    pub prepare_s: f64,
    /// Every stage in order.
    pub stages: Vec<StageReport>,
    /// Warnings (corrupt cache entries, failed cache writes).
    pub warnings: Vec<String>,
    /// Wall time of the whole run, seconds.
    pub wall_s: f64,
    /// CPU time of the whole run, seconds.
    pub cpu_s: Option<f64>,
    /// Peak resident memory of the process (its high-water mark, never reset: what
    /// `/usr/bin/time -v` reports), bytes.
    pub peak_rss_bytes: Option<u64>,
}

impl RunReport {
    /// The report of one stage.
    pub fn stage(&self, stage: Stage) -> Option<&StageReport> {
        self.stages.iter().find(|s| s.stage == stage)
    }
}
