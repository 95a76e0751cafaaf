//! The rotation fit of the local step: `R = argmax_{R in SO(3)} tr(R S)` for a 3x3 `S`
//! (\[LJ19\] eq. 6, the orthogonal Procrustes problem with a determinant constraint).
//!
//! The fast path is Horn's closed-form quaternion method (B. K. P. Horn, "Closed-form solution
//! of absolute orientation using unit quaternions", JOSA A 4(4), 1987): `tr(R S)` is the
//! quadratic form `q^T N q` of the unit quaternion `q` of `R`, for a symmetric traceless 4x4
//! `N` built from `S`, so the best rotation is the eigenvector of `N`'s largest eigenvalue.
//! That eigenvalue is the largest root of the characteristic quartic, found by Newton's method
//! from an upper bound (monotone from above because all roots are real), and its eigenvector is
//! the largest column of the adjugate of `N - lambda I` (as in Theobald's QCP method). Both
//! steps are a fixed, small number of flops and need no branches on the data except the stop.
//!
//! When the top eigenvalue is close to the next one, the adjugate column is small and
//! inaccurate; then (and for zero or non-finite `S`) the fit falls back to a 3x3 SVD
//! (nalgebra) with the reference's determinant fix: `S = U Sigma V^T`, `R = V U^T`, and when
//! `det R < 0` the column of `U` of the smallest singular value is negated.
//!
//! Warm start ([`fit_rotation_near`]): the local step solves the same vertex's problem every
//! outer iteration, and after the first few iterations its answer barely moves, so the fit
//! starts from the previous rotation and takes Newton steps on SO(3) (`f(exp([w]x) R) = f(R) +
//! g.w - 1/2 w^T A w + O(|w|^3)` with `M = R S`, `g = vee(M^T - M)` and `A = tr(M) I -
//! sym(M)`); one or two steps reach round-off. This path also covers the case the closed form
//! handles worst: when the ADMM penalty `rho` has grown large, `S` is nearly rank one, Horn's
//! top eigenvalue nearly double and the adjugate column tiny, so the fast path above falls
//! back to the SVD (25% of all fits on bumpy.obj before the warm start). Newton's convergence
//! there is limited only by the problem's own conditioning (see [`refine_rotation`]).
//!
//! Shapes: `Mat3` is row-major `[[f64; 3]; 3]`, `m[r][c]`.

use cubist_mesh::math::SymAdjugate;
pub use cubist_mesh::math::{Mat3, det, mul, mul_transpose_vec, mul_vec, trace_product, transpose};

/// The identity.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Newton iterations for the quartic's largest root before giving up on the fast path. From the
/// upper bound `sqrt(3) |S|_F` a simple root is reached in 5 to 8 steps; a (near) double root
/// converges only linearly, and such an `S` goes to the SVD anyway.
const MAX_NEWTON: usize = 40;

/// Newton stops after a step below this (for `|S|_F = 1`, where the root is of order 1).
/// Convergence is quadratic at a root separated by the gap that [`MIN_ADJUGATE`] guarantees
/// (at least about 2.5e-4), so the remaining error is about `step^2 / gap < 1e-16`; a much
/// smaller threshold would never be met through the rounding noise of the quartic.
const NEWTON_TOL: f64 = 1e-10;

/// The fast path is trusted when the largest adjugate column of `N - lambda I` (for `|S|_F = 1`)
/// has at least this norm. That column equals `prod_{j > 1} (lambda_j - lambda_1) q` and its
/// error from a root error `delta` is about `delta / prod`, with `delta ~ 1e-16 / prod`; so
/// `1e-3` keeps the quaternion error near `1e-10` and sends only nearly degenerate fits (two
/// singular values nearly cancelling) to the SVD.
const MIN_ADJUGATE: f64 = 1e-3;

/// Newton steps on SO(3) before the warm-started fit gives up and calls [`fit_rotation`]: from
/// a good start one or two suffice; more means the start was far (the first outer iterations)
/// and the closed form is cheaper than wandering.
const MAX_REFINE: usize = 4;

