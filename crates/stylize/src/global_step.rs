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
//! The substitutions are our own loops over the factor's supernodes rather than faer's
//! `solve_in_place`: the three right-hand sides are stored interleaved (`[f64; 3]` per row,
//! one cache line touched per update instead of three), the diagonal is inverted once, and
//! each supernode (a run of columns sharing their rows below) is one block whose row indices
//! are stored once and whose entries below are stored in row-major chunks of four columns,
//! so that one row index and one load of that row's unknowns serve four columns held in
//! registers (see [`Block`]). The ordering (AMD, [`crate::dissection`]) numbers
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
//! substitution was measured 4-8x slower for three columns on a 2-core machine.
//!
//! The blocks change the order of the sums, so results differ from a column-by-column
//! substitution by round-off. Measured against it (profile shares against the unchanged
//! rotation fit, one thread): the solve 13% cheaper on bumpy.obj and 18% on igea.ply. Tried
//! and dropped on the way: the row indices stored once per supernode but every column still
//! walked on its own (7-15% slower: the extra short loops cost more than the index traffic
//! saves), and blocks whose entries below were one row-major matrix walked four columns at a
//! time (wide blocks' rows were then read from memory once per chunk: 15-30% slower than the
//! column loops). Also dropped: running `S` (1.07M of igea.ply's 7.2M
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
    /// The factor's blocks (see [`Block`]), in column order; `A`'s, then `B`'s, then `S`'s.
    blocks: Vec<Block>,
    /// Where `B`'s and `S`'s blocks start in `blocks`.
    b_blocks: usize,
    s_blocks: usize,
    /// The blocks' rows below their columns, sorted, concatenated.
    rows: Vec<u32>,
    /// The strictly lower triangles of the blocks' diagonal blocks, column by column.
    diag: Vec<f64>,
    /// The blocks' entries below their columns, row-major (one row's `w` entries together).
    below: Vec<f64>,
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
                blocks: Vec::new(),
                b_blocks: 0,
                s_blocks: 0,
                rows: Vec::new(),
                diag: Vec::new(),
                below: Vec::new(),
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
        // block (lower triangle) on top of the rows of its pattern, shared by all its columns.
        // Cut at the halves' borders (a subtree's root may share its supernode with its parent
        // in `S`), each piece is one [`Block`].
        let s0 = n_a + n_b;
        let mut factor_blocks = FactorBlocks::with_capacity(nf, factor.len(), s0);
        let mut split = true;
        for s in 0..sn.n_supernodes() {
            let (c0, c1) = (sn.supernode_begin()[s], sn.supernode_end()[s]);
            let pattern = &sn.row_idx()[sn.col_ptr_for_row_idx()[s]..sn.col_ptr_for_row_idx()[s + 1]];
            let block = &factor[sn.col_ptr_for_val()[s]..sn.col_ptr_for_val()[s + 1]];
            let mut cuts = vec![c0];
            cuts.extend([n_a, s0].into_iter().filter(|&t| c0 < t && t < c1));
            cuts.push(c1);
            for piece in cuts.windows(2) {
                let (lo, hi) = if piece[0] < n_a { (0, n_a) } else { (n_a, s0) };
                let ok = factor_blocks.push(SupernodePiece { c0, c1, pattern, block }, piece[0]..piece[1])?;
                // The dissection's promise: a half's column has rows in its own half or in S.
                if piece[0] < s0 && ok.iter().map(|&r| r as usize).any(|r| r < lo || (r >= hi && r < s0)) {
                    split = false;
                }
            }
        }
        // Never expected (whole subtrees never touch each other's rows); if it happens the
        // whole system is solved sequentially as one `S`, which is always correct.
        let FactorBlocks { mut blocks, rows, diag, below, inv_diag, .. } = factor_blocks;
        let (n_a, n_b) = if split { (n_a, n_b) } else { (0, 0) };
        if !split {
            for b in &mut blocks {
                b.mid = b.end;
            }
        }
        let b_blocks = blocks.partition_point(|b| (b.c0 as usize) < n_a);
        let s_blocks = blocks.partition_point(|b| (b.c0 as usize) < n_a + n_b);
        // Row k of the permuted system is reduced row perm[k].
        let order = perm.iter().map(|&r| free[r]).collect();
        let constant = perm.iter().map(|&r| constant[r]).collect();
        Ok(Self {
            order,
            pinned,
            constant,
            blocks,
            b_blocks,
            s_blocks,
            rows,
            diag,
            below,
            inv_diag,
            n_a,
            n_b,
        })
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
        self.diag.len() + self.below.len() + self.inv_diag.len()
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
        let (a, bb, s) = (
            &self.blocks[..self.b_blocks],
            &self.blocks[self.b_blocks..self.s_blocks],
            &self.blocks[self.s_blocks..],
        );
        let (x_a, rest) = x.split_at_mut(n_a);
        let (x_b, x_s) = rest.split_at_mut(self.n_b);
        // F y = P b.
        rayon::join(|| self.forward(a, x_a, 0, s_a, s0), || self.forward(bb, x_b, n_a, s_b, s0));
        for ((xs, a), b) in x_s.iter_mut().zip(s_a.iter()).zip(s_b.iter()) {
            for k in 0..3 {
                xs[k] = xs[k] - a[k] - b[k];
            }
        }
        self.forward(s, x_s, s0, &mut [], s0);
        // F^T x = y.
        self.backward(s, x_s, s0, &[], s0);
        let x_s = &*x_s;
        rayon::join(|| self.backward(a, x_a, 0, x_s, s0), || self.backward(bb, x_b, n_a, x_s, s0));
        for (xi, &vi) in x.iter().zip(&self.order) {
            out[vi as usize] = *xi;
        }
        for &(p, pos) in &self.pinned {
            out[p as usize] = pos;
        }
    }

    /// Forward substitution over `blocks`, whose columns are the rows of `x` (starting at
    /// `off`); their updates of the rows of `S` (from `s0` on, the blocks' rows from `mid`)
    /// are summed into `s_acc`.
    fn forward(&self, blocks: &[Block], x: &mut [[f64; 3]], off: usize, s_acc: &mut [[f64; 3]], s0: usize) {
        s_acc.fill([0.0; 3]);
        for bl in blocks {
            let (c0, c1) = (bl.c0 as usize - off, bl.c1 as usize - off);
            let w = c1 - c0;
            let (head, tail) = x.split_at_mut(c1);
            let xb = &mut head[c0..];
            let diag = &self.diag[bl.diag as usize..];
            let mut d = 0;
            for k in 0..w {
                let xk = scaled(xb[k], self.inv_diag[bl.c0 as usize + k]);
                xb[k] = xk;
                for kk in k + 1..w {
                    axpy(&mut xb[kk], -diag[d], xk);
                    d += 1;
                }
            }
            let xb = &*xb;
            let below = &self.below[bl.below as usize..];
            let (own, to_s) =
                (&self.rows[bl.rows as usize..bl.mid as usize], &self.rows[bl.mid as usize..bl.end as usize]);
            let n_rows = own.len() + to_s.len();
            for k0 in (0..w).step_by(CHUNK) {
                let vals = below.get(k0 * n_rows..).unwrap_or(&[]);
                match w - k0 {
                    1 => scatter_chunk::<1>(xb, k0, own, vals, tail, off + c1, to_s, s_acc, s0),
                    2 => scatter_chunk::<2>(xb, k0, own, vals, tail, off + c1, to_s, s_acc, s0),
                    3 => scatter_chunk::<3>(xb, k0, own, vals, tail, off + c1, to_s, s_acc, s0),
                    _ => scatter_chunk::<CHUNK>(xb, k0, own, vals, tail, off + c1, to_s, s_acc, s0),
                }
            }
        }
    }

    /// Backward substitution over `blocks` (in reverse), reading the solved `x_S`.
    fn backward(&self, blocks: &[Block], x: &mut [[f64; 3]], off: usize, x_s: &[[f64; 3]], s0: usize) {
        for bl in blocks.iter().rev() {
            let (c0, c1) = (bl.c0 as usize - off, bl.c1 as usize - off);
            let w = c1 - c0;
            let (head, tail) = x.split_at_mut(c1);
            let xb = &mut head[c0..];
            let below = &self.below[bl.below as usize..];
            let (own, from_s) =
                (&self.rows[bl.rows as usize..bl.mid as usize], &self.rows[bl.mid as usize..bl.end as usize]);
            let n_rows = own.len() + from_s.len();
            for k0 in (0..w).step_by(CHUNK) {
                let vals = below.get(k0 * n_rows..).unwrap_or(&[]);
                match w - k0 {
                    1 => gather_chunk::<1>(xb, k0, own, vals, tail, off + c1, from_s, x_s, s0),
                    2 => gather_chunk::<2>(xb, k0, own, vals, tail, off + c1, from_s, x_s, s0),
                    3 => gather_chunk::<3>(xb, k0, own, vals, tail, off + c1, from_s, x_s, s0),
                    _ => gather_chunk::<CHUNK>(xb, k0, own, vals, tail, off + c1, from_s, x_s, s0),
                }
            }
            let diag = &self.diag[bl.diag as usize..];
            for k in (0..w).rev() {
                // Column k's entries below the diagonal start after those of columns 0..k.
                let d0 = k * (w - 1) - k * k.saturating_sub(1) / 2;
                let mut acc = xb[k];
                for (kk, &l) in (k + 1..w).zip(&diag[d0..]) {
                    axpy(&mut acc, -l, xb[kk]);
                }
                xb[k] = scaled(acc, self.inv_diag[bl.c0 as usize + k]);
            }
        }
    }
}

