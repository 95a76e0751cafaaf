//! The guards a candidate collapse must pass, each refusing one way a collapse can break the
//! mesh. Topological guards run first (they are cheap and their failure is certain), the
//! geometric ones last.

use cubist_mesh::math::{Vec3, cross, dot, sub};

use crate::adjacency::Adjacency;
use crate::branch_free::select;
use crate::vertex::Vertex;

/// A guard that refused a collapse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Guard {
    /// See [`link_condition`].
    Link,
    /// See [`is_boundary_bridge`].
    BoundaryBridge,
    /// See [`closes_tetrahedron`].
    Tetrahedron,
    /// See [`FaceCheck::check`]: a normal turned too far.
    NormalFlip,
    /// See [`FaceCheck::check`]: a face became a sliver.
    Sliver,
    /// The collapse's error exceeds `max_error_rel`.
    ErrorLimit,
}

/// Marks for neighbour-set tests without clearing, kept in each [`Vertex`]'s `mark` (next to
/// the data the same test reads): a vertex is marked when its mark equals the current stamp,
/// and starting a new set is one increment.
#[derive(Debug, Clone, Default)]
pub struct Marks {
    stamp: u32,
}

impl Marks {
    /// Starts a new set (clears every mark in O(1)); takes two stamps so that [`Marks::promote`]
    /// has a second level.
    #[inline]
    pub fn clear(&mut self, verts: &mut [Vertex]) {
        if self.stamp >= u32::MAX - 2 {
            verts.iter_mut().for_each(|v| v.mark = 0);
            self.stamp = 0;
        }
        self.stamp += 2;
    }

    /// Marks `v`; returns whether it was unmarked. Without a branch on the mark (the store
    /// selects its value): whether a neighbour was seen before is a coin toss to the branch
    /// predictor.
    #[inline]
    pub fn insert(&mut self, verts: &mut [Vertex], v: u32) -> bool {
        let m = &mut verts[v as usize].mark;
        let fresh = (*m != self.stamp) & (*m != self.stamp + 1);
        *m = select(fresh, self.stamp, *m);
        fresh
    }

    /// Marks `v` on the first level, whatever it was.
    #[inline]
    pub fn set(&mut self, verts: &mut [Vertex], v: u32) {
        verts[v as usize].mark = self.stamp;
    }

    /// Moves `v` to the second level when `eligible` and it is on the first; returns whether
    /// it moved. Branch-free like [`Marks::insert`].
    #[inline]
    pub fn promote(&mut self, verts: &mut [Vertex], v: u32, eligible: bool) -> bool {
        let m = &mut verts[v as usize].mark;
        let first = eligible & (*m == self.stamp);
        *m = select(first, self.stamp + 1, *m);
        first
    }
}

/// The link condition [Dey et al. 1999; Hoppe et al. 1993]: collapsing `(a, b)` keeps a
/// manifold manifold exactly when the vertices adjacent to both `a` and `b` are the opposite
/// vertices of the faces on the edge, two for an interior edge and one for a boundary edge.
/// A further common neighbour means a triangle `a b x` that is not a face (a "handle" through
/// the edge, or a three-edge hole): collapsing would fuse the edges `a x` and `b x` into one
/// edge with three or more faces, or close the hole into a non-manifold edge.
///
/// `n_shared` is the number of faces on the edge.
pub fn link_condition(
    adj: &Adjacency,
    faces: &[[u32; 3]],
    verts: &mut [Vertex],
    marks: &mut Marks,
    a: u32,
    b: u32,
    n_shared: usize,
) -> bool {
    // Without branches on the corners (a fifth of the decimation's mispredicted branches on
    // rocker-arm were these tests): every corner of `a`'s faces is marked, `a` and `b`
    // included, and the second loop leaves those two out of the count.
    marks.clear(verts);
    for &fi in adj.faces_of(a as usize) {
        for &v in &faces[fi as usize] {
            marks.set(verts, v);
        }
    }
    let mut common = 0;
    for &fi in adj.faces_of(b as usize) {
        for &v in &faces[fi as usize] {
            common += marks.promote(verts, v, (v != a) & (v != b)) as usize;
        }
    }
    common == n_shared
}

/// An interior edge (two faces) whose endpoints are both on a boundary. Collapsing it would
/// make the merged vertex touch the boundary twice, a non-manifold "bowtie" vertex where two
/// boundary stretches (possibly of different holes or components' borders) meet. This is the
/// boundary half of the link condition: the virtual vertex that closes each boundary is in the
/// link of both endpoints but not in the edge's.
pub fn is_boundary_bridge(n_shared: usize, a_boundary: bool, b_boundary: bool) -> bool {
    n_shared >= 2 && a_boundary && b_boundary
}

