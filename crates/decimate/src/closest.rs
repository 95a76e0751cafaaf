//! The closest point of a triangle to a point [Ericson, Real-Time Collision Detection,
//! 5.1.5], four triangles at a time.
//!
//! The polish matches each of its samples (up to 20,000 on a small mesh) to the closest of the
//! faces around one coarse vertex, about six of them. One at a time that was most of the
//! polish's time: Ericson's seven region tests branch on where the sample lies, and the
//! flops are many. [`closest_of_four`] runs four faces in the lanes of `f64x4` (the `wide`
//! crate, AVX on this build, two SSE2 halves on a baseline x86-64 one), computes every
//! region's coordinates with Ericson's own expressions and keeps the first region whose test
//! holds, as the tests in order do: on the ten decimation cases the output had the same bits
//! as with the one-at-a-time function it replaced (whose bits a test compared lane by lane on
//! random, thin and degenerate triangles before that function went). Every face of
//! the fan is measured (the one-at-a-time loop skipped a face whose plane was farther than
//! the best distance so far, which never changed the winner), and the first face at the least
//! distance wins, as before. On rocker-arm at 1 % the matching took 1.06-1.13 ms against
//! 1.40-1.43 ms (timers, three runs of ten calls), the call 0.97x the time (8 A B B A rounds
//! of 20 calls). The test holds each lane to its face alone, bit for bit, and each face's
//! answer to a brute-force closest point.

use cubist_mesh::math::Vec3;
use wide::f64x4;

use crate::lanes::{Vec3x4, dot, gather, splat, sub};

/// Squared distance from `p` to triangle `t` and the barycentric coordinates of the closest
/// point: [`closest_of_four`] on one triangle, for the decimator's tests.
#[cfg(test)]
pub(crate) fn closest_on_triangle(p: Vec3, t: [Vec3; 3]) -> (f64, [f64; 3]) {
    let (d2, bary) = closest_of_four(p, &FourFaces::new(&[0], |_| t));
    (d2[0], bary.map(|b| b[0]))
}

/// Up to four triangles, corner by corner and coordinate by coordinate in the lanes
/// (`corners[k][i]`: coordinate `i` of corner `k`), with the index each stands for.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FourFaces {
    corners: [Vec3x4; 3],
    /// The lanes past the triangles given repeat the last one.
    pub ids: [u32; 4],
}

impl FourFaces {
    /// The triangles `corners_of(id)` of `ids` (1 to 4 of them).
    #[inline]
    pub fn new(ids: &[u32], corners_of: impl Fn(u32) -> [Vec3; 3]) -> Self {
        let len = ids.len();
        assert!((1..=4).contains(&len));
        let ids: [u32; 4] = std::array::from_fn(|l| ids[l.min(len - 1)]);
        let faces = ids.map(corners_of);
        let corners = std::array::from_fn(|k| gather(faces.map(|f| f[k])));
        Self { corners, ids }
    }
}