/// A run of consecutive columns `c0..c1` of the factor that share their rows below `c1` (a
/// fundamental supernode, or the part of one inside a half or `S`): its strictly lower
/// diagonal triangle, column by column, at `diag` in [`GlobalSolver`]'s `diag`; its rows
/// below at `rows..end` of `rows`, and their entries from `below` on in chunks of
/// [`CHUNK`] columns (the last chunk narrower), each chunk all rows times its width,
/// row-major. In a half's block, rows `mid..end` are the rows of `S`; elsewhere `mid = end`.
#[derive(Debug, Clone, Copy)]
struct Block {
    c0: u32,
    c1: u32,
    rows: u32,
    mid: u32,
    end: u32,
    diag: u32,
    below: u32,
}

/// A supernode of faer's factor: columns `c0..c1`, its `pattern` below them and its dense
/// column-major `block` (rows `c0..c1` then `pattern`).
struct SupernodePiece<'a> {
    c0: usize,
    c1: usize,
    pattern: &'a [usize],
    block: &'a [f64],
}

/// [`GlobalSolver`]'s blocks while they are built.
struct FactorBlocks {
    blocks: Vec<Block>,
    rows: Vec<u32>,
    diag: Vec<f64>,
    below: Vec<f64>,
    inv_diag: Vec<f64>,
    s0: usize,
}

