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

use std::ops::{Add, Mul};

use cubist_mesh::math::{SymAdjugate, Vec3};
use wide::f64x4;

use crate::lanes::Vec3x4;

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
        let v = quadratic_form(&self.m, p, 2.0);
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

/// Four sums of quadrics in the lanes of `f64x4` (`m[k]` holds entry `k` of each lane's sum),
/// for planning four edges of one vertex at once: [`QuadricX4::minimizers`] and
/// [`QuadricX4::evals`] give each lane the bits of [`Quadric::minimizer`] and
/// [`Quadric::eval`] on its own sum, the same expressions term by term (see `lanes.rs`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct QuadricX4 {
    m: [f64x4; 10],
}

impl QuadricX4 {
    /// `q.sum(others[l])` in lane `l` (the weights left out: a plan's cost does not need them).
    #[inline]
    pub fn sums(q: &Quadric, others: [&Quadric; 4]) -> Self {
        // Entries 0-7 as two 4x4 blocks (one contiguous load per quadric, then a transpose),
        // entries 8 and 9 one by one. Listed, not mapped: `array::map` compiled to a call in
        // the first candidates' sweep.
        let [o0, o1, o2, o3] = others;
        let block = |at: usize| {
            let row = |o: &Quadric| f64x4::new([o.m[at], o.m[at + 1], o.m[at + 2], o.m[at + 3]]);
            f64x4::transpose([row(o0), row(o1), row(o2), row(o3)])
        };
        let ([m0, m1, m2, m3], [m4, m5, m6, m7]) = (block(0), block(4));
        let lanes = [
            m0,
            m1,
            m2,
            m3,
            m4,
            m5,
            m6,
            m7,
            f64x4::new([o0.m[8], o1.m[8], o2.m[8], o3.m[8]]),
            f64x4::new([o0.m[9], o1.m[9], o2.m[9], o3.m[9]]),
        ];
        // Addition commutes bit for bit, so `q + other` is `other + q` whichever endpoint is `a`.
        Self { m: std::array::from_fn(|k| f64x4::splat(q.m[k]) + lanes[k]) }
    }

    /// [`Quadric::minimizer`] in each lane: the points, and bit `l` set where lane `l`'s is
    /// `Some` (elsewhere the point is meaningless).
    #[inline]
    pub fn minimizers(&self) -> (Vec3x4, u32) {
        let m = &self.m;
        let (a00, a01, a02, a11, a12, a22) = (m[0], m[1], m[2], m[4], m[5], m[7]);
        let scale = (a00 + a11 + a22) / f64x4::splat(3.0);
        let adj = SymAdjugate::of([a00, a01, a02, a11, a12, a22]);
        let det = adj.det;
        let p = adj.solve_scaled([-m[3], -m[6], -m[8]], f64x4::splat(1.0) / det);
        // `Some` exactly when the scalar tests pass: `scale > 0` (not NaN), `|det|` above the
        // threshold (not NaN), every coordinate finite.
        let conditioned = det.abs().simd_gt(f64x4::splat(DET_REL) * scale * scale * scale);
        let ok = scale.simd_gt(f64x4::splat(0.0))
            & conditioned
            & p[0].is_finite()
            & p[1].is_finite()
            & p[2].is_finite();
        (p, ok.to_bitmask())
    }

    /// [`Quadric::eval`] in each lane, at lane `l`'s point of `p`.
    #[inline]
    pub fn evals(&self, p: Vec3x4) -> f64x4 {
        let v = quadratic_form(&self.m, p, f64x4::splat(2.0));
        let zero = f64x4::splat(0.0);
        v.simd_gt(zero).select(v, zero)
    }
}

/// `(p, 1)^T Q (p, 1)` for the upper triangle `m` of `Q` (`two` is 2 in `T`): the one
/// expression of [`Quadric::eval`] and [`QuadricX4::evals`], so that each lane has the
/// scalar bits.
#[inline]
fn quadratic_form<T: Copy + Add<Output = T> + Mul<Output = T>>(m: &[T; 10], [x, y, z]: [T; 3], two: T) -> T {
    m[0] * x * x
        + m[4] * y * y
        + m[7] * z * z
        + two * (m[1] * x * y + m[2] * x * z + m[5] * y * z)
        + two * (m[3] * x + m[6] * y + m[8] * z)
        + m[9]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::gather;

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

    /// Four lanes are four scalar plans, bit for bit: random quadrics (sums of planes), with
    /// rank-deficient ones (a single plane, a crease) and tiny and huge scales mixed in.
    #[test]
    fn four_lanes_are_four_scalar_plans() {
        let mut uniform = crate::testing::uniform(0x9e37_79b9_7f4a_7c15);
        let mut next = move || uniform() - 0.5;
        fn planes(next: &mut impl FnMut() -> f64, n: usize, scale: f64) -> Quadric {
            let mut q = Quadric::default();
            for _ in 0..n {
                let v = [next(), next(), next()];
                let len = cubist_mesh::math::norm(v);
                q.add(&Quadric::plane(v.map(|x| x / len), next() * scale, next() + 0.5));
            }
            q
        }
        let (mut some, mut none) = (0, 0);
        for round in 0..5000 {
            let scale = [1.0, 1e-6, 1e6][round % 3];
            let v = planes(&mut next, 1 + round % 5, scale);
            let others: [Quadric; 4] = std::array::from_fn(|l| planes(&mut next, (round / 5 + l) % 4, scale));
            let q = QuadricX4::sums(&v, others.each_ref());
            let (p, ok) = q.minimizers();
            let lane = |x: Vec3x4, l: usize| [x[0].to_array()[l], x[1].to_array()[l], x[2].to_array()[l]];
            let points: [Vec3; 4] = std::array::from_fn(|_| [next() * scale, next() * scale, next() * scale]);
            let (at_points, at_minimizers) = (q.evals(gather(points)).to_array(), q.evals(p).to_array());
            for (l, other) in others.iter().enumerate() {
                let sum = other.sum(&v);
                let want = sum.minimizer();
                assert_eq!(ok >> l & 1 != 0, want.is_some(), "round {round} lane {l}");
                if let Some(w) = want {
                    assert_eq!(lane(p, l).map(f64::to_bits), w.map(f64::to_bits), "round {round} lane {l}");
                    assert_eq!(at_minimizers[l].to_bits(), sum.eval(w).to_bits(), "round {round} lane {l}");
                    some += 1;
                } else {
                    none += 1;
                }
                assert_eq!(at_points[l].to_bits(), sum.eval(points[l]).to_bits(), "round {round} lane {l}");
            }
        }
        assert!(some > 5000 && none > 2000, "{some} {none}");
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
