//! The cubeness term and its ADMM splitting: the pluggable part of the local step.
//!
//! \[LJ19\] eq. 1 penalises `lambda_i a_i |R_i n_i|_1`; with the artistic controls (section 5)
//! this is `kappa_i sum_k w_k |(Q_i^T R_i n_i)_k|` with `kappa_i = lambda_i a_i`, axis weights
//! `w` and a frame `Q_i`. The ADMM of the local step splits `y = split(R n)` (here
//! `y = Q^T R n`) and needs four operations on it, which is the [`Target`] trait:
//!
//! - `split(R n)`: the split variable of a rotated normal;
//! - `lift(y)`: the adjoint, the 3-vector `t` with `<split(x), y> = <x, t>` for all `x`, so the
//!   augmented term `rho/2 |split(R n) - (z - u)|^2` adds `rho n lift(z - u)^T` to the
//!   Procrustes matrix. This needs `|split(R n)|` independent of `R`: true when `split` is an
//!   isometry (`Q^T`) and when it is a tight frame (`|B x|^2 = c |x|^2 = c` for a unit `x`). The
//!   adjoint is `B^T y`, not `B^T y / c`: the `c` only enters the constant `rho c / 2`, and
//!   dividing by it would solve the R-step with `rho / c` while the z-step uses `rho`, which is
//!   not ADMM on this split;
//! - `prox(x, t)`: `argmin_z t * penalty(z) + 1/2 |z - x|^2`, the z-step;
//! - `penalty(y)`: the term's value without `kappa`.
//!
//! Implementations, all with per-vertex frames ([`Frames`]):
//! - [`Cube`]: the paper's cube, `B = I`, with per-axis weights (3-dim split, closed form);
//! - [`TightFrame`]: a polyhedron whose normals form a tight frame (every built-in of
//!   [`crate::Polyhedron`]): `k`-dim split `y = B Q^T R n`, closed-form shrink;
//! - [`GeneralNormals`]: any list of normals: 3-dim split `z = Q^T R n`, z-step solved
//!   iteratively to a stated tolerance.
//!
//! [`AnyTarget`] is the closed set of them that the driver dispatches over once per run, so the
//! local step is monomorphised per target (the cube path is the same machine code as before).

use cubist_mesh::math::{cross, dot};

use crate::Error;
use crate::polyhedron::{self, Polyhedron};
use crate::rotation::{self, Mat3};

/// A small fixed-size vector for the split variable: `[f64; N]`.
pub trait SplitVec: Copy + Send + Sync + std::fmt::Debug {
    /// Number of entries (the `n` of \[B11\]'s `sqrt(n) ABSTOL` tolerances).
    const DIM: usize;
    /// The zero vector.
    fn zero() -> Self;
    /// The vector with the entries of `v` (missing ones zero, extra ones ignored).
    fn from_slice(v: &[f64]) -> Self;
    /// `a + b`.
    fn add(self, b: Self) -> Self;
    /// `a - b`.
    fn sub(self, b: Self) -> Self;
    /// `s a`.
    fn scale(self, s: f64) -> Self;
    /// Euclidean norm.
    fn norm(self) -> f64;
}

// Plain indexed loops rather than `array::from_fn` / `map` closures, which rustc left as
// out-of-line calls in the local step's hot loop.
impl<const N: usize> SplitVec for [f64; N] {
    const DIM: usize = N;
    #[inline]
    fn zero() -> Self {
        [0.0; N]
    }
    fn from_slice(v: &[f64]) -> Self {
        let mut out = [0.0; N];
        for (o, x) in out.iter_mut().zip(v) {
            *o = *x;
        }
        out
    }
    #[inline]
    fn add(mut self, b: Self) -> Self {
        for k in 0..N {
            self[k] += b[k];
        }
        self
    }
    #[inline]
    fn sub(mut self, b: Self) -> Self {
        for k in 0..N {
            self[k] -= b[k];
        }
        self
    }
    #[inline]
    fn scale(mut self, s: f64) -> Self {
        for x in &mut self {
            *x *= s;
        }
        self
    }
    #[inline]
    fn norm(self) -> f64 {
        let mut n2 = 0.0;
        for x in self {
            n2 += x * x;
        }
        n2.sqrt()
    }
}

