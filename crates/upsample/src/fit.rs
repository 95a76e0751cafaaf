//! The regularised affine fit of one stencil [MS11, section 4].
//!
//! # Symbols
//! | paper / docs | here | shape |
//! |---|---|---|
//! | stencil `N(s) = {s} + one-ring` | `stencil` | vertex indices |
//! | rest positions `p_j`, deformed `q_j` | `rest[j]`, `deformed[j]` | `[f64; 3]` |
//! | centroids `p̄`, `q̄` | [`Fit::rest_centroid`], [`Fit::deformed_centroid`] | `[f64; 3]` |
//! | `C = sum (p_j - p̄)(p_j - p̄)^T` | `c` | 3x3 symmetric |
//! | `M = sum (q_j - q̄)(p_j - p̄)^T` | `m` | 3x3 |
//! | affine map `q = A p + b` | [`Fit::linear`] `= A`, `b = q̄ - A p̄` | 3x3 row-major |
//! | prior `A_0` | `prior` | 3x3 row-major |
//!
//! # What is solved
//! `min_A sum_j |A (p_j - p̄) - (q_j - q̄)|^2 + sum_k lambda_k |(A - A_0) v_k|^2`, where
//! `C = sum_k sigma_k v_k v_k^T` and `lambda_k = max(0, t - sigma_k)` with
//! `t = max(tau * sigma_max, floor)`. Its solution is, direction by direction,
//! `A v_k = (M v_k + lambda_k A_0 v_k) / (sigma_k + lambda_k)`.
//!
//! # Invariants
//! - Exact for affine data: if `q_j = A* p_j + b*` then `M v_k = sigma_k A* v_k`, so every
//!   direction with `lambda_k = 0` gets `A* v_k` whatever the prior, and every other direction
//!   gets `A* v_k` whenever the prior is `A*` on it. The upsampler's priors are inherited from
//!   coarser fits, so an affine deformation of the coarse mesh is reproduced exactly at every
//!   level (this is why the prior is a fitted map and not a rotation: a pull towards the
//!   Procrustes rotation would bias every non-rigid affine map).
//! - Stable: the denominators are at least `t > 0`, so flat, collinear, tiny and single-point
//!   stencils give a finite map that tends to the prior as the stencil degenerates.
//! - Scale-invariant: `tau` is relative to the stencil's own largest spread; `floor` (from the
//!   mesh's bounding box) only acts on stencils whose points coincide to ~8 digits.
//!
//! # Cost
//! O(stencil) for the sums; a well-conditioned stencil (`4 det C >= tau tr(C)^3`, which
//! implies `sigma_min >= tau sigma_max`) is solved by the adjugate, the rest by a cyclic
//! Jacobi eigensolver (about four sweeps to machine precision). No allocation.

pub(crate) use cubist_mesh::math::{Mat3, mul_vec};
use cubist_mesh::math::{Vec3, add, cross, det, sub};

/// The identity map.
pub(crate) const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// A vertex's rest and deformed positions side by side, `[p, q]` at the current level: a fit
/// reads both, so one cache line (or two) serves a stencil vertex.
///
/// A plain array rather than a struct with named fields so that a buffer of them comes zeroed
/// from the allocator (`vec![[[0.0; 3]; 2]; n]`, which Rust allocates zeroed for arrays of
/// floats but not for structs): the kernel then provides each page when the replay first
/// writes it, instead of the serial set-up writing 26 MB (on igea-loop-1m) of placeholders
/// that no fit ever reads.
pub(crate) type Point = [Vec3; 2];

/// How far a fit relied on its prior.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FitKind {
    /// Every direction was determined by the data: plain least squares.
    Determined,
    /// At least one thin direction took part of its image from the prior.
    Regularized,
    /// The stencil's points coincide (or it is one point): the prior's linear part is used.
    Degenerate,
}

/// The thresholds of the fit.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Conditioning {
    /// Relative threshold `tau` on `sigma_k / sigma_max` (see [`crate::Params::regularization`]).
    pub tau: f64,
    /// Absolute threshold on `sigma_k`, in squared length units.
    pub floor: f64,
}

