//! The closest point of a triangle to a point [Ericson, Real-Time Collision Detection,
//! 5.1.5], for the polish's matching of input samples to coarse faces.

use cubist_mesh::math::{Vec3, dot, sub};

/// Squared distance from `p` to triangle `[a, b, c]` and the barycentric coordinates of the
/// closest point. Ericson's region tests in his order: the vertex regions, then the edge
/// regions, then the interior.
pub(crate) fn closest_on_triangle(p: Vec3, [a, b, c]: [Vec3; 3]) -> (f64, [f64; 3]) {
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    let vc = d1 * d4 - d3 * d2;
    let vb = d5 * d2 - d1 * d6;
    let va = d3 * d6 - d5 * d4;
    let (e, f) = (d4 - d3, d5 - d6);
    let bary = if d1 <= 0.0 && d2 <= 0.0 {
        [1.0, 0.0, 0.0]
    } else if d3 >= 0.0 && d4 <= d3 {
        [0.0, 1.0, 0.0]
    } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        [1.0 - v, v, 0.0]
    } else if d6 >= 0.0 && d5 <= d6 {
        [0.0, 0.0, 1.0]
    } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        [1.0 - w, 0.0, w]
    } else if va <= 0.0 && e >= 0.0 && f >= 0.0 {
        let w = e / (e + f);
        [0.0, 1.0 - w, w]
    } else {
        let denom = 1.0 / (va + vb + vc);
        let (v, w) = (vb * denom, vc * denom);
        [1.0 - v - w, v, w]
    };
    let q: Vec3 = std::array::from_fn(|i| a[i] * bary[0] + b[i] * bary[1] + c[i] * bary[2]);
    let d = sub(p, q);
    (dot(d, d), bary)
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
    fn closest_points_are_the_nearest_points_of_each_triangle() {
        let mut uniform = crate::testing::uniform(0x9e37_79b9_7f4a_7c15);
        let mut next = move || uniform() - 0.5;
        let mut regions = [0usize; 5];
        for _ in 0..4000 {
            let face = [[next(), next(), next()], [next(), next(), next()], [next(), next(), next()]];
            let p = [next() * 2.0, next() * 2.0, next() * 2.0];
            let (d2, beta) = closest_on_triangle(p, face);
            let want = brute_force(p, face);
            assert!((d2 - want).abs() <= 1e-12 * (1.0 + want), "{d2} against {want}");
            assert!(beta.iter().all(|&x| (-1e-12..=1.0 + 1e-12).contains(&x)), "{beta:?}");
            assert!((beta.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{beta:?}");
            let q = add(add(scale(face[0], beta[0]), scale(face[1], beta[1])), scale(face[2], beta[2]));
            assert!((dot(sub(p, q), sub(p, q)) - d2).abs() <= 1e-12 * (1.0 + d2));
            regions[beta.iter().filter(|&&x| x == 0.0).count() + 2 * (beta.contains(&1.0) as usize)] += 1;
        }
        // The inside (no zero coordinate), the edges (one) and the corners (two zeros and a
        // one) were all reached.
        assert!(regions[0] > 100 && regions[1] > 100 && regions[4] > 100, "{regions:?}");
        // A degenerate triangle (all corners in one point) gives the distance to that point.
        let (d2, _) = closest_on_triangle([1.0, 0.0, 0.0], [[0.0; 3]; 3]);
        assert_eq!(d2, 1.0);
    }
}