/// The cubeness penalty's splitting (see the module doc). `vi` is the vertex, so a target may
/// vary per vertex.
pub trait Target: Sync {
    /// The split variable.
    type Split: SplitVec;
    /// `y = split(R n)` for vertex `vi`'s rotated normal `rn`.
    fn split(&self, vi: usize, rn: [f64; 3]) -> Self::Split;
    /// The adjoint of `split` (see the module doc).
    fn lift(&self, vi: usize, y: Self::Split) -> [f64; 3];
    /// The proximal operator of `t * penalty` at `x`.
    fn prox(&self, vi: usize, x: Self::Split, t: f64) -> Self::Split;
    /// The penalty of a split value (without `kappa_i`).
    fn penalty(&self, vi: usize, y: Self::Split) -> f64;
}

/// The per-vertex frames `Q_i` (\[LJ19\] section 5, "orientation"): the columns of `Q_i` are the
/// target's axes in the input frame, and the target sees `Q_i^T R_i n_i`.
#[derive(Debug, Clone)]
pub struct Frames {
    /// The distinct frames; `frames[0]` is the global one.
    frames: Vec<Mat3>,
    /// Frame index per vertex; empty when every vertex uses `frames[0]`.
    frame_of: Vec<u32>,
    /// Whether every vertex uses the identity (skips the two 3x3 products per ADMM iteration).
    identity: bool,
}

impl Frames {
    /// The same frames with the vertices renumbered: vertex `k` gets the frame of vertex
    /// `order[k]`.
    pub fn permuted(self, order: &[u32]) -> Self {
        if self.frame_of.is_empty() {
            return self;
        }
        let frame_of = order.iter().map(|&v| self.frame_of[v as usize]).collect();
        Self { frame_of, ..self }
    }

    /// One frame `q` for every vertex.
    pub fn global(q: Mat3) -> Self {
        Self::new(vec![q], Vec::new())
    }

    /// Frames with per-vertex indices (`frame_of` empty: all `frames[0]`).
    pub fn new(frames: Vec<Mat3>, frame_of: Vec<u32>) -> Self {
        debug_assert!(!frames.is_empty());
        debug_assert!(frame_of.iter().all(|&f| (f as usize) < frames.len()));
        let identity = frame_of.is_empty() && frames[0] == rotation::IDENTITY;
        Self { frames, frame_of, identity }
    }

    /// The frame shared by every vertex, if there is one.
    fn shared(&self) -> Option<&Mat3> {
        self.frame_of.is_empty().then_some(&self.frames[0])
    }

    #[inline]
    fn frame(&self, vi: usize) -> &Mat3 {
        match self.frame_of.get(vi) {
            Some(&f) => &self.frames[f as usize],
            None => &self.frames[0],
        }
    }

    /// `Q_i^T v`: an input-frame vector in vertex `vi`'s target frame.
    #[inline]
    pub fn to_target(&self, vi: usize, v: [f64; 3]) -> [f64; 3] {
        if self.identity { v } else { rotation::mul_transpose_vec(self.frame(vi), v) }
    }

    /// `Q_i v`: the inverse of [`Frames::to_target`].
    #[inline]
    pub fn to_input(&self, vi: usize, v: [f64; 3]) -> [f64; 3] {
        if self.identity { v } else { rotation::mul_vec(self.frame(vi), v) }
    }

    /// The normals `b` seen from the input frame when the frame is shared (`Q b`, so that
    /// `b . Q^T x = (Q b) . x`), together with identity frames; per-vertex frames are kept.
    fn fold_into(self, normals: &[[f64; 3]]) -> (Self, Vec<[f64; 3]>) {
        match self.shared() {
            Some(q) => {
                let b = normals.iter().map(|&n| rotation::mul_vec(q, n)).collect();
                (Frames::global(rotation::IDENTITY), b)
            }
            None => (self, normals.to_vec()),
        }
    }
}

/// The cube: `penalty(y) = sum_k w_k |y_k|` with `y = Q_i^T R n` (\[LJ19\] eq. 1 with the
/// section 5 controls).
#[derive(Debug, Clone)]
pub struct Cube {
    frames: Frames,
    /// Per-axis weights `w`.
    axis_weights: [f64; 3],
}

impl Cube {
    /// A cube with the given frames and per-axis weights.
    pub fn new(frames: Frames, axis_weights: [f64; 3]) -> Self {
        Self { frames, axis_weights }
    }
}

impl Target for Cube {
    type Split = [f64; 3];

