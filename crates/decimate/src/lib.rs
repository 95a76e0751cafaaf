//! Quadric edge-collapse decimation \[GH97\] that records every collapse, the first stage of
//! cubist's pipeline (`decimate -> stylize -> upsample`).
//!
//! [`decimate()`] collapses the cheapest edge by the Garland-Heckbert quadric error metric
//! until a face count, a ratio or an error bound is reached, and returns the coarse mesh, its
//! [`History`](cubist_mesh::History) (one self-contained record per collapse, which the
//! upsampling stage undoes as vertex splits) and a [`Report`]. The coarse mesh is numbered as
//! the history's coarse end, so `history.coarse_mesh(input) == coarse`.
//!
//! > \[GH97\] M. Garland and P. S. Heckbert, "Surface simplification using quadric error
//! > metrics", SIGGRAPH 1997.
//!
//! # Tour
//! The driver (`decimate`) reads as the algorithm box; each step is one named function in the
//! module of its phase (`docs/decimation.md` maps them):
//! * `setup`: the normalised frame, the vertex records, fan classification (`fan`) and the
//!   vertex quadrics ([`quadric`]: the 4x4 error quadric and the optimal placement).
//! * `plan`: a candidate's placement and cost, the one entry point `State::plan`.
//! * `collapse`: the guards (`guards`: link condition, boundary bridges, tetrahedra, normal
//!   turn, face quality), the collapse with its history record (`record`: the records as
//!   the loop keeps them, completed at the end), the re-queueing.
//! * `queue`: the lazy-invalidation radix heap; `adjacency`: per-vertex face lists in one
//!   pool; `vertex`: the compact vertex record.
//! * `rounds`: the local rounds over the Morton-ordered cells of `cells`, which decimate a
//!   large mesh cell by cell before the global queue takes over (see `Params::exact_greedy`).
//! * `latency`: prefetch hints and the warm-up of a collapse's surroundings;
//!   `branch_free`: the corner tests without branches.
//! * `polish`: the final fit of the coarse vertices to the input surface [Hoppe et al. 1993],
//!   written into each vertex's last collapse record; `closest`: its closest points on
//!   triangles.
//! * [`Params`], [`Report`], [`Error`].
//!
//! Decisions are made in a normalised, grid-rounded frame, so the result does not depend on
//! the mesh's scale, and the loop is sequential with a total order on candidates (the cells
//! and their order depend only on the positions and the numbering), so the output and history
//! are identical from run to run and at any thread count.
//!
//! ```
//! use cubist_decimate::{decimate, Params};
//! use cubist_mesh::{shapes, Topology};
//!
//! let mesh = shapes::icosphere(3); // 1280 faces
//! let out = decimate(&mesh, &Params::to_faces(200), &mut |_, _| {})?;
//! assert!(out.coarse.n_faces() <= 200);
//! assert_eq!(Topology::new(&out.coarse).non_manifold_edges, 0);
//! assert_eq!(out.history.coarse_mesh(&mesh)?, out.coarse);
//! assert_eq!(out.history.full_mesh(&out.coarse)?, mesh);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod adjacency;
mod branch_free;
mod cells;
mod closest;
mod collapse;
mod decimate;
mod error;
mod fan;
mod guards;
mod latency;
mod params;
mod plan;
mod polish;
pub mod quadric;
mod queue;
mod record;
mod report;
mod rounds;
mod setup;
#[cfg(test)]
mod testing;
mod vertex;

pub use decimate::{Decimated, decimate};
pub use error::Error;
pub use params::Params;
pub use report::{Rejections, Report, StopReason};
