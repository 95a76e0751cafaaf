//! The global step [LJ19] section 4.2 ([SA07] eq. 9): with the rotations fixed, the deformed
//! positions minimise the ARAP energy, i.e. solve
//!
//! ```text
//! L' U = b(R),   b_j = sum_{f ∋ j} (R_a + R_b + R_c)/3 g_{f, c(j)} = sum_m R_m G_jm
//! ```
//!
//! (`L'` and `G` from [`crate::stencil`]: the spokes-and-rims energy's own Laplacian and
//! face-averaged-rotation right-hand side, algorithms.md's system with every half-edge carrying
//! its edge's weight, so that the step is the exact minimiser of the energy), with the pinned vertices held at
//! their rest positions. Eliminating them leaves `L_ff U_f = b_f - L_fp V_p`, symmetric positive
//! definite once every connected component has a pinned vertex. The matrix never changes: it
//! is factored once (faer's sparse Cholesky with AMD ordering, symbolic then numeric) and each
//! iteration costs one sparse product for `b` (parallel over rows) and one forward/backward
//! substitution with three right-hand-side columns.
//!
//! Parallelism: the substitution runs with `Par::Seq`. With three columns it is bound by
//! reading the factor once; faer's parallel path was measured 4-8x slower for it on this
//! 2-core machine (issue 4), and rayon's threads are better spent on the local step and `b`.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, Par, Side};
use rayon::prelude::*;

use crate::Error;
use crate::local_step::VertexState;
use crate::stencil::Stencil;

/// Marks a pinned vertex in [`GlobalSolver::reduced_of`].
const PINNED: u32 = u32::MAX;

/// The factored pinned Laplacian.
pub struct GlobalSolver {
    /// Vertex of each reduced index.
    free: Vec<u32>,
    /// Pinned vertices with their fixed positions.
    pinned: Vec<(u32, [f64; 3])>,
    /// `-L_fp V_p` per reduced row.
    constant: Vec<[f64; 3]>,
    symbolic: SymbolicCholesky<usize>,
    factor: Vec<f64>,
}

impl std::fmt::Debug for GlobalSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GlobalSolver")
            .field("unknowns", &self.free.len())
            .field("pinned", &self.pinned.len())
            .field("factor_len", &self.factor.len())
            .finish()
    }
}

/// Reusable buffers of the solve.
pub struct GlobalScratch {
    rhs: Mat<f64>,
    stack: MemBuffer,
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
                let l = stencil.lap[e];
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
            return Ok(Self { free, pinned, constant, symbolic: symbolic_of(0, &[])?, factor: Vec::new() });
        }
        let symbolic = symbolic_of(nf, &triplets)?;
        let mat = SparseColMat::<usize, f64>::try_new_from_triplets(nf, nf, &triplets)
            .map_err(|e| Error::Factorization(format!("{e:?}")))?;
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
            .map_err(|e| Error::Factorization(format!("{e:?}")))?;
        Ok(Self { free, pinned, constant, symbolic, factor })
    }

    /// Buffers for [`GlobalSolver::solve`].
    pub fn scratch(&self) -> GlobalScratch {
        let nf = self.free.len();
        let req = if nf == 0 {
            faer::dyn_stack::StackReq::empty()
        } else {
            self.symbolic.solve_in_place_scratch::<f64>(3, Par::Seq)
        };
        GlobalScratch { rhs: Mat::zeros(nf, 3), stack: MemBuffer::new(req) }
    }

    /// Number of nonzeros of the Cholesky factor.
    pub fn factor_len(&self) -> usize {
        self.factor.len()
    }

    /// Solves `L_ff U_f = b_f - L_fp V_p` and writes every vertex's position into `out`
    /// (pinned ones at rest).
    pub fn solve(&self, b: &[[f64; 3]], scratch: &mut GlobalScratch, out: &mut [[f64; 3]]) {
        let nf = self.free.len();
        if nf > 0 {
            let rhs = &mut scratch.rhs;
            for k in 0..3 {
                let col = rhs.col_mut(k).try_as_col_major_mut();
                let Some(col) = col else { unreachable!("a Mat column is contiguous") };
                let col = col.as_slice_mut();
                for (ri, x) in col.iter_mut().enumerate() {
                    *x = b[self.free[ri] as usize][k] + self.constant[ri][k];
                }
            }
            LltRef::<'_, usize, f64>::new(&self.symbolic, &self.factor).solve_in_place_with_conj(
                Conj::No,
                rhs.as_mut(),
                Par::Seq,
                MemStack::new(&mut scratch.stack),
            );
            for k in 0..3 {
                let col = rhs.col(k).try_as_col_major();
                let Some(col) = col else { unreachable!("a Mat column is contiguous") };
                for (ri, &x) in col.as_slice().iter().enumerate() {
                    out[self.free[ri] as usize][k] = x;
                }
            }
        }
        for &(p, pos) in &self.pinned {
            out[p as usize] = pos;
        }
    }
}

fn symbolic_of(n: usize, triplets: &[Triplet<usize, usize, f64>]) -> Result<SymbolicCholesky<usize>, Error> {
    let mat = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, triplets)
        .map_err(|e| Error::Factorization(format!("{e:?}")))?;
    factorize_symbolic_cholesky(
        mat.symbolic(),
        Side::Lower,
        SymmetricOrdering::Amd,
        // Simplicial: for the three-column substitution on mesh Laplacians of 20k-130k rows
        // it was measured about 30% faster than the supernodal variant (and its AMD factor
        // is smaller, 0.82M against 1.11M nonzeros on bumpy.obj).
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        },
    )
    .map_err(|e| Error::Factorization(format!("{e:?}")))
}

/// The right-hand side `b_j = sum_m R_m G_jm` for every vertex (pinned ones included: the
/// energy needs them), parallel over rows.
pub fn rhs<Z: Sync + Send>(stencil: &Stencil, states: &[VertexState<Z>], b: &mut [[f64; 3]]) {
    b.par_iter_mut().enumerate().with_min_len(1024).for_each(|(j, bj)| {
        let mut acc = [0.0; 3];
        for e in stencil.row(j) {
            let r = &states[stencil.cols[e] as usize].r;
            let g = stencil.g[e];
            for k in 0..3 {
                acc[k] += r[k][0] * g[0] + r[k][1] * g[1] + r[k][2] * g[2];
            }
        }
        *bj = acc;
    });
}
