//! `cubist batch CONFIG [--jobs N] [--memory MB] [--shard I/N] [--keep-going] [--report FILE]`:
//! runs every scan of a batch config, several at once within a memory budget; `--emit-slurm
//! FILE` writes the Slurm array job instead, and `--summarize` joins its shards' reports.
//!
//! Each scan runs in a worker process of this same binary (`--worker SCAN`), which calls
//! `cubist_pipeline::run` on the scan's config with the shared cache. A process per scan keeps
//! each run's measurements its own (CPU time and peak memory are per process, and the memory
//! estimate is calibrated per process), and keeps one scan's crash from taking the others
//! with it. A worker watches its standard input, a pipe from the batch: when the batch is
//! killed the pipe closes and the worker exits too, leaving at most a temporary file that the
//! next run removes.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use cubist_pipeline::batch_report::{BatchReport, ScanRecord, ScanStatus};
use cubist_pipeline::plan::{Budget, Plan, Planned};
use cubist_pipeline::shard::Shard;
use cubist_pipeline::{Batch, Observer, RunOptions, Stage, StageReport};

use crate::progress::Context;

/// Arguments of `cubist batch`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The batch config (TOML): `[input] paths`/`glob`, `[output] dir`/`name`, and the tables
    /// of a single run, which apply to every scan (`[[input.scan]]` entries override them).
    pub config: PathBuf,
    /// Scans run at once, at most (default: the number of cores).
    #[arg(long, short, value_name = "N")]
    pub jobs: Option<usize>,
    /// Memory budget in MiB: a scan starts only while the estimated peaks of the running ones
    /// and its own fit (default: half the machine's memory).
    #[arg(long, value_name = "MB")]
    pub memory: Option<u64>,
    /// Run only the I-th of N size-balanced shards, numbered from 1 (default inside a Slurm
    /// array task: the task's, from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    /// Start the remaining scans after one fails (by default none starts after a failure; the
    /// running ones finish).
    #[arg(long)]
    pub keep_going: bool,
    /// Write the batch report: every scan x stage, as CSV when FILE ends in .csv, else JSON
    /// (default: `[report] path`, if set).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Override a config value for every scan, e.g. `--set stylize.lambda=0.4` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Worker threads of each scan (default: the cores shared among the jobs).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Write an sbatch script running the batch as a Slurm array job, and exit.
    #[arg(long, value_name = "FILE", conflicts_with = "summarize")]
    pub emit_slurm: Option<PathBuf>,
    /// With --emit-slurm: array tasks (shards); with --summarize: the shard count to join
    /// (default: 4 tasks; the count whose reports are there).
    #[arg(long, value_name = "N")]
    pub array: Option<usize>,
    /// With --emit-slurm: the Slurm partition.
    #[arg(long, value_name = "P", requires = "emit_slurm")]
    pub partition: Option<String>,
    /// With --emit-slurm: the time limit per task, in Slurm's syntax (e.g. 2:00:00).
    #[arg(long, value_name = "T", requires = "emit_slurm")]
    pub time: Option<String>,
    /// With --emit-slurm: the memory per task, in Slurm's syntax (default: the largest estimate
    /// of a shard's scans, with a margin).
    #[arg(long, value_name = "M", requires = "emit_slurm")]
    pub mem: Option<String>,
    /// Join the reports the Slurm tasks wrote into one, print its table and exit non-zero
    /// when a scan failed or is missing.
    #[arg(long)]
    pub summarize: bool,
    /// Run one scan as a worker of a batch (internal).
    #[arg(long, value_name = "SCAN", hide = true)]
    pub worker: Option<String>,
    /// Where a worker writes its result (internal).
    #[arg(long, value_name = "FILE", hide = true, requires = "worker")]
    pub worker_result: Option<PathBuf>,
}

/// Array tasks of `--emit-slurm` when `--array` is not given.
const DEFAULT_TASKS: usize = 4;

