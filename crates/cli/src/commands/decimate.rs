//! `cubist decimate IN OUT (--faces N | --ratio R | --max-error E) [--history FILE]`:
//! quadric edge-collapse decimation that records every collapse.

use std::path::PathBuf;

use anyhow::Context as _;

use crate::progress::Context;

/// Arguments of `cubist decimate`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("target").required(true).multiple(true).args(["faces", "ratio", "max_error"])))]
pub struct Args {
    /// The mesh to decimate (OBJ, PLY or STL).
    pub input: PathBuf,
    /// The coarse mesh to write; its vertex order is the history's coarse numbering.
    pub output: PathBuf,
    /// Stop at this many faces.
    #[arg(long)]
    pub faces: Option<usize>,
    /// Stop at this fraction of the input's faces, in [0, 1].
    #[arg(long)]
    pub ratio: Option<f64>,
    /// Refuse collapses whose error exceeds this fraction of the bounding-box diagonal.
    #[arg(long = "max-error", value_name = "E")]
    pub max_error: Option<f64>,
    /// Write the collapse history here (binary, versioned), for `cubist upsample`.
    #[arg(long, value_name = "FILE")]
    pub history: Option<PathBuf>,
    /// Keep boundary vertices where they are.
    #[arg(long)]
    pub lock_boundary: bool,
    /// Keep the quadric positions: skip the final fit of the coarse vertices to the input
    /// surface (which lowers the mean distance by 20-35 % and makes every level of the history
    /// but the last meet the guards exactly, see `cubist_decimate::Params::polish`).
    #[arg(long)]
    pub no_polish: bool,
    /// Always collapse the cheapest edge of the whole mesh, as \[GH97\]. By default a mesh of
    /// 2^17 vertices or more is first decimated in local rounds, cell by cell, which is faster
    /// and as close to the input (see `cubist_decimate::Params::exact_greedy`).
    #[arg(long)]
    pub exact_greedy: bool,
    /// Decimate the mesh exactly as read. By default it is cleaned first (degenerate and
    /// duplicate faces and unreferenced vertices dropped), and the history's full
    /// resolution is the cleaned mesh (identical to the input when nothing needed cleaning).
    #[arg(long)]
    pub no_clean: bool,
    /// Write the decimation report as JSON.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Fail, writing nothing, when the result is suspect (the target missed).
    #[arg(long)]
    pub strict: bool,
}

/// Runs `cubist decimate`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    cubist_io::Format::from_path(&args.output)?;
    cubist_io::FilePlan::new()
        .reads("input mesh", &args.input)
        .writes("output mesh", &args.output)
        .writes_opt("history", args.history.as_ref())
        .writes_opt("report", args.report.as_ref())
        .prepare()?;
    let params = cubist_decimate::Params {
        target_faces: args.faces,
        target_ratio: args.ratio,
        max_error_rel: args.max_error,
        lock_boundary: args.lock_boundary,
        polish: !args.no_polish,
        exact_greedy: args.exact_greedy,
        ..cubist_decimate::Params::default()
    };
    params.validate().context("invalid decimation target")?;
    let mut mesh = super::read_surface(&args.input, "decimate")?;
    if !args.no_clean {
        mesh = super::clean_for_stage(&mesh, &args.input, "the full resolution", ctx);
    }
    let mut bar = ctx.bar("decimate");
    let started = std::time::Instant::now();
    let mut out = cubist_decimate::decimate(&mesh, &params, &mut |done, total| {
        bar.set(done as u64, Some(total as u64), String::new);
    })
    .with_context(|| format!("decimating {}", args.input.display()))?;
    bar.finish();
    let seconds = started.elapsed().as_secs_f64();
    let r = &out.report;
    let warnings: Vec<String> =
        r.shortfall_on(&mesh).map(|s| format!("{}: {s}", args.input.display())).into_iter().collect();
    for w in &warnings {
        ctx.warn(w);
    }
    super::fail_if_strict(args.strict, &warnings)?;
    if r.kept_input() {
        ctx.note(&format!(
            "{} has {} faces, at or below the target of {}: kept as it is",
            args.input.display(),
            r.input_faces,
            r.target_faces
        ));
    }
    // With the coarse rest positions the history file alone, plus any deformed copy of the
    // coarse mesh, is enough for `cubist upsample`.
    out.history.set_coarse_positions(out.coarse.positions()).context("recording the coarse positions")?;
    cubist_io::write_mesh(&args.output, &out.coarse, &cubist_io::WriteOptions::default())?;
    if let Some(h) = &args.history {
        cubist_io::write_atomically(h, |w| out.history.write_to(w).map_err(std::io::Error::other))
            .with_context(|| format!("writing the history {}", h.display()))?;
    }
    if let Some(path) = &args.report {
        let mut doc = serde_json::to_value(&out.report).context("serialising the report")?;
        doc["seconds"] = serde_json::json!(seconds);
        doc["warnings"] = serde_json::json!(warnings);
        super::write_report(path, &doc)?;
    }
    if !ctx.quiet {
        let r = &out.report;
        eprintln!(
            "decimated {} -> {} faces ({} collapses, max error {:.3e} of the diagonal, stopped: {:?}) in {seconds:.2} s",
            r.input_faces, r.faces, r.collapses, r.max_error_rel, r.stop
        );
    }
    Ok(())
}