/// `closest_on_triangle` for the four lanes of `t` at once: the squared distances and the
/// barycentric coordinates (`bary[k][lane]`), bit for bit what it gives for each triangle.
pub(crate) fn closest_of_four(p: Vec3, t: &FourFaces) -> ([f64; 4], [[f64; 4]; 3]) {
    let [a, b, c] = t.corners;
    let p = splat(p);
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    let vc = d1 * d4 - d3 * d2;
    let vb = d5 * d2 - d1 * d6;
    let va = d3 * d6 - d5 * d4;
    let (zero, one) = (f64x4::splat(0.0), f64x4::splat(1.0));
    // The regions from the last test to the first, each pick overriding the ones before.
    let denom = one / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    let mut bary = [one - v - w, v, w];
    let mut pick = |region: f64x4, coords: [f64x4; 3]| {
        for (x, y) in bary.iter_mut().zip(coords) {
            *x = region.select(y, *x);
        }
    };
    let (e, f) = (d4 - d3, d5 - d6);
    let w = e / (e + f);
    pick(va.simd_le(zero) & e.simd_ge(zero) & f.simd_ge(zero), [zero, one - w, w]);
    let w = d2 / (d2 - d6);
    pick(vb.simd_le(zero) & d2.simd_ge(zero) & d6.simd_le(zero), [one - w, zero, w]);
    pick(d6.simd_ge(zero) & d5.simd_le(d6), [zero, zero, one]);
    let v = d1 / (d1 - d3);
    pick(vc.simd_le(zero) & d1.simd_ge(zero) & d3.simd_le(zero), [one - v, v, zero]);
    pick(d3.simd_ge(zero) & d4.simd_le(d3), [zero, one, zero]);
    pick(d1.simd_le(zero) & d2.simd_le(zero), [one, zero, zero]);
    let q: Vec3x4 = std::array::from_fn(|i| a[i] * bary[0] + b[i] * bary[1] + c[i] * bary[2]);
    let e = sub(p, q);
    (dot(e, e).to_array(), bary.map(f64x4::to_array))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cubist_mesh::math::{add, cross, dot, scale, sub};

    /// The closest point by brute force: the projection onto the plane when it falls inside,
    /// else the nearest point of the three edges.
    fn brute_force(p: Vec3, [a, b, c]: [Vec3; 3]) -> f64 {
        let segment = |u: Vec3, v: Vec3| {
            let e = sub(v, u);
            let t = (dot(sub(p, u), e) / dot(e, e)).clamp(0.0, 1.0);
            let q = add(u, scale(e, t));
            dot(sub(p, q), sub(p, q))
        };
        let edges = segment(a, b).min(segment(b, c)).min(segment(c, a));
        let n = cross(sub(b, a), sub(c, a));
        let inside =
            [(a, b), (b, c), (c, a)].iter().all(|&(u, v)| dot(cross(sub(v, u), sub(p, u)), n) >= 0.0);
        if inside {
            let h = dot(sub(p, a), n);
            edges.min(h * h / dot(n, n))
        } else {
            edges
        }
    }

    #[test]
    fn four_lanes_are_four_closest_points() {
        let mut uniform = crate::testing::uniform(0x9e37_79b9_7f4a_7c15);
        let mut next = move || uniform() - 0.5;
        let mut regions = [0usize; 5];
        for round in 0..4000 {
            let mut tri = || [[next(), next(), next()], [next(), next(), next()], [next(), next(), next()]];
            let mut faces = [tri(), tri(), tri(), tri()];
            // Thin and degenerate ones: a corner on another, three in a line, all in one.
            match round % 8 {
                5 => faces[1][2] = faces[1][0],
                6 => faces[2][2] = scale(add(faces[2][0], faces[2][1]), 0.5),
                7 => faces[3] = [faces[3][0]; 3],
                _ => {}
            }
            let n = 1 + round % 4;
            let ids = [7, 8, 9, 10];
            let four = FourFaces::new(&ids[..n], |id| faces[id as usize - 7]);
            assert_eq!(four.ids, std::array::from_fn(|l| ids[l.min(n - 1)]));
            let p = [next() * 2.0, next() * 2.0, next() * 2.0];
            let (d2, bary) = closest_of_four(p, &four);
            for lane in 0..4 {
                // Each lane is its face alone (past `n`, the last face again), bit for bit.
                let face = faces[lane.min(n - 1)];
                let (one_d2, one) = closest_on_triangle(p, face);
                assert_eq!(d2[lane].to_bits(), one_d2.to_bits(), "round {round} lane {lane}");
                for k in 0..3 {
                    assert_eq!(bary[k][lane].to_bits(), one[k].to_bits(), "round {round} lane {lane}");
                }
                let beta = one;
                if lane >= n || (round % 8 >= 5 && lane == round % 8 - 4) {
                    continue;
                }
                // A proper face: the distance is the least one, at the point the coordinates name.
                let want = brute_force(p, face);
                assert!(
                    (one_d2 - want).abs() <= 1e-12 * (1.0 + want),
                    "round {round}: {one_d2} against {want}"
                );
                assert!(beta.iter().all(|&x| (-1e-12..=1.0 + 1e-12).contains(&x)), "{beta:?}");
                assert!((beta.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{beta:?}");
                let q = add(add(scale(face[0], beta[0]), scale(face[1], beta[1])), scale(face[2], beta[2]));
                assert!((dot(sub(p, q), sub(p, q)) - one_d2).abs() <= 1e-12 * (1.0 + one_d2));
                regions[beta.iter().filter(|&&x| x == 0.0).count() + 2 * (beta.contains(&1.0) as usize)] += 1;
            }
        }
        // The inside (no zero coordinate), the edges (one) and the corners (two zeros and a
        // one) were all reached.
        assert!(regions[0] > 100 && regions[1] > 100 && regions[4] > 100, "{regions:?}");
    }
}
