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
//! `E_arap(U, R) = 3/2 (A + U^T L' U) - 3 U . b(R)` with `A = sum_f sum_e h_e |d_e|^2` and `L'`
//! the Laplacian with weights `sum_{f ∋ jk} h_e` (twice the cotangent Laplacian on interior
//! edges, once on boundary edges), which is also the global step's matrix, so the global step
//! minimises exactly this energy (see `energy.rs`).

use cubist_mesh::{CsrMatrix, TriMesh, cotan_laplacian};

/// The operators `P`, `G` and `L` on one CSR pattern.
#[derive(Debug, Clone)]
pub struct Stencil {
    /// Row `i`'s entries are `offsets[i]..offsets[i + 1]`.
    pub offsets: Vec<u32>,
    /// Column (vertex) of each entry; sorted within a row, the diagonal included.
    pub cols: Vec<u32>,
    /// `P_im` per entry.
    pub p: Vec<[f64; 3]>,
    /// `G_im` per entry.
    pub g: Vec<[f64; 3]>,
    /// The energy's Laplacian `L'_im` (positive semi-definite, see the module doc) per entry.
    pub lap: Vec<f64>,
    /// `A = sum_f sum_e h_e |d_e|^2 = V^T L' V`, the rest part of the ARAP energy.
    pub rest_quadratic: f64,
}

impl Stencil {
    /// Builds the operators for `mesh` (the rest mesh in the normalised frame).
    pub fn new(mesh: &TriMesh, nonnegative_weights: bool) -> Self {
        let lap: CsrMatrix = cotan_laplacian(mesh);
        let n = mesh.n_vertices();
        let offsets: Vec<u32> = lap.offsets.iter().map(|&o| o as u32).collect();
        let mut p = vec![[0.0; 3]; lap.nnz()];
        let mut g = vec![[0.0; 3]; lap.nnz()];
        let pos = mesh.positions();
        let mut rest_quadratic = 0.0;
        let entry = |r: usize, c: usize| -> usize {
            let range = lap.offsets[r]..lap.offsets[r + 1];
            match lap.cols[range.clone()].binary_search(&(c as u32)) {
                Ok(k) => range.start + k,
                // Every pair of corners of a face is an edge or the diagonal of the Laplacian.
                Err(_) => unreachable!("pair ({r}, {c}) of a face is not in the Laplacian"),
            }
        };
        let mut lap_half = vec![0.0; lap.nnz()];
        for f in mesh.faces() {
            let v = f.map(|x| pos[x as usize]);
            // Each half-edge (c, c1) carries the full cotangent weight of its edge.
            // With `nonnegative_weights` a negative weight (an edge whose opposite angles sum
            // past 180 degrees) counts as zero, which keeps the ARAP energy bounded below.
            let w: [f64; 3] = [0, 1, 2].map(|c| {
                let w = -lap.values[entry(f[c] as usize, f[(c + 1) % 3] as usize)];
                if nonnegative_weights { w.max(0.0) } else { w }
            });
            let mut corner = [[0.0; 3]; 3];
            for c in 0..3 {
                let (c1, c2) = ((c + 1) % 3, (c + 2) % 3);
                // Half-edge (c, c1) has weight w[c]; half-edge (c2, c) has weight w[c2].
                corner[c] = [0, 1, 2].map(|k| w[c] * (v[c][k] - v[c1][k]) + w[c2] * (v[c][k] - v[c2][k]));
                let d: [f64; 3] = [0, 1, 2].map(|k| v[c1][k] - v[c][k]);
                rest_quadratic += w[c] * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                let (a, b) = (f[c] as usize, f[c1] as usize);
                lap_half[entry(a, b)] -= w[c];
                lap_half[entry(b, a)] -= w[c];
                lap_half[entry(a, a)] += w[c];
                lap_half[entry(b, b)] += w[c];
            }
            for a in 0..3 {
                for b in 0..3 {
                    let e = entry(f[a] as usize, f[b] as usize);
                    for k in 0..3 {
                        p[e][k] += corner[b][k];
                        g[e][k] += corner[a][k] / 3.0;
                    }
                }
            }
        }
        debug_assert_eq!(offsets.len(), n + 1);
        Self { offsets, cols: lap.cols, p, g, lap: lap_half, rest_quadratic }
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
