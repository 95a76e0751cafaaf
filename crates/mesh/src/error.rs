//! The mesh crate's error type.

/// What can be wrong with the buffers handed to [`crate::TriMesh::new`] or with a history.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate {value} (axis {axis})")]
    NonFiniteCoordinate {
        /// Vertex index.
        vertex: usize,
        /// Axis 0, 1 or 2.
        axis: usize,
        /// The offending value.
        value: f64,
    },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {index}, but the mesh has {n_vertices} vertices")]
    FaceIndexOutOfRange {
        /// Face index.
        face: usize,
        /// The offending vertex index.
        index: u32,
        /// Number of vertices.
        n_vertices: usize,
    },
    /// More vertices than a `u32` index can address.
    #[error("{n_vertices} vertices exceed the u32 index range")]
    TooManyVertices {
        /// Number of vertices.
        n_vertices: usize,
    },
    /// A replacement position buffer has the wrong length.
    #[error("expected {expected} positions, got {got}")]
    PositionCountMismatch {
        /// Number expected (the mesh's vertex count).
        expected: usize,
        /// Number given.
        got: usize,
    },
}
