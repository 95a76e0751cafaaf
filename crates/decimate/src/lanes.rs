//! Vectors of four lanes: one 3-vector per lane in three `f64x4` (`v[i]` holds coordinate
//! `i` of each lane), for the computations that run four at a time (the closest points of
//! `closest.rs`, the plans of `quadric::QuadricX4`). Each operation is the scalar one of
//! `cubist_mesh::math` term by term, in the same order and without fused multiply-adds, so
//! every lane has the bits that the scalar expression gives for its own inputs.

use cubist_mesh::math::Vec3;
use wide::f64x4;

/// A 3-vector per lane.
pub(crate) type Vec3x4 = [f64x4; 3];

/// The lanes' points, one per lane.
#[inline]
pub(crate) fn gather([a, b, c, d]: [Vec3; 4]) -> Vec3x4 {
    [
        f64x4::new([a[0], b[0], c[0], d[0]]),
        f64x4::new([a[1], b[1], c[1], d[1]]),
        f64x4::new([a[2], b[2], c[2], d[2]]),
    ]
}

/// The same point in every lane.
#[inline]
pub(crate) fn splat(p: Vec3) -> Vec3x4 {
    p.map(f64x4::splat)
}

/// `a - b`, lane by lane.
#[inline]
pub(crate) fn sub(a: Vec3x4, b: Vec3x4) -> Vec3x4 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a . b`, lane by lane.
#[inline]
pub(crate) fn dot(a: Vec3x4, b: Vec3x4) -> f64x4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use cubist_mesh::math;

    #[test]
    fn lanes_have_the_scalar_bits() {
        let mut lcg = crate::testing::lcg(0x2545_f491_4f6c_dd1d);
        let mut next = move || {
            let state = lcg();
            (crate::testing::unit(state) - 0.5) * 10f64.powi((state % 7) as i32 - 3)
        };
        for _ in 0..1000 {
            let a: [Vec3; 4] = std::array::from_fn(|_| [next(), next(), next()]);
            let b: [Vec3; 4] = std::array::from_fn(|_| [next(), next(), next()]);
            let (la, lb) = (gather(a), gather(b));
            let (s, d) = (sub(la, lb), dot(la, lb).to_array());
            for l in 0..4 {
                let bits = |v: Vec3x4| std::array::from_fn::<u64, 3, _>(|i| v[i].to_array()[l].to_bits());
                assert_eq!(bits(s), math::sub(a[l], b[l]).map(f64::to_bits));
                assert_eq!(d[l].to_bits(), math::dot(a[l], b[l]).to_bits());
                assert_eq!(bits(splat(a[l])), a[l].map(f64::to_bits));
            }
        }
    }
}
