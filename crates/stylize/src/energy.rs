//! The cubic stylization energy \[LJ19\] eq. 1 in the normalised frame:
//!
//! ```text
//! E(U, R) = sum_i 1/2 tr((R_i D_i - D~_i) W_i (R_i D_i - D~_i)^T) + kappa_i penalty(split(R_i n_i))
//! ```
//!
//! split into its ARAP part and its cubeness part (`kappa_i = lambda_i a_i`; with the default
//! controls `penalty(split(R n)) = |R n|_1`).
//!
//! The ARAP part is evaluated in closed form from quantities the iteration already has (see
//! the `stencil` module): `E_arap = 3/2 (A + U^T L' U) - sum_i tr(R_i S_i(U))`, an O(nnz) pass
//! instead of re-forming every vertex's spokes and rims; right after a consistent global step
//! [`arap_energy_solved`] uses `L' U = b` to make it O(n). [`arap_energy_direct`] is the literal sum, kept
//! as the test oracle.

use cubist_mesh::{TriMesh, cotan_laplacian};

use crate::rotation::{self, Mat3};
use crate::stencil::Stencil;

/// `E_arap(U, R) = 3/2 (A + U^T L' U) - sum_i tr(R_i S_i(U))` for positions `u` and
/// rotations `r` (all vertices): the closed form of the module doc, whichever system the
/// global step solves. Parallel over chunks of rows of a fixed size, summed in chunk order,
/// so the value is the same at any thread count (the accelerator's safeguard decides on it).
pub fn arap_energy(stencil: &Stencil, u: &[[f64; 3]], r: &[Mat3]) -> f64 {
    use rayon::prelude::*;
    const CHUNK: usize = 512;
    let partial: Vec<(f64, f64)> = (0..u.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let (mut ulu, mut trs) = (0.0, 0.0);
            for i in c * CHUNK..((c + 1) * CHUNK).min(u.len()) {
                let (ri, ui) = (&r[i], u[i]);
                let mut lu = [0.0; 3];
                for e in stencil.row(i) {
                    let (l, um, pm) = (stencil.lap[e], u[stencil.cols[e] as usize], stencil.p[e]);
                    lu[0] += l * um[0];
                    lu[1] += l * um[1];
                    lu[2] += l * um[2];
                    // tr(R_i P_im u_m^T) = u_m . (R_i P_im)
                    for k in 0..3 {
                        trs += um[k] * (ri[k][0] * pm[0] + ri[k][1] * pm[1] + ri[k][2] * pm[2]);
                    }
                }
                ulu += ui[0] * lu[0] + ui[1] * lu[1] + ui[2] * lu[2];
            }
            (ulu, trs)
        })
        .collect();
    let (ulu, trs) = partial.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    1.5 * (stencil.rest_quadratic + ulu) - trs
}

