//! `cubist convert IN OUT [--clean] [--weld TOL] [--ascii]`: read any supported format,
//! optionally clean, write another (chosen by OUT's extension).

use std::path::PathBuf;

use cubist_io::{PlyEncoding, StlEncoding};
use cubist_mesh::{CleanParams, Weld, clean};

use crate::progress::Context;

/// Arguments of `cubist convert`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mesh to read (OBJ, PLY or STL).
    pub input: PathBuf,
    /// The mesh to write; the extension (.obj, .ply, .stl) picks the format.
    pub output: PathBuf,
    /// Drop degenerate and duplicate faces and unreferenced vertices.
    #[arg(long)]
    pub clean: bool,
    /// Also weld vertices closer than TOL times the bounding-box diagonal (0 welds only
    /// bit-identical positions); implies --clean. Triangle soups from STL need it.
    #[arg(long, value_name = "TOL")]
    pub weld: Option<f64>,
    /// Write PLY and STL as text instead of binary.
    #[arg(long)]
    pub ascii: bool,
    /// Write a mesh without faces (a point set) instead of refusing it.
    #[arg(long)]
    pub keep_points: bool,
}

/// Runs `cubist convert`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    let weld = match args.weld {
        None => Weld::Off,
        Some(t) if !(t.is_finite() && t >= 0.0) => {
            anyhow::bail!("--weld: tolerance must be a finite number >= 0, got {t}")
        }
        Some(0.0) => Weld::Exact,
        Some(t) => Weld::Relative(t),
    };
    // Fail on a bad output extension or path before reading a large input.
    cubist_io::Format::from_path(&args.output)?;
    cubist_io::FilePlan::new()
        .reads("input mesh", &args.input)
        .writes("output mesh", &args.output)
        .prepare()?;
    let mut mesh = cubist_io::read_mesh(&args.input)?;
    if !args.keep_points {
        cubist_io::require_faces(&mesh, &args.input, "convert (pass --keep-points to write its vertices)")?;
    }
    if args.clean || args.weld.is_some() {
        let cleaned = clean(&mesh, &CleanParams { weld });
        if !ctx.quiet {
            let r = &cleaned.report;
            eprintln!(
                "cleaned: {} welded vertices, {} degenerate faces, {} duplicate faces, {} unreferenced vertices removed",
                r.welded_vertices, r.degenerate_faces, r.duplicate_faces, r.unreferenced_vertices
            );
        }
        mesh = cleaned.mesh;
    }
    let opts = if args.ascii {
        cubist_io::WriteOptions { ply_encoding: PlyEncoding::Ascii, stl_encoding: StlEncoding::Ascii }
    } else {
        cubist_io::WriteOptions::default()
    };
    cubist_io::write_mesh(&args.output, &mesh, &opts)?;
    if !ctx.quiet {
        eprintln!(
            "wrote {} ({} vertices, {} faces)",
            args.output.display(),
            mesh.n_vertices(),
            mesh.n_faces()
        );
    }
    Ok(())
}
