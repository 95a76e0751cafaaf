//! `cubist study STUDY.toml [--threads N] [-v]`: runs a parameter sweep and writes CSV, JSON
//! and an SVG plot of the time per stage per swept key (see `cubist_pipeline::study` for the
//! procedure). `cubist study --from-batch REPORT.json... [--out DIR]` runs nothing: it plots
//! the batch reports' stage times against input faces (`cubist_pipeline::collection`).

use std::path::PathBuf;

use cubist_pipeline::collection::CollectionReport;
use cubist_pipeline::study::{Study, StudyObserver};
use cubist_pipeline::{Observer, RunReport, Stage, StageReport};

use crate::commands::run::{Bars, seconds};
use crate::progress::Context;

/// Arguments of `cubist study`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The study file (TOML): `base`, `repeat`, `out`, `set` and a `[sweep]` table.
    #[arg(required_unless_present = "from_batch")]
    pub study: Option<PathBuf>,
    /// Instead of a study file: `cubist batch --report` JSON files, whose computed stages are
    /// plotted against input faces with a fitted cost per million faces.
    #[arg(long, value_name = "REPORT", num_args = 1.., conflicts_with = "study")]
    pub from_batch: Vec<PathBuf>,
    /// Results folder of `--from-batch` (default `collection-results`).
    #[arg(long, value_name = "DIR", requires = "from_batch")]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores, or RAYON_NUM_THREADS).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Print a line per run.
    #[arg(short, long, action = clap::ArgAction::Count)]
    pub verbose: u8,
}

struct Runs<'a> {
    bars: Bars<'a>,
    ctx: &'a Context,
    verbose: u8,
    label: String,
}

impl Observer for Runs<'_> {
    fn stage_started(&mut self, stage: Stage, computing: bool) {
        self.bars.stage_started(stage, computing);
    }
    fn progress(&mut self, stage: Stage, done: u64, total: u64) {
        self.bars.progress(stage, done, total);
    }
    fn iteration(&mut self, info: &cubist_stylize::IterationInfo, tolerance: f64) {
        self.bars.iteration(info, tolerance);
    }
    fn stage_finished(&mut self, report: &StageReport) {
        self.bars.stage_finished(report);
    }
    fn warning(&mut self, message: &str) {
        self.bars.warning(message);
    }
    fn note(&mut self, message: &str) {
        self.bars.note(message);
    }
}

impl StudyObserver for Runs<'_> {
    fn run_started(&mut self, pass: &str, repeat: usize, combination: usize, set: &[String]) {
        let swept: Vec<&String> =
            set.iter().filter(|s| !s.starts_with("cache.") && !s.starts_with("output.")).collect();
        self.label = format!(
            "{pass} {repeat} #{combination} {}",
            swept.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(" ")
        );
    }
    fn run_finished(&mut self, report: &RunReport) {
        if self.verbose > 0 && !self.ctx.quiet {
            eprintln!("{:<60} {}", self.label, seconds(report.wall_s));
        }
    }
}

/// Runs `cubist study`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    let Some(path) = &args.study else { return from_batch(&args, ctx) };
    let study = Study::load(path)?;
    let mut obs = Runs { bars: Bars::new(ctx, 0, false), ctx, verbose: args.verbose, label: String::new() };
    let report = cubist_pipeline::with_threads(args.threads, || study.run(&mut obs))??;
    if !ctx.quiet {
        let keys: Vec<&str> = report.sweeps.iter().map(|s| s.key.as_str()).collect();
        eprintln!("{:<40} {:>12} {:>12}", keys.join(" x "), "cold total", "warm total");
        for s in report.summary.iter().filter(|s| s.stage == "total") {
            let f = |m: Option<f64>| m.map_or_else(|| "-".to_owned(), seconds);
            eprintln!("{:<40} {:>12} {:>12}", s.values.join(", "), f(s.cold_median_s), f(s.warm_median_s));
        }
        for f in &report.files {
            eprintln!("wrote {}", f.display());
        }
    }
    for w in &report.warnings {
        ctx.warn(w);
    }
    Ok(())
}

/// `--from-batch`: the collection's fits, printed, and its files.
fn from_batch(args: &Args, ctx: &Context) -> anyhow::Result<()> {
    let mut report = CollectionReport::from_batch_reports(&args.from_batch)?;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("collection-results"));
    report.write(&out)?;
    if !ctx.quiet {
        eprintln!("{:<10} {:>8} {:>18} {:>12}", "stage", "samples", "s per M faces", "intercept");
        for f in &report.fits {
            eprintln!(
                "{:<10} {:>8} {:>18.3} {:>12}",
                f.stage,
                f.samples,
                f.per_million_faces_s,
                seconds(f.intercept_s)
            );
        }
        for f in &report.files {
            eprintln!("wrote {}", f.display());
        }
    }
    Ok(())
}