    #[inline]
    fn split(&self, vi: usize, rn: [f64; 3]) -> [f64; 3] {
        self.frames.to_target(vi, rn)
    }

    #[inline]
    fn lift(&self, vi: usize, y: [f64; 3]) -> [f64; 3] {
        self.frames.to_input(vi, y)
    }

    /// Soft thresholding per entry with threshold `t w_k` (algorithms.md's `shrink`).
    #[inline]
    fn prox(&self, _vi: usize, x: [f64; 3], t: f64) -> [f64; 3] {
        let w = &self.axis_weights;
        [shrink(x[0], t * w[0]), shrink(x[1], t * w[1]), shrink(x[2], t * w[2])]
    }

    #[inline]
    fn penalty(&self, _vi: usize, y: [f64; 3]) -> f64 {
        self.axis_weights[0] * y[0].abs()
            + self.axis_weights[1] * y[1].abs()
            + self.axis_weights[2] * y[2].abs()
    }
}

/// A polyhedron whose `K` normals form a tight frame, `B^T B = c I`: the split is
/// `y = B Q_i^T R n` (`K` entries), `lift(y) = Q_i B^T y` and the z-step is the plain shrink of
/// `|y|_1` (\[LJ19\] eqs. 6-9 with `z = B R n`). Tightness is what keeps the
/// R-step a Procrustes problem, `S = D W D~^T + rho n (Q B^T (z - u))^T` (see the module doc).
///
/// Cost per ADMM iteration over the cube: `2 K` 3-dot products for `split` and `lift`, `K`
/// shrinks, and `K`-vector residual norms instead of 3-vector ones; the rotation fit, which
/// dominates, is the same.
#[derive(Debug, Clone)]
pub struct TightFrame<const K: usize> {
    frames: Frames,
    /// The rows of `B`, already rotated by the frame when it is shared.
    b: [[f64; 3]; K],
}

impl<const K: usize> TightFrame<K> {
    /// `None` unless `normals` has `K` rows that form a tight frame to
    /// [`polyhedron::TIGHT_TOL`].
    pub fn new(frames: Frames, normals: &[[f64; 3]]) -> Option<Self> {
        if normals.len() != K {
            return None;
        }
        polyhedron::tight_frame_constant(normals)?;
        let (frames, b) = frames.fold_into(normals);
        Some(Self { frames, b: std::array::from_fn(|j| b[j]) })
    }
}

impl<const K: usize> Target for TightFrame<K> {
    type Split = [f64; K];

    #[inline]
    fn split(&self, vi: usize, rn: [f64; 3]) -> [f64; K] {
        let x = self.frames.to_target(vi, rn);
        self.b.map(|b| b[0] * x[0] + b[1] * x[1] + b[2] * x[2])
    }

    #[inline]
    fn lift(&self, vi: usize, y: [f64; K]) -> [f64; 3] {
        let mut t = [0.0; 3];
        for (b, yj) in self.b.iter().zip(y) {
            t[0] += b[0] * yj;
            t[1] += b[1] * yj;
            t[2] += b[2] * yj;
        }
        self.frames.to_input(vi, t)
    }

    #[inline]
    fn prox(&self, _vi: usize, x: [f64; K], t: f64) -> [f64; K] {
        x.map(|xj| shrink(xj, t))
    }

    #[inline]
    fn penalty(&self, _vi: usize, y: [f64; K]) -> f64 {
        y.iter().map(|v| v.abs()).sum()
    }
}

