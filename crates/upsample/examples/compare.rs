//! The pipeline (decimate to N faces, stylize, upsample) against stylizing the full mesh
//! directly: writes both meshes for `scripts/compare_upsampling.py` and prints correspondence
//! metrics (the two share the full mesh's connectivity).
//!
//! ```text
//! cargo run --release -p cubist-upsample --example compare -- MESH N OUT_DIR [kept|refit] [REFINE]
//!     [--gauge centroid|pinned] [--coarse-weights nonnegative|signed] [--direct-tol T] [--refine-tol T]
//!     [--acceleration none|anderson]
//! ```
//! Every stylization (direct, coarse, refinement) runs with the reference's parameters and the
//! `--gauge` (default `centroid`: the stylization is defined up to one translation per
//! component, and the area-weighted mean is the gauge in which two runs on different meshes
//! are comparable; `pinned` is the reference's). The coarse run and the refinement count
//! negative cotangent weights as zero unless `--coarse-weights signed`, as the pipeline does by
//! default (`nonnegative_weights`, used by its refinement too); the direct run keeps the
//! reference's signed weights.
//! `--direct-tol` stops the direct run at that `reldv_tolerance` instead of the reference's
//! `1e-3` (with no cap on the iterations): the bunny is still forming facets when `reldV` first
//! falls below `1e-3`, so the converged result (`1e-5`) is the one to compare with.
//! `--refine-tol` stops the refinement (default the pipeline's `[refine] tolerance`, `1e-4`).
//! `--acceleration anderson` runs all three with Anderson acceleration (`m = 5`), as the
//! pipeline does by default, instead of the plain iteration.
//!
//! The direct stylization is cached in `OUT_DIR/<mesh>-direct-<gauge>.ply`; the pipeline
//! result goes to `OUT_DIR/<mesh>-<N>-<transform>-r<REFINE>-<gauge>-<weights>.ply` (both names
//! gain `-tol<T>` and `-anderson` tags when those options are set). One JSON
//! line of metrics (with both paths) is printed.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use cubist_mesh::math::{cross, dot, norm, sub};
use cubist_mesh::{CleanParams, TriMesh, clean, geometry::Aabb};
use cubist_stylize::{Acceleration, Gauge};
use cubist_upsample::{Params, TransformUpdate, upsample};

