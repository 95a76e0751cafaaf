//! Per-face and per-vertex geometric quantities computed from the positions.
//!
//! Conventions: a face's normal follows the right-hand rule over its corners (counter-clockwise
//! seen from the side it points to); areas are unsigned.

use crate::TriMesh;
use crate::math::{cross, dot, norm, normalized, scale, sub};

/// Relative threshold under which a face counts as having zero area: `|e1 x e2|` below
/// `DEGENERATE_REL * (longest edge)^2`. `1e-12` is a few thousand ulps of the squared edge length,
/// so it catches faces that are exactly collinear in exact arithmetic and only rounding noise in
/// floats, while a genuine sliver with an aspect ratio up to about 1e12 still counts as a face.
/// Relative to the face's own size, so the test does not change with the mesh's scale.
pub const DEGENERATE_REL: f64 = 1e-12;

/// Twice the signed area vector `(p1 - p0) x (p2 - p0)` of face `fi`.
#[inline]
pub fn face_area_vector(mesh: &TriMesh, fi: usize) -> [f64; 3] {
    let [p0, p1, p2] = mesh.face_positions(fi);
    cross(sub(p1, p0), sub(p2, p0))
}

/// Whether face `fi` repeats a vertex or has zero area (see [`DEGENERATE_REL`]).
pub fn is_degenerate(mesh: &TriMesh, fi: usize) -> bool {
    let f = mesh.faces()[fi];
    if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
        return true;
    }
    let [p0, p1, p2] = mesh.face_positions(fi);
    let (e0, e1, e2) = (sub(p1, p0), sub(p2, p1), sub(p0, p2));
    // Written out: the clean stage runs this on every face of a scan, and an iterator over
    // the three edges stayed an out-of-line closure call per edge.
    let longest2 = dot(e0, e0).max(dot(e1, e1)).max(dot(e2, e2));
    norm(cross(e0, sub(p2, p0))) <= DEGENERATE_REL * longest2
}

/// Face areas.
pub fn face_areas(mesh: &TriMesh) -> Vec<f64> {
    (0..mesh.n_faces()).map(|fi| 0.5 * norm(face_area_vector(mesh, fi))).collect()
}

/// Unit face normals; a zero-area face gets `[0, 0, 0]`.
pub fn face_normals(mesh: &TriMesh) -> Vec<[f64; 3]> {
    (0..mesh.n_faces()).map(|fi| normalized(face_area_vector(mesh, fi)).unwrap_or([0.0; 3])).collect()
}

/// For each coordinate axis, the share of the surface area whose face normal lies within
/// `degrees` of that axis (either sign): the measure of how cubic a result is, since a cube
/// puts a third of its area on each axis and a sphere almost none.
pub fn axis_aligned_area_share(mesh: &TriMesh, degrees: f64) -> [f64; 3] {
    let (normals, areas) = (face_normals(mesh), face_areas(mesh));
    let total: f64 = areas.iter().sum();
    let cos = degrees.to_radians().cos();
    [0, 1, 2].map(|k| {
        let near: f64 = normals.iter().zip(&areas).filter(|(n, _)| n[k].abs() > cos).map(|(_, a)| a).sum();
        if total > 0.0 { near / total } else { 0.0 }
    })
}

/// Area-weighted unit vertex normals: the normalised sum of the incident faces' area vectors
/// (the `n_i` of \[LJ19\] eq. 1). A vertex with no faces or cancelling faces gets `[0, 0, 0]`.
pub fn vertex_normals(mesh: &TriMesh) -> Vec<[f64; 3]> {
    let mut acc = vec![[0.0; 3]; mesh.n_vertices()];
    for (fi, f) in mesh.faces().iter().enumerate() {
        let a = face_area_vector(mesh, fi);
        for &v in f {
            let n = &mut acc[v as usize];
            n[0] += a[0];
            n[1] += a[1];
            n[2] += a[2];
        }
    }
    acc.into_iter().map(|n| normalized(n).unwrap_or([0.0; 3])).collect()
}

