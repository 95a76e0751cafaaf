//! The local step \[LJ19\] section 4.1: per vertex, `R_i = argmin_R E_i(R)` with the deformed
//! positions fixed, by ADMM on the split `z = split(R_i n_i)` (\[LJ19\] eqs. 6-9, \[B11\] with
//! residual balancing), exactly as algorithms.md states it.
//!
//! Symbols -> Rust: `R_i` -> `VertexState::r` (3x3), `z`, `u` -> `VertexState::z`, `::u`
//! (the target's split vector, 3 entries for the cube), `rho` -> `VertexState::rho`, `n_i` ->
//! `normals[i]`, `lambda_i a_i` -> `kappa[i]`, `D_i W_i D~_i^T` -> `Stencil::procrustes`.
//!
//! The state is warm-started across outer iterations (at the start of a run rho = rho0 and z,
//! u as [`crate::AdmmStart`] says: the reference's draws by default, or zero), so after the
//! first few outer iterations the ADMM loop takes one or two iterations per vertex. Cost per
//! vertex: one gather of about 7 rank-one 3x3 updates, then per ADMM iteration one rotation
//! fit warm-started from the current rotation (`rotation::fit_rotation_near`, usually one or
//! two Newton steps) and a few 3-vector operations; nothing allocates. Vertices are
//! independent and run in parallel (rayon).
//!
//! Safeguard (with `monotone`): the candidate rotation replaces the previous one only when it
//! does not raise the vertex's objective `-tr(R S_i) + kappa_i penalty(split(R n_i))`, so the
//! local step never raises the energy. A vertex whose ADMM hits the iteration cap is treated
//! the same way: its last iterate is a candidate, else it keeps its rotation.

use rayon::prelude::*;

use crate::params::AdmmStart;
use crate::rotation::{self, Mat3};
use crate::stencil::Stencil;
use crate::target::{SplitVec, Target};

/// The per-vertex state of the local step.
#[derive(Debug, Clone, Copy)]
pub struct VertexState<Z> {
    /// The rotation `R_i`.
    pub r: Mat3,
    /// ADMM split variable `z`.
    pub z: Z,
    /// ADMM scaled dual `u`.
    pub u: Z,
    /// ADMM penalty `rho`.
    pub rho: f64,
    /// `kappa_i penalty(split(R_i n_i))` for the current `r` (the monotone test's previous
    /// objective reads it instead of re-evaluating it).
    pub cubeness: f64,
    /// ADMM iterations of the last local step.
    pub admm_iterations: u32,
    /// Whether the last local step's ADMM met its tolerances.
    pub converged: bool,
}

impl<Z: SplitVec> VertexState<Z> {
    /// The start of a run: identity rotation, zero `z` and `u`, `rho = rho0`.
    pub fn initial(rho0: f64) -> Self {
        Self {
            r: rotation::IDENTITY,
            z: Z::zero(),
            u: Z::zero(),
            rho: rho0,
            cubeness: 0.0,
            admm_iterations: 0,
            converged: false,
        }
    }
}

/// The state of every vertex at the start of a run (see [`VertexState::initial`]), with the
/// identity rotation's cubeness; with [`AdmmStart::Reference`] and a three-entry split (the
/// cube, whatever its orientation), `z` and `u` as the authors' program draws them.
/// `input_index[k]` is the input vertex of vertex `k` (the draws follow the input's order).
pub fn initial_states<T: Target>(
    problem: &LocalProblem<'_, T>,
    rho0: f64,
    start: AdmmStart,
    input_index: &[u32],
) -> Vec<VertexState<T::Split>> {
    let n = problem.normals.len();
    let draws = (start == AdmmStart::Reference && <T::Split as SplitVec>::DIM == 3).then(|| {
        // Eigen's setRandom for doubles: -1 + 2 rand() / RAND_MAX, in storage order (the
        // 3 x n matrix zAll column by column, then uAll).
        let seq = glibc_rand_sequence(6 * n);
        move |k: usize| -1.0 + 2.0 * f64::from(seq[k]) / f64::from(GLIBC_RAND_MAX)
    });
    (0..n)
        .map(|vi| {
            let mut st = VertexState {
                cubeness: problem.kappa[vi]
                    * problem.target.penalty(vi, problem.target.split(vi, problem.normals[vi])),
                ..VertexState::initial(rho0)
            };
            if let Some(draw) = &draws {
                let v = input_index[vi] as usize;
                st.z = T::Split::from_slice(&[draw(3 * v), draw(3 * v + 1), draw(3 * v + 2)]);
                st.u =
                    T::Split::from_slice(&[draw(3 * (n + v)), draw(3 * (n + v) + 1), draw(3 * (n + v) + 2)]);
            }
            st
        })
        .collect()
}