/// Any list of `k` normals: the split stays `z = Q_i^T R n` (3 entries, an isometry, so the
/// R-step is the cube's) and the penalty is `|B z|_1`, whose proximal operator has no closed
/// form when `B^T B` is not a multiple of `I`.
///
/// The z-step `argmin_z t |B z|_1 + 1/2 |z - x|^2` is solved through its dual
/// `min_{|w|_inf <= t} 1/2 |x - B^T w|^2`, `z = x - B^T w` (the Fenchel dual: the dual norm of
/// the 1-norm is the infinity norm), a box-constrained QP in `k` variables, by cyclic
/// coordinate descent: each coordinate step is `w_j <- clip(w_j + b_j . z, -t, t)` (unit `b_j`)
/// with `z` updated in place. After every sweep it evaluates the duality gap
/// `sum_j (t |b_j . z| - w_j b_j . z) >= 0` and stops at [`PROX_GAP_TOL`]` (1 + |x|^2)`; the
/// primal is 1-strongly convex, so then `|z - z*| <= sqrt(2 gap)`, about `1.4e-7 (1 + |x|)`, far
/// inside the ADMM tolerances (`ABSTOL = 1e-5`, `RELTOL = 1e-3`).
///
/// Coordinate descent is slow where the dual is degenerate or ill-conditioned: when `z* = 0`
/// (`x` inside the zonotope `t Z`, `Z = {B^T w : |w|_inf <= 1}`, which `w` then reaches in
/// many ways) and when `z*` sits on a kink of the 1-norm between nearly parallel normals, which
/// is where ADMM drives it. So after [`PROX_FAST_SWEEPS`] sweeps without convergence it
/// (1) tests `z* = 0` exactly, `max_m |nu_m . x| / h_m <= t` over the zonotope's facet normals
/// `nu_m = b_i x b_j` with support `h_m = sum_l |b_l . nu_m|`, and (2) solves exactly for the
/// current sign pattern of `w` (an active-set step, `GeneralNormals::polish`), accepting it
/// only if its duality gap certifies it. Otherwise it sweeps on, up to [`PROX_MAX_SWEEPS`]; a
/// z-step stopped there keeps its last iterate, whose gap bounds its error, and the local
/// step's monotone safeguard still keeps the energy from rising.
///
/// Cost: a sweep is `k` dot products and up to `k` 3-vector updates, the gap another `k` dots,
/// the zero test `k (k - 1) / 2` dots, the polish a Gram solve of at most 3x3 and one gap. With
/// `B = I` one sweep is exactly the cube's shrink.
#[derive(Debug, Clone)]
pub struct GeneralNormals {
    frames: Frames,
    /// The unit rows of `B`, already rotated by the frame when it is shared.
    b: Vec<[f64; 3]>,
    /// The zonotope's facets: unit normal `nu` and support `h = sum_l |b_l . nu|`.
    facets: Vec<([f64; 3], f64)>,
}

/// Duality-gap tolerance of [`GeneralNormals`]' z-step, relative to `1 + |x|^2`.
pub const PROX_GAP_TOL: f64 = 1e-14;

/// Sweeps after which [`GeneralNormals`]' z-step tests for `z* = 0`.
pub const PROX_FAST_SWEEPS: usize = 2;

/// Cap on coordinate-descent sweeps of [`GeneralNormals`]' z-step.
pub const PROX_MAX_SWEEPS: usize = 100;

/// Below this `|b_i x b_j|` two normals are parallel and span no facet.
const PARALLEL_TOL: f64 = 1e-9;

/// A z-step with its certificate.
#[derive(Debug, Clone, Copy)]
pub struct ProxResult {
    /// The minimiser, to within `sqrt(2 gap)`.
    pub z: [f64; 3],
    /// The duality gap: `objective(z) - min objective <= gap`.
    pub gap: f64,
    /// Coordinate-descent sweeps taken.
    pub sweeps: usize,
}

impl GeneralNormals {
    /// The target with unit `normals` (1 to [`polyhedron::MAX_NORMALS`] of them).
    pub fn new(frames: Frames, normals: &[[f64; 3]]) -> Self {
        debug_assert!(!normals.is_empty() && normals.len() <= polyhedron::MAX_NORMALS);
        let (frames, b) = frames.fold_into(normals);
        let mut facets = Vec::new();
        for (i, bi) in b.iter().enumerate() {
            for bj in &b[i + 1..] {
                let c = cross(*bi, *bj);
                let l = dot(c, c).sqrt();
                if l > PARALLEL_TOL {
                    let nu = c.map(|x| x / l);
                    facets.push((nu, b.iter().map(|bl| dot(*bl, nu).abs()).sum()));
                }
            }
        }
        // Normals spanning only a plane give a flat zonotope, which these facets do not
        // describe (every `h` is 0): no shortcut then.
        if facets.iter().all(|&(_, h)| h <= PARALLEL_TOL) {
            facets.clear();
        }
        Self { frames, b, facets }
    }

    /// Whether `x` lies in the zonotope `t Z` (then the z-step's minimiser is 0); always
    /// `false` when the normals span less than 3 dimensions.
    fn in_zonotope(&self, x: [f64; 3], t: f64) -> bool {
        !self.facets.is_empty() && self.facets.iter().all(|(nu, h)| dot(*nu, x).abs() <= t * h)
    }