/// The warm-started fit stops after a Newton step of at most this norm (radians, for
/// `|S|_F = 1`). Newton's error after a step of size `h` is at most `h^2 / (2 lambda_min(A))`,
/// and `1e-16 / lambda_min(A)` is the rotation's own sensitivity to round-off in `S` (the
/// condition number of the polar factor), so `h <= 1e-8` leaves an error no larger than what
/// any exact method gets from the rounding of `S`.
const REFINE_TOL: f64 = 1e-8;

/// Smallest accepted pivot of `A`'s LDL^T factorisation (relative to `|S|_F`): the start is near a strict local
/// maximum (which on SO(3) is the global one) only when `A` is positive definite.
const MIN_PIVOT: f64 = 1e-14;

/// `R = argmax tr(R S)` starting from a rotation `guess` near the answer (see the module doc):
/// Newton steps on SO(3), else the closed form [`fit_rotation`].
#[inline]
pub fn fit_rotation_near(s: &Mat3, guess: &Mat3) -> Mat3 {
    match refine_rotation(s, guess) {
        Some(r) => r,
        None => fit_rotation(s),
    }
}

/// Newton's method for `max tr(R S)` on SO(3) from `guess`; `None` when it does not converge in
/// `MAX_REFINE` steps or meets a point where `A` is not positive definite (so `guess` was
/// not in the basin of the maximum), or `S` is zero or not finite.
///
/// Every critical point of `tr(R S)` is an eigenvector of Horn's `N` and only the top one is a
/// local maximum, so a converged iterate with `A` positive definite is the global optimum.
/// The iterate is kept as a unit quaternion, composed on the left with the step
/// `(1, w / 2)` normalised (a second-order retraction, enough for quadratic convergence), so
/// the result is orthogonal to round-off however many steps were taken.
pub fn refine_rotation(s: &Mat3, guess: &Mat3) -> Option<Mat3> {
    let f2: f64 = s.iter().flatten().map(|x| x * x).sum();
    if !(f2 > 1e-300 && f2.is_finite()) {
        return None;
    }
    let norm = f2.sqrt();
    // The iterate is an unnormalised quaternion `q`: its matrix formula gives `|q|^2 R`, which
    // scales `M`, `A` and `g` alike and leaves the step unchanged, so the loop needs one
    // division (the determinant) per step and none for normalising.
    let mut q = scaled_quaternion(guess);
    for _ in 0..MAX_REFINE {
        let m = mul(&quaternion_to_matrix(q), s);
        let scale = norm * (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        let tr = m[0][0] + m[1][1] + m[2][2];
        let g = [m[1][2] - m[2][1], m[2][0] - m[0][2], m[0][1] - m[1][0]];
        // A = tr(M) I - sym(M); positive definite by Sylvester's criterion with every pivot
        // (d0 = m1, d1 = m2 / m1, d2 = det / m2) above MIN_PIVOT relative to |M|.
        let (a00, a11, a22) = (tr - m[0][0], tr - m[1][1], tr - m[2][2]);
        let a01 = -0.5 * (m[0][1] + m[1][0]);
        let a02 = -0.5 * (m[0][2] + m[2][0]);
        let a12 = -0.5 * (m[1][2] + m[2][1]);
        let adj = SymAdjugate::of([a00, a01, a02, a11, a12, a22]);
        let t = MIN_PIVOT * scale;
        // Negated so that NaN (a non-finite guess) also returns None.
        if !(a00 > t && adj.c[5] > t * a00 && adj.det > t * adj.c[5]) {
            return None;
        }
        let w = adj.solve(g);
        let h2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
        q = quaternion_product([1.0, 0.5 * w[0], 0.5 * w[1], 0.5 * w[2]], q);
        if h2 <= REFINE_TOL * REFINE_TOL {
            let inv = 1.0 / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
            let mut r = quaternion_to_matrix(q);
            for x in r.iter_mut().flatten() {
                *x *= inv;
            }
            return Some(r);
        }
    }
    None
}

/// `R = argmax tr(R S)` over rotations (see the module doc).
#[inline]
pub fn fit_rotation(s: &Mat3) -> Mat3 {
    match fit_rotation_horn(s) {
        Some(r) => r,
        None => fit_rotation_svd(s),
    }
}

/// Horn's quaternion method; `None` when the problem is too ill-conditioned for it (or `S` is
/// zero or not finite).
pub fn fit_rotation_horn(s: &Mat3) -> Option<Mat3> {
    let f2: f64 = s.iter().flatten().map(|x| x * x).sum();
    if !(f2 > 1e-300 && f2.is_finite()) {
        return None;
    }
    let inv = 1.0 / f2.sqrt();
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s.map(|r| r.map(|x| x * inv));

    // Horn's N, for tr(R S) = sum b^T R a with S = sum a b^T.
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    // det(N - x I) = x^4 + c2 x^2 + c1 x + c0 with c2 = -2 |S|_F^2 = -2, c1 = -8 det S.
    let det_s = sxx * (syy * szz - syz * szy) - sxy * (syx * szz - syz * szx) + sxz * (syx * szy - syy * szx);
    let c2 = -2.0;
    let c1 = -8.0 * det_s;
    let c0 = det4(&n);
    // The largest eigenvalue is at most sigma_1 + sigma_2 + sigma_3 <= sqrt(3) |S|_F.
    let mut x = 3f64.sqrt();
    let mut converged = false;
    for _ in 0..MAX_NEWTON {
        let x2 = x * x;
        let p = (x2 + c2) * x2 + c1 * x + c0;
        let dp = (4.0 * x2 + 2.0 * c2) * x + c1;
        if dp <= 0.0 {
            break;
        }
        let step = p / dp;
        x -= step;
        if step.abs() <= NEWTON_TOL {
            converged = true;
            break;
        }
    }
    if !converged {
        return None;
    }
    let mut a = n;
    for (k, row) in a.iter_mut().enumerate() {
        row[k] -= x;
    }
    let adj = adjugate4(&a);
    let mut best = 0;
    let mut best_norm2 = -1.0;
    for (k, col) in adj.iter().enumerate() {
        let n2: f64 = col.iter().map(|c| c * c).sum();
        if n2 > best_norm2 {
            best_norm2 = n2;
            best = k;
        }
    }
    if best_norm2.is_nan() || best_norm2 < MIN_ADJUGATE * MIN_ADJUGATE {
        return None;
    }
    let q = adj[best].map(|c| c / best_norm2.sqrt());
    Some(quaternion_to_matrix(q))
}

/// The SVD fit with the reference's determinant fix (see the module doc). Zero or non-finite
/// `S` gives the identity.
pub fn fit_rotation_svd(s: &Mat3) -> Mat3 {
    if !s.iter().flatten().all(|x| x.is_finite()) {
        return IDENTITY;
    }
    let m = nalgebra::Matrix3::from_fn(|r, c| s[r][c]);
    let svd = m.svd(true, true);
    let (Some(mut u), Some(v_t)) = (svd.u, svd.v_t) else {
        return IDENTITY;
    };
    let v = v_t.transpose();
    let r = v * u.transpose();
    let r = if r.determinant() < 0.0 {
        let sv = svd.singular_values;
        let mut k = 0;
        for j in 1..3 {
            if sv[j] < sv[k] {
                k = j;
            }
        }
        for row in 0..3 {
            u[(row, k)] = -u[(row, k)];
        }
        v * u.transpose()
    } else {
        r
    };
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| r[(i, j)]))
}