/// `RAND_MAX` of glibc.
const GLIBC_RAND_MAX: u32 = 2_147_483_647;

/// The first `len` outputs of glibc's `rand()` unseeded (seed 1): its additive feedback
/// generator `r_i = r_{i-3} + r_{i-31}`, seeded by `r_i = 16807 r_{i-1} mod (2^31 - 1)`, with
/// the first 310 outputs discarded, each output `r_i >> 1`.
fn glibc_rand_sequence(len: usize) -> Vec<u32> {
    let mut r: Vec<i64> = Vec::with_capacity(344 + len);
    r.push(1);
    for i in 1..31 {
        let hi = r[i - 1] / 127773;
        let lo = r[i - 1] % 127773;
        let mut word = 16807 * lo - 2836 * hi;
        if word < 0 {
            word += 2147483647;
        }
        r.push(word);
    }
    for i in 31..34 {
        r.push(r[i - 31]);
    }
    for i in 34..344 + len {
        r.push((r[i - 31] + r[i - 3]) & 0xffff_ffff);
    }
    r[344..].iter().map(|&x| (x as u32) >> 1).collect()
}

/// The ADMM constants (see [`crate::Params`]).
#[derive(Debug, Clone, Copy)]
pub struct Admm {
    /// `ABSTOL`.
    pub abstol: f64,
    /// `RELTOL`.
    pub reltol: f64,
    /// `mu`.
    pub mu: f64,
    /// `tau`.
    pub tau: f64,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Keep the previous rotation when the candidate raises the vertex's objective.
    pub monotone: bool,
}

/// The fixed inputs of the local step.
pub struct LocalProblem<'a, T> {
    /// Spokes-and-rims operators.
    pub stencil: &'a Stencil,
    /// Unit rest normals `n_i`.
    pub normals: &'a [[f64; 3]],
    /// `kappa_i = lambda_i a_i`.
    pub kappa: &'a [f64],
    /// The cubeness target.
    pub target: &'a T,
    /// ADMM constants.
    pub admm: Admm,
}

/// The totals of one local step over all vertices.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LocalSums {
    /// The cubeness energy `sum_i kappa_i penalty(split(R_i n_i))`.
    pub cubeness: f64,
    /// ADMM iterations.
    pub admm_iterations: u64,
}

/// One local step: updates every vertex's state for the deformed positions `u`, copies the
/// new rotations into `rotations` (the global step's compact input) and returns the totals.
///
/// The totals are summed per chunk of a fixed size while the chunk's states are still in
/// cache (a separate pass reads the 144-byte states back from memory), then over the chunks
/// in order, so they are the same at any thread count.
pub fn local_step<T: Target>(
    problem: &LocalProblem<'_, T>,
    u: &[[f64; 3]],
    states: &mut [VertexState<T::Split>],
    rotations: &mut [Mat3],
) -> LocalSums {
    // Chunks of a few hundred vertices amortise rayon's task overhead (a vertex costs about
    // 0.2 us) while leaving enough chunks to balance two or more cores.
    const CHUNK: usize = 256;
    let partial: Vec<LocalSums> = states
        .par_chunks_mut(CHUNK)
        .zip(rotations.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, (chunk, rs))| {
            let mut sums = LocalSums::default();
            for (k, (st, r)) in chunk.iter_mut().zip(rs).enumerate() {
                fit_vertex(problem, c * CHUNK + k, u, st);
                *r = st.r;
                sums.cubeness += st.cubeness;
                sums.admm_iterations += u64::from(st.admm_iterations);
            }
            sums
        })
        .collect();
    partial.iter().fold(LocalSums::default(), |a, p| LocalSums {
        cubeness: a.cubeness + p.cubeness,
        admm_iterations: a.admm_iterations + p.admm_iterations,
    })
}

