//! The global step \[LJ19\] section 4.2 ([SA07] eq. 9): with the rotations fixed, the deformed
//! positions solve
//!
//! ```text
//! L_s U = b_s(R),   b_j = sum_m R_m G_jm
//! ```
//!
//! (`L_s` and `G` from [`crate::stencil`]: by default the reference's system, the cotangent
//! Laplacian with the per-face half-cotangent right-hand side; with
//! [`crate::GlobalSystem::Consistent`] the local energy's own Laplacian `L'`), with the pinned
//! vertices held at their rest positions. Eliminating them leaves `L_ff U_f = b_f - L_fp V_p`,
//! symmetric positive definite once every connected component has a pinned vertex. The matrix never changes: it
//! is factored once (faer's supernodal Cholesky, symbolic then numeric, in our ordering) and each
//! iteration costs one sparse product for `b` (parallel over rows) and one forward/backward
//! substitution with three right-hand-side columns.
//!
//! The substitutions are our own loops over the factor's columns rather than faer's
//! `solve_in_place`: the three right-hand sides are stored interleaved (`[f64; 3]` per row,
//! one cache line touched per update instead of three), the factor's row indices are copied
//! to `u32` and its diagonal inverted once. The ordering (AMD, [`crate::dissection`]) numbers
//! two independent sets of subtrees of the elimination tree first, so the factor splits into
//! halves `A`, `B` that never touch each other's rows and a rest `S` (the tree's top):
//!
//! - forward: the columns of `A` and of `B` on two threads (`rayon::join`), each adding its
//!   updates of the rest's rows into its own buffer, then `x_S -= s_A; x_S -= s_B`, then
//!   the columns of `S`;
//! - backward: the columns of `S`, then `A` and `B` on two threads (both only read `x_S`).
//!
//! The arithmetic is the same whether `join` runs the halves in parallel or one after the
//! other, so the result does not depend on the thread count. faer's own parallel
//! substitution was measured 4-8x slower for three columns on this 2-core machine (issue 4).
//!
//! Tried and dropped: storing the row indices once per fundamental supernode (a run of
//! columns sharing their rows below; 812,823 indices become 137,916 on bumpy.obj) with the
//! same arithmetic order. The extra short loops per column cost more than the index traffic
//! saves: the global step was 7-15% slower on bumpy.obj, one thread, run alternately. Also
//! dropped: running `S` (1.07M of igea.ply's 7.2M entries with the halves balanced by
//! entries, see [`crate::dissection`]) on two threads in blocks of 128 columns (rows below
//! each block split between the threads forward, columns split backward): igea's global step
//! was 33.5-35.0 ms against 34.0-34.3 ms, alternated; the two threads already share one
//! memory bandwidth in the halves.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::linalg::{SupernodalThreshold, SymbolicSupernodalParams};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Par, Side};
use rayon::prelude::*;

use crate::Error;
use crate::dissection;
use crate::rotation::Mat3;
use crate::stencil::Stencil;

/// Marks a pinned vertex while the free vertices are numbered.
const PINNED: u32 = u32::MAX;

/// The factored pinned Laplacian `P L_ff P^T = F F^T` (`P` the fill-reducing permutation).
pub struct GlobalSolver {
    /// The vertex of each row of the permuted system.
    order: Vec<u32>,
    /// Pinned vertices with their fixed positions.
    pinned: Vec<(u32, [f64; 3])>,
    /// `-L_fp V_p` per row of the permuted system.
    constant: Vec<[f64; 3]>,
    /// The strictly lower part of `F`, by columns: column `j` is
    /// `col_ptr[j]..col_ptr[j + 1]` of `row_idx` and `values`, rows sorted; in the halves'
    /// columns the entries from `col_mid[j]` on are the rows of `S`.
    col_ptr: Vec<u32>,
    col_mid: Vec<u32>,
    row_idx: Vec<u32>,
    values: Vec<f64>,
    /// `1 / F_jj`.
    inv_diag: Vec<f64>,
    /// Sizes of the halves `A = 0..n_a` and `B = n_a..n_a + n_b`; the rest is `S` (all of the
    /// system when the ordering did not split it).
    n_a: usize,
    n_b: usize,
}