    /// The z-step with its duality gap (see the type's doc).
    pub fn prox_certified(&self, x: [f64; 3], t: f64) -> ProxResult {
        let mut w = [0.0; polyhedron::MAX_NORMALS];
        let mut z = x;
        let tol = PROX_GAP_TOL * (1.0 + dot(x, x));
        let mut gap = f64::INFINITY;
        for sweep in 1..=PROX_MAX_SWEEPS {
            for (wj, b) in w.iter_mut().zip(&self.b) {
                let new = (*wj + dot(*b, z)).clamp(-t, t);
                let d = new - *wj;
                if d != 0.0 {
                    z = [z[0] - d * b[0], z[1] - d * b[1], z[2] - d * b[2]];
                    *wj = new;
                }
            }
            gap = w
                .iter()
                .zip(&self.b)
                .map(|(wj, b)| {
                    let c = dot(*b, z);
                    t * c.abs() - wj * c
                })
                .sum();
            if gap <= tol {
                return ProxResult { z, gap, sweeps: sweep };
            }
            if sweep == PROX_FAST_SWEEPS {
                if self.in_zonotope(x, t) {
                    return ProxResult { z: [0.0; 3], gap: 0.0, sweeps: sweep };
                }
                if let Some(r) = self.polish(x, t, &w[..self.b.len()], tol) {
                    return ProxResult { sweeps: sweep, ..r };
                }
            }
        }
        ProxResult { z, gap, sweeps: PROX_MAX_SWEEPS }
    }
}

impl GeneralNormals {
    /// The exact minimiser for the sign pattern of `w`, if that pattern is optimal: with the
    /// bounded entries `|w_j| = t` fixed, the free ones (at most 3, else `None`) must make `z`
    /// orthogonal to their normals, so `z` is the projection of `x - t sum_bounded s_j b_j`
    /// onto the complement of the free normals' span (a 3x3 at most Gram solve). Accepted
    /// only if the free `w_j` stay in `[-t, t]` and the duality gap certifies it.
    fn polish(&self, x: [f64; 3], t: f64, w: &[f64], tol: f64) -> Option<ProxResult> {
        let mut free = [0usize; 3];
        let mut n_free = 0;
        let mut y = x;
        for (j, (&wj, b)) in w.iter().zip(&self.b).enumerate() {
            if wj.abs() < t {
                if n_free == 3 {
                    return None;
                }
                free[n_free] = j;
                n_free += 1;
            } else {
                y = [y[0] - wj * b[0], y[1] - wj * b[1], y[2] - wj * b[2]];
            }
        }
        let f = &free[..n_free];
        // Gram system G a = B_F y, G = B_F B_F^T; then z = y - B_F^T a.
        let g = |p: usize, q: usize| dot(self.b[f[p]], self.b[f[q]]);
        let rhs: [f64; 3] = std::array::from_fn(|p| if p < n_free { dot(self.b[f[p]], y) } else { 0.0 });
        let a: [f64; 3] = match n_free {
            0 => [0.0; 3],
            1 => [rhs[0], 0.0, 0.0],
            2 => {
                let (g00, g01, g11) = (g(0, 0), g(0, 1), g(1, 1));
                let det = g00 * g11 - g01 * g01;
                if det <= GRAM_TOL {
                    return None;
                }
                [(g11 * rhs[0] - g01 * rhs[1]) / det, (g00 * rhs[1] - g01 * rhs[0]) / det, 0.0]
            }
            _ => {
                let m: Mat3 = std::array::from_fn(|p| std::array::from_fn(|q| g(p, q)));
                let det = rotation::det(&m);
                if det <= GRAM_TOL {
                    return None;
                }
                // Three independent normals leave only z = 0: a = G^-1 B_F y exactly.
                let mut a = [0.0; 3];
                for (c, ac) in a.iter_mut().enumerate() {
                    let mut mc = m;
                    for (row, r) in mc.iter_mut().zip(rhs) {
                        row[c] = r;
                    }
                    *ac = rotation::det(&mc) / det;
                }
                a
            }
        };
        if a[..n_free].iter().any(|ap| ap.abs() > t) {
            return None;
        }
        let mut z = y;
        let mut wn = [0.0; polyhedron::MAX_NORMALS];
        wn[..w.len()].copy_from_slice(w);
        for (p, &j) in f.iter().enumerate() {
            let b = &self.b[j];
            z = [z[0] - a[p] * b[0], z[1] - a[p] * b[1], z[2] - a[p] * b[2]];
            wn[j] = a[p];
        }
        let gap: f64 = wn
            .iter()
            .zip(&self.b)
            .map(|(wj, b)| {
                let c = dot(*b, z);
                t * c.abs() - wj * c
            })
            .sum();
        (gap <= tol).then_some(ProxResult { z, gap, sweeps: 0 })
    }
}