/// The ADMM loop of algorithms.md for one vertex.
#[inline]
fn fit_vertex<T: Target>(
    problem: &LocalProblem<'_, T>,
    vi: usize,
    u: &[[f64; 3]],
    st: &mut VertexState<T::Split>,
) {
    let LocalProblem { stencil, normals, kappa, target, admm } = problem;
    let s0 = stencil.procrustes(vi, u);
    let n = normals[vi];
    let kappa = kappa[vi];
    let dim = <T::Split as SplitVec>::DIM as f64;
    let eps_abs_pri = (2.0 * dim).sqrt() * admm.abstol;
    let eps_abs_dual = dim.sqrt() * admm.abstol;

    let (mut z, mut du, mut rho) = (st.z, st.u, st.rho);
    let mut r = st.r;
    let mut y = target.split(vi, rotation::mul_vec(&r, n));
    let mut converged = false;
    let mut iterations = 0;
    while iterations < admm.max_iterations {
        iterations += 1;
        // R-step: argmax tr(R (S0 + rho n lift(z - u)^T)).
        let w = target.lift(vi, z.sub(du));
        let mut s = s0;
        for (a, row) in s.iter_mut().enumerate() {
            let rn = rho * n[a];
            row[0] += rn * w[0];
            row[1] += rn * w[1];
            row[2] += rn * w[2];
        }
        r = rotation::fit_rotation_near(&s, &r);
        y = target.split(vi, rotation::mul_vec(&r, n));
        // z-step and u-step.
        let z_old = z;
        z = target.prox(vi, y.add(du), kappa / rho);
        du = du.add(y).sub(z);
        // Residuals ([B11] eq. 3.11), s with the rho of this iteration.
        let r_norm = z.sub(y).norm();
        let s_norm = rho * z.sub(z_old).norm();
        // Residual balancing ([B11] eq. 3.13).
        if r_norm > admm.mu * s_norm {
            rho *= admm.tau;
            du = du.scale(1.0 / admm.tau);
        } else if s_norm > admm.mu * r_norm {
            rho /= admm.tau;
            du = du.scale(admm.tau);
        }
        let eps_pri = eps_abs_pri + admm.reltol * y.norm().max(z.norm());
        let eps_dual = eps_abs_dual + admm.reltol * rho * du.norm();
        if r_norm < eps_pri && s_norm < eps_dual {
            converged = true;
            break;
        }
    }
    let mut cubeness = kappa * target.penalty(vi, y);
    if admm.monotone && r != st.r {
        let old_cubeness = st.cubeness;
        let f_old = old_cubeness - rotation::trace_product(&st.r, &s0);
        let f_new = cubeness - rotation::trace_product(&r, &s0);
        if f_new > f_old {
            r = st.r;
            cubeness = old_cubeness;
        }
    }
    st.r = r;
    st.z = z;
    st.u = du;
    st.rho = rho;
    st.cubeness = cubeness;
    st.admm_iterations = iterations as u32;
    st.converged = converged;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_draws_are_glibc_rand_from_seed_one() {
        // The first outputs of glibc's unseeded rand(), as any C program on Linux prints them.
        assert_eq!(glibc_rand_sequence(4), [1804289383, 846930886, 1681692777, 1714636915]);
        assert!(glibc_rand_sequence(10_000).iter().all(|&x| x <= GLIBC_RAND_MAX));
    }
}
