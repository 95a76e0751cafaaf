//! [`Vertex`]: the per-vertex working record of the decimator.

use cubist_mesh::math::Vec3;

use crate::quadric::Quadric;

/// Everything the collapse loop reads about a vertex, in one record aligned to a pair of
/// cache lines. Greedy decimation visits the mesh in cost order, i.e. at random places, so
/// nearly every vertex it touches is a cache miss; separate arrays (positions, quadrics,
/// marks, flags) made that up to seven misses per vertex, one record makes it two.
#[derive(Debug, Clone, Copy, Default)]
#[repr(align(64))]
pub struct Vertex {
    /// The accumulated quadric.
    pub q: Quadric,
    /// Position in the normalised frame.
    pub pos: Vec3,
    /// Scratch mark of [`crate::guards::Marks`].
    pub mark: u32,
    /// Never collapsed (non-manifold surroundings or a face with a repeated corner).
    pub locked: bool,
    /// Pinned in place by `lock_boundary`.
    pub pinned: bool,
    /// On a boundary edge.
    pub boundary: bool,
    /// The step that last kept this vertex (its position in the input's units is that step's
    /// `kept_after`), or [`Vertex::NEVER_KEPT`] (the input's position): in the record's spare
    /// bytes, instead of an array of positions in the input's units (24 bytes per vertex).
    pub last: u32,
}

impl Vertex {
    /// [`Vertex::last`] of a vertex no collapse has kept.
    pub const NEVER_KEPT: u32 = u32::MAX;
}

// Two cache lines, as the doc says.
const _: () = assert!(std::mem::size_of::<Vertex>() == 128);