/// An interior edge whose endpoints both have three faces is an edge of a closed tetrahedron
/// (the link condition holds there); collapsing it would leave two faces on the same three
/// vertices, a degenerate double-sided sheet. Likewise a collapse that would leave the kept
/// vertex with no face at all (a lone triangle) erases a component instead of simplifying it.
pub fn closes_tetrahedron(deg_a: usize, deg_b: usize, n_shared: usize) -> bool {
    (n_shared == 2 && deg_a == 3 && deg_b == 3) || deg_a + deg_b <= 2 * n_shared
}

/// Twice the area vector of the triangle `(p0, p1, p2)`.
#[inline]
fn normal(p0: Vec3, p1: Vec3, p2: Vec3) -> Vec3 {
    cross(sub(p1, p0), sub(p2, p0))
}

/// The sum of the squared edge lengths of the triangle `(p0, p1, p2)`.
#[inline]
fn edge_squares(p0: Vec3, p1: Vec3, p2: Vec3) -> f64 {
    dot(sub(p1, p0), sub(p1, p0)) + dot(sub(p2, p1), sub(p2, p1)) + dot(sub(p0, p2), sub(p0, p2))
}

/// Shape quality `4 sqrt(3) area / (l0^2 + l1^2 + l2^2)` from the doubled area vector `n` and
/// the edges' squares `l` ([`edge_squares`]): 1 for an equilateral triangle, 0 for a
/// degenerate one.
#[inline]
fn quality(n: Vec3, l: f64) -> f64 {
    if l > 0.0 { 2.0 * 3f64.sqrt() * dot(n, n).sqrt() / l } else { 0.0 }
}

/// The geometric guard on each face that survives a collapse but has a corner moved.
#[derive(Debug, Clone, Copy)]
pub struct FaceCheck {
    /// `cos(max_normal_turn_deg)`.
    pub cos_max_turn: f64,
    /// `min_quality`.
    pub min_quality: f64,
}

impl FaceCheck {
    /// Compares face `(p0, p1, p2)` before with `(q0, q1, q2)` after the collapse.
    ///
    /// * Normal turn: a normal that turns by more than the threshold means the face folds
    ///   over its neighbours (at 180 degrees it is flipped); past 90 degrees the surface already
    ///   crosses itself locally, and sharp turns are where later self-intersections start. A
    ///   face that had zero area before has no normal to compare and passes this test.
    /// * Sliver: a face whose quality falls below `min_quality`, and below what it had, is a
    ///   needle or cap that makes later normals unreliable and later collapses fail; a face that
    ///   was already that bad in the input and does not get worse is left alone (otherwise a
    ///   scan's own slivers would freeze their neighbourhood). A face that becomes exactly
    ///   degenerate always fails.
    #[inline]
    pub fn check(&self, before: [Vec3; 3], after: [Vec3; 3]) -> Result<(), Guard> {
        let n0 = normal(before[0], before[1], before[2]);
        let n1 = normal(after[0], after[1], after[2]);
        let (l0, l1) = (dot(n0, n0), dot(n1, n1));
        if l1.is_nan() || l1 <= 0.0 {
            return Err(Guard::Sliver);
        }
        if l0 > 0.0 && dot(n0, n1) < self.cos_max_turn * (l0 * l1).sqrt() {
            return Err(Guard::NormalFlip);
        }
        if self.min_quality > 0.0 {
            let q1 = quality(n1, edge_squares(after[0], after[1], after[2]));
            if q1 < self.min_quality && q1 < quality(n0, edge_squares(before[0], before[1], before[2])) {
                return Err(Guard::Sliver);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_check_catches_flips_and_slivers() {
        let check = FaceCheck { cos_max_turn: 0.0, min_quality: 0.1 };
        let before = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(check.check(before, [[0.1, 0.1, 0.0], before[1], before[2]]), Ok(()));
        assert_eq!(check.check(before, [[1.0, 1.0, 0.0], before[1], before[2]]), Err(Guard::NormalFlip));
        assert_eq!(check.check(before, [[0.5, 0.5, 0.0], before[1], before[2]]), Err(Guard::Sliver));
        assert_eq!(check.check(before, [[0.49, 0.49, 0.0], before[1], before[2]]), Err(Guard::Sliver));
    }

    #[test]
    fn tetrahedron_and_bridge() {
        assert!(closes_tetrahedron(3, 3, 2));
        assert!(!closes_tetrahedron(3, 4, 2));
        assert!(closes_tetrahedron(1, 1, 1));
        assert!(is_boundary_bridge(2, true, true));
        assert!(!is_boundary_bridge(1, true, true));
    }
}