/// Runs `cubist batch`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    if let Some(scan) = &args.worker {
        return worker(&args, scan);
    }
    let batch = Batch::load(&args.config, &args.set)?;
    if args.summarize {
        return summarize(&args, &batch, ctx);
    }
    if let Some(script) = &args.emit_slurm {
        return emit_slurm(&args, &batch, script, ctx);
    }
    let shard = match args.shard {
        Some(s) => Some(s),
        None => Shard::from_slurm(|k| std::env::var(k).ok()).map_err(anyhow::Error::msg)?,
    };
    let plan = Plan::new(&batch, shard.map_or(1, |s| s.count));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or(cores);
    if jobs == 0 {
        bail!("--jobs 0: at least one scan must run at a time");
    }
    let budget = Budget {
        jobs,
        bytes: args.memory.map_or_else(cubist_pipeline::estimate::default_budget_bytes, |mb| mb << 20),
    };
    let threads = args.threads.unwrap_or((cores / jobs).max(1));
    let started = Instant::now();
    let records = execute(&args, &batch, &plan, shard, budget, threads, ctx)?;
    let report = BatchReport {
        config: batch.config.path.clone(),
        shard,
        jobs,
        memory_budget_bytes: budget.bytes,
        wall_s: started.elapsed().as_secs_f64(),
        scans: records,
    };
    let report_path = args.report.clone().or_else(|| batch.config.report_path());
    if let Some(path) = &report_path {
        write_batch_report(path, &report)?;
    }
    if !ctx.quiet {
        eprint!("{}", table(&report));
    }
    finish(&report)
}

/// The error of a batch with failed (or missing) scans, after its table is printed.
fn finish(report: &BatchReport) -> anyhow::Result<()> {
    let bad: Vec<&ScanRecord> = report.scans.iter().filter(|s| !s.status.ok()).collect();
    if bad.is_empty() {
        return Ok(());
    }
    let names: Vec<String> =
        bad.iter().take(5).map(|s| format!("{} ({})", s.scan, s.status.name())).collect();
    bail!(
        "{} of {} scans did not complete: {}{}",
        bad.len(),
        report.scans.len(),
        names.join(", "),
        if bad.len() > 5 { ", ..." } else { "" }
    )
}

fn write_batch_report(path: &Path, report: &BatchReport) -> anyhow::Result<()> {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
        let text = report.csv();
        cubist_io::write_atomically(path, |w| w.write_all(text.as_bytes()))
            .with_context(|| format!("writing the report {}", path.display()))
    } else {
        super::write_report(path, report)
    }
}

/// A scan's record before it runs.
fn record(batch: &Batch, p: &Planned, status: ScanStatus) -> ScanRecord {
    let scan = &batch.scans[p.scan];
    ScanRecord {
        scan: scan.id.clone(),
        output: scan.output.clone(),
        shard: p.shard,
        faces: p.faces,
        peak_estimate_bytes: p.peak_bytes,
        status,
        error: None,
        wall_s: 0.0,
        cpu_s: None,
        peak_rss_bytes: None,
        warnings: Vec::new(),
        stages: Vec::new(),
    }
}

/// What a worker tells the batch.
enum Event {
    /// Scan (index in the run order) entered a stage.
    Stage(usize, String),
    /// Scan finished: its exit status text (when not success) and its standard error.
    Exited(usize, Option<String>, String),
}

/// A worker's result file: the run report, or the error.
#[derive(serde::Deserialize)]
struct WorkerResult {
    error: Option<String>,
    #[serde(default)]
    stages: Vec<StageReport>,
    #[serde(default)]
    wall_s: f64,
    cpu_s: Option<f64>,
    peak_rss_bytes: Option<u64>,
    #[serde(default)]
    warnings: Vec<String>,
}

