//! [`BatchReport`]: what a batch (or one shard of it) did, scan by scan and stage by stage,
//! as JSON or CSV; [`BatchReport::merge`] joins the shards' reports into one.
//!
//! Each scan's stages are the [`StageReport`]s of its run, so a batch's figures (wall, CPU,
//! peak memory, faces in and out, iterations, cache hit) are the ones `cubist run` reports.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::report::StageReport;
use crate::shard::Shard;

/// What became of a scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScanStatus {
    /// It ran and wrote its output.
    Done,
    /// Its output was already up to date; nothing ran.
    UpToDate,
    /// It failed (see the error).
    Failed,
    /// It did not start: an earlier scan failed and `--keep-going` was not given.
    NotStarted,
    /// In a merged report: no shard's report lists it (a task that never finished).
    Missing,
}

impl ScanStatus {
    /// Short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Done => "done",
            Self::UpToDate => "up to date",
            Self::Failed => "failed",
            Self::NotStarted => "not started",
            Self::Missing => "missing",
        }
    }

    /// Whether the scan's output is there and current.
    pub fn ok(self) -> bool {
        matches!(self, Self::Done | Self::UpToDate)
    }
}

/// One scan of a batch report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ScanRecord {
    /// The scan's name (see [`crate::batch::Scan::id`]).
    pub scan: String,
    /// The output file.
    pub output: PathBuf,
    /// Its shard, numbered from 1.
    pub shard: usize,
    /// Faces of the input as estimated from its header.
    pub faces: u64,
    /// Estimated peak memory of its run, bytes.
    pub peak_estimate_bytes: u64,
    /// What became of it.
    pub status: ScanStatus,
    /// The error, when it failed.
    pub error: Option<String>,
    /// Wall time of its run (0 when nothing ran), seconds.
    pub wall_s: f64,
    /// CPU time of its run, seconds.
    pub cpu_s: Option<f64>,
    /// Measured peak resident memory of its run, bytes.
    pub peak_rss_bytes: Option<u64>,
    /// Warnings of its run.
    pub warnings: Vec<String>,
    /// Every stage of its run (empty when nothing ran).
    pub stages: Vec<StageReport>,
}

/// A batch, or one shard of it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BatchReport {
    /// The batch config.
    pub config: PathBuf,
    /// The shard this report covers; `None` for the whole batch.
    pub shard: Option<Shard>,
    /// Scans run at once, at most.
    pub jobs: usize,
    /// The memory budget, bytes.
    pub memory_budget_bytes: u64,
    /// Wall time of the whole batch (of the slowest shard, merged), seconds.
    pub wall_s: f64,
    /// Every scan, by name.
    pub scans: Vec<ScanRecord>,
}

impl BatchReport {
    /// How many scans have `status`.
    pub fn count(&self, status: ScanStatus) -> usize {
        self.scans.iter().filter(|s| s.status == status).count()
    }

    /// Whether every scan's output is there and current.
    pub fn ok(&self) -> bool {
        self.scans.iter().all(|s| s.status.ok())
    }

    /// Joins the reports of a batch's shards into one report of the batch. `expected` are the
    /// batch's scans (name, output, shard, faces, peak estimate); one no report lists is
    /// [`ScanStatus::Missing`].
    ///
    /// # Errors
    /// A message naming a scan that two reports list, or one that is not in the batch.
    pub fn merge(
        shards: Vec<BatchReport>,
        expected: &[ScanRecord],
        config: PathBuf,
    ) -> Result<BatchReport, String> {
        let mut by_name: std::collections::BTreeMap<String, (ScanRecord, Option<Shard>)> = Default::default();
        let jobs = shards.iter().map(|r| r.jobs).max().unwrap_or(1);
        let memory_budget_bytes = shards.iter().map(|r| r.memory_budget_bytes).max().unwrap_or(0);
        let wall_s = shards.iter().map(|r| r.wall_s).fold(0.0, f64::max);
        for r in shards {
            for s in r.scans {
                if !expected.iter().any(|e| e.scan == s.scan) {
                    return Err(format!(
                        "{} is in the report of shard {} but not in the batch",
                        s.scan,
                        shard_name(r.shard)
                    ));
                }
                if let Some((_, other)) = by_name.get(&s.scan) {
                    return Err(format!(
                        "{} is in the reports of shards {} and {}",
                        s.scan,
                        shard_name(*other),
                        shard_name(r.shard)
                    ));
                }
                by_name.insert(s.scan.clone(), (s, r.shard));
            }
        }
        let scans = expected
            .iter()
            .map(|e| {
                by_name
                    .remove(&e.scan)
                    .map_or_else(|| ScanRecord { status: ScanStatus::Missing, ..e.clone() }, |(s, _)| s)
            })
            .collect();
        Ok(BatchReport { config, shard: None, jobs, memory_budget_bytes, wall_s, scans })
    }