/// A fitted affine map, stored around the stencil's centroids for accuracy:
/// `q = linear (p - rest_centroid) + deformed_centroid`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fit {
    /// `A`.
    pub linear: Mat3,
    /// `p̄`.
    pub rest_centroid: Vec3,
    /// `q̄`.
    pub deformed_centroid: Vec3,
    /// How much the prior contributed.
    pub kind: FitKind,
}

impl Fit {
    /// The fitted map applied to a rest position: `A (p - p̄) + q̄`.
    #[inline]
    pub(crate) fn apply(&self, p: Vec3) -> Vec3 {
        add(mul_vec(&self.linear, sub(p, self.rest_centroid)), self.deformed_centroid)
    }
}

/// The regularised least-squares affine map from `rest` to `deformed` over `stencil`
/// [MS11, eq. 2, with the Tikhonov term of the module doc].
pub(crate) fn fit_affine(points: &[Point], stencil: &[u32], prior: &Mat3, cond: &Conditioning) -> Fit {
    debug_assert!(!stencil.is_empty(), "a stencil holds at least its centre");
    let inv_n = 1.0 / stencil.len() as f64;
    let (mut pc, mut qc) = ([0.0; 3], [0.0; 3]);
    for &v in stencil {
        let [p, q] = points[v as usize];
        pc = add(pc, p);
        qc = add(qc, q);
    }
    pc = pc.map(|x| x * inv_n);
    qc = qc.map(|x| x * inv_n);
    // Second pass around the centroids: the sums of products stay accurate however far the
    // stencil is from the origin.
    let mut c = [[0.0; 3]; 3];
    let mut m = [[0.0; 3]; 3];
    for &v in stencil {
        let [p, q] = points[v as usize];
        let x = sub(p, pc);
        let y = sub(q, qc);
        for r in 0..3 {
            for k in r..3 {
                c[r][k] += x[r] * x[k];
            }
            for k in 0..3 {
                m[r][k] += y[r] * x[k];
            }
        }
    }
    c[1][0] = c[0][1];
    c[2][0] = c[0][2];
    c[2][1] = c[1][2];
    let (linear, kind) = solve_regularized(&c, &m, prior, cond);
    Fit { linear, rest_centroid: pc, deformed_centroid: qc, kind }
}

/// `A` solving `A (C + Lambda) = M + A_0 Lambda` with `Lambda = sum_k lambda_k v_k v_k^T` (module
/// doc), given the stencil's covariance `c` and cross-covariance `m`.
pub(crate) fn solve_regularized(c: &Mat3, m: &Mat3, prior: &Mat3, cond: &Conditioning) -> (Mat3, FitKind) {
    let trace = c[0][0] + c[1][1] + c[2][2];
    // NaN-safe: a non-positive or NaN spread is degenerate.
    if trace.is_nan() || trace <= cond.floor {
        return (*prior, FitKind::Degenerate);
    }
    let det = det(c);
    // sigma_max <= tr and sigma_mid * sigma_max <= (tr / 2)^2, so sigma_min = det / (sigma_mid
    // sigma_max) >= 4 det / tr^2; when that bound clears tau * tr, every direction is determined.
    if det > 0.0 && 4.0 * det >= cond.tau * trace * trace * trace && 4.0 * det >= cond.floor * trace * trace {
        return (solve_shifted(c, m, None), FitKind::Determined);
    }
    let sigma = symmetric_eigenvalues(c);
    let threshold = (cond.tau * sigma[0]).max(cond.floor);
    if sigma[2] >= threshold {
        return (solve_shifted(c, m, None), FitKind::Determined);
    }
    if sigma[1] >= threshold {
        // The common case, a flat stencil: only the thinnest direction is regularised.
        if let Some(v3) = null_vector(c, sigma[2], sigma[0]) {
            let lambda = threshold - sigma[2];
            return (solve_shifted(c, m, Some((lambda, v3, mul_vec(prior, v3)))), FitKind::Regularized);
        }
    }
    (solve_spectral(c, m, prior, threshold), FitKind::Regularized)
}

