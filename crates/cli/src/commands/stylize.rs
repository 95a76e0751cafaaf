//! `cubist stylize IN OUT [--lambda L] [--config FILE] [--lambda-map FILE] [--labels FILE]
//! [--report FILE]`: cubic stylization of a whole mesh at its own resolution.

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
    /// Cubeness weight, a finite number >= 0 (useful 0 to about 1); overrides the config
    /// file's value.
    #[arg(long, value_parser = parse_lambda_arg, allow_negative_numbers = true)]
    pub lambda: Option<f64>,
    /// A TOML file whose `[stylize]` table (or, without one, the whole file) holds the
    /// stylization parameters: lambda, axis_weights, orientation, regions, handles, ...
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// A painted per-vertex lambda: a text file with one number per vertex, one per line.
    #[arg(long, value_name = "FILE")]
    pub lambda_map: Option<PathBuf>,
    /// Per-vertex region labels (a segmentation): a text file with one non-negative integer
    /// per vertex, one per line, for regions with `select = { label = N }`.
    #[arg(long, value_name = "FILE")]
    pub labels: Option<PathBuf>,
    /// Count negative cotangent weights as zero: recommended on decimated meshes, whose
    /// obtuse triangles otherwise make the ARAP energy unbounded below (spikes).
    #[arg(long)]
    pub nonnegative_weights: bool,
    /// The defaults for a decimated mesh, as the pipeline's stylize stage uses them
    /// (non-negative weights, Anderson acceleration), for what `--config` leaves out.
    #[arg(long)]
    pub decimated: bool,
    /// Write the run's report (iterations, energies, timings, warnings) as JSON.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Fail, writing nothing, when the result is suspect (not converged, local steps
    /// unconverged, lambda above the useful range).
    #[arg(long)]
    pub strict: bool,
}

/// Reads a text file the user gave (only regular files, see [`cubist_io::read_file`]).
fn read_text(path: &Path) -> anyhow::Result<String> {
    String::from_utf8(cubist_io::read_file(path)?).map_err(|e| {
        anyhow::anyhow!(
            "{}: not text (invalid UTF-8 at byte {})",
            path.display(),
            e.utf8_error().valid_up_to()
        )
    })
}

/// Reads stylization parameters from a TOML config.
/// The `[stylize]` table of `path` (or the whole file), with the decimated-mesh defaults for
/// what it leaves out when `decimated`.
fn read_params(path: Option<&Path>, decimated: bool) -> anyhow::Result<cubist_stylize::Params> {
    let table = match path {
        None => toml::Table::new(),
        Some(path) => {
            let text = read_text(path)?;
            let doc: toml::Table =
                toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            match doc.get("stylize") {
                Some(toml::Value::Table(t)) => t.clone(),
                Some(_) => anyhow::bail!("{}: `stylize` must be a table", path.display()),
                None => doc,
            }
        }
    };
    let mut params: cubist_stylize::Params = table.clone().try_into().map_err(|e: toml::de::Error| {
        anyhow::anyhow!("{}: [stylize]: {e}", path.map_or_else(String::new, |p| p.display().to_string()))
    })?;
    if decimated {
        cubist_pipeline::config::apply_decimated_defaults(&mut params, |key| table.contains_key(key));
    }
    Ok(params)
}

/// Reads one value per vertex, one per line, blank lines and `#` comments ignored; `parse`
/// turns a line into a value or says what it expected.
fn read_per_vertex<T>(
    path: &Path,
    n_vertices: usize,
    parse: impl Fn(&str) -> Result<T, String>,
) -> anyhow::Result<Vec<T>> {
    let text = read_text(path)?;
    let mut values = Vec::with_capacity(n_vertices);
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        values.push(parse(line).map_err(|e| anyhow::anyhow!("{}: line {}: {e}", path.display(), i + 1))?);
    }
    if values.len() != n_vertices {
        anyhow::bail!("{}: {} values for a mesh of {n_vertices} vertices", path.display(), values.len());
    }
    Ok(values)
}

