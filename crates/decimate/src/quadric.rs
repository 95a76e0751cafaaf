//! Garland-Heckbert error quadrics \[GH97\] and the optimal placement of a collapsed vertex.
//!
//! A plane `n . x + d = 0` (unit `n`) gives the quadric `Q = w (n, d)(n, d)^T`, a symmetric 4x4
//! matrix stored as its upper triangle in ten `f64`s:
//!
//! ```text
//! m = [aa, ab, ac, ad, bb, bc, bd, cc, cd, dd]   with (a, b, c) = n
//! ```
//!
//! `Q(p) = (p, 1)^T Q (p, 1)` is the weighted sum of squared distances from `p` to the planes.
//! The quadric also carries the total weight `w` of its planes, so `Q(p) / w` is the weighted
//! *mean* squared distance: a squared length, which is what the decimator reports as a
//! collapse's error.

use cubist_mesh::math::{SymAdjugate, Vec3};

/// `|det A|` must exceed this fraction of `(tr A / 3)^3` for the 3x3 system to count as well
/// conditioned. The ratio is 1 for an isotropic `A` (a sharp corner) and 0 for a rank-deficient
/// one (a plane or a crease, where the minimiser is a whole line or plane). It is
/// dimensionless, so the test does not change with the mesh's scale. `1e-7` accepts gently
/// curved regions (normals spread by a few degrees give ratios around `1e-5`) while refusing
/// systems whose solution would be dominated by rounding and land far from the edge.
pub const DET_REL: f64 = 1e-7;

/// A symmetric 4x4 error quadric with the total weight of its planes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Quadric {
    /// Upper triangle, row-major: `[aa, ab, ac, ad, bb, bc, bd, cc, cd, dd]`.
    pub m: [f64; 10],
    /// Sum of the plane weights.
    pub weight: f64,
}

impl Quadric {
    /// The quadric of the plane `n . x + d = 0` (`n` unit) with weight `w` [GH97, eq. 2].
    #[inline]
    pub fn plane(n: Vec3, d: f64, w: f64) -> Self {
        let [a, b, c] = n;
        Self {
            m: [
                w * a * a,
                w * a * b,
                w * a * c,
                w * a * d,
                w * b * b,
                w * b * c,
                w * b * d,
                w * c * c,
                w * c * d,
                w * d * d,
            ],
            weight: w,
        }
    }

    /// `self += other`.
    #[inline]
    pub fn add(&mut self, other: &Self) {
        for k in 0..10 {
            self.m[k] += other.m[k];
        }
        self.weight += other.weight;
    }

    /// `self + other`.
    #[inline]
    pub fn sum(&self, other: &Self) -> Self {
        let mut s = *self;
        s.add(other);
        s
    }

    /// `Q(p) = (p, 1)^T Q (p, 1)`, the weighted squared distance sum [GH97, eq. 1]; clamped at 0
    /// against rounding (the exact value is a sum of squares).
    #[inline]
    pub fn eval(&self, p: Vec3) -> f64 {
        let v = quadratic_form(&self.m, p);
        if v > 0.0 { v } else { 0.0 }
    }

    /// The minimiser of `Q(p)`: the solution of `A p = -b` with `A` the upper-left 3x3 block
    /// and `b` the last column [GH97, eq. 3], or `None` when `A` is not well conditioned (see
    /// [`DET_REL`]).
    #[inline]
    pub fn minimizer(&self) -> Option<Vec3> {
        let m = &self.m;
        let (a00, a01, a02, a11, a12, a22) = (m[0], m[1], m[2], m[4], m[5], m[7]);
        let scale = (a00 + a11 + a22) / 3.0;
        if scale.is_nan() || scale <= 0.0 {
            return None;
        }
        let adj = SymAdjugate::of([a00, a01, a02, a11, a12, a22]);
        if adj.det.is_nan() || adj.det.abs() <= DET_REL * scale * scale * scale {
            return None;
        }
        let p = adj.solve([-m[3], -m[6], -m[8]]);
        p.iter().all(|x| x.is_finite()).then_some(p)
    }
}

/// `(p, 1)^T Q (p, 1)` for the upper triangle `m` of `Q`.
#[inline]
fn quadratic_form(m: &[f64; 10], [x, y, z]: Vec3) -> f64 {
    m[0] * x * x
        + m[4] * y * y
        + m[7] * z * z
        + 2.0 * (m[1] * x * y + m[2] * x * z + m[5] * y * z)
        + 2.0 * (m[3] * x + m[6] * y + m[8] * z)
        + m[9]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_planes_meet_at_their_corner() {
        let mut q = Quadric::plane([1.0, 0.0, 0.0], -1.0, 1.0);
        q.add(&Quadric::plane([0.0, 1.0, 0.0], -2.0, 2.0));
        q.add(&Quadric::plane([0.0, 0.0, 1.0], 3.0, 0.5));
        let p = q.minimizer().unwrap();
        for (a, b) in p.iter().zip([1.0, 2.0, -3.0]) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!(q.eval(p) < 1e-20);
        // Distance 1 from the first plane with weight 1.
        assert!((q.eval([2.0, 2.0, -3.0]) - 1.0).abs() < 1e-12);
        assert_eq!(q.weight, 3.5);
    }

    #[test]
    fn a_single_plane_has_no_unique_minimiser() {
        let q = Quadric::plane([0.0, 0.6, 0.8], 0.3, 1.0);
        assert!(q.minimizer().is_none());
        let mut crease = q;
        crease.add(&Quadric::plane([1.0, 0.0, 0.0], 0.0, 1.0));
        assert!(crease.minimizer().is_none());
    }
}
