//! The spokes-and-rims operators, precomputed once from the rest mesh.
//!
//! Symbols (\[LJ19\] eq. 1, algorithms.md section 1): for face `f` with corners `c`, the
//! half-edge `e = (j, k)` has weight `h_e = w_jk = 1/2 (cot alpha + cot beta)`, the full
//! cotangent weight of its edge (algorithms.md; this reading reproduces the reference's final
//! energies to 1e-4, where each face's own half-cotangent gives 4% less), rest vector
//! `d_e = v_k - v_j` and deformed vector `d~_e = u_k - u_j`. Vertex `i`'s spokes and rims are the half-edges of its faces, and
//!
//! ```text
//! S_i = D_i W_i D~_i^T = sum_{f ∋ i} sum_{e ∈ f} h_e d_e d~_e^T = sum_{f ∋ i} sum_{c ∈ f} g_{f,c} u_c^T
//! ```
//!
//! with the corner vectors `g_{f,c} = sum of h_e (v_c - v_other)` over the two half-edges at
//! `c`. Grouping by vertex gives one sparse operator on the Laplacian's pattern (the one-ring
//! plus the diagonal):
//!
//! - `S_i = sum_m P_im u_m^T` with `P_im = sum_{f ∋ i, m} g_{f, c(m)}` (the local step's
//!   Procrustes matrix: about 7 3x3 rank-one updates per vertex instead of 18);
//! - the global step's right-hand side `b_j = sum_{f ∋ j} (R_a + R_b + R_c)/3 g_{f, c(j)} =
//!   sum_m R_m G_jm` with `G_jm = P_mj / 3` (the adjoint of the map `U -> (S_i)`, as the energy
//!   demands).
//!
//! The energy's ARAP part then has the closed form
//! `E_arap(U, R) = 3/2 (A + U^T L' U) - 3 U . b(R) = 3/2 (A + U^T L' U) - sum_i tr(R_i S_i)`
//! with `A = sum_f sum_e h_e |d_e|^2` and `L'` the Laplacian with weights `sum_{f ∋ jk} h_e`
//! (twice the cotangent Laplacian on interior edges, once on boundary edges); see `energy.rs`.
//!
//! The global step solves `L_s U = b_s(R)` (algorithms.md, "global step"). With
//! [`GlobalSystem::Consistent`] that is `L' U = b(R)` with the operators above, the exact
//! minimiser of `E_arap`. With [`GlobalSystem::Reference`] (the default, the authors'
//! program's) the half-edge `e` of face `f` carries that face's own half-cotangent
//! `c_{f,e} = 1/2 cot(angle opposite e in f)` instead of `h_e`: `L_s` is the cotangent
//! Laplacian (`sum_f c_{f,e}` per edge, a sum of per-face Dirichlet energies, positive
//! semi-definite on every mesh) and `b_s` is built like `b` from corner vectors weighted by
//! `c_{f,e}`.

use cubist_mesh::{TriMesh, cotan_laplacian_with_face_entries, geometry};

use crate::GlobalSystem;

/// The operators `P`, `G` and `L` on one CSR pattern.
#[derive(Debug, Clone)]
pub struct Stencil {
    /// Row `i`'s entries are `offsets[i]..offsets[i + 1]`.
    pub offsets: Vec<u32>,
    /// Column (vertex) of each entry; sorted within a row, the diagonal included.
    pub cols: Vec<u32>,
    /// `P_im` per entry.
    pub p: Vec<[f64; 3]>,
    /// The global step's right-hand side operator `G_im` per entry (`b_s`, see the module doc).
    pub g: Vec<[f64; 3]>,
    /// The energy's Laplacian `L'_im` per entry.
    pub lap: Vec<f64>,
    /// The global step's matrix `L_s` per entry: the cotangent Laplacian, or `L'` with
    /// [`GlobalSystem::Consistent`].
    pub lap_solve: Vec<f64>,
    /// Whether the global step solves `L' U = b` exactly ([`GlobalSystem::Consistent`]), which
    /// lets the energy use the solved form.
    pub consistent: bool,
    /// `A = sum_f sum_e h_e |d_e|^2 = V^T L' V`, the rest part of the ARAP energy.
    pub rest_quadratic: f64,
}