/// `A = (M + lambda (A_0 v) v^T) (C + lambda v v^T)^-1` by the adjugate, for a rank-one
/// regularisation `Some((lambda, v, A_0 v))` or none. Exact for affine data whatever `v` is, as
/// long as the prior is exact along it; the shifted matrix has eigenvalues at least the
/// threshold, so the inverse is bounded by `1 / (tau sigma_max)`.
fn solve_shifted(c: &Mat3, m: &Mat3, rank_one: Option<(f64, Vec3, Vec3)>) -> Mat3 {
    let (mut cs, mut ms) = (*c, *m);
    if let Some((lambda, v, pv)) = rank_one {
        for r in 0..3 {
            for k in 0..3 {
                cs[r][k] += lambda * v[r] * v[k];
                ms[r][k] += lambda * pv[r] * v[k];
            }
        }
    }
    let adj = adjugate(&cs);
    let inv_det = 1.0 / det(&cs);
    let mut a = [[0.0; 3]; 3];
    for r in 0..3 {
        for k in 0..3 {
            a[r][k] = (ms[r][0] * adj[0][k] + ms[r][1] * adj[1][k] + ms[r][2] * adj[2][k]) * inv_det;
        }
    }
    a
}

/// The general case (two or three thin directions: collinear or nearly coincident stencils):
/// `A v_k = (M v_k + lambda_k A_0 v_k) / (sigma_k + lambda_k)` over a Jacobi eigenbasis.
fn solve_spectral(c: &Mat3, m: &Mat3, prior: &Mat3, threshold: f64) -> Mat3 {
    let (sigma, v) = symmetric_eigen(*c);
    let mut a = [[0.0; 3]; 3];
    for k in 0..3 {
        let vk = [v[0][k], v[1][k], v[2][k]];
        // Rounding can leave a zero eigenvalue slightly negative.
        let s = sigma[k].max(0.0);
        let lambda = (threshold - s).max(0.0);
        let mv = mul_vec(m, vk);
        let pv = mul_vec(prior, vk);
        let inv = 1.0 / (s + lambda);
        for r in 0..3 {
            let col = (mv[r] + lambda * pv[r]) * inv;
            for j in 0..3 {
                a[r][j] += col * vk[j];
            }
        }
    }
    a
}

/// The eigenvalues of a symmetric 3x3 matrix, largest first, clamped at zero (the matrices
/// here are covariances). The largest comes from the closed form of O. K. Smith, *Eigenvalues
/// of a symmetric 3x3 matrix*, CACM 4(4), 1961; the other two from the trace and the
/// determinant (`sigma_2 + sigma_3 = tr - sigma_1`, `sigma_2 sigma_3 = det / sigma_1`), which
/// keeps a small `sigma_3` accurate to rounding relative to itself where the closed form's
/// `acos` would lose half the digits near a repeated root.
pub(crate) fn symmetric_eigenvalues(c: &Mat3) -> [f64; 3] {
    let p1 = c[0][1] * c[0][1] + c[0][2] * c[0][2] + c[1][2] * c[1][2];
    let trace = c[0][0] + c[1][1] + c[2][2];
    let q = trace / 3.0;
    let d = [c[0][0] - q, c[1][1] - q, c[2][2] - q];
    let p2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + 2.0 * p1;
    if p2.is_nan() || p2 <= 0.0 {
        let q = q.max(0.0);
        return [q, q, q];
    }
    let p = (p2 / 6.0).sqrt();
    let b = [
        [d[0] / p, c[0][1] / p, c[0][2] / p],
        [c[1][0] / p, d[1] / p, c[1][2] / p],
        [c[2][0] / p, c[2][1] / p, d[2] / p],
    ];
    let r = (0.5 * det(&b)).clamp(-1.0, 1.0);
    let sigma1 = (q + 2.0 * p * (r.acos() / 3.0).cos()).max(0.0);
    if sigma1.is_nan() || sigma1 <= 0.0 {
        return [0.0; 3];
    }
    let sum = (trace - sigma1).max(0.0);
    let product = (det(c) / sigma1).max(0.0);
    let sigma2 = (0.5 * (sum + (sum * sum - 4.0 * product).max(0.0).sqrt())).min(sigma1);
    let sigma3 = if sigma2 > 0.0 { (product / sigma2).min(sigma2) } else { 0.0 };
    [sigma1, sigma2, sigma3]
}