impl std::fmt::Debug for GlobalSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GlobalSolver")
            .field("unknowns", &self.order.len())
            .field("pinned", &self.pinned.len())
            .field("factor_len", &self.factor_len())
            .finish()
    }
}

/// Reusable buffers of the solve.
pub struct GlobalScratch {
    x: Vec<[f64; 3]>,
    /// The halves' updates of the rows of `S`.
    s_a: Vec<[f64; 3]>,
    s_b: Vec<[f64; 3]>,
}

impl GlobalSolver {
    /// Eliminates `pinned` (vertex indices, kept at `rest`) and factors the rest of `L`.
    pub fn new(stencil: &Stencil, rest: &[[f64; 3]], pinned: &[u32]) -> Result<Self, Error> {
        let n = stencil.n();
        let mut reduced_of = vec![0u32; n];
        for &p in pinned {
            reduced_of[p as usize] = PINNED;
        }
        let mut free = Vec::with_capacity(n);
        for (vi, r) in reduced_of.iter_mut().enumerate() {
            if *r != PINNED {
                *r = free.len() as u32;
                free.push(vi as u32);
            }
        }
        let nf = free.len();
        let mut triplets = Vec::with_capacity(stencil.cols.len() / 2 + nf);
        let mut constant = vec![[0.0; 3]; nf];
        for (ri, &vi) in free.iter().enumerate() {
            for e in stencil.row(vi as usize) {
                let c = stencil.cols[e] as usize;
                let l = stencil.lap_solve[e];
                match reduced_of[c] {
                    PINNED => {
                        for k in 0..3 {
                            constant[ri][k] -= l * rest[c][k];
                        }
                    }
                    rc if (rc as usize) >= ri => triplets.push(Triplet::new(rc as usize, ri, l)),
                    _ => {}
                }
            }
        }
        let pinned = pinned.iter().map(|&p| (p, rest[p as usize])).collect();
        if nf == 0 {
            return Ok(Self {
                order: free,
                pinned,
                constant,
                col_ptr: vec![0],
                col_mid: Vec::new(),
                row_idx: Vec::new(),
                values: Vec::new(),
                inv_diag: Vec::new(),
                n_a: 0,
                n_b: 0,
            });
        }
        let factorization = |e: &dyn std::fmt::Debug| Error::Factorization(format!("{e:?}"));
        let mat = SparseColMat::<usize, f64>::try_new_from_triplets(nf, nf, &triplets)
            .map_err(|e| factorization(&e))?;
        // The ordering: the reduced system's adjacency and the free vertices' rest positions.
        let mut adj_ptr = Vec::with_capacity(nf + 1);
        let mut adj = Vec::with_capacity(stencil.cols.len());
        adj_ptr.push(0);
        for (ri, &vi) in free.iter().enumerate() {
            for e in stencil.row(vi as usize) {
                let rc = reduced_of[stencil.cols[e] as usize];
                if rc != PINNED && rc as usize != ri {
                    adj.push(rc as usize);
                }
            }
            adj_ptr.push(adj.len());
        }
        let dissection::Dissection { perm, n_a, n_b } = dissection::order(&adj_ptr, &adj);
        let mut inv = vec![0usize; nf];
        for (k, &r) in perm.iter().enumerate() {
            inv[r] = k;
        }
        let symbolic = symbolic_of(&mat, PermRef::new_checked(&perm, &inv, nf))?;
        let mut factor = vec![0.0; symbolic.len_val()];
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
        let mut buf = MemBuffer::new(req);
        symbolic
            .factorize_numeric_llt::<f64>(
                &mut factor,
                mat.as_ref(),
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .map_err(|e| factorization(&e))?;
        let SymbolicCholeskyRaw::Supernodal(sn) = symbolic.raw() else {
            return Err(Error::Factorization("expected a supernodal factor".into()));
        };
        // Each supernode's values are one dense column-major block: its columns' diagonal
        // block (lower triangle) on top of the rows of its pattern. Split off the diagonal
        // and copy the strictly lower part of every column, sorted, for the loops below.
        let s0 = n_a + n_b;
        let mut col_ptr = Vec::with_capacity(nf + 1);
        let mut col_mid = Vec::with_capacity(nf);
        let mut row_idx = Vec::with_capacity(factor.len().saturating_sub(nf));
        let mut values = Vec::with_capacity(factor.len().saturating_sub(nf));
        let mut inv_diag = Vec::with_capacity(nf);
        let mut entries: Vec<(usize, f64)> = Vec::new();
        let mut split = true;
        col_ptr.push(0u32);
        for s in 0..sn.n_supernodes() {
            let (c0, c1) = (sn.supernode_begin()[s], sn.supernode_end()[s]);
            let ncols = c1 - c0;
            let pattern = &sn.row_idx()[sn.col_ptr_for_row_idx()[s]..sn.col_ptr_for_row_idx()[s + 1]];
            let block = &factor[sn.col_ptr_for_val()[s]..sn.col_ptr_for_val()[s + 1]];
            let nrows = ncols + pattern.len();
            for k in 0..ncols {
                let j = c0 + k;
                let col = &block[k * nrows..(k + 1) * nrows];
                let diag = col[k];
                if diag.is_nan() || diag <= 0.0 {
                    return Err(Error::Factorization(format!(
                        "column {j} of the factor has no positive diagonal"
                    )));
                }
                inv_diag.push(1.0 / diag);
                entries.clear();
                entries.extend((k + 1..ncols).map(|r| (c0 + r, col[r])));
                entries.extend(pattern.iter().zip(&col[ncols..]).map(|(&r, &v)| (r, v)));
                // faer keeps each pattern sorted, below the supernode's own rows; checked, since
                // the substitution relies on it.
                if !entries.is_sorted_by_key(|&(r, _)| r) {
                    entries.sort_unstable_by_key(|&(r, _)| r);
                }
                // The dissection's promise: a half's column has rows in its own half or in S.
                let (lo, hi) = if j < n_a { (0, n_a) } else { (n_a, s0) };
                if j < s0 && entries.iter().any(|&(r, _)| r < lo || (r >= hi && r < s0)) {
                    split = false;
                }
                let mid = entries.iter().position(|&(r, _)| r >= s0).unwrap_or(entries.len());
                col_mid.push((row_idx.len() + if j < s0 { mid } else { entries.len() }) as u32);
                for &(r, v) in &entries {
                    row_idx.push(r as u32);
                    values.push(v);
                }
                col_ptr.push(row_idx.len() as u32);
            }
        }
        // Never expected (whole subtrees never touch each other's rows); if it happens the
        // whole system is solved sequentially as one `S`, which is always correct.
        let (n_a, n_b) = if split { (n_a, n_b) } else { (0, 0) };
        if !split {
            col_mid.clone_from_slice(&col_ptr[1..]);
        }
        // Row k of the permuted system is reduced row perm[k].
        let order = perm.iter().map(|&r| free[r]).collect();
        let constant = perm.iter().map(|&r| constant[r]).collect();
        Ok(Self { order, pinned, constant, col_ptr, col_mid, row_idx, values, inv_diag, n_a, n_b })
    }

    /// Buffers for [`GlobalSolver::solve`].
    pub fn scratch(&self) -> GlobalScratch {
        let n_s = self.order.len() - self.n_a - self.n_b;
        GlobalScratch {
            x: vec![[0.0; 3]; self.order.len()],
            s_a: vec![[0.0; 3]; n_s],
            s_b: vec![[0.0; 3]; n_s],
        }
    }

    /// The pinned vertices (held at rest by [`GlobalSolver::solve`]).
    pub fn pinned_rows(&self) -> impl Iterator<Item = usize> + '_ {
        self.pinned.iter().map(|&(p, _)| p as usize)
    }

