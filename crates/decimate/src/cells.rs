//! [`Cells`]: the vertices grouped into small, compact pieces of space, for the decimator's
//! local rounds (see `State::local_rounds`).
//!
//! Greedy decimation visits the mesh in cost order, which is random in space: on a scan of a
//! million faces nearly every vertex a collapse reads is a cache miss. The local rounds
//! decimate one cell at a time instead, and a cell of a few thousand vertices keeps its
//! records, lists and faces in the core's own cache while it is worked on.
//!
//! The cells are runs of a grid's boxes in Morton (Z-curve) order: the cube of side 1 around
//! the normalised frame's origin (it holds the bounding box) is cut into `2^GRID_BITS` boxes
//! per axis, the vertices are counted into boxes, and consecutive boxes along the curve are
//! joined until a cell holds at least `target` vertices (a box is never split). A counting
//! sort over the boxes, so no comparison sort of a million codes (0.02 s on igea-loop-1m),
//! and every step depends only on the positions and the vertex numbering: the cells are the
//! same at any thread count and at any scale (the frame is).

use cubist_mesh::geometry::morton;
use cubist_mesh::math::Vec3;

/// Boxes per axis, as a power of two: `2^18` boxes in all, a 1 MiB count array. On
/// igea-loop-1m a box holds ~100 vertices, so cells of a few thousand are joined from
/// dozens of boxes and follow the surface closely.
const GRID_BITS: u32 = 6;

/// The vertices in cells; each cell's members in increasing vertex order.
#[derive(Debug, Clone)]
pub struct Cells {
    /// The vertices, cell after cell.
    members: Vec<u32>,
    /// Cell `c`'s members are `members[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    /// Each vertex's cell.
    cell_of: Vec<u32>,
}

impl Cells {
    /// Groups the vertices at `positions` (normalised frame: the bounding box centred at the
    /// origin, its diagonal 1) into cells of at least `target` vertices each (the last may
    /// hold fewer).
    pub fn new(positions: impl ExactSizeIterator<Item = Vec3>, target: usize) -> Self {
        let n = positions.len();
        let boxes = 1usize << (3 * GRID_BITS);
        let box_of: Vec<u32> = positions.map(|p| morton(p.map(grid_coordinate)) as u32).collect();
        // Counting sort by box: `first[b]` is where box `b`'s vertices begin.
        let mut first = vec![0u32; boxes + 1];
        for &b in &box_of {
            first[b as usize + 1] += 1;
        }
        for b in 0..boxes {
            first[b + 1] += first[b];
        }
        let mut fill = first.clone();
        let mut members = vec![0u32; n];
        for (v, &b) in box_of.iter().enumerate() {
            members[fill[b as usize] as usize] = v as u32;
            fill[b as usize] += 1;
        }
        // Whole boxes joined along the curve into cells.
        let mut start = vec![0u32];
        for b in 1..=boxes {
            let begin = *start.last().unwrap_or(&0);
            if (first[b] - begin) as usize >= target.max(1) || (b == boxes && first[b] > begin) {
                start.push(first[b]);
            }
        }
        let mut cell_of = vec![0u32; n];
        for c in 0..start.len() - 1 {
            for &v in &members[start[c] as usize..start[c + 1] as usize] {
                cell_of[v as usize] = c as u32;
            }
        }
        // Members in vertex order within each cell: the sweeps over a cell then read the
        // per-vertex arrays in increasing address.
        for c in 0..start.len() - 1 {
            members[start[c] as usize..start[c + 1] as usize].sort_unstable();
        }
        Self { members, start, cell_of }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }

    /// The vertices of cell `c`, in increasing order.
    pub fn members(&self, c: usize) -> &[u32] {
        &self.members[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// The cell of vertex `v`.
    #[inline]
    pub fn of(&self, v: u32) -> u32 {
        self.cell_of[v as usize]
    }
}

/// A normalised coordinate (in `[-1/2, 1/2]` for any vertex: the bounding box is centred
/// and no side exceeds the diagonal) as a box index along its axis.
#[inline]
fn grid_coordinate(x: f64) -> u32 {
    let side = (1u32 << GRID_BITS) as f64;
    // `as` saturates (and takes NaN to 0), so any input gives a valid box.
    (((x + 0.5) * side) as u32).min((1 << GRID_BITS) - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_partition_the_vertices_into_compact_runs() {
        // A 40 x 40 grid of points on a plane, shuffled by a fixed permutation.
        let side = 40usize;
        let n = side * side;
        let positions: Vec<Vec3> = (0..n)
            .map(|i| {
                let j = (i * 7919) % n;
                [(j % side) as f64 / side as f64 - 0.5, (j / side) as f64 / side as f64 - 0.5, 0.0]
            })
            .collect();
        let cells = Cells::new(positions.iter().copied(), 100);
        let mut seen = vec![false; n];
        let mut total = 0;
        for c in 0..cells.len() {
            let m = cells.members(c);
            assert!(m.len() >= 100 || c == cells.len() - 1, "cell {c} has {}", m.len());
            assert!(m.windows(2).all(|w| w[0] < w[1]));
            for &v in m {
                assert!(!seen[v as usize]);
                seen[v as usize] = true;
                assert_eq!(cells.of(v), c as u32);
            }
            total += m.len();
            // Compact: a cell of a few boxes spans a small part of the plane.
            let extent = |axis: usize| {
                let xs = m.iter().map(|&v| positions[v as usize][axis]);
                xs.clone().fold(f64::MIN, f64::max) - xs.fold(f64::MAX, f64::min)
            };
            assert!(extent(0) < 0.6 && extent(1) < 0.6, "cell {c}: {} x {}", extent(0), extent(1));
        }
        assert_eq!(total, n);
        assert!(cells.len() >= 4);
    }

    #[test]
    fn grid_coordinates_cover_the_frame() {
        assert_eq!(grid_coordinate(-0.5), 0);
        assert_eq!(grid_coordinate(0.0), 1 << (GRID_BITS - 1));
        assert_eq!(grid_coordinate(0.5), (1 << GRID_BITS) - 1);
        assert_eq!(grid_coordinate(-3.0), 0);
        assert_eq!(grid_coordinate(f64::NAN), 0);
    }
}