/// A unit vector spanning the null space of `C - sigma I` for a simple eigenvalue `sigma`: the
/// longest cross product of two rows. `None` when the other two eigenvalues are too close to
/// `sigma` (relative to `scale`) for the rows to define it.
fn null_vector(c: &Mat3, sigma: f64, scale: f64) -> Option<Vec3> {
    let r0 = [c[0][0] - sigma, c[0][1], c[0][2]];
    let r1 = [c[1][0], c[1][1] - sigma, c[1][2]];
    let r2 = [c[2][0], c[2][1], c[2][2] - sigma];
    let mut best = [0.0; 3];
    let mut best_len2 = 0.0;
    for x in [cross(r0, r1), cross(r0, r2), cross(r1, r2)] {
        let l2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
        if l2 > best_len2 {
            best = x;
            best_len2 = l2;
        }
    }
    // The cross products scale as (sigma_1 - sigma)(sigma_2 - sigma); below 1e-10 of sigma_1^2 the
    // rows are too nearly parallel to give a direction to better than rounding.
    if best_len2.is_nan() || best_len2 <= (1e-10 * scale * scale).powi(2) {
        return None;
    }
    let inv = 1.0 / best_len2.sqrt();
    Some(best.map(|x| x * inv))
}

/// Eigenvalues and eigenvectors of a symmetric 3x3 matrix by cyclic Jacobi rotations
/// (Numerical Recipes, section 11.1): returns `sigma` and `V` with column `k` of `V`
/// (`v[.][k]`) the unit eigenvector of `sigma[k]`; `V` is orthogonal to rounding.
pub(crate) fn symmetric_eigen(mut a: Mat3) -> ([f64; 3], Mat3) {
    let mut v = IDENTITY;
    // Jacobi converges quadratically; 3x3 matrices reach rounding level in 3-5 sweeps, and
    // the cap only guards against a pathological input looping forever.
    for _sweep in 0..16 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if off.is_nan() || off <= 1e-32 * diag {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            let apq = a[p][q];
            if apq == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
            // t = tan of the rotation angle, the smaller root of t^2 + 2 theta t - 1 = 0; for
            // huge theta the square would overflow and t -> 1 / (2 theta).
            let t = if theta.abs() > 1e150 {
                0.5 / theta
            } else {
                theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
            };
            let cs = 1.0 / (t * t + 1.0).sqrt();
            let sn = t * cs;
            a[p][p] -= t * apq;
            a[q][q] += t * apq;
            a[p][q] = 0.0;
            a[q][p] = 0.0;
            let r = 3 - p - q;
            let (arp, arq) = (a[r][p], a[r][q]);
            a[r][p] = cs * arp - sn * arq;
            a[p][r] = a[r][p];
            a[r][q] = sn * arp + cs * arq;
            a[q][r] = a[r][q];
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = cs * vp - sn * vq;
                row[q] = sn * vp + cs * vq;
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

fn adjugate(c: &Mat3) -> Mat3 {
    [
        [
            c[1][1] * c[2][2] - c[1][2] * c[2][1],
            c[0][2] * c[2][1] - c[0][1] * c[2][2],
            c[0][1] * c[1][2] - c[0][2] * c[1][1],
        ],
        [
            c[1][2] * c[2][0] - c[1][0] * c[2][2],
            c[0][0] * c[2][2] - c[0][2] * c[2][0],
            c[0][2] * c[1][0] - c[0][0] * c[1][2],
        ],
        [
            c[1][0] * c[2][1] - c[1][1] * c[2][0],
            c[0][1] * c[2][0] - c[0][0] * c[2][1],
            c[0][0] * c[1][1] - c[0][1] * c[1][0],
        ],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    const COND: Conditioning = Conditioning { tau: 1e-3, floor: 1e-20 };

    fn affine(p: Vec3) -> Vec3 {
        [
            2.0 * p[0] + 0.3 * p[1] - 0.1 * p[2] + 1.0,
            -0.2 * p[0] + 0.5 * p[1] + 0.7 * p[2] - 2.0,
            0.4 * p[0] - 0.6 * p[1] + 1.5 * p[2] + 0.5,
        ]
    }

    fn close(a: Vec3, b: Vec3, tol: f64) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() <= tol)
    }

    #[test]
    fn eigen_reconstructs_symmetric_matrices() {
        let mats = [
            [[4.0, 1.0, 0.5], [1.0, 3.0, -0.2], [0.5, -0.2, 1e-9]],
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [[2.0, 2.0, 0.0], [2.0, 2.0, 0.0], [0.0, 0.0, 0.0]],
            [[1e-12, 3e-13, 0.0], [3e-13, 5e-12, 1e-13], [0.0, 1e-13, 2e-12]],
        ];
        for c in mats {
            let (s, v) = symmetric_eigen(c);
            for r in 0..3 {
                for k in 0..3 {
                    let rec: f64 = (0..3).map(|j| v[r][j] * s[j] * v[k][j]).sum();
                    let scale = c.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
                    assert!((rec - c[r][k]).abs() <= 1e-14 * scale, "{c:?}");
                    let orth: f64 = (0..3).map(|j| v[j][r] * v[j][k]).sum();
                    assert!((orth - if r == k { 1.0 } else { 0.0 }).abs() < 1e-14);
                }
            }
        }
    }

    #[test]
    fn affine_data_are_reproduced_on_full_and_flat_stencils_with_an_exact_prior() {
        let a_true = [[2.0, 0.3, -0.1], [-0.2, 0.5, 0.7], [0.4, -0.6, 1.5]];
        let wrong = [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 3.0]];
        let full: Vec<Vec3> =
            vec![[0.0; 3], [1.0, 0.1, 0.0], [0.0, 1.0, 0.2], [0.3, 0.2, 1.0], [1.0, 1.0, 1.0]];
        let flat: Vec<Vec3> = vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        let probe = [0.3, -0.4, 0.8];
        for (pts, prior) in [(&full, wrong), (&flat, a_true)] {
            let pts: Vec<Point> = pts.iter().map(|&p| [p, affine(p)]).collect();
            let st: Vec<u32> = (0..pts.len() as u32).collect();
            let fit = fit_affine(&pts, &st, &prior, &COND);
            assert!(close(fit.apply(probe), affine(probe), 1e-12), "{:?}", fit.kind);
        }
    }

    #[test]
    fn closed_form_eigenvalues_match_jacobi() {
        // Covariances (sums of outer products): a thin stencil, a flat one, a line, a ball.
        let gram = |xs: &[Vec3]| {
            let mut c = [[0.0; 3]; 3];
            for x in xs {
                for r in 0..3 {
                    for k in 0..3 {
                        c[r][k] += x[r] * x[k];
                    }
                }
            }
            c
        };
        let mats = [
            gram(&[[1.0, 0.2, 1e-4], [-0.3, 1.0, -2e-4], [-0.7, -1.2, 1e-4], [0.5, -0.4, 3e-5]]),
            gram(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, -1.0, 0.0]]),
            gram(&[[1.0, 1.0, 0.0], [-2.0, -2.0, 0.0]]),
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [[3.0, 0.1, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 1e-6]],
        ];
        for c in mats {
            let mut jac = symmetric_eigen(c).0;
            jac.sort_by(|a, b| b.total_cmp(a));
            let closed = symmetric_eigenvalues(&c);
            for k in 0..3 {
                assert!((jac[k].max(0.0) - closed[k]).abs() <= 1e-14 * jac[0], "{c:?}: {jac:?} {closed:?}");
            }
            assert!((jac[2].max(0.0) - closed[2]).abs() <= 1e-12 * jac[2].abs().max(1e-300), "{c:?}");
        }
    }

    #[test]
    fn degenerate_stencils_give_finite_maps_near_the_prior() {
        let prior = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        // One point, coincident points, collinear points.
        let cases: [Vec<Vec3>; 3] = [
            vec![[1.0, 2.0, 3.0]],
            vec![[1.0, 2.0, 3.0]; 4],
            vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        ];
        for pts in cases {
            let pts: Vec<Point> = pts.iter().map(|&p| [p, [p[0] * 2.0, p[1] + 5.0, p[2]]]).collect();
            let st: Vec<u32> = (0..pts.len() as u32).collect();
            let fit = fit_affine(&pts, &st, &prior, &COND);
            assert!(fit.linear.iter().flatten().all(|x| x.is_finite()));
            assert_ne!(fit.kind, FitKind::Determined);
            // Off the stencil's span, the prior's image is used.
            let off = mul_vec(&fit.linear, [0.0, 0.0, 1.0]);
            assert!(close(off, [0.0, 0.0, 1.0], 1e-12), "{off:?}");
        }
    }
}