impl Stencil {
    /// Builds the operators for `mesh` (the rest mesh in the normalised frame).
    pub fn new(mesh: &TriMesh, nonnegative_weights: bool, system: GlobalSystem) -> Self {
        let consistent = system == GlobalSystem::Consistent;
        // The full cotangent weights need both faces of an edge, so the Laplacian (with each
        // face's nine entries) is built before the faces are visited again.
        let (lap, at) = cotan_laplacian_with_face_entries(mesh);
        let nnz = lap.nnz();
        let offsets: Vec<u32> = lap.offsets.iter().map(|&o| o as u32).collect();
        let n = mesh.n_vertices();
        let mut p = vec![[0.0; 3]; nnz];
        let mut g = vec![[0.0; 3]; nnz];
        let pos = mesh.positions();
        let mut rest_quadratic = 0.0;
        let mut lap_half = vec![0.0; nnz];
        let mut lap_solve = if consistent { Vec::new() } else { vec![0.0; nnz] };
        // The corner vectors of one face for half-edge weights `w` (half-edge (c, c1) has
        // weight w[c], half-edge (c2, c) weight w[c2]).
        let corners = |v: &[[f64; 3]; 3], w: &[f64; 3]| -> [[f64; 3]; 3] {
            [0, 1, 2].map(|c| {
                let (c1, c2) = ((c + 1) % 3, (c + 2) % 3);
                [0, 1, 2].map(|k| w[c] * (v[c][k] - v[c1][k]) + w[c2] * (v[c][k] - v[c2][k]))
            })
        };
        // With `nonnegative_weights` a negative weight counts as zero.
        let clamp = |w: f64| if nonnegative_weights { w.max(0.0) } else { w };
        for (fi, (f, at)) in mesh.faces().iter().zip(&at).enumerate() {
            let v = f.map(|x| pos[x as usize]);
            let at = at.map(|row| row.map(|e| e as usize));
            // Each half-edge (c, c1) carries the full cotangent weight of its edge (the local
            // step's and the energy's weights).
            let w: [f64; 3] = [0, 1, 2].map(|c| clamp(-lap.values[at[c][(c + 1) % 3]]));
            // The face's own half-cotangent of each half-edge: cot[k] is the angle at corner k,
            // opposite half-edge (k + 1, k + 2).
            let cot = geometry::face_cotangents(mesh, fi);
            let c_face: [f64; 3] = [0, 1, 2].map(|c| clamp(0.5 * cot[(c + 2) % 3]));
            let corner = corners(&v, &w);
            let corner_solve = if consistent { corner } else { corners(&v, &c_face) };
            for c in 0..3 {
                let c1 = (c + 1) % 3;
                let d: [f64; 3] = [0, 1, 2].map(|k| v[c1][k] - v[c][k]);
                rest_quadratic += w[c] * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                for (lap, weight) in [(&mut lap_half, w[c]), (&mut lap_solve, c_face[c])] {
                    if lap.is_empty() {
                        continue;
                    }
                    lap[at[c][c1]] -= weight;
                    lap[at[c1][c]] -= weight;
                    lap[at[c][c]] += weight;
                    lap[at[c1][c1]] += weight;
                }
            }
            for a in 0..3 {
                for b in 0..3 {
                    let e = at[a][b];
                    for k in 0..3 {
                        p[e][k] += corner[b][k];
                        g[e][k] += corner_solve[a][k] / 3.0;
                    }
                }
            }
        }
        if consistent {
            lap_solve = lap_half.clone();
        }
        debug_assert_eq!(offsets.len(), n + 1);
        Self { offsets, cols: lap.cols, p, g, lap: lap_half, lap_solve, consistent, rest_quadratic }
    }

    /// The entry range of row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }

    /// Number of rows (vertices).
    pub fn n(&self) -> usize {
        self.offsets.len() - 1
    }

    /// `S_i = sum_m P_im u_m^T` (row-major 3x3) for deformed positions `u`.
    #[inline]
    pub fn procrustes(&self, i: usize, u: &[[f64; 3]]) -> [[f64; 3]; 3] {
        let mut s = [[0.0; 3]; 3];
        for e in self.row(i) {
            let pm = self.p[e];
            let um = u[self.cols[e] as usize];
            for r in 0..3 {
                for c in 0..3 {
                    s[r][c] += pm[r] * um[c];
                }
            }
        }
        s
    }
}