/// Below this determinant the free normals' Gram matrix is treated as singular (nearly
/// parallel normals) and the polish is skipped.
const GRAM_TOL: f64 = 1e-10;

impl Target for GeneralNormals {
    type Split = [f64; 3];

    #[inline]
    fn split(&self, vi: usize, rn: [f64; 3]) -> [f64; 3] {
        self.frames.to_target(vi, rn)
    }

    #[inline]
    fn lift(&self, vi: usize, y: [f64; 3]) -> [f64; 3] {
        self.frames.to_input(vi, y)
    }

    fn prox(&self, _vi: usize, x: [f64; 3], t: f64) -> [f64; 3] {
        self.prox_certified(x, t).z
    }

    #[inline]
    fn penalty(&self, _vi: usize, y: [f64; 3]) -> f64 {
        self.b.iter().map(|b| dot(*b, y).abs()).sum()
    }
}

/// The closed set of targets the driver dispatches over (one `match` per run, each arm a
/// monomorphised local step). The tight-frame arms are the built-in polyhedra by their number
/// of normal pairs.
#[derive(Debug, Clone)]
pub enum AnyTarget {
    /// `B = I` with axis weights: the paper's cube.
    Cube(Cube),
    /// The octahedron (4 normal pairs).
    Tight4(TightFrame<4>),
    /// The rhombic dodecahedron and the dodecahedron (6 normal pairs).
    Tight6(TightFrame<6>),
    /// The icosahedron (10 normal pairs).
    Tight10(TightFrame<10>),
    /// A user-given list of normals.
    General(GeneralNormals),
}

impl AnyTarget {
    /// The target for `polyhedron` with `frames`; `axis_weights` apply to the cube only
    /// ([`crate::Params::validate`] refuses others with another target).
    ///
    /// # Errors
    /// An invalid user list of normals.
    pub fn new(polyhedron: &Polyhedron, frames: Frames, axis_weights: [f64; 3]) -> Result<Self, Error> {
        if *polyhedron == Polyhedron::Cube {
            return Ok(AnyTarget::Cube(Cube::new(frames, axis_weights)));
        }
        let b = polyhedron.normals()?;
        let built = match (polyhedron, b.len()) {
            (Polyhedron::Normals(_), _) => None,
            (_, 4) => TightFrame::new(frames.clone(), &b).map(AnyTarget::Tight4),
            (_, 6) => TightFrame::new(frames.clone(), &b).map(AnyTarget::Tight6),
            (_, 10) => TightFrame::new(frames.clone(), &b).map(AnyTarget::Tight10),
            _ => None,
        };
        // Every built-in is tight (tested), so only a user list reaches the general target.
        Ok(built.unwrap_or_else(|| AnyTarget::General(GeneralNormals::new(frames, &b))))
    }
}