struct Running {
    order: usize,
    estimate: u64,
    // Held open so the worker sees the batch alive; dropping it tells the worker to stop.
    _stdin: std::process::ChildStdin,
    result: PathBuf,
    started: Instant,
}

fn execute(
    args: &Args,
    batch: &Batch,
    plan: &Plan,
    shard: Option<Shard>,
    budget: Budget,
    threads: usize,
    ctx: &Context,
) -> anyhow::Result<Vec<ScanRecord>> {
    let order = plan.run_order(shard);
    let total = order.len();
    let mut records: Vec<ScanRecord> =
        order.iter().map(|p| record(batch, p, ScanStatus::NotStarted)).collect();
    let mut pending: Vec<usize> = Vec::new();
    for (i, p) in order.iter().enumerate() {
        if cubist_pipeline::stamp::is_up_to_date(&batch.scans[p.scan].config) {
            records[i].status = ScanStatus::UpToDate;
        } else if !budget.admits(p.peak_bytes) {
            records[i].status = ScanStatus::Failed;
            records[i].error = Some(format!(
                "its estimated peak memory, {} MiB for {} faces, is over the budget of {} MiB; raise --memory",
                p.peak_bytes >> 20,
                p.faces,
                budget.bytes >> 20
            ));
        } else {
            pending.push(i);
        }
    }
    let mut done = total - pending.len();
    let results = tempfile::Builder::new()
        .prefix(".cubist-batch-")
        .tempdir()
        .context("making a folder for the workers' results")?;
    let exe = std::env::current_exe().context("finding the cubist binary to run the scans")?;
    let (tx, rx) = mpsc::channel::<Event>();
    let mut running: Vec<Running> = Vec::new();
    let mut stages: Vec<String> = vec![String::new(); total];
    let mut stop = records.iter().any(|r| r.status == ScanStatus::Failed) && !args.keep_going;
    let mut bar = ctx.bar("batch");
    let show = |bar: &mut crate::progress::Bar, done: usize, running: &[Running], stages: &[String]| {
        bar.set(done as u64, Some(total as u64), || {
            let now: Vec<String> = running
                .iter()
                .map(|r| format!("{} {}", short(&records_id(batch, &order, r.order)), stages[r.order]))
                .collect();
            now.join(", ")
        });
    };
    loop {
        // After a failure without --keep-going, nothing more starts.
        while let Some(k) = (!stop).then(|| next(&budget, &pending, &running, &order)).flatten() {
            let i = pending.remove(k);
            let scan = &batch.scans[order[i].scan];
            let result = results.path().join(format!("{i}.json"));
            let child = spawn_worker(&exe, args, &scan.id, &result, threads)
                .with_context(|| format!("starting the worker of {}", scan.id))?;
            running.push(watch(child, i, order[i].peak_bytes, result, &tx)?);
        }
        if running.is_empty() {
            break;
        }
        match rx.recv_timeout(Duration::from_millis(250)) {
            Ok(Event::Stage(i, stage)) => stages[i] = stage,
            Ok(Event::Exited(i, status, stderr)) => {
                let Some(pos) = running.iter().position(|r| r.order == i) else { continue };
                let r = running.swap_remove(pos);
                let rec = &mut records[i];
                collect(rec, &r, status, &stderr);
                done += 1;
                if rec.status == ScanStatus::Failed && !args.keep_going {
                    stop = true;
                }
                if !ctx.quiet && !ctx.show_progress() {
                    let what = match &rec.error {
                        Some(e) => format!("failed: {e}"),
                        None => format!("done in {}", super::run::seconds(rec.wall_s)),
                    };
                    bar.suspend(|| eprintln!("[{done}/{total}] {} {what}", rec.scan));
                } else if let Some(e) = &rec.error {
                    let line = format!("error: {}: {e}", rec.scan);
                    bar.suspend(|| eprintln!("{line}"));
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        show(&mut bar, done, &running, &stages);
    }
    bar.finish();
    // Back in the batch's order (by name) for the report.
    records.sort_by(|a, b| a.scan.cmp(&b.scan));
    Ok(records)
}

/// The position in `pending` of the scan that may start now (see [`Budget::next_to_start`]).
fn next(budget: &Budget, pending: &[usize], running: &[Running], order: &[Planned]) -> Option<usize> {
    let waiting: Vec<u64> = pending.iter().map(|&i| order[i].peak_bytes).collect();
    let now: Vec<u64> = running.iter().map(|r| r.estimate).collect();
    budget.next_to_start(&waiting, &now)
}

fn records_id(batch: &Batch, order: &[Planned], i: usize) -> String {
    batch.scans[order[i].scan].id.clone()
}

/// The last path component, for the progress line.
fn short(id: &str) -> &str {
    id.rsplit('/').next().unwrap_or(id)
}

fn spawn_worker(
    exe: &Path,
    args: &Args,
    scan: &str,
    result: &Path,
    threads: usize,
) -> std::io::Result<Child> {
    let mut cmd = Command::new(exe);
    cmd.arg("batch").arg(&args.config).arg("--worker").arg(scan).arg("--worker-result").arg(result);
    cmd.arg("--threads").arg(threads.to_string());
    for s in &args.set {
        cmd.arg("--set").arg(s);
    }
    cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn()
}

/// Threads that turn the worker's stage lines and its exit into events.
fn watch(
    mut child: Child,
    i: usize,
    estimate: u64,
    result: PathBuf,
    tx: &mpsc::Sender<Event>,
) -> anyhow::Result<Running> {
    let (Some(stdin), Some(stdout), Some(mut stderr)) =
        (child.stdin.take(), child.stdout.take(), child.stderr.take())
    else {
        bail!("the worker's pipes were not opened");
    };
    let errors = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    let tx = tx.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Some(stage) = line.strip_prefix("stage ") {
                let _ = tx.send(Event::Stage(i, stage.to_owned()));
            }
        }
        let status = match child.wait() {
            Ok(s) if s.success() => None,
            Ok(s) => Some(s.to_string()),
            Err(e) => Some(e.to_string()),
        };
        let _ = tx.send(Event::Exited(i, status, errors.join().unwrap_or_default()));
    });
    Ok(Running { order: i, estimate, _stdin: stdin, result, started: Instant::now() })
}