/// Barycentric vertex areas: one third of the area of each incident face (the `a_i` of \[LJ19\]).
pub fn barycentric_areas(mesh: &TriMesh) -> Vec<f64> {
    let mut area = vec![0.0; mesh.n_vertices()];
    for (fi, f) in mesh.faces().iter().enumerate() {
        let third = norm(face_area_vector(mesh, fi)) / 6.0;
        for &v in f {
            area[v as usize] += third;
        }
    }
    area
}

/// Axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Aabb {
    /// Per-axis minimum.
    pub min: [f64; 3],
    /// Per-axis maximum.
    pub max: [f64; 3],
}

impl Aabb {
    /// The box of `points`, or `None` when there are none.
    pub fn of(points: &[[f64; 3]]) -> Option<Self> {
        let first = *points.first()?;
        let mut b = Self { min: first, max: first };
        for p in points {
            for k in 0..3 {
                b.min[k] = b.min[k].min(p[k]);
                b.max[k] = b.max[k].max(p[k]);
            }
        }
        Some(b)
    }

    /// Side lengths.
    pub fn extent(&self) -> [f64; 3] {
        sub(self.max, self.min)
    }

    /// Length of the diagonal.
    pub fn diagonal(&self) -> f64 {
        norm(self.extent())
    }

    /// Centre point.
    pub fn center(&self) -> [f64; 3] {
        scale(crate::math::add(self.min, self.max), 0.5)
    }
}

/// Cotangents of the three corner angles of face `fi`: entry `k` is the cotangent of the angle
/// at corner `k`, which is the weight contribution of the opposite edge (corners `k + 1`,
/// `k + 2`). Zero for a zero-area face, so degenerate faces add nothing to a Laplacian.
#[inline]
pub fn face_cotangents(mesh: &TriMesh, fi: usize) -> [f64; 3] {
    let p = mesh.face_positions(fi);
    let twice_area = norm(face_area_vector(mesh, fi));
    if twice_area == 0.0 {
        return [0.0; 3];
    }
    let mut c = [0.0; 3];
    for (k, ck) in c.iter_mut().enumerate() {
        let a = sub(p[(k + 1) % 3], p[k]);
        let b = sub(p[(k + 2) % 3], p[k]);
        // cot = cos / sin = (a . b) / |a x b|, and |a x b| is twice the area for every corner.
        *ck = crate::math::dot(a, b) / twice_area;
    }
    c
}

/// Cotangents of every face's corners (see [`face_cotangents`]).
pub fn cotangents(mesh: &TriMesh) -> Vec<[f64; 3]> {
    (0..mesh.n_faces()).map(|fi| face_cotangents(mesh, fi)).collect()
}

/// A renumbering of the vertices along a Z-order (Morton) curve of their positions: `order[k]`
/// is the vertex to put at position `k`. Neighbours on the surface then get nearby numbers, so
/// per-vertex gathers over one-rings hit the cache; scans and subdivided models are often numbered
/// far from that (bumpy.obj's edges join vertices a median 7,488 apart; 4 after this order).
/// Positions are quantised to 21 bits per axis of the bounding box; ties keep the input order.
pub fn spatial_order(positions: &[[f64; 3]]) -> Vec<u32> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let side = (0..3).map(|k| hi[k] - lo[k]).fold(0.0f64, f64::max);
    let scale = if side > 0.0 && side.is_finite() { ((1u64 << 21) - 1) as f64 / side } else { 0.0 };
    let code = |p: &[f64; 3]| -> u64 {
        let q = |k: usize| {
            let v = ((p[k] - lo[k]) * scale).round();
            if v.is_finite() { v.clamp(0.0, ((1u64 << 21) - 1) as f64) as u32 } else { 0 }
        };
        morton([q(0), q(1), q(2)])
    };
    let mut keyed: Vec<(u64, u32)> = positions.iter().enumerate().map(|(i, p)| (code(p), i as u32)).collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The Morton (Z-order) code of a point on an integer grid: the low 21 bits of its three