    /// Number of nonzeros of the Cholesky factor.
    pub fn factor_len(&self) -> usize {
        self.values.len() + self.inv_diag.len()
    }

    /// Solves `L_ff U_f = b_f - L_fp V_p` and writes every vertex's position into `out`
    /// (pinned ones at rest).
    pub fn solve(&self, b: &[[f64; 3]], scratch: &mut GlobalScratch, out: &mut [[f64; 3]]) {
        let GlobalScratch { x, s_a, s_b } = scratch;
        for ((xi, &vi), c) in x.iter_mut().zip(&self.order).zip(&self.constant) {
            let bi = b[vi as usize];
            *xi = [bi[0] + c[0], bi[1] + c[1], bi[2] + c[2]];
        }
        let (n_a, s0) = (self.n_a, self.n_a + self.n_b);
        let (x_a, rest) = x.split_at_mut(n_a);
        let (x_b, x_s) = rest.split_at_mut(self.n_b);
        // F y = P b.
        rayon::join(|| self.forward_half(0, x_a, s_a, s0), || self.forward_half(n_a, x_b, s_b, s0));
        for ((xs, a), b) in x_s.iter_mut().zip(s_a.iter()).zip(s_b.iter()) {
            for k in 0..3 {
                xs[k] = xs[k] - a[k] - b[k];
            }
        }
        for j in s0..self.inv_diag.len() {
            let d = self.inv_diag[j];
            let xj = scaled(x_s[j - s0], d);
            x_s[j - s0] = xj;
            for (&i, &l) in self.entries(self.col_ptr[j], self.col_ptr[j + 1]) {
                axpy(&mut x_s[i as usize - s0], -l, xj);
            }
        }
        // F^T x = y.
        for j in (s0..self.inv_diag.len()).rev() {
            let mut acc = x_s[j - s0];
            for (&i, &l) in self.entries(self.col_ptr[j], self.col_ptr[j + 1]) {
                axpy(&mut acc, -l, x_s[i as usize - s0]);
            }
            x_s[j - s0] = scaled(acc, self.inv_diag[j]);
        }
        let x_s = &*x_s;
        rayon::join(|| self.backward_half(0, x_a, x_s, s0), || self.backward_half(n_a, x_b, x_s, s0));
        for (xi, &vi) in x.iter().zip(&self.order) {
            out[vi as usize] = *xi;
        }
        for &(p, pos) in &self.pinned {
            out[p as usize] = pos;
        }
    }