impl FactorBlocks {
    fn with_capacity(n: usize, len: usize, s0: usize) -> Self {
        Self {
            blocks: Vec::new(),
            rows: Vec::new(),
            diag: Vec::new(),
            below: Vec::with_capacity(len.saturating_sub(n)),
            inv_diag: Vec::with_capacity(n),
            s0,
        }
    }

    /// Appends the block of `sn`'s columns `cols` and returns its rows below them.
    fn push(&mut self, sn: SupernodePiece<'_>, cols: std::ops::Range<usize>) -> Result<&[u32], Error> {
        let SupernodePiece { c0, c1, pattern, block } = sn;
        let nrows = (c1 - c0) + pattern.len();
        let at = |q: usize, k: usize| block[(k - c0) * nrows + q];
        let row = |q: usize| if q < c1 - c0 { c0 + q } else { pattern[q - (c1 - c0)] };
        let to_u32 = |v: usize| u32::try_from(v).map_err(|_| Error::Factorization("factor too large".into()));
        let start_rows = self.rows.len();
        let start = Block {
            c0: to_u32(cols.start)?,
            c1: to_u32(cols.end)?,
            rows: to_u32(start_rows)?,
            mid: 0,
            end: 0,
            diag: to_u32(self.diag.len())?,
            below: to_u32(self.below.len())?,
        };
        for k in cols.clone() {
            let d = at(k - c0, k);
            if d.is_nan() || d <= 0.0 {
                return Err(Error::Factorization(format!(
                    "column {k} of the factor has no positive diagonal"
                )));
            }
            self.inv_diag.push(1.0 / d);
        }
        for k in cols.clone() {
            self.diag.extend((k + 1..cols.end).map(|kk| at(kk - c0, k)));
        }
        // faer keeps each pattern sorted, below the supernode's own rows; sorted here anyway,
        // since the substitution's split into a half's rows and S's relies on it.
        let mut qs: Vec<usize> = (cols.end - c0..nrows).collect();
        if !qs.is_sorted_by_key(|&q| row(q)) {
            qs.sort_unstable_by_key(|&q| row(q));
        }
        for &q in &qs {
            self.rows.push(to_u32(row(q))?);
        }
        for k0 in cols.clone().step_by(CHUNK) {
            let k1 = (k0 + CHUNK).min(cols.end);
            for &q in &qs {
                self.below.extend((k0..k1).map(|k| at(q, k)));
            }
        }
        let rows = &self.rows[start_rows..];
        let end = to_u32(self.rows.len())?;
        let mid = if cols.start >= self.s0 {
            end
        } else {
            to_u32(start_rows + rows.partition_point(|&r| (r as usize) < self.s0))?
        };
        self.blocks.push(Block { mid, end, ..start });
        Ok(&self.rows[start_rows..])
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

/// Columns of a block handled together by [`scatter_chunk`] and [`gather_chunk`], their
/// unknowns held in registers (a loop over a block's run-time width keeps them in memory,
/// and every row's update then waits on the last one's store).
const CHUNK: usize = 4;

/// Forward: subtracts the block's columns `k0..k0 + C` (solved, in `xb`) times their
/// entries from every row below: the own rows (entries `vals`, stride `w`, unknowns
/// `x[r - sub]`) and the rows of `S` (`s_vals`, summed into `s_acc[r - s0]`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn scatter_chunk<const C: usize>(
    xb: &[[f64; 3]],
    k0: usize,
    own: &[u32],
    vals: &[f64],
    x: &mut [[f64; 3]],
    sub: usize,
    to_s: &[u32],
    s_acc: &mut [[f64; 3]],
    s0: usize,
) {
    let xc: [[f64; 3]; C] = std::array::from_fn(|c| xb[k0 + c]);
    let dot = |v: &[f64]| {
        let mut t = [0.0; 3];
        for c in 0..C {
            axpy(&mut t, v[c], xc[c]);
        }
        t
    };
    for (ri, &r) in own.iter().enumerate() {
        let t = dot(&vals[ri * C..ri * C + C]);
        axpy(&mut x[r as usize - sub], -1.0, t);
    }
    let s_vals = &vals[own.len() * C..];
    for (ri, &r) in to_s.iter().enumerate() {
        let t = dot(&s_vals[ri * C..ri * C + C]);
        axpy(&mut s_acc[r as usize - s0], 1.0, t);
    }
}

/// Backward: subtracts from the block's unknowns `k0..k0 + C` (in `xb`) their entries times
/// the solved unknowns of every row below (own rows from `x`, rows of `S` from `x_s`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn gather_chunk<const C: usize>(
    xb: &mut [[f64; 3]],
    k0: usize,
    own: &[u32],
    vals: &[f64],
    x: &[[f64; 3]],
    sub: usize,
    from_s: &[u32],
    x_s: &[[f64; 3]],
    s0: usize,
) {
    let mut acc = [[0.0; 3]; C];
    for (ri, &r) in own.iter().enumerate() {
        let (xr, v) = (x[r as usize - sub], &vals[ri * C..ri * C + C]);
        for c in 0..C {
            axpy(&mut acc[c], v[c], xr);
        }
    }
    let s_vals = &vals[own.len() * C..];
    for (ri, &r) in from_s.iter().enumerate() {
        let (xr, v) = (x_s[r as usize - s0], &s_vals[ri * C..ri * C + C]);
        for c in 0..C {
            axpy(&mut acc[c], v[c], xr);
        }
    }
    for c in 0..C {
        axpy(&mut xb[k0 + c], -1.0, acc[c]);
    }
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
/// bumpy.obj: 1.2 ms of about 10; it does not speed up with a second thread.)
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