/// The rotation matrix of the unit quaternion `(w, x, y, z)`.
#[inline]
fn quaternion_to_matrix([w, x, y, z]: [f64; 4]) -> Mat3 {
    [
        [w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (y * x + w * z), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x)],
        [2.0 * (z * x - w * y), 2.0 * (z * y + w * x), w * w - x * x - y * y + z * z],
    ]
}

/// The Hamilton product `a b` of quaternions `(w, x, y, z)`: the rotation of `a` after that
/// of `b`.
#[inline]
fn quaternion_product([aw, ax, ay, az]: [f64; 4], [bw, bx, by, bz]: [f64; 4]) -> [f64; 4] {
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + bw * ax + ay * bz - az * by,
        aw * by + bw * ay + az * bx - ax * bz,
        aw * bz + bw * az + ax * by - ay * bx,
    ]
}

/// A quaternion of a rotation matrix, scaled by `4 q_k` for its largest component `q_k`
/// (Shepperd's method without the square root and the division: the branch on the largest
/// of `w^2, x^2, y^2, z^2` keeps it well away from zero).
#[inline]
fn scaled_quaternion(m: &Mat3) -> [f64; 4] {
    let tr = m[0][0] + m[1][1] + m[2][2];
    if tr > m[0][0].max(m[1][1]).max(m[2][2]) {
        [1.0 + tr, m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1]]
    } else if m[0][0] >= m[1][1] && m[0][0] >= m[2][2] {
        [m[2][1] - m[1][2], 1.0 + m[0][0] - m[1][1] - m[2][2], m[0][1] + m[1][0], m[0][2] + m[2][0]]
    } else if m[1][1] >= m[2][2] {
        [m[0][2] - m[2][0], m[0][1] + m[1][0], 1.0 + m[1][1] - m[0][0] - m[2][2], m[1][2] + m[2][1]]
    } else {
        [m[1][0] - m[0][1], m[0][2] + m[2][0], m[1][2] + m[2][1], 1.0 + m[2][2] - m[0][0] - m[1][1]]
    }
}

