//! The stylize crate's error type.

/// Why a stylization could not be set up or did not produce a valid result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The mesh has no faces.
    #[error("the mesh has no faces")]
    EmptyMesh,
    /// A vertex no face uses: it has no rotation and no Laplacian row.
    #[error("vertex {vertex} is not used by any face ({count} such vertices); clean the mesh first")]
    UnreferencedVertex {
        /// The first such vertex.
        vertex: usize,
        /// How many there are.
        count: usize,
    },
    /// A face with a repeated index or (near) zero area: its cotangents are undefined.
    #[error("face {face} is degenerate ({count} such faces); clean the mesh first")]
    DegenerateFace {
        /// The first such face.
        face: usize,
        /// How many there are.
        count: usize,
    },
    /// A parameter is out of range.
    #[error("parameter {name} {reason}")]
    InvalidParam {
        /// The field, dotted for nested ones.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A per-vertex buffer has the wrong length.
    #[error("{what} has {got} entries but the mesh has {expected} vertices")]
    LengthMismatch {
        /// Which buffer.
        what: &'static str,
        /// The vertex count.
        expected: usize,
        /// The buffer's length.
        got: usize,
    },
    /// A handle refers to a vertex that does not exist.
    #[error("handle {handle} refers to vertex {vertex}, but the mesh has {n_vertices} vertices")]
    HandleOutOfRange {
        /// Index of the handle in [`crate::Params::handles`].
        handle: usize,
        /// The vertex it names.
        vertex: usize,
        /// Number of vertices.
        n_vertices: usize,
    },
    /// The pinned Laplacian is not positive definite (a cotangent weight so negative that the
    /// system is indefinite, typically on badly shaped or non-manifold meshes).
    #[error("the pinned cotangent Laplacian could not be factored: {0}")]
    Factorization(String),
    /// A NaN or infinity appeared.
    #[error("non-finite value in {stage} (vertex {vertex})")]
    NonFinite {
        /// Where: "rest geometry", "initial positions", "local step", "global step".
        stage: &'static str,
        /// The first offending vertex.
        vertex: usize,
    },
}