fn main() -> Result<()> {
    let mut args: Vec<String> = std::env::args().collect();
    let (mut gauge, mut nonnegative) = (Gauge::Centroid, true);
    let (mut direct_tol, mut refine_tol): (Option<f64>, Option<f64>) = (None, None);
    let mut acceleration = Acceleration::None;
    while let Some(i) = args.iter().position(|a| a.starts_with("--")) {
        let value = args.get(i + 1).cloned().unwrap_or_default();
        match (args[i].as_str(), value.as_str()) {
            ("--gauge", "centroid") => gauge = Gauge::Centroid,
            ("--gauge", "pinned") => gauge = Gauge::PinnedVertex,
            ("--coarse-weights", "nonnegative") => nonnegative = true,
            ("--coarse-weights", "signed") => nonnegative = false,
            ("--direct-tol", t) => direct_tol = Some(t.parse().context("--direct-tol")?),
            ("--refine-tol", t) => refine_tol = Some(t.parse().context("--refine-tol")?),
            ("--acceleration", "none") => acceleration = Acceleration::None,
            ("--acceleration", "anderson") => acceleration = Acceleration::Anderson { m: 5 },
            (flag, value) => bail!("unknown option {flag} {value}"),
        }
        args.drain(i..(i + 2).min(args.len()));
    }
    if args.len() < 4 {
        bail!(
            "usage: compare MESH N OUT_DIR [kept|refit] [REFINE_ITERATIONS] [--gauge centroid|pinned] \
             [--coarse-weights nonnegative|signed] [--direct-tol T] [--refine-tol T] \
             [--acceleration none|anderson]"
        );
    }
    let path = Path::new(&args[1]);
    let n_faces: usize = args[2].parse().context("N")?;
    let out_dir = PathBuf::from(&args[3]);
    let transform = match args.get(4).map(String::as_str) {
        None | Some("kept") => TransformUpdate::Kept,
        Some("refit") => TransformUpdate::Refit,
        Some(other) => bail!("unknown transform {other}"),
    };
    let refine: usize = args.get(5).map_or(Ok(0), |s| s.parse()).context("REFINE")?;
    std::fs::create_dir_all(&out_dir)?;
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();

    // Stylization rejects unreferenced vertices (the bunny has some): clean first.
    let read = cubist_io::read_mesh(path).with_context(|| format!("reading {}", path.display()))?;
    let full = clean(&read, &CleanParams::default()).mesh;
    let stylize_params = cubist_stylize::Params { gauge, acceleration, ..cubist_stylize::Params::default() };
    let coarse_params = cubist_stylize::Params { nonnegative_weights: nonnegative, ..stylize_params.clone() };
    let gauge_name = if gauge == Gauge::Centroid { "centroid" } else { "pinned" };
    let weights_name = if nonnegative { "nonnegative" } else { "signed" };

    let direct_params = match direct_tol {
        Some(t) => cubist_stylize::Params {
            reldv_tolerance: t,
            max_iterations: usize::MAX,
            ..stylize_params.clone()
        },
        None => stylize_params.clone(),
    };
    let accel_tag = if acceleration == Acceleration::None { "" } else { "-anderson" };
    let direct_tag = direct_tol.map_or(String::new(), |t| format!("-tol{t:e}")) + accel_tag;
    let direct_path = out_dir.join(format!("{stem}-direct-{gauge_name}{direct_tag}.ply"));
    let direct = match cubist_io::read_mesh(&direct_path) {
        Ok(m) if m.n_vertices() == full.n_vertices() && m.faces() == full.faces() => m,
        _ => {
            let t0 = Instant::now();
            let s = cubist_stylize::stylize(&full, &direct_params).context("direct stylization")?;
            eprintln!(
                "direct stylization: {} iterations, {:.1} s",
                s.report.iterations,
                t0.elapsed().as_secs_f64()
            );
            let m = full.with_positions(s.positions)?;
            cubist_io::write_mesh(&direct_path, &m, &Default::default())?;
            m
        }
    };

    let t0 = Instant::now();
    let dec = cubist_decimate::decimate(&full, &cubist_decimate::Params::to_faces(n_faces), &mut |_, _| {})?;
    let t_dec = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let coarse = cubist_stylize::stylize(&dec.coarse, &coarse_params).context("coarse stylization")?;
    let t_sty = t0.elapsed().as_secs_f64();
    // What the coarse level itself holds, apart from the upsampler's error.
    let coarse_cubeness = cubeness(&dec.coarse.with_positions(coarse.positions.clone())?);
    let params = Params { transform, ..Params::default() };
    let t0 = Instant::now();
    let up = upsample(&dec.history, &dec.coarse, &coarse.positions, &params, &mut |_, _| {})?;
    assert_eq!(up.faces, full.faces());
    // The refinement as the pipeline's refine stage runs it: warm-started from the upsampled
    // positions, on the full rest mesh.
    let mut refine_iterations = 0;
    let positions = if refine > 0 {
        let p = cubist_stylize::Params {
            max_iterations: refine,
            reldv_tolerance: refine_tol.unwrap_or(1e-4),
            ..coarse_params
        };
        let refined = cubist_stylize::Stylizer::new(&full, &p)?
            .run(Some(&up.positions), &mut |_| std::ops::ControlFlow::Continue(()))?;
        refine_iterations = refined.report.iterations;
        refined.positions
    } else {
        up.positions
    };
    let t_up = t0.elapsed().as_secs_f64();
    let piped = TriMesh::new(positions, up.faces)?;
    let refine_tag = refine_tol.map_or(String::new(), |t| format!("-tol{t:e}"));
    let name = format!(
        "{stem}-{n_faces}-{transform:?}-r{refine}{refine_tag}-{gauge_name}-{weights_name}{direct_tag}"
    )
    .to_lowercase();
    let piped_path = out_dir.join(format!("{name}.ply"));
    cubist_io::write_mesh(&piped_path, &piped, &Default::default())?;

    let diag = Aabb::of(direct.positions()).map_or(1.0, |b| b.diagonal());
    let d: Vec<f64> =
        piped.positions().iter().zip(direct.positions()).map(|(a, b)| norm(sub(*a, *b)) / diag).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let max = d.iter().copied().fold(0.0, f64::max);
    let (na, nb) = (normals(&piped), normals(&direct));
    let flipped = na
        .iter()
        .zip(&nb)
        .filter(|(a, b)| match (a, b) {
            (Some(a), Some(b)) => dot(*a, *b) < 30f64.to_radians().cos(),
            _ => false,
        })
        .count() as f64
        / na.len() as f64;
    println!(
        "{{\"mesh\":\"{stem}\",\"n\":{n_faces},\"transform\":\"{transform:?}\",\"refine\":{refine},\
         \"corr_mean\":{mean:.6},\"corr_max\":{max:.6},\"normal_gt30\":{flipped:.6},\
         \"cubeness_pipeline\":{:.4},\"cubeness_direct\":{:.4},\"cubeness_coarse\":{coarse_cubeness:.4},\
         \"coarse_iterations\":{},\"refine_iterations\":{},\"t_decimate\":{t_dec:.3},\"t_stylize_coarse\":{t_sty:.3},\
         \"t_upsample\":{t_up:.3},\"regularized\":{},\"fits\":{},\"direct\":{:?},\"pipeline\":{:?}}}",
        cubeness(&piped),
        cubeness(&direct),
        coarse.report.iterations,
        refine_iterations,
        up.report.n_regularized,
        up.report.n_fits,
        direct_path.display().to_string(),
        piped_path.display().to_string(),
    );
    Ok(())
}

fn normals(mesh: &TriMesh) -> Vec<Option<[f64; 3]>> {
    (0..mesh.n_faces())
        .map(|fi| {
            let [a, b, c] = mesh.face_positions(fi);
            cubist_mesh::math::normalized(cross(sub(b, a), sub(c, a)))
        })
        .collect()
}

/// Area fraction of faces whose normal is within 5 degrees of a coordinate axis.
fn cubeness(mesh: &TriMesh) -> f64 {
    let cos5 = 5f64.to_radians().cos();
    let (mut total, mut aligned) = (0.0, 0.0);
    for fi in 0..mesh.n_faces() {
        let [a, b, c] = mesh.face_positions(fi);
        let n = cross(sub(b, a), sub(c, a));
        let area = 0.5 * norm(n);
        total += area;
        if area > 0.0 && n.iter().any(|x| x.abs() / (2.0 * area) >= cos5) {
            aligned += area;
        }
    }
    if total > 0.0 { aligned / total } else { 0.0 }
}