    /// The factor's entries `from..to` (of one column) as (row, value) pairs.
    #[inline]
    fn entries(&self, from: u32, to: u32) -> impl Iterator<Item = (&u32, &f64)> {
        let range = from as usize..to as usize;
        self.row_idx[range.clone()].iter().zip(&self.values[range])
    }

    /// Forward substitution over the columns of one half (`x` its rows, starting at `off`),
    /// its updates of the rows of `S` (from `s0` on) summed into `s_acc`.
    fn forward_half(&self, off: usize, x: &mut [[f64; 3]], s_acc: &mut [[f64; 3]], s0: usize) {
        s_acc.fill([0.0; 3]);
        for j in off..off + x.len() {
            let d = self.inv_diag[j];
            let xj = scaled(x[j - off], d);
            x[j - off] = xj;
            for (&i, &l) in self.entries(self.col_ptr[j], self.col_mid[j]) {
                axpy(&mut x[i as usize - off], -l, xj);
            }
            for (&i, &l) in self.entries(self.col_mid[j], self.col_ptr[j + 1]) {
                axpy(&mut s_acc[i as usize - s0], l, xj);
            }
        }
    }

    /// Backward substitution over the columns of one half, reading the solved `x_S`.
    fn backward_half(&self, off: usize, x: &mut [[f64; 3]], x_s: &[[f64; 3]], s0: usize) {
        for j in (off..off + x.len()).rev() {
            let mut acc = x[j - off];
            for (&i, &l) in self.entries(self.col_ptr[j], self.col_mid[j]) {
                axpy(&mut acc, -l, x[i as usize - off]);
            }
            for (&i, &l) in self.entries(self.col_mid[j], self.col_ptr[j + 1]) {
                axpy(&mut acc, -l, x_s[i as usize - s0]);
            }
            x[j - off] = scaled(acc, self.inv_diag[j]);
        }
    }
}

#[inline]
fn scaled(x: [f64; 3], d: f64) -> [f64; 3] {
    [x[0] * d, x[1] * d, x[2] * d]
}

/// `y += a x`.
#[inline]
fn axpy(y: &mut [f64; 3], a: f64, x: [f64; 3]) {
    y[0] += a * x[0];
    y[1] += a * x[1];
    y[2] += a * x[2];
}

