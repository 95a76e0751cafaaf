//! The mesh core of cubist: a flat, validated triangle mesh ([`TriMesh`]), derived
//! connectivity built on demand ([`VertexFaces`], [`Edges`]), topology ([`Topology`]),
//! geometric operators ([`geometry`], [`cotan_laplacian`]), the reference normalisation
//! ([`Normalization`]) and cleaning ([`clean()`]).
//!
//! Every other crate of the pipeline (`decimate`, `stylize`, `upsample`) builds on these types;
//! reading and writing files lives in `cubist-io`.
//!
//! ```
//! use cubist_mesh::{shapes, cotan_laplacian, geometry, Topology};
//!
//! let mesh = shapes::icosphere(3);
//! let topo = Topology::new(&mesh);
//! assert_eq!(topo.components[0].genus, Some(0));
//! let areas = geometry::barycentric_areas(&mesh);
//! let total: f64 = areas.iter().sum();
//! // The inscribed polyhedron's area approaches the sphere's 4 pi from below.
//! assert!(total < 4.0 * std::f64::consts::PI && total > 0.98 * 4.0 * std::f64::consts::PI);
//! let l = cotan_laplacian(&mesh);
//! assert_eq!(l.n, mesh.n_vertices());
//! ```

pub mod clean;
mod connectivity;
mod error;
pub mod fan;
pub mod geometry;
mod laplacian;
pub mod math;
mod normalize;
pub mod shapes;
pub mod shared_meshes;
pub mod topology;
mod trimesh;

pub use clean::{CleanParams, CleanReport, Cleaned, Seams, Weld, clean};
pub use connectivity::{Edges, VertexFaces};
pub use error::Error;
pub use fan::{FanScratch, FanShape};
pub use laplacian::{CsrMatrix, cotan_laplacian, cotan_laplacian_with_face_entries};
pub use normalize::Normalization;
pub use topology::{Components, Topology};
pub use trimesh::TriMesh;
pub mod history;
pub use history::{Collapse, History, HistoryError, RemovedFace};