    /// One row per scan and stage (and one per scan that ran no stage), with a header.
    pub fn csv(&self) -> String {
        let mut out = String::from(
            "scan,status,shard,stage,cache,wall_s,cpu_s,peak_rss_bytes,faces_in,faces_out,iterations,error\n",
        );
        let opt = |v: Option<String>| v.unwrap_or_default();
        for s in &self.scans {
            let lead = format!("{},{},{}", csv_field(&s.scan), s.status.name(), s.shard);
            if s.stages.is_empty() {
                out.push_str(&format!("{lead},,,,,,,,,{}\n", csv_field(s.error.as_deref().unwrap_or(""))));
            }
            for st in &s.stages {
                out.push_str(&format!(
                    "{lead},{},{},{},{},{},{},{},{},{}\n",
                    st.stage.name(),
                    st.cache.name(),
                    st.wall_s,
                    opt(st.cpu_s.map(|c| c.to_string())),
                    opt(st.peak_rss_bytes.map(|b| b.to_string())),
                    opt(st.counts.faces_in.map(|c| c.to_string())),
                    opt(st.counts.faces_out.map(|c| c.to_string())),
                    opt(st.counts.iterations.map(|c| c.to_string())),
                    csv_field(s.error.as_deref().unwrap_or("")),
                ));
            }
        }
        out
    }
}

fn shard_name(s: Option<Shard>) -> String {
    s.map_or_else(|| "(whole batch)".to_owned(), |s| s.to_string())
}

/// A CSV field, quoted when it holds a comma, quote or line break.
pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_owned() }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn record(name: &str, shard: usize, status: ScanStatus) -> ScanRecord {
        ScanRecord {
            scan: name.into(),
            output: PathBuf::from(format!("out/{name}")),
            shard,
            faces: 10,
            peak_estimate_bytes: 100,
            status,
            error: None,
            wall_s: 0.0,
            cpu_s: None,
            peak_rss_bytes: None,
            warnings: Vec::new(),
            stages: vec![StageReport::skipped(crate::Stage::Load)],
        }
    }

    fn report(shard: usize, scans: Vec<ScanRecord>) -> BatchReport {
        BatchReport {
            config: "b.toml".into(),
            shard: Some(Shard { index: shard, count: 2 }),
            jobs: 1,
            memory_budget_bytes: 1,
            wall_s: shard as f64,
            scans,
        }
    }

    #[test]
    fn merge_lists_each_scan_once_and_marks_the_missing() {
        let expected: Vec<_> = ["a", "b", "c"]
            .iter()
            .enumerate()
            .map(|(i, n)| record(n, i % 2 + 1, ScanStatus::NotStarted))
            .collect();
        let m = BatchReport::merge(
            vec![
                report(2, vec![record("b", 2, ScanStatus::Done)]),
                report(1, vec![record("a", 1, ScanStatus::Done)]),
            ],
            &expected,
            "b.toml".into(),
        )
        .unwrap();
        let got: Vec<_> = m.scans.iter().map(|s| (s.scan.as_str(), s.status)).collect();
        assert_eq!(got, [("a", ScanStatus::Done), ("b", ScanStatus::Done), ("c", ScanStatus::Missing)]);
        assert!(!m.ok());
        assert_eq!(m.wall_s, 2.0);
        let twice = vec![
            report(1, vec![record("a", 1, ScanStatus::Done)]),
            report(2, vec![record("a", 1, ScanStatus::Done)]),
        ];
        assert!(
            BatchReport::merge(twice, &expected, "b.toml".into()).unwrap_err().contains("shards 1/2 and 2/2")
        );
        let csv = m.csv();
        assert_eq!(csv.lines().count(), 4);
        assert!(csv.lines().nth(1).unwrap().starts_with("a,done,1,load,skipped,"), "{csv}");
        let json = serde_json::to_string(&m).unwrap();
        let back: BatchReport = serde_json::from_str(&json).unwrap();
        assert_eq!(back.scans.len(), 3);
    }
}