/// coordinates interleaved, `x` in the lowest bit.
#[inline]
pub fn morton(q: [u32; 3]) -> u64 {
    // Spreads the low 21 bits of x to every third bit.
    fn spread(x: u32) -> u64 {
        let mut x = x as u64 & 0x1f_ffff;
        x = (x | x << 32) & 0x1f_0000_0000_ffff;
        x = (x | x << 16) & 0x1f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        x = (x | x << 2) & 0x1249_2492_4924_9249;
        x
    }
    spread(q[0]) | spread(q[1]) << 1 | spread(q[2]) << 2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves_the_axes() {
        assert_eq!(morton([1, 0, 0]), 1);
        assert_eq!(morton([0, 1, 0]), 2);
        assert_eq!(morton([0, 0, 1]), 4);
        assert_eq!(morton([3, 0, 0]), 0b1001);
        assert_eq!(morton([0x1f_ffff; 3]), (1 << 63) - 1);
    }

    #[test]
    fn spatial_order_is_a_permutation_that_brings_neighbours_together() {
        // A 64x64 grid numbered by a scrambling bijection of its indices.
        let n = 64 * 64;
        let scramble = |i: usize| (i * 2671) % n;
        let mut positions = vec![[0.0; 3]; n];
        for i in 0..n {
            positions[scramble(i)] = [(i % 64) as f64, (i / 64) as f64, 0.0];
        }
        let order = spatial_order(&positions);
        let mut seen = vec![false; n];
        for &v in &order {
            assert!(!seen[v as usize]);
            seen[v as usize] = true;
        }
        let mut at = vec![0usize; n];
        for (k, &v) in order.iter().enumerate() {
            at[v as usize] = k;
        }
        // Median index distance between right-hand grid neighbours, before and after.
        let median = |f: &dyn Fn(usize) -> usize| {
            let mut d: Vec<usize> = (0..n).filter(|i| i % 64 < 63).map(|i| f(i).abs_diff(f(i + 1))).collect();
            d.sort_unstable();
            d[d.len() / 2]
        };
        let before = median(&|i| scramble(i));
        let after = median(&|i| at[scramble(i)]);
        assert!(after * 100 < before, "{after} vs {before}");
        assert_eq!(spatial_order(&positions), order, "deterministic");
    }
    use crate::shapes;

    #[test]
    fn unit_square_areas_normals_and_cotangents() {
        let m = shapes::grid(1, 1, 1.0);
        let a = face_areas(&m);
        assert!(a.iter().all(|&x| (x - 0.5).abs() < 1e-15));
        for n in face_normals(&m) {
            assert!((n[2] - 1.0).abs() < 1e-15);
        }
        // Right isosceles triangles: cot 90 = 0, cot 45 = 1.
        let mut c: Vec<f64> = face_cotangents(&m, 0).to_vec();
        c.sort_by(f64::total_cmp);
        assert!((c[0]).abs() < 1e-15 && (c[1] - 1.0).abs() < 1e-15 && (c[2] - 1.0).abs() < 1e-15);
        let ba = barycentric_areas(&m);
        assert!((ba.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn vertex_normals_of_octahedron_point_outwards() {
        let m = shapes::octahedron();
        for (p, n) in m.positions().iter().zip(vertex_normals(&m)) {
            assert!((crate::math::dot(*p, n) - 1.0).abs() < 1e-12, "{p:?} {n:?}");
        }
    }

    #[test]
    fn degenerate_detection_is_scale_invariant() {
        for s in [1e-6, 1.0, 1e6] {
            let m = TriMesh::new(
                vec![[0.0, 0.0, 0.0], [s, 0.0, 0.0], [2.0 * s, 0.0, 0.0], [0.0, s, 0.0]],
                vec![[0, 1, 2], [0, 1, 3], [0, 0, 1]],
            )
            .unwrap();
            assert!(is_degenerate(&m, 0));
            assert!(!is_degenerate(&m, 1));
            assert!(is_degenerate(&m, 2));
        }
    }

    #[test]
    fn bounding_box() {
        let b = Aabb::of(&[[1.0, -2.0, 3.0], [-1.0, 4.0, 0.0]]).unwrap();
        assert_eq!(b.min, [-1.0, -2.0, 0.0]);
        assert_eq!(b.max, [1.0, 4.0, 3.0]);
        assert_eq!(b.center(), [0.0, 1.0, 1.5]);
        assert!(Aabb::of(&[]).is_none());
    }
}