/// Fills a scan's record from its worker's result file, exit status and standard error.
fn collect(rec: &mut ScanRecord, r: &Running, status: Option<String>, stderr: &str) {
    let parsed = std::fs::read(&r.result).ok().and_then(|b| serde_json::from_slice::<WorkerResult>(&b).ok());
    match parsed {
        Some(w) => {
            rec.stages = w.stages;
            rec.wall_s = w.wall_s;
            rec.cpu_s = w.cpu_s;
            rec.peak_rss_bytes = w.peak_rss_bytes;
            rec.warnings = w.warnings;
            match (w.error, status) {
                (None, None) => rec.status = ScanStatus::Done,
                (Some(e), _) => {
                    rec.status = ScanStatus::Failed;
                    rec.error = Some(e);
                }
                (None, Some(s)) => {
                    rec.status = ScanStatus::Failed;
                    rec.error = Some(format!("the worker ended with {s}"));
                }
            }
        }
        None => {
            rec.status = ScanStatus::Failed;
            rec.wall_s = r.started.elapsed().as_secs_f64();
            let tail: Vec<&str> =
                stderr.lines().rev().take(3).collect::<Vec<_>>().into_iter().rev().collect();
            rec.error = Some(format!(
                "the worker ended with {} and no result{}",
                status.as_deref().unwrap_or("success"),
                if tail.is_empty() { String::new() } else { format!(": {}", tail.join(" / ")) }
            ));
        }
    }
}

/// Prints a line per stage the worker enters, for the batch's progress bar.
struct StageLines;