/// `E_arap` as `3/2 (A + U^T L' U) - 3 U . b` for positions `u` that solve the consistent
/// global step ([`crate::GlobalSystem::Consistent`]) for `b`, i.e. `(L' U)_i = b_i` on every
/// free row: then `U^T L' U = sum_i U_i . b_i` over the free rows plus
/// `U_p . (L' U)_p` over the `pinned` ones, so the energy costs one pass over `n` vertices and
/// the pinned rows' one-rings instead of a product with `L'` (6% of an iteration on
/// bumpy.obj). A backward-stable solve leaves a residual at round-off, and so does this.
pub fn arap_energy_solved(
    stencil: &Stencil,
    u: &[[f64; 3]],
    b: &[[f64; 3]],
    pinned: impl Iterator<Item = usize>,
) -> f64 {
    let dot = |x: &[f64; 3], y: &[f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let ub: f64 = u.iter().zip(b).map(|(ui, bi)| dot(ui, bi)).sum();
    let mut ulu = ub;
    for p in pinned {
        let mut lu = [0.0; 3];
        for e in stencil.row(p) {
            let (l, um) = (stencil.lap[e], u[stencil.cols[e] as usize]);
            lu[0] += l * um[0];
            lu[1] += l * um[1];
            lu[2] += l * um[2];
        }
        ulu += dot(&u[p], &lu) - dot(&u[p], &b[p]);
    }
    1.5 * (stencil.rest_quadratic + ulu) - 3.0 * ub
}

/// The literal spokes-and-rims sum `sum_i sum_{f ∋ i} sum_{e ∈ f} w_e/2 |R_i d_e - d~_e|^2`
/// (`w_e` the edge's cotangent weight) over the rest mesh `rest` (normalised frame), deformed
/// positions `u` and rotations `r`.
pub fn arap_energy_direct(rest: &TriMesh, u: &[[f64; 3]], r: &[Mat3]) -> f64 {
    let pos = rest.positions();
    let lap = cotan_laplacian(rest);
    let mut e = 0.0;
    for f in rest.faces() {
        for &i in f {
            for c in 0..3 {
                let (j, k) = (f[c] as usize, f[(c + 1) % 3] as usize);
                let h = -lap.get(j, k);
                let d = [0, 1, 2].map(|a| pos[k][a] - pos[j][a]);
                let dd = [0, 1, 2].map(|a| u[k][a] - u[j][a]);
                let rd = rotation::mul_vec(&r[i as usize], d);
                let diff: f64 = (0..3).map(|a| (rd[a] - dd[a]).powi(2)).sum();
                e += 0.5 * h * diff;
            }
        }
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::global_step::{rhs, test_systems};
    use crate::local_step::VertexState;

    #[test]
    fn closed_form_equals_the_literal_sum() {
        for mesh in [cubist_mesh::shapes::icosphere(2), cubist_mesh::shapes::grid(4, 3, 0.3)] {
            let n = mesh.n_vertices();
            let stencil = Stencil::new(&mesh, false, crate::GlobalSystem::Reference);
            let mut seed = 7u64;
            let mut next = || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let u: Vec<[f64; 3]> = mesh
                .positions()
                .iter()
                .map(|p| [p[0] + 0.1 * next(), 1.3 * p[1] + 0.1 * next(), p[2] + 0.1 * next()])
                .collect();
            let states: Vec<VertexState<[f64; 3]>> = (0..n)
                .map(|_| {
                    let m = [0; 3].map(|_| [0; 3].map(|_| next()));
                    VertexState { r: rotation::fit_rotation(&m), ..VertexState::initial(1.0) }
                })
                .collect();
            let r: Vec<Mat3> = states.iter().map(|s| s.r).collect();
            let fast = arap_energy(&stencil, &u, &r);
            let direct = arap_energy_direct(&mesh, &u, &r);
            assert!((fast - direct).abs() <= 1e-10 * direct.abs().max(1.0), "{fast} vs {direct}");
            // And S_i from the operator equals the literal D W D~^T.
            let lap = cotan_laplacian(&mesh);
            let vf = cubist_mesh::VertexFaces::new(&mesh);
            let pos = mesh.positions();
            for i in 0..n {
                let s = stencil.procrustes(i, &u);
                let mut lit = [[0.0; 3]; 3];
                for &fi in vf.faces_of(i) {
                    let f = mesh.faces()[fi as usize];
                    for c in 0..3 {
                        let (j, k) = (f[c] as usize, f[(c + 1) % 3] as usize);
                        let w = -lap.get(j, k);
                        for a in 0..3 {
                            for bb in 0..3 {
                                lit[a][bb] += w * (pos[k][a] - pos[j][a]) * (u[k][bb] - u[j][bb]);
                            }
                        }
                    }
                }
                for a in 0..3 {
                    for bb in 0..3 {
                        assert!((s[a][bb] - lit[a][bb]).abs() < 1e-12, "vertex {i}");
                    }
                }
            }
        }
    }

    #[test]
    fn solved_form_equals_the_closed_form_after_a_global_step() {
        for (mesh, pinned, stencil, solver) in test_systems() {
            let n = mesh.n_vertices();
            // Rotations about a varying axis, so that b is far from the rest's.
            let r: Vec<Mat3> = (0..n)
                .map(|i| {
                    let t = 0.3 + i as f64 * 0.05;
                    let (c, s) = (t.cos(), t.sin());
                    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
                })
                .collect();
            let mut b = vec![[0.0; 3]; n];
            rhs(&stencil, &r, &mut b);
            let mut u = vec![[0.0; 3]; n];
            solver.solve(&b, &mut solver.scratch(), &mut u);
            let full = arap_energy(&stencil, &u, &r);
            let solved = arap_energy_solved(&stencil, &u, &b, pinned.iter().map(|&p| p as usize));
            assert!(full > 1e-3, "{full}: the test needs a deformation");
            assert!((full - solved).abs() <= 1e-12 * full.max(stencil.rest_quadratic), "{full} vs {solved}");
            // Away from a solution the identity does not hold: the pinned rows alone are not
            // enough, so the two differ.
            let moved: Vec<[f64; 3]> = u.iter().map(|p| [p[0] * 1.1, p[1], p[2]]).collect();
            let far = arap_energy_solved(&stencil, &moved, &b, pinned.iter().map(|&p| p as usize));
            assert!((arap_energy(&stencil, &moved, &r) - far).abs() > 1e-6);
        }
    }
}
