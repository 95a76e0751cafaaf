//! `cubist stylize IN OUT [--lambda L] [--config FILE] [--lambda-map FILE] [--report FILE]`:
//! cubic stylization of a whole mesh at its own resolution.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::progress::Context;

/// Arguments of `cubist stylize`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mesh to stylize (OBJ, PLY or STL).
    pub input: PathBuf,
    /// The stylized mesh to write (same vertex order and faces as the cleaned input).
    pub output: PathBuf,
    /// Cubeness weight; overrides the config file's value.
    #[arg(long)]
    pub lambda: Option<f64>,
    /// A TOML file whose `[stylize]` table (or, without one, the whole file) holds the
    /// stylization parameters: lambda, axis_weights, orientation, regions, handles, ...
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// A painted per-vertex lambda: a text file with one number per vertex, one per line.
    #[arg(long, value_name = "FILE")]
    pub lambda_map: Option<PathBuf>,
    /// Count negative cotangent weights as zero: recommended on decimated meshes, whose
    /// obtuse triangles otherwise make the ARAP energy unbounded below (spikes).
    #[arg(long)]
    pub nonnegative_weights: bool,
    /// Write the run's report (iterations, energies, timings) as JSON.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
}

/// Reads stylization parameters from a TOML config.
fn read_params(path: &Path) -> anyhow::Result<cubist_stylize::Params> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let doc: toml::Table = toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let table = match doc.get("stylize") {
        Some(toml::Value::Table(t)) => t.clone(),
        Some(_) => anyhow::bail!("{}: `stylize` must be a table", path.display()),
        None => doc,
    };
    table.try_into().map_err(|e: toml::de::Error| anyhow::anyhow!("{}: [stylize]: {e}", path.display()))
}

/// Reads a painted lambda map: one finite number `>= 0` per line, blank lines and `#`
/// comments ignored.
fn read_lambda_map(path: &Path, n_vertices: usize) -> anyhow::Result<Vec<f64>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let mut values = Vec::with_capacity(n_vertices);
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let v: f64 = line.parse().map_err(|_| {
            anyhow::anyhow!("{}: line {}: expected a number, found '{line}'", path.display(), i + 1)
        })?;
        if !(v.is_finite() && v >= 0.0) {
            anyhow::bail!("{}: line {}: lambda must be finite and >= 0, got {v}", path.display(), i + 1);
        }
        values.push(v);
    }
    if values.len() != n_vertices {
        anyhow::bail!("{}: {} values for a mesh of {n_vertices} vertices", path.display(), values.len());
    }
    Ok(values)
}

/// Runs `cubist stylize`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    cubist_io::Format::from_path(&args.output)?;
    let mut params = match &args.config {
        Some(p) => read_params(p)?,
        None => cubist_stylize::Params::default(),
    };
    if let Some(l) = args.lambda {
        params.lambda = l;
    }
    params.nonnegative_weights |= args.nonnegative_weights;
    let input = cubist_io::read_mesh(&args.input)?;
    let mesh = super::clean_for_stage(&input, &args.input, "the output", ctx);
    if let Some(p) = &args.lambda_map {
        params.lambda_map = Some(read_lambda_map(p, mesh.n_vertices())?);
    }
    let stylizer = cubist_stylize::Stylizer::new(&mesh, &params)
        .with_context(|| format!("preparing to stylize {}", args.input.display()))?;
    let bar = ctx.bar(params.max_iterations as u64, "stylize");
    let out = stylizer
        .run(None, &mut |info| {
            bar.set_position(info.iteration as u64);
            bar.set_message(format!("reldV {:.2e}", info.reldv));
            ControlFlow::Continue(())
        })
        .with_context(|| format!("stylizing {}", args.input.display()))?;
    bar.finish_and_clear();
    let result = mesh.with_positions(out.positions).context("the stylized positions")?;
    cubist_io::write_mesh(&args.output, &result, &cubist_io::WriteOptions::default())?;
    if let Some(r) = &args.report {
        super::write_report(r, &out.report)?;
    }
    if !ctx.quiet {
        let r = &out.report;
        eprintln!(
            "stylized {} vertices: {} iterations, reldV {:.2e}, energy {:.4} (ARAP {:.4} + cubeness {:.4}){} in {:.2} s",
            r.vertices,
            r.iterations,
            r.reldv,
            r.energy,
            r.energy_arap,
            r.energy_cubeness,
            if r.converged { "" } else { ", not converged" },
            r.seconds.total
        );
    }
    Ok(())
}