/// A painted lambda: a finite number `>= 0`.
fn parse_lambda(line: &str) -> Result<f64, String> {
    match line.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        Ok(v) => Err(format!("lambda must be finite and >= 0, got {v}")),
        Err(_) => Err(format!("expected a number, found '{line}'")),
    }
}

/// A region label: a non-negative integer.
fn parse_label(line: &str) -> Result<u32, String> {
    line.parse::<u32>().map_err(|_| format!("expected a non-negative integer label, found '{line}'"))
}

/// `--lambda`: a finite number >= 0 (anything else cannot be meant).
fn parse_lambda_arg(s: &str) -> Result<f64, String> {
    parse_lambda(s.trim())
}

/// Runs `cubist stylize`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    cubist_io::Format::from_path(&args.output)?;
    let mut plan = cubist_io::FilePlan::new().reads("input mesh", &args.input);
    for (role, path) in [("config", &args.config), ("lambda map", &args.lambda_map), ("labels", &args.labels)]
    {
        if let Some(p) = path {
            plan = plan.reads(role, p);
        }
    }
    plan.writes("output mesh", &args.output).writes_opt("report", args.report.as_ref()).prepare()?;
    let mut params = read_params(args.config.as_deref(), args.decimated)?;
    if let Some(l) = args.lambda {
        params.lambda = l;
    }
    params.nonnegative_weights |= args.nonnegative_weights;
    let input = super::read_surface(&args.input, "stylize")?;
    let mesh = super::clean_for_stage(&input, &args.input, "the output", ctx);
    if let Some(p) = &args.lambda_map {
        params.lambda_map = Some(read_per_vertex(p, mesh.n_vertices(), parse_lambda)?);
    }
    if let Some(p) = &args.labels {
        params.labels = Some(read_per_vertex(p, mesh.n_vertices(), parse_label)?);
    }
    let stylizer = cubist_stylize::Stylizer::new(&mesh, &params)
        .with_context(|| format!("preparing to stylize {}", args.input.display()))?;
    let mut warnings = params.warnings();
    for w in &warnings {
        ctx.warn(w);
    }
    let mut bar = ctx.bar("stylize");
    let tolerance = params.reldv_tolerance;
    let out = stylizer
        .run(None, &mut |info| {
            bar.set(info.iteration as u64, None, || {
                format!(
                    "iteration {}, reldV {:.2e} (stops below {tolerance:.1e}), energy {:.5}",
                    info.iteration, info.reldv, info.energy
                )
            });
            ControlFlow::Continue(())
        })
        .with_context(|| format!("stylizing {}", args.input.display()))?;
    bar.finish();
    for w in out.report.warnings(&params) {
        ctx.warn(&format!("{}: {w}", args.input.display()));
        warnings.push(w);
    }
    super::fail_if_strict(args.strict, &warnings)?;
    let result = mesh.with_positions(out.positions).context("the stylized positions")?;
    cubist_io::write_mesh(&args.output, &result, &cubist_io::WriteOptions::default())?;
    if let Some(r) = &args.report {
        let mut doc = serde_json::to_value(&out.report).context("serialising the report")?;
        doc["warnings"] = serde_json::json!(warnings);
        super::write_report(r, &doc)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_vertex_files_parse_and_name_the_bad_line() {
        let dir = std::env::temp_dir().join(format!("cubist-labels-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("labels.txt");
        std::fs::write(&good, "0\n# a comment\n1 # inline\n\n2\n").unwrap();
        assert_eq!(read_per_vertex(&good, 3, parse_label).unwrap(), vec![0, 1, 2]);
        assert!(read_per_vertex(&good, 4, parse_label).unwrap_err().to_string().contains("3 values"));
        let bad = dir.join("bad.txt");
        std::fs::write(&bad, "0\n-1\n").unwrap();
        let e = read_per_vertex(&bad, 2, parse_label).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("label"), "{e}");
        std::fs::write(&bad, "0.5\nnan\n").unwrap();
        let e = read_per_vertex(&bad, 2, parse_lambda).unwrap_err().to_string();
        assert!(e.contains("line 2"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