/// Determinant of a 4x4 matrix by its 2x2 minors.
#[inline]
fn det4(m: &[[f64; 4]; 4]) -> f64 {
    let (s, c) = minors2(m);
    s[0] * c[5] - s[1] * c[4] + s[2] * c[3] + s[3] * c[2] - s[4] * c[1] + s[5] * c[0]
}

/// The twelve 2x2 minors of rows 0-1 (`s`) and rows 2-3 (`c`) used by the Laplace expansion.
#[inline]
fn minors2(m: &[[f64; 4]; 4]) -> ([f64; 6], [f64; 6]) {
    let s = [
        m[0][0] * m[1][1] - m[1][0] * m[0][1],
        m[0][0] * m[1][2] - m[1][0] * m[0][2],
        m[0][0] * m[1][3] - m[1][0] * m[0][3],
        m[0][1] * m[1][2] - m[1][1] * m[0][2],
        m[0][1] * m[1][3] - m[1][1] * m[0][3],
        m[0][2] * m[1][3] - m[1][2] * m[0][3],
    ];
    let c = [
        m[2][0] * m[3][1] - m[3][0] * m[2][1],
        m[2][0] * m[3][2] - m[3][0] * m[2][2],
        m[2][0] * m[3][3] - m[3][0] * m[2][3],
        m[2][1] * m[3][2] - m[3][1] * m[2][2],
        m[2][1] * m[3][3] - m[3][1] * m[2][3],
        m[2][2] * m[3][3] - m[3][2] * m[2][3],
    ];
    (s, c)
}

