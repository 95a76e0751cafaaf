//! `cubist run CONFIG [--from STAGE] [--until STAGE] [--force] [--set K=V]... [--report FILE]
//! [--threads N] [-v]`: runs a TOML pipeline with cached stages and prints a table of what
//! each stage cost.

use std::path::PathBuf;

use crate::progress::{Bar, Context};
use cubist_pipeline::{Config, Observer, RunOptions, RunReport, Stage, StageReport};

/// Arguments of `cubist run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pipeline config (TOML); see configs/reference.toml for every field.
    pub config: PathBuf,
    /// Recompute this stage and the later ones; the earlier ones must be in the cache
    /// (load, clean, decimate, stylize, upsample, write).
    #[arg(long, value_name = "STAGE")]
    pub from: Option<Stage>,
    /// Stop after this stage.
    #[arg(long, value_name = "STAGE")]
    pub until: Option<Stage>,
    /// Recompute every stage, replacing cached entries.
    #[arg(long)]
    pub force: bool,
    /// Override a config value, e.g. `--set stylize.lambda=0.4` (repeatable; type-checked).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Write the run report as JSON to this file (default: `[report] path`, if set).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Worker threads (default: all cores, or RAYON_NUM_THREADS).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Fail at the first stage whose result is suspect (sets `[checks] strict`).
    #[arg(long)]
    pub strict: bool,
    /// More detail: cache keys and per-stage lines as they finish.
    #[arg(short, long, action = clap::ArgAction::Count)]
    pub verbose: u8,
}

/// Draws one progress bar per stage and prints warnings above it; off a terminal it prints a
/// line per stage as it ends instead, so that a long run in a log is not silent.
pub struct Bars<'a> {
    ctx: &'a Context,
    verbose: u8,
    stage_lines: bool,
    bar: Option<Bar>,
}

impl<'a> Bars<'a> {
    /// Bars drawn according to `ctx`; `stage_lines`: print a line per finished stage off a
    /// terminal (a study, which runs many pipelines, prints a line per run instead).
    pub fn new(ctx: &'a Context, verbose: u8, stage_lines: bool) -> Self {
        Self { ctx, verbose, stage_lines, bar: None }
    }

    fn print(&self, line: &str) {
        match &self.bar {
            Some(b) => b.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
    }
}

impl Observer for Bars<'_> {
    fn stage_started(&mut self, stage: Stage, _computing: bool) {
        self.bar = Some(self.ctx.bar(stage.name()));
    }

    fn progress(&mut self, _stage: Stage, done: u64, total: u64) {
        if let Some(b) = &mut self.bar {
            b.set(done, Some(total), String::new);
        }
    }

    fn iteration(&mut self, info: &cubist_stylize::IterationInfo, tolerance: f64) {
        if let Some(b) = &mut self.bar {
            b.set(info.iteration as u64, None, || {
                format!(
                    "iteration {}, reldV {:.2e} (stops below {tolerance:.1e})",
                    info.iteration, info.reldv
                )
            });
        }
    }

    fn stage_finished(&mut self, report: &StageReport) {
        if let Some(b) = self.bar.take() {
            b.finish();
        }
        if !self.ctx.quiet && (self.verbose > 0 || (self.stage_lines && !self.ctx.show_progress())) {
            let key = if self.verbose > 0 { report.key.as_deref().map_or("", |k| &k[..16]) } else { "" };
            eprintln!(
                "  {:<9} {:<9} {:>9}  {key}",
                report.stage.name(),
                report.cache.name(),
                seconds(report.wall_s)
            );
        }
    }

    fn warning(&mut self, message: &str) {
        self.print(&format!("warning: {message}"));
    }

    fn interrupted(&mut self) -> bool {
        crate::interrupt::requested()
    }

    fn note(&mut self, message: &str) {
        if !self.ctx.quiet {
            self.print(&format!("note: {message}"));
        }
    }
}

/// Seconds with a unit, short.
pub fn seconds(s: f64) -> String {
    if s < 1.0 { format!("{:.1} ms", s * 1e3) } else { format!("{s:.2} s") }
}

fn mib(b: Option<u64>) -> String {
    b.map_or_else(|| "-".to_owned(), |b| format!("{:.0}", b as f64 / (1024.0 * 1024.0)))
}

fn count(c: Option<usize>) -> String {
    c.map_or_else(|| "-".to_owned(), |c| c.to_string())
}

/// The terminal table of a run report.
pub fn table(r: &RunReport, verbose: u8) -> String {
    let mut out = format!(
        "{:<9} {:<9} {:>9} {:>8} {:>6} {:>9} {:>9} {:>7} {:>10}  {:>5}\n",
        "stage", "cache", "wall", "cpu", "MiB", "faces in", "faces out", "iters", "energy", "share"
    );
    let total: f64 = r.stages.iter().map(|s| s.wall_s).sum::<f64>().max(1e-12);
    for s in &r.stages {
        out.push_str(&format!(
            "{:<9} {:<9} {:>9} {:>8} {:>6} {:>9} {:>9} {:>7} {:>10}  {:>4.0}%\n",
            s.stage.name(),
            s.cache.name(),
            seconds(s.wall_s),
            s.cpu_s.map_or_else(|| "-".to_owned(), |c| format!("{c:.2} s")),
            mib(s.peak_rss_bytes),
            count(s.counts.faces_in),
            count(s.counts.faces_out),
            count(s.counts.iterations),
            s.counts.energy.map_or_else(|| "-".to_owned(), |e| format!("{e:.4e}")),
            100.0 * s.wall_s / total,
        ));
    }
    out.push_str(&format!(
        "total {} (prepare {}), cpu {}, peak {} MiB, {} threads\n",
        seconds(r.wall_s),
        seconds(r.prepare_s),
        r.cpu_s.map_or_else(|| "-".to_owned(), |c| format!("{c:.2} s")),
        mib(r.peak_rss_bytes),
        r.threads
    ));
    if let Some(o) = &r.output {
        out.push_str(&format!("wrote {}\n", o.display()));
    }
    if let Some(p) = &r.preview {
        out.push_str(&format!("preview {}\n", p.display()));
    }
    if verbose > 0 {
        out.push_str(&format!(
            "input {} (blake3 {})\ncache {}\n",
            r.input.display(),
            r.input_hash,
            r.cache_dir.display()
        ));
    }
    out
}

/// Runs `cubist run`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    let mut config = Config::load(&args.config, &args.set)?;
    if let Some(r) = &args.report {
        // The flag's path is relative to the working directory, the config's to the config.
        config.spec.report.path = Some(std::path::absolute(r)?);
    }
    config.spec.checks.strict |= args.strict;
    let options = RunOptions { from: args.from, until: args.until, force: args.force };
    let mut bars = Bars::new(ctx, args.verbose, true);
    crate::interrupt::install();
    let report =
        cubist_pipeline::with_threads(args.threads, || cubist_pipeline::run(&config, &options, &mut bars))??;
    if let Some(path) = config.report_path() {
        super::write_report(&path, &report)?;
    }
    if !ctx.quiet {
        eprint!("{}", table(&report, args.verbose));
    }
    Ok(())
}