/// `shrink(x, k) = max(x - k, 0) - max(-x - k, 0)` (\[B11\] section 4.4.3).
#[inline]
pub fn shrink(x: f64, k: f64) -> f64 {
    (x - k).max(0.0) - (-x - k).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shrink_is_soft_thresholding() {
        assert_eq!(shrink(3.0, 1.0), 2.0);
        assert_eq!(shrink(-3.0, 1.0), -2.0);
        assert_eq!(shrink(0.5, 1.0), 0.0);
        assert_eq!(shrink(-0.5, 1.0), 0.0);
    }

    fn random(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    fn dot<const N: usize>(a: [f64; N], b: [f64; N]) -> f64 {
        a.iter().zip(b).map(|(p, q)| p * q).sum()
    }

    #[test]
    fn lift_is_the_adjoint_of_split() {
        let q = crate::Orientation::from_euler_deg([10.0, 20.0, 30.0]).unwrap().matrix();
        let b = Polyhedron::Icosahedron.normals().unwrap();
        let per_vertex = Frames::new(vec![rotation::IDENTITY, q], vec![1, 0]);
        let cube = Cube::new(Frames::global(q), [1.0; 3]);
        let ico = TightFrame::<10>::new(per_vertex.clone(), &b).unwrap();
        let ico_global = TightFrame::<10>::new(Frames::global(q), &b).unwrap();
        let general = GeneralNormals::new(per_vertex, &b);
        let mut seed = 3;
        for _ in 0..20 {
            let x = [0; 3].map(|_| random(&mut seed));
            let y3 = [0; 3].map(|_| random(&mut seed));
            let y10 = [0; 10].map(|_| random(&mut seed));
            for vi in 0..2 {
                assert!((dot(cube.split(vi, x), y3) - dot(cube.lift(vi, y3), x)).abs() < 1e-14);
                assert!((dot(ico.split(vi, x), y10) - dot(ico.lift(vi, y10), x)).abs() < 1e-14);
                assert!((dot(general.split(vi, x), y3) - dot(general.lift(vi, y3), x)).abs() < 1e-14);
            }
            // Folding a shared frame into B changes nothing but round-off.
            let (a, c) = (ico.split(0, x), ico_global.split(0, x));
            assert!(a.iter().zip(c).all(|(p, q)| (p - q).abs() < 1e-14));
            // A tight frame scales lengths by sqrt(c): what keeps the R-step a Procrustes one.
            let n2 = dot(x, x);
            assert!((dot(ico.split(1, x), ico.split(1, x)) - 10.0 / 3.0 * n2).abs() < 1e-13);
        }
    }

    #[test]
    fn the_identity_frame_is_the_cube_in_every_target() {
        let id = Polyhedron::Cube.normals().unwrap();
        let cube = Cube::new(Frames::global(rotation::IDENTITY), [1.0; 3]);
        let tight = TightFrame::<3>::new(Frames::global(rotation::IDENTITY), &id).unwrap();
        let general = GeneralNormals::new(Frames::global(rotation::IDENTITY), &id);
        let mut seed = 11;
        for _ in 0..100 {
            let x = [0; 3].map(|_| random(&mut seed));
            let t = random(&mut seed).abs();
            let z = cube.prox(0, x, t);
            assert_eq!(tight.prox(0, tight.split(0, x), t), z);
            assert_eq!(general.prox(0, x, t), z, "the dual sweep is the shrink for B = I");
            assert_eq!(general.penalty(0, x), cube.penalty(0, x));
        }
    }

    /// `t |B z|_1 + 1/2 |z - x|^2`.
    fn prox_objective(g: &GeneralNormals, x: [f64; 3], t: f64, z: [f64; 3]) -> f64 {
        let d = [z[0] - x[0], z[1] - x[1], z[2] - x[2]];
        t * g.penalty(0, z) + 0.5 * dot(d, d)
    }

    #[test]
    fn the_general_z_step_is_the_minimiser() {
        // A skewed, non-tight list of 7 normals, and random points and thresholds.
        let mut seed = 5;
        let normals: Vec<[f64; 3]> = (0..7).map(|_| [0; 3].map(|_| random(&mut seed))).collect();
        let b = Polyhedron::Normals(normals).normals().unwrap();
        assert!(polyhedron::tight_frame_constant(&b).is_none());
        let g = GeneralNormals::new(Frames::global(rotation::IDENTITY), &b);
        let mut certified = 0;
        let trials = 400;
        for _ in 0..trials {
            let x = [0; 3].map(|_| 2.0 * random(&mut seed));
            let t = 0.5 * random(&mut seed).abs();
            let r = g.prox_certified(x, t);
            assert_eq!(g.prox(0, x, t), r.z);
            if r.gap <= PROX_GAP_TOL * (1.0 + dot(x, x)) {
                certified += 1;
            }
            // Weak duality: f(z) - f(z*) <= gap, so no point beats z by more than the gap.
            let fz = prox_objective(&g, x, t, r.z);
            let slack = r.gap + 1e-14;
            for scale in [1e-1, 1e-3, 1e-5] {
                for _ in 0..20 {
                    let d = [0; 3].map(|_| scale * random(&mut seed));
                    let probe = [r.z[0] + d[0], r.z[1] + d[1], r.z[2] + d[2]];
                    assert!(prox_objective(&g, x, t, probe) >= fz - slack, "x {x:?} t {t}");
                }
            }
            assert!(prox_objective(&g, x, t, [0.0; 3]) >= fz - slack);
        }
        assert!(certified * 100 >= 97 * trials, "only {certified} of {trials} met the gap tolerance");
    }
}
