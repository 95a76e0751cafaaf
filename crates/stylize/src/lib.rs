//! Cubic stylization: deform a mesh so that it looks cubic while keeping its details, by
//! minimising an as-rigid-as-possible energy plus an L1 penalty on the rotated vertex normals.
//!
//! H.-T. D. Liu and A. Jacobson, *Cubic Stylization*, ACM Transactions on Graphics 38(6), 2019
//! (arXiv 1910.02926), implemented as stated in `shared/docs/algorithms.md` section 1, with the
//! paper's artistic controls (per-axis weights, per-vertex and per-region `lambda`, orientation,
//! pinned handles) and an optional Anderson acceleration.
//!
//! In the pipeline it runs on the decimated (coarse) mesh; its result is then upsampled to the
//! full resolution, and a few full-resolution iterations warm-started from the upsampled
//! positions ([`Stylizer::run`] with `initial`) refine it.
//!
//! A guided tour:
//! - [`Params`] (`params.rs`): the knobs, reference defaults, TOML-deserialisable.
//! - [`Stylizer::new`] (`solver.rs`): normalise, build the spokes-and-rims operators
//!   (`stencil.rs`), factor the pinned Laplacian once (`global_step.rs`).
//! - [`Stylizer::run`]: `loop { local_step(); global_step(); if converged { break } }`, the local
//!   step being per-vertex ADMM (`local_step.rs`) around a closed-form rotation fit
//!   (`rotation.rs`), the cubeness target pluggable (`target.rs`): the cube or another
//!   polyhedron (`polyhedron.rs`), with per-region frames blended across borders
//!   (`regions.rs`).
//! - [`Report`] (`report.rs`): iterations, energies (`energy.rs`), timings.
//!
//! ```
//! use cubist_mesh::{TriMesh, geometry, shapes};
//! use cubist_stylize::{Params, stylize};
//!
//! let sphere = shapes::icosphere(3);
//! let out = stylize(&sphere, &Params { lambda: 0.4, ..Params::default() }).unwrap();
//! assert!(out.report.converged);
//! let cubic = sphere.with_positions(out.positions).unwrap();
//! // The share of the surface whose normal lies within 10 degrees of a coordinate axis.
//! let axis_aligned = |m: &TriMesh| {
//!     let (normals, areas) = (geometry::face_normals(m), geometry::face_areas(m));
//!     let near = |n: &[f64; 3]| n.iter().any(|c| c.abs() > 10f64.to_radians().cos());
//!     let aligned: f64 = normals.iter().zip(&areas).filter(|(n, _)| near(n)).map(|(_, a)| a).sum();
//!     aligned / areas.iter().sum::<f64>()
//! };
//! let (before, after) = (axis_aligned(&sphere), axis_aligned(&cubic));
//! assert!(after > 3.0 * before, "{before} -> {after}");
//! ```

mod anderson;
mod dissection;
pub mod energy;
mod error;
mod global_step;
mod local_step;
mod params;
pub mod polyhedron;
mod regions;
mod report;
mod rigid;
pub mod rotation;
mod solver;
mod stencil;
pub mod target;

pub use error::Error;
pub use params::{
    ANDERSON_TIGHTENING, Acceleration, AdmmStart, Gauge, GlobalSystem, Handle, LAMBDA_DEGRADES_ABOVE,
    Orientation, Params, Region, Selection,
};
pub use polyhedron::Polyhedron;
pub use report::{IterationInfo, Report, Timings};
pub use solver::Stylizer;

use cubist_mesh::TriMesh;

/// A stylized mesh: new positions for the input's vertices (same faces) and the report.
#[derive(Debug, Clone)]
pub struct Stylized {
    /// Deformed positions in the input's frame and scale.
    pub positions: Vec<[f64; 3]>,
    /// What the run did.
    pub report: Report,
}

/// Stylizes `mesh` with `params` from its rest shape, without an observer.
///
/// # Errors
/// See [`Stylizer::new`] and [`Stylizer::run`].
pub fn stylize(mesh: &TriMesh, params: &Params) -> Result<Stylized, Error> {
    Stylizer::new(mesh, params)?.run(None, &mut |_| std::ops::ControlFlow::Continue(()))
}