impl Observer for StageLines {
    fn stage_started(&mut self, stage: Stage, computing: bool) {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "stage {}{}", stage.name(), if computing { "" } else { " (cached)" });
        let _ = out.flush();
    }
}

/// Exit status of a worker whose batch went away.
const ORPHANED_EXIT: i32 = 3;

/// `--worker SCAN`: runs one scan and writes its result; the exit status says whether it ran.
fn worker(args: &Args, scan_id: &str) -> anyhow::Result<()> {
    std::thread::spawn(|| {
        // The batch holds the other end; end of input means it is gone.
        let mut sink = [0u8; 64];
        while matches!(std::io::stdin().read(&mut sink), Ok(n) if n > 0) {}
        std::process::exit(ORPHANED_EXIT);
    });
    let result_path = args.worker_result.clone().context("--worker needs --worker-result")?;
    let outcome = (|| -> anyhow::Result<cubist_pipeline::RunReport> {
        let batch = Batch::load(&args.config, &args.set)?;
        let scan = batch.scan(scan_id).with_context(|| format!("no scan {scan_id} in the batch"))?;
        let report = cubist_pipeline::with_threads(args.threads, || {
            cubist_pipeline::run(&scan.config, &RunOptions::default(), &mut StageLines)
        })??;
        cubist_pipeline::stamp::record(&scan.config, &report.input_hash)?;
        Ok(report)
    })();
    let (json, failed) = match outcome {
        Ok(report) => (serde_json::to_value(&report)?, None),
        Err(e) => {
            let text = crate::error_text(&e);
            (serde_json::json!({ "error": text }), Some(e))
        }
    };
    super::write_report(&result_path, &json)?;
    match failed {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

fn emit_slurm(args: &Args, batch: &Batch, script: &Path, ctx: &Context) -> anyhow::Result<()> {
    let tasks = args.array.unwrap_or(DEFAULT_TASKS);
    if tasks == 0 {
        bail!("--array 0: the array job needs at least one task");
    }
    let plan = Plan::new(batch, tasks);
    let reports_dir = std::path::absolute(reports_dir(batch))?;
    std::fs::create_dir_all(&reports_dir)
        .with_context(|| format!("creating the reports folder {}", reports_dir.display()))?;
    let params = cubist_pipeline::slurm::ScriptParams {
        exe: std::env::current_exe().context("finding the cubist binary for the script")?,
        config: std::path::absolute(&args.config)?,
        set: args.set.clone(),
        tasks,
        partition: args.partition.clone(),
        time: args.time.clone(),
        mem: args.mem.clone(),
        largest_peak_bytes: plan.largest_peak(None),
        cpus_per_task: args.threads.unwrap_or(1),
        reports_dir: reports_dir.clone(),
        keep_going: true,
    };
    if let Some(m) = &args.mem
        && cubist_pipeline::slurm::slurm_mb(m).is_none()
    {
        bail!("--mem {m:?}: expected Slurm's syntax, a number with an optional K, M, G or T");
    }
    let text = cubist_pipeline::slurm::script(&params);
    cubist_io::write_atomically(script, |w| w.write_all(text.as_bytes()))
        .with_context(|| format!("writing the script {}", script.display()))?;
    let empty = (1..=tasks).filter(|&t| plan.entries.iter().all(|e| e.shard != t)).count();
    if !ctx.quiet {
        eprintln!(
            "wrote {}: {} scans in {tasks} tasks of {} MiB; reports in {}",
            script.display(),
            batch.scans.len(),
            cubist_pipeline::slurm::task_memory_mb(params.largest_peak_bytes),
            reports_dir.display()
        );
        if empty > 0 {
            ctx.note(&format!("{empty} of the {tasks} tasks have no scan (fewer scans than tasks)"));
        }
    }
    Ok(())
}

/// Where the Slurm tasks write their shard reports and logs.
fn reports_dir(batch: &Batch) -> PathBuf {
    batch.output_dir().join("slurm")
}

fn summarize(args: &Args, batch: &Batch, ctx: &Context) -> anyhow::Result<()> {
    let dir = reports_dir(batch);
    let mut found: std::collections::BTreeMap<usize, Vec<(usize, PathBuf)>> = Default::default();
    if let Ok(rd) = std::fs::read_dir(&dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let parsed = name
                .strip_prefix("shard-")
                .and_then(|r| r.strip_suffix(".json"))
                .and_then(|r| r.split_once("-of-"))
                .and_then(|(i, n)| Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
            if let Some((i, n)) = parsed {
                found.entry(n).or_default().push((i, e.path()));
            }
        }
    }
    let count = match args.array {
        Some(n) => n,
        None => match found.keys().collect::<Vec<_>>().as_slice() {
            [] => {
                bail!("no shard reports (shard-I-of-N.json) in {}: have the Slurm tasks run?", dir.display())
            }
            [n] => **n,
            many => bail!(
                "{} holds the reports of runs with {} shards; say which with --array N",
                dir.display(),
                many.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(" and ")
            ),
        },
    };
    let mut shards = Vec::new();
    for (_, path) in found.remove(&count).unwrap_or_default() {
        let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
        let r: BatchReport = serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not a batch report", path.display()))?;
        shards.push(r);
    }
    let plan = Plan::new(batch, count);
    let expected: Vec<ScanRecord> =
        plan.entries.iter().map(|p| record(batch, p, ScanStatus::Missing)).collect();
    let merged =
        BatchReport::merge(shards, &expected, batch.config.path.clone()).map_err(anyhow::Error::msg)?;
    let out = args.report.clone().unwrap_or_else(|| dir.join("batch-report.json"));
    write_batch_report(&out, &merged)?;
    if !ctx.quiet {
        eprint!("{}", table(&merged));
        eprintln!("wrote {}", out.display());
    }
    finish(&merged)
}

/// The summary table: a line per scan, then the totals.
fn table(r: &BatchReport) -> String {
    let width = r.scans.iter().map(|s| s.scan.len()).max().unwrap_or(4).clamp(4, 48);
    let mut out = format!(
        "{:<width$} {:<11} {:>9} {:>9} {:>6} {:>8}  {}\n",
        "scan", "status", "faces", "wall", "MiB", "computed", "error"
    );
    for s in &r.scans {
        let computed = s.stages.iter().filter(|st| st.cache.computed()).count();
        let mib = s.peak_rss_bytes.map_or_else(|| "-".to_owned(), |b| (b >> 20).to_string());
        let wall = if s.stages.is_empty() { "-".to_owned() } else { super::run::seconds(s.wall_s) };
        out.push_str(&format!(
            "{:<width$} {:<11} {:>9} {:>9} {:>6} {:>8}  {}\n",
            s.scan,
            s.status.name(),
            s.faces,
            wall,
            mib,
            if s.stages.is_empty() { "-".to_owned() } else { computed.to_string() },
            s.error.as_deref().unwrap_or("")
        ));
    }
    let n = |st| r.count(st);
    out.push_str(&format!(
        "{} scans{}: {} done, {} up to date, {} failed{}{} in {} ({} jobs, budget {} MiB)\n",
        r.scans.len(),
        r.shard.map_or_else(String::new, |s| format!(" (shard {s})")),
        n(ScanStatus::Done),
        n(ScanStatus::UpToDate),
        n(ScanStatus::Failed),
        match n(ScanStatus::NotStarted) {
            0 => String::new(),
            k => format!(", {k} not started"),
        },
        match n(ScanStatus::Missing) {
            0 => String::new(),
            k => format!(", {k} missing"),
        },
        super::run::seconds(r.wall_s),
        r.jobs,
        r.memory_budget_bytes >> 20
    ));
    out
}
