//! Reads a mesh, decimates it, writes the coarse mesh (and optionally the history), and prints
//! one JSON line with the time of the decimation call alone and the report:
//!
//! ```text
//! cargo run --release -p cubist-decimate --example decimate_file -- IN OUT (--faces N | --ratio R | --max-error E) [--history FILE] [--lock-boundary] [--exact-greedy] [--repeat N]
//! ```
//!
//! `--repeat N` decimates N times in the same process and adds `warm_seconds`, the last call's
//! time (and the fastest and the median of the calls after the first, which compare two builds
//! on a noisy host better than single calls do): the first call of a process pays for the first touch of every page it allocates
//! (about a quarter of its time on this machine's virtual machine, where zeroing fresh pages
//! is slow), later calls reuse pages the allocator already has. A library user decimating
//! many meshes in one process sees the warm time, a command-line user the first.
//! `calls_seconds` lists every call's time in order.
//!
//! `scripts/compare_decimation.py` runs this; `cubist decimate` prints the same line.

use std::path::PathBuf;
use std::time::Instant;

use cubist_decimate::{Params, decimate};

/// The allocator of the `cubist` binary, so that this measures what `cubist decimate` does.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: decimate_file IN OUT (--faces N | --ratio R | --max-error E) [--history FILE] [--lock-boundary] [--max-normal-turn-deg D] [--min-quality Q] [--boundary-weight W] [--no-optimal-placement] [--no-polish] [--exact-greedy] [--repeat N]";
    let input = PathBuf::from(args.next().ok_or(usage)?);
    let output = PathBuf::from(args.next().ok_or(usage)?);
    let mut params = Params::default();
    let mut history_path = None;
    let mut repeat = 1usize;
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or(format!("{flag} needs a value"));
        match flag.as_str() {
            "--faces" => params.target_faces = Some(value()?.parse()?),
            "--ratio" => params.target_ratio = Some(value()?.parse()?),
            "--max-error" => params.max_error_rel = Some(value()?.parse()?),
            "--history" => history_path = Some(PathBuf::from(value()?)),
            "--lock-boundary" => params.lock_boundary = true,
            "--max-normal-turn-deg" => params.max_normal_turn_deg = value()?.parse()?,
            "--min-quality" => params.min_quality = value()?.parse()?,
            "--boundary-weight" => params.boundary_weight = value()?.parse()?,
            "--no-optimal-placement" => params.optimal_placement = false,
            "--no-polish" => params.polish = false,
            "--exact-greedy" => params.exact_greedy = true,
            "--repeat" => repeat = value()?.parse()?,
            _ => return Err(format!("unknown argument {flag}\n{usage}").into()),
        }
    }
    let mesh = cubist_io::read_mesh(&input)?;
    let (start, cpu_start) = (Instant::now(), cpu_seconds());
    let mut out = decimate(&mesh, &params, &mut |_, _| {})?;
    let seconds = start.elapsed().as_secs_f64();
    let cpu = cpu_seconds().zip(cpu_start).map(|(b, a)| b - a);
    let mut warm_calls = Vec::new();
    for _ in 1..repeat.max(1) {
        drop(out);
        let start = Instant::now();
        out = decimate(&mesh, &params, &mut |_, _| {})?;
        warm_calls.push(start.elapsed().as_secs_f64());
    }
    let warm = warm_calls.last().copied();
    let calls: Vec<f64> = std::iter::once(seconds).chain(warm_calls.iter().copied()).collect();
    warm_calls.sort_by(f64::total_cmp);
    let warm_min = warm_calls.first().copied();
    let warm_median = warm_calls.get(warm_calls.len() / 2).copied();
    cubist_io::write_mesh(&output, &out.coarse, &cubist_io::WriteOptions::default())?;
    if let Some(path) = history_path {
        let file = std::io::BufWriter::new(std::fs::File::create(&path)?);
        out.history.write_to(file)?;
    }
    let line = serde_json::json!({
        "decimate_seconds": seconds,
        "decimate_cpu_seconds": cpu,
        "warm_seconds": warm,
        "warm_min_seconds": warm_min,
        "warm_median_seconds": warm_median,
        "calls_seconds": calls,
        "report": out.report,
    });
    println!("{line}");
    Ok(())
}

/// User + system CPU time of this process from `/proc/self/stat` (Linux; 10 ms ticks), which
/// unlike the wall clock does not count time spent waiting for a core on a loaded machine.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}