fn symbolic_of(
    mat: &SparseColMat<usize, f64>,
    perm: PermRef<'_, usize>,
) -> Result<SymbolicCholesky<usize>, Error> {
    factorize_symbolic_cholesky(
        mat.symbolic(),
        Side::Lower,
        SymmetricOrdering::Custom(perm),
        // Supernodal, for the numeric factorisation's dense kernels (igea.ply: 0.4 s against
        // the simplicial 3.4 s), without relaxation, so the supernodes are fundamental and the
        // factor keeps exactly the simplicial pattern, which the substitution loops walk
        // column by column (relaxed supernodes store explicit zeros: 1.11M against 0.82M
        // nonzeros on bumpy.obj, and the substitution was about 30% slower with them).
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            supernodal_params: SymbolicSupernodalParams { relax: None },
            ..Default::default()
        },
    )
    .map_err(|e| Error::Factorization(format!("{e:?}")))
}

/// The right-hand side `b_j = sum_m R_m G_jm` for every vertex (pinned ones included: the
/// energy needs them), parallel over rows. The rotations come as their own array rather than
/// inside the local step's per-vertex state, so the gather reads 72 contiguous bytes per
/// neighbour instead of picking them out of 144-byte records. (Its share of an iteration on
/// bumpy.obj: 1.2 ms of about 10; it does not speed up with a second thread, see issue 4.)
pub fn rhs(stencil: &Stencil, rotations: &[Mat3], b: &mut [[f64; 3]]) {
    b.par_iter_mut().enumerate().with_min_len(1024).for_each(|(j, bj)| {
        let mut acc = [0.0; 3];
        for e in stencil.row(j) {
            let r = &rotations[stencil.cols[e] as usize];
            let g = stencil.g[e];
            for k in 0..3 {
                acc[k] += r[k][0] * g[0] + r[k][1] * g[1] + r[k][2] * g[2];
            }
        }
        *bj = acc;
    });
}

/// Test systems: a closed mesh with one pinned vertex and one with a boundary and three,
/// each with its stencil and factored solver.
#[cfg(test)]
pub(crate) fn test_systems() -> Vec<(cubist_mesh::TriMesh, Vec<u32>, Stencil, GlobalSolver)> {
    test_systems_of(crate::GlobalSystem::Consistent)
}

/// [`test_systems`] with the global step's system chosen.
#[cfg(test)]
pub(crate) fn test_systems_of(
    system: crate::GlobalSystem,
) -> Vec<(cubist_mesh::TriMesh, Vec<u32>, Stencil, GlobalSolver)> {
    [(cubist_mesh::shapes::icosphere(3), vec![0u32]), (cubist_mesh::shapes::grid(9, 7, 0.2), vec![0, 5, 40])]
        .into_iter()
        .map(|(mesh, pinned)| {
            let stencil = Stencil::new(&mesh, false, system);
            let solver = GlobalSolver::new(&stencil, mesh.positions(), &pinned).unwrap();
            (mesh, pinned, stencil, solver)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The solve's output satisfies `L_s U = b` on every free row (the pinned rows are held at
    /// rest), to round-off relative to `b`, on a closed mesh and on one with a boundary.
    #[test]
    fn solve_satisfies_the_system_on_free_rows() {
        let both = [crate::GlobalSystem::Reference, crate::GlobalSystem::Consistent];
        for (mesh, pinned, stencil, solver) in both.into_iter().flat_map(test_systems_of) {
            let n = mesh.n_vertices();
            assert_eq!(solver.order.len(), n - pinned.len());
            let b: Vec<[f64; 3]> =
                (0..n).map(|i| [0, 1, 2].map(|k| ((i * 7 + k * 13) % 11) as f64 / 11.0 - 0.5)).collect();
            let mut out = vec![[f64::NAN; 3]; n];
            solver.solve(&b, &mut solver.scratch(), &mut out);
            for &p in &pinned {
                assert_eq!(out[p as usize], mesh.positions()[p as usize]);
            }
            let scale = b.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
            for i in (0..n).filter(|i| !pinned.contains(&(*i as u32))) {
                let mut lu = [0.0; 3];
                for e in stencil.row(i) {
                    for k in 0..3 {
                        lu[k] += stencil.lap_solve[e] * out[stencil.cols[e] as usize][k];
                    }
                }
                for k in 0..3 {
                    assert!((lu[k] - b[i][k]).abs() < 1e-10 * scale, "row {i}: {lu:?} vs {:?}", b[i]);
                }
            }
        }
    }
}
