//! Affine progressive-mesh upsampling: carries a deformation of the coarse mesh (the stylized
//! decimated scan) back to every vertex of the full scan, with the scan's own connectivity.
//!
//! After J. Manson and S. Schaefer, *Hierarchical Deformation of Locally Rigid Meshes*,
//! Computer Graphics Forum 30(8), 2011 \[MS11\], on the progressive mesh of H. Hoppe,
//! *Progressive Meshes*, SIGGRAPH 1996 \[H96\]; algorithms.md section 3.
//!
//! # Where it sits
//! `decimate` records a [`cubist_mesh::History`] while collapsing the scan to a few thousand
//! faces; `stylize` deforms that coarse mesh; [`upsample`] undoes the collapses, last to first,
//! as vertex splits. Each split of `s` into `(s, t)` fits the affine map that best sends the
//! stencil (`s` and its one-ring at the coarser level) from rest to deformed positions and
//! places both halves of the split with it. The output has the full mesh's faces and vertex
//! order.
//!
//! # Choices (see [`Params`])
//! - Regularisation: the fit is plain least squares in every direction the stencil spans
//!   (thickness at least `sqrt(tau)` of its extent); a thinner direction is pulled towards the
//!   split vertex's own map, inherited from the coarser fit that placed it. The prior is
//!   itself a fitted map, so an affine deformation is reproduced exactly at every level, and
//!   the pull vanishes smoothly at the threshold. A rotation prior (Procrustes) would bias
//!   every non-rigid affine map; see the `fit` module.
//! - A vertex keeps the map and position its split gave it ([`TransformUpdate::Kept`]);
//!   refitting the neighbours after each split ([`TransformUpdate::Refit`]) smooths creases.
//! - A few warm-started full-resolution stylization iterations after upsampling (the
//!   pipeline's `refine` stage) add what the coarse level could not express; they belong to
//!   the stylizer, so this crate does not depend on it.
//!
//! # Measured: Kept against Refit
//! Pipeline (cubist-decimate to N, cubist-stylize defaults, upsample) against stylizing the
//! full mesh directly (`examples/compare.rs`; per-vertex distance in % of the diagonal, faces
//! whose normal turns > 30 degrees from the direct run, cubeness = area within 5 degrees of an
//! axis normal):
//!
//! | mesh, N | mean / max dist Kept | Refit | normals > 30 Kept | Refit | cubeness Kept | Refit | direct |
//! |---|---|---|---|---|---|---|---|
//! | rocker-arm 5k | 1.96 / 7.0 | 1.96 / 6.0 | 0.90 % | 0.61 % | 0.299 | 0.285 | 0.389 |
//! | bumpy 20k | 1.12 / 2.09 | 1.12 / 2.05 | 0 | 0 | 0.568 | 0.562 | 0.547 |
//! | bunny 5k | 3.61 / 9.7 | 3.61 / 8.8 | 7.9 % | 9.5 % | 0.101 | 0.095 | 0.378 |
//! | bunny 20k | 2.42 / 6.0 | 2.41 / 4.7 | 3.2 % | 3.1 % | 0.238 | 0.227 | 0.378 |
//!
//! (Per-vertex distances from the example's own output; the Hausdorff comparison of all nine
//! cases, with and without refinement, is in `docs/upsampling.md`.)
//!
//! The two agree to a few percent everywhere: the gap to the direct run is the coarse
//! stylization's, not the upsampler's. Refit is slightly smoother (lower max distance) but
//! always less cubic, spreads a rigid piece's boundary several times further into it (see
//! `tests/upsample.rs`) and costs 4-8x the time, so Kept is the default.
//!
//! # Cost
//! O(history) time with one small fit per split and no allocation during the replay once its
//! few chunk buffers exist; memory is two position buffers, the face buffer, one 3x3 map per
//! vertex and the per-level adjacency ([`Report::working_bytes`]). The replay is two halves:
//! the connectivity of each level and the stencil of each fit (which depend only on the
//! history), and the fits themselves. With two threads in the current rayon pool they run side
//! by side, the stencils streaming from one to the other in replay order; the output is the
//! same bytes at any thread count.
//!
//! ```
//! use cubist_mesh::{History, shapes};
//! use cubist_upsample::{Params, upsample};
//!
//! // With no collapses the coarse mesh is the full mesh; an affine map of it comes back as is.
//! let full = shapes::icosphere(2);
//! let history = History::new(full.n_vertices(), full.n_faces());
//! let deformed: Vec<[f64; 3]> =
//!     full.positions().iter().map(|p| [2.0 * p[0] + p[1], p[1], 0.5 * p[2] + 1.0]).collect();
//! let out = upsample(&history, &full, &deformed, &Params::default(), &mut |_, _| {}).unwrap();
//! assert_eq!(out.positions, deformed);
//! assert_eq!(out.faces, full.faces());
//! ```

mod adjacency;
mod error;
mod fit;
mod params;
mod stencils;
mod upsample;

pub use error::Error;
pub use params::{Params, TransformUpdate};
pub use upsample::{Report, Upsampled, upsample};
