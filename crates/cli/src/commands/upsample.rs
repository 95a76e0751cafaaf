//! `cubist upsample --history H --coarse-deformed C OUT`: carry a deformation of the coarse
//! mesh back to every vertex of the full mesh by affine vertex splits.

use std::path::PathBuf;

use anyhow::Context as _;
use cubist_mesh::{History, TriMesh};

use crate::progress::Context;

/// Arguments of `cubist upsample`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The collapse history written by `cubist decimate --history`.
    #[arg(long, value_name = "FILE")]
    pub history: PathBuf,
    /// The deformed (e.g. stylized) coarse mesh: the decimated mesh's faces and vertex order.
    #[arg(long = "coarse-deformed", value_name = "FILE")]
    pub coarse_deformed: PathBuf,
    /// The full-resolution result to write.
    pub output: PathBuf,
    /// The undeformed coarse mesh, for a history that does not record the coarse rest
    /// positions (those written by `cubist decimate` do).
    #[arg(long = "coarse-rest", value_name = "FILE")]
    pub coarse_rest: Option<PathBuf>,
    /// Full-resolution stylization iterations after upsampling (0: none).
    #[arg(long, default_value_t = 0)]
    pub refine: usize,
    /// The refinement stops earlier once reldV (the step's largest move relative to the largest
    /// displacement) falls below this.
    #[arg(long = "refine-tolerance", value_name = "T", default_value_t = cubist_pipeline::spec::DEFAULT_REFINE_TOLERANCE)]
    pub refine_tolerance: f64,
    /// Cubeness weight of the refinement iterations (the value the coarse mesh was stylized with).
    #[arg(long, default_value_t = cubist_stylize::Params::default().lambda)]
    pub lambda: f64,
}

/// Runs `cubist upsample`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    cubist_io::Format::from_path(&args.output)?;
    let mut plan = cubist_io::FilePlan::new()
        .reads("history", &args.history)
        .reads("deformed coarse mesh", &args.coarse_deformed);
    if let Some(p) = &args.coarse_rest {
        plan = plan.reads("coarse rest mesh", p);
    }
    plan.writes("output mesh", &args.output).prepare()?;
    let bytes = cubist_io::read_file(&args.history)?;
    let history = History::from_bytes(&bytes).with_context(|| format!("{}", args.history.display()))?;
    let deformed = super::read_surface(&args.coarse_deformed, "upsample")?;
    let rest = match (&args.coarse_rest, history.coarse_positions()) {
        (Some(p), _) => super::read_surface(p, "upsample")?,
        (None, Some(positions)) => {
            if positions.len() != deformed.n_vertices() {
                anyhow::bail!(
                    "{}: {} vertices, but the history's coarse mesh has {}",
                    args.coarse_deformed.display(),
                    deformed.n_vertices(),
                    positions.len()
                );
            }
            TriMesh::new(positions.to_vec(), deformed.faces().to_vec())
                .with_context(|| format!("{}: coarse rest positions", args.history.display()))?
        }
        (None, None) => anyhow::bail!(
            "{}: the history does not record the coarse rest positions; pass --coarse-rest",
            args.history.display()
        ),
    };
    let mut bar = ctx.bar("upsample");
    let started = std::time::Instant::now();
    let out = cubist_upsample::upsample(
        &history,
        &rest,
        deformed.positions(),
        &Default::default(),
        &mut |done, total| {
            bar.set(done as u64, Some(total as u64), String::new);
        },
    )
    .with_context(|| {
        format!("upsampling {} with {}", args.coarse_deformed.display(), args.history.display())
    })?;
    bar.finish();
    let n_splits = out.report.n_splits;
    let mut mesh = out.into_mesh().context("the upsampled positions")?;
    if args.refine > 0 {
        let full_rest = history.full_mesh(&rest).with_context(|| format!("{}", args.history.display()))?;
        let refine =
            cubist_pipeline::spec::RefineSpec { iterations: args.refine, tolerance: args.refine_tolerance };
        let params = refine.params(&cubist_stylize::Params { lambda: args.lambda, ..Default::default() });
        let mut bar = ctx.bar("refine");
        let refined = cubist_pipeline::stages::refine(&full_rest, mesh.positions(), &params, &mut |info| {
            bar.set(info.iteration as u64, Some(args.refine as u64), String::new);
            std::ops::ControlFlow::Continue(())
        })
        .context("refining at full resolution")?;
        bar.finish();
        mesh = mesh.with_positions(refined.positions).context("the refined positions")?;
    }
    let seconds = started.elapsed().as_secs_f64();
    cubist_io::write_mesh(&args.output, &mesh, &cubist_io::WriteOptions::default())?;
    if !ctx.quiet {
        eprintln!(
            "upsampled {} -> {} vertices ({n_splits} splits) in {seconds:.2} s",
            deformed.n_vertices(),
            mesh.n_vertices()
        );
    }
    Ok(())
}
