//! The `sbatch` script of a batch: one Slurm array job, one task per [`crate::shard::Shard`].
//!
//! Each task runs `cubist batch CONFIG --shard ID/N` on its node with one scan at a time and
//! writes its shard's report to `shard-ID-of-N.json` in the reports folder; `cubist batch
//! CONFIG --summarize` joins them. The memory each task asks for is the largest estimated peak
//! among its shard's scans plus [`MEMORY_MARGIN`]. Every task uses the one cache of the config,
//! which may sit on a shared file system: entries are written to a temporary file named for the
//! host and process and renamed into place, and checked on every read, so tasks on many nodes
//! never read each other's half-written entries and need no locks.
//!
//! The script passes `--shard` itself rather than leaving it to `SLURM_ARRAY_TASK_ID`: a task
//! resubmitted alone (`sbatch --array=3 SCRIPT`) then still runs shard 3 of N.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Head room over a shard's largest estimate in the memory a task asks for: the estimate is a
/// fit, and Slurm kills a task that exceeds its request.
pub const MEMORY_MARGIN: f64 = 1.25;

/// What the script asks of Slurm and how it calls `cubist`.
#[derive(Debug, Clone)]
pub struct ScriptParams {
    /// The `cubist` binary the tasks run (an absolute path).
    pub exe: PathBuf,
    /// The batch config (an absolute path).
    pub config: PathBuf,
    /// `--set` overrides to pass on.
    pub set: Vec<String>,
    /// Array tasks, one per shard.
    pub tasks: usize,
    /// `--partition`, if any.
    pub partition: Option<String>,
    /// `--time`, if any (Slurm's syntax, e.g. `2:00:00`).
    pub time: Option<String>,
    /// `--mem` in Slurm's syntax (`4000M`, `8G`); default from the estimate.
    pub mem: Option<String>,
    /// The largest estimated peak of any shard's scan, bytes.
    pub largest_peak_bytes: u64,
    /// CPUs per task (and threads per scan).
    pub cpus_per_task: usize,
    /// Where the shard reports and Slurm's logs go.
    pub reports_dir: PathBuf,
    /// Give `--keep-going` to every task.
    pub keep_going: bool,
}

/// The name of shard `index` of `count`'s report in the reports folder.
pub fn shard_report_name(index: usize, count: usize) -> String {
    format!("shard-{index}-of-{count}.json")
}

/// Megabytes (2^20 bytes) a task asks for: the largest estimate with the margin, rounded up.
pub fn task_memory_mb(largest_peak_bytes: u64) -> u64 {
    ((largest_peak_bytes as f64 * MEMORY_MARGIN) / f64::from(1 << 20)).ceil() as u64
}

/// The script's text.
pub fn script(p: &ScriptParams) -> String {
    let mb = task_memory_mb(p.largest_peak_bytes);
    let mem = p.mem.clone().unwrap_or_else(|| format!("{mb}M"));
    let reports = p.reports_dir.display().to_string();
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(s, "# Written by `cubist batch --emit-slurm`: {} array tasks, one shard each.", p.tasks);
    let _ = writeln!(s, "# Submit with `sbatch THIS`; then `cubist batch {} --summarize`.", quote(&p.config));
    let _ = writeln!(s, "#SBATCH --job-name=cubist-batch");
    let _ = writeln!(s, "#SBATCH --array=1-{}", p.tasks);
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", p.cpus_per_task);
    let _ = writeln!(s, "#SBATCH --mem={mem}");
    if let Some(part) = &p.partition {
        let _ = writeln!(s, "#SBATCH --partition={part}");
    }
    if let Some(t) = &p.time {
        let _ = writeln!(s, "#SBATCH --time={t}");
    }
    let dir = p.config.parent().unwrap_or(Path::new("/"));
    let _ = writeln!(s, "#SBATCH --chdir={}", dir.display());
    let _ = writeln!(s, "#SBATCH --output={reports}/slurm-%A_%a.out");
    s.push_str("set -euo pipefail\n");
    let _ = write!(
        s,
        "exec {} batch {} --shard \"${{SLURM_ARRAY_TASK_ID}}/{n}\" --jobs 1 --threads {} --memory {} \\\n  --report {}/\"shard-${{SLURM_ARRAY_TASK_ID}}-of-{n}.json\"",
        quote(&p.exe),
        quote(&p.config),
        p.cpus_per_task,
        // The task's own budget: what it asked Slurm for (the estimate's, or `--mem`'s).
        p.mem.as_deref().and_then(slurm_mb).unwrap_or(mb),
        quote(&p.reports_dir),
        n = p.tasks,
    );
    for o in &p.set {
        let _ = write!(s, " --set {}", quote(Path::new(o)));
    }
    if p.keep_going {
        s.push_str(" --keep-going");
    }
    s.push('\n');
    s
}

/// Slurm's `--mem` text in megabytes (`4000`, `4000M`, `8G`, `1T`); `None` when unreadable.
pub fn slurm_mb(text: &str) -> Option<u64> {
    let t = text.trim();
    let (num, unit) = t.find(|c: char| !c.is_ascii_digit()).map_or((t, ""), |i| t.split_at(i));
    let n: u64 = num.parse().ok()?;
    match unit.to_ascii_uppercase().as_str() {
        "" | "M" => Some(n),
        "K" => Some(n.div_ceil(1024)),
        "G" => Some(n * 1024),
        "T" => Some(n * 1024 * 1024),
        _ => None,
    }
}

/// A word for the shell, in single quotes.
fn quote(p: &Path) -> String {
    format!("'{}'", p.to_string_lossy().replace('\'', "'\\''"))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn script_asks_for_the_shards_and_the_memory() {
        let p = ScriptParams {
            exe: "/opt/cubist".into(),
            config: "/data/it's/batch.toml".into(),
            set: vec!["stylize.lambda=0.3".into()],
            tasks: 4,
            partition: Some("short".into()),
            time: None,
            mem: None,
            largest_peak_bytes: 800 << 20,
            cpus_per_task: 2,
            reports_dir: "/data/out/slurm".into(),
            keep_going: true,
        };
        let s = script(&p);
        assert!(s.contains("#SBATCH --array=1-4\n"), "{s}");
        assert!(s.contains("#SBATCH --mem=1000M\n"), "{s}");
        assert!(s.contains("#SBATCH --partition=short\n") && !s.contains("--time"), "{s}");
        assert!(s.contains("'/data/it'\\''s/batch.toml' --shard \"${SLURM_ARRAY_TASK_ID}/4\""), "{s}");
        assert!(s.contains("--memory 1000 "), "{s}");
        assert!(s.contains("--set 'stylize.lambda=0.3' --keep-going\n"), "{s}");
        let s = script(&ScriptParams { mem: Some("2G".into()), ..p });
        assert!(s.contains("#SBATCH --mem=2G\n") && s.contains("--memory 2048 "), "{s}");
        assert_eq!(slurm_mb("512K"), Some(1));
        assert_eq!(slurm_mb("lots"), None);
    }
}