/// The adjugate of a 4x4 matrix (the inverse times the determinant), as columns: `adj[k]` is
/// column `k`. For a symmetric matrix rows and columns coincide.
#[inline]
fn adjugate4(m: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let (s, c) = minors2(m);
    // Row r of the inverse-times-determinant; the matrix is symmetric here, so these rows are
    // also the columns.
    [
        [
            m[1][1] * c[5] - m[1][2] * c[4] + m[1][3] * c[3],
            -m[0][1] * c[5] + m[0][2] * c[4] - m[0][3] * c[3],
            m[3][1] * s[5] - m[3][2] * s[4] + m[3][3] * s[3],
            -m[2][1] * s[5] + m[2][2] * s[4] - m[2][3] * s[3],
        ],
        [
            -m[1][0] * c[5] + m[1][2] * c[2] - m[1][3] * c[1],
            m[0][0] * c[5] - m[0][2] * c[2] + m[0][3] * c[1],
            -m[3][0] * s[5] + m[3][2] * s[2] - m[3][3] * s[1],
            m[2][0] * s[5] - m[2][2] * s[2] + m[2][3] * s[1],
        ],
        [
            m[1][0] * c[4] - m[1][1] * c[2] + m[1][3] * c[0],
            -m[0][0] * c[4] + m[0][1] * c[2] - m[0][3] * c[0],
            m[3][0] * s[4] - m[3][1] * s[2] + m[3][3] * s[0],
            -m[2][0] * s[4] + m[2][1] * s[2] - m[2][3] * s[0],
        ],
        [
            -m[1][0] * c[3] + m[1][1] * c[1] - m[1][2] * c[0],
            m[0][0] * c[3] - m[0][1] * c[1] + m[0][2] * c[0],
            -m[3][0] * s[3] + m[3][1] * s[1] - m[3][2] * s[0],
            m[2][0] * s[3] - m[2][1] * s[1] + m[2][2] * s[0],
        ],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (SplitMix64) so the tests need no rand dependency.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
        fn mat(&mut self) -> Mat3 {
            [0; 3].map(|_| [0; 3].map(|_| self.next()))
        }
    }

    /// Agreement of the fit with the SVD oracle (the tolerance the issue asks for).
    const ORACLE_TOL: f64 = 1e-9;

    fn max_diff(a: &Mat3, b: &Mat3) -> f64 {
        a.iter().flatten().zip(b.iter().flatten()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
    }

    fn is_rotation(r: &Mat3) -> bool {
        let rtr = mul(&transpose(r), r);
        max_diff(&rtr, &IDENTITY) < 1e-12 && (det(r) - 1.0).abs() < 1e-12
    }

    /// How well the optimum is separated: the gap of Horn's top eigenvalue relative to the
    /// norm. Below 1e-6 the optimal rotation itself is ill-conditioned and two exact methods may
    /// disagree by more than 1e-9 while being equally optimal.
    fn separation(s: &Mat3) -> f64 {
        let m = nalgebra::Matrix3::from_fn(|r, c| s[r][c]);
        let mut sv: Vec<f64> = m.singular_values().iter().copied().collect();
        sv.sort_by(|a, b| b.total_cmp(a));
        let sign = m.determinant().signum();
        (sv[1] + sign * sv[2]) / sv[0].max(1e-300)
    }

    fn check(s: &Mat3) {
        let oracle = fit_rotation_svd(s);
        check_fit(s, &fit_rotation(s), &oracle);
        // Warm starts: at the answer, near it, and far from it (identity, its reverse).
        let near = mul(&small_rotation([1e-3, -2e-3, 5e-4]), &oracle);
        let far = mul(&small_rotation([2.0, 0.5, -1.0]), &oracle);
        for guess in [oracle, near, far, IDENTITY, transpose(&oracle)] {
            check_fit(s, &fit_rotation_near(s, &guess), &oracle);
        }
    }

    /// `exp([w]x)` by Rodrigues' formula.
    fn small_rotation(w: [f64; 3]) -> Mat3 {
        let t = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let k = w.map(|x| x / t);
        let (sn, cs) = t.sin_cos();
        let kx: Mat3 = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
        let kx2 = mul(&kx, &kx);
        [0, 1, 2].map(|i| [0, 1, 2].map(|j| IDENTITY[i][j] + sn * kx[i][j] + (1.0 - cs) * kx2[i][j]))
    }

    fn check_fit(s: &Mat3, r: &Mat3, oracle: &Mat3) {
        let r = *r;
        let oracle = *oracle;
        assert!(is_rotation(&r), "{r:?}");
        assert!(
            trace_product(&r, s) >= trace_product(&oracle, s) - 1e-12,
            "fit is less optimal than the SVD for {s:?}"
        );
        if separation(s) > 1e-6 {
            assert!(max_diff(&r, &oracle) < ORACLE_TOL, "{s:?}: {r:?} vs {oracle:?}");
        }
    }

    #[test]
    fn agrees_with_svd_on_random_matrices() {
        let mut rng = Rng(1);
        for _ in 0..20_000 {
            check(&rng.mat());
        }
    }

    #[test]
    fn agrees_with_svd_on_rank_two_and_rank_one() {
        let mut rng = Rng(2);
        for _ in 0..5000 {
            // S = a1 b1^T + a2 b2^T has rank two, like the spokes of a flat one-ring.
            let a = [0; 2].map(|_| [rng.next(), rng.next(), rng.next()]);
            let b = [0; 2].map(|_| [rng.next(), rng.next(), rng.next()]);
            let s: Mat3 = [0, 1, 2].map(|i| [0, 1, 2].map(|j| a[0][i] * b[0][j] + a[1][i] * b[1][j]));
            check(&s);
            let s1: Mat3 = [0, 1, 2].map(|i| [0, 1, 2].map(|j| a[0][i] * b[0][j]));
            for r in [fit_rotation(&s1), fit_rotation_near(&s1, &IDENTITY)] {
                assert!(is_rotation(&r));
                assert!(trace_product(&r, &s1) >= trace_product(&fit_rotation_svd(&s1), &s1) - 1e-12);
            }
        }
    }

    #[test]
    fn agrees_with_svd_on_reflected_inputs() {
        let mut rng = Rng(3);
        for _ in 0..5000 {
            let mut s = rng.mat();
            if det(&s) > 0.0 {
                for v in &mut s[0] {
                    *v = -*v;
                }
            }
            check(&s);
        }
        // A pure reflection with a clear smallest singular value.
        check(&[[1.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, -0.1]]);
    }

    #[test]
    fn recovers_a_known_rotation() {
        let mut rng = Rng(4);
        for _ in 0..1000 {
            let r0 = fit_rotation_svd(&rng.mat());
            // S = sum a (R0 a)^T = A A^T R0^T is maximised by R0 when A A^T is SPD.
            let pts: Vec<[f64; 3]> = (0..5).map(|_| [rng.next(), rng.next(), rng.next()]).collect();
            let mut s = [[0.0; 3]; 3];
            for p in &pts {
                let q = mul_vec(&r0, *p);
                for i in 0..3 {
                    for j in 0..3 {
                        s[i][j] += p[i] * q[j];
                    }
                }
            }
            let r = fit_rotation(&s);
            assert!(max_diff(&r, &r0) < ORACLE_TOL);
            assert!(fit_rotation_horn(&s).is_some(), "well-posed fits take the fast path");
            let near = mul(&small_rotation([1e-4, 3e-4, -2e-4]), &r0);
            let refined = refine_rotation(&s, &near).expect("a warm start near the answer converges");
            assert!(max_diff(&refined, &r0) < ORACLE_TOL);
        }
    }

    /// The regime of a large ADMM penalty: `S = S0 + rho n w^T` with `|S0| / rho` tiny, where
    /// the top eigenvalue of Horn's matrix is nearly double. From near the answer the warm start
    /// converges (no fallback) to a certified optimum: `R S` symmetric to round-off (the
    /// first-order condition; nalgebra's SVD misses it by up to 5e-9 relative here, and Horn's
    /// adjugate is no better, so neither is an oracle at 1e-9 in this regime) and an objective no
    /// lower than the SVD's.
    #[test]
    fn warm_start_handles_a_dominant_rank_one_term() {
        let mut rng = Rng(5);
        for rho in [1e2, 1e4, 1e6] {
            for _ in 0..2000 {
                let s0 = rng.mat();
                let (n, w) = ([rng.next(), rng.next(), rng.next()], [rng.next(), rng.next(), rng.next()]);
                let s: Mat3 = [0, 1, 2].map(|i| [0, 1, 2].map(|j| s0[i][j] + rho * n[i] * w[j]));
                let oracle = fit_rotation_svd(&s);
                let guess = mul(&small_rotation([1e-5, -1e-5, 2e-5]), &oracle);
                let r = refine_rotation(&s, &guess).expect("converges from a near start");
                assert!(is_rotation(&r));
                let norm = s.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
                assert!(trace_product(&r, &s) >= trace_product(&oracle, &s) - 1e-14 * norm);
                let m = mul(&r, &s);
                let skew = [m[1][2] - m[2][1], m[2][0] - m[0][2], m[0][1] - m[1][0]];
                assert!(skew.iter().all(|x| x.abs() < 1e-13 * norm), "rho {rho}: {skew:?}");
            }
        }
    }

    #[test]
    fn quaternion_round_trip() {
        let mut rng = Rng(6);
        for _ in 0..1000 {
            let r = fit_rotation_svd(&rng.mat());
            let q = scaled_quaternion(&r);
            let inv = 1.0 / q.iter().map(|c| c * c).sum::<f64>();
            let back = quaternion_to_matrix(q).map(|row| row.map(|x| x * inv));
            assert!(max_diff(&back, &r) < 1e-14);
        }
    }

    #[test]
    fn degenerate_inputs_give_a_rotation() {
        for s in [[[0.0; 3]; 3], [[f64::NAN; 3]; 3], [[1e-200; 3]; 3]] {
            assert!(is_rotation(&fit_rotation(&s)));
            assert!(is_rotation(&fit_rotation_near(&s, &IDENTITY)));
        }
        assert_eq!(fit_rotation(&IDENTITY), IDENTITY);
    }
}
