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
    /// For a vertex whose fan was a closed disk at the set-up: bit `2i` (`2i + 1`) is set when
    /// the first (second) corner other than the vertex, in storage order, of the `i`-th face
    /// of its list is a neighbour above it that the list meets there first, so the set-up's
    /// candidates list its edges without searching (see `listed_above` in `decimate.rs`).
    /// [`UNKNOWN_FAN`] for any other fan. It describes the fans of the set-up's mesh only.
    /// The record had the room: it still takes two cache lines.
    pub first_above: u32,
}

/// The most faces a [`Vertex::first_above`] mask covers: two bits a face.
pub const MASKED_FAN_MAX: usize = (u32::BITS / 2) as usize;

/// [`Vertex::first_above`] when the fan is not a closed disk of at most [`MASKED_FAN_MAX`]
/// faces. No mask has every bit set: a closed disk of `MASKED_FAN_MAX` faces lists at most
/// that many corners, half of its bits.
pub const UNKNOWN_FAN: u32 = u32::MAX;

// Two cache lines, as the doc says.
const _: () = assert!(std::mem::size_of::<Vertex>() == 128);
