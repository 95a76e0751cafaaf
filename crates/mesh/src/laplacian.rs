//! The cotangent Laplacian [SA07, eq. 9; Pinkall and Polthier 1993] as a sparse symmetric matrix.
//!
//! `L[i][j] = -w_ij` for an edge `(i, j)` and `L[i][i] = sum_j w_ij`, with
//! `w_ij = 1/2 (cot alpha_ij + cot beta_ij)` summed over the faces of the edge (one term on a
//! boundary edge). This sign convention makes `L` positive semi-definite, so after pinning a
//! vertex per component it is positive definite and a Cholesky factorisation applies.

use crate::{TriMesh, geometry};

/// A square sparse matrix in compressed-sparse-row form with sorted column indices and no
/// repeated entries. Both triangles of a symmetric matrix are stored.
#[derive(Debug, Clone, PartialEq)]
pub struct CsrMatrix {
    /// Number of rows (and columns).
    pub n: usize,
    /// Row `r`'s entries are `cols[offsets[r]..offsets[r + 1]]`.
    pub offsets: Vec<usize>,
    /// Column index of each entry.
    pub cols: Vec<u32>,
    /// Value of each entry.
    pub values: Vec<f64>,
}

impl CsrMatrix {
    /// Assembles a matrix from `(row, col, value)` triplets, summing repeated positions.
    pub fn from_triplets(n: usize, mut triplets: Vec<(u32, u32, f64)>) -> Self {
        // A stable sort keeps the summation order of equal positions as given, so the result is
        // bit-for-bit reproducible.
        triplets.sort_by_key(|&(r, c, _)| ((r as u64) << 32) | c as u64);
        let mut offsets = vec![0usize; n + 1];
        let mut cols = Vec::with_capacity(triplets.len());
        let mut values: Vec<f64> = Vec::with_capacity(triplets.len());
        let mut last: Option<(u32, u32)> = None;
        for (r, c, v) in triplets {
            if last == Some((r, c)) {
                if let Some(x) = values.last_mut() {
                    *x += v;
                }
                continue;
            }
            last = Some((r, c));
            offsets[r as usize + 1] += 1;
            cols.push(c);
            values.push(v);
        }
        for r in 0..n {
            offsets[r + 1] += offsets[r];
        }
        Self { n, offsets, cols, values }
    }

    /// The `(col, value)` entries of row `r`.
    pub fn row(&self, r: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let range = self.offsets[r]..self.offsets[r + 1];
        self.cols[range.clone()].iter().map(|&c| c as usize).zip(self.values[range].iter().copied())
    }

    /// Entry `(r, c)`, zero when not stored.
    pub fn get(&self, r: usize, c: usize) -> f64 {
        let range = self.offsets[r]..self.offsets[r + 1];
        match self.cols[range.clone()].binary_search(&(c as u32)) {
            Ok(k) => self.values[range.start + k],
            Err(_) => 0.0,
        }
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// `y = A x` for one column of values.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n).map(|r| self.row(r).map(|(c, v)| v * x[c]).sum()).collect()
    }
}

/// The cotangent Laplacian of `mesh` (positive semi-definite convention, see the module doc).
pub fn cotan_laplacian(mesh: &TriMesh) -> CsrMatrix {
    let mut t = Vec::with_capacity(mesh.n_faces() * 12);
    for (fi, f) in mesh.faces().iter().enumerate() {
        let cot = geometry::face_cotangents(mesh, fi);
        for k in 0..3 {
            let (i, j) = (f[(k + 1) % 3], f[(k + 2) % 3]);
            let w = 0.5 * cot[k];
            t.push((i, j, -w));
            t.push((j, i, -w));
            t.push((i, i, w));
            t.push((j, j, w));
        }
    }
    CsrMatrix::from_triplets(mesh.n_vertices(), t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    #[test]
    fn rows_sum_to_zero_and_matrix_is_symmetric() {
        for m in [shapes::icosphere(2), shapes::torus(10, 7, 1.0, 0.4), shapes::grid(5, 4, 0.3)] {
            let l = cotan_laplacian(&m);
            for r in 0..l.n {
                let s: f64 = l.row(r).map(|(_, v)| v).sum();
                let scale: f64 = l.row(r).map(|(_, v)| v.abs()).sum();
                assert!(s.abs() <= 1e-12 * scale.max(1.0), "row {r} sums to {s}");
                for (c, v) in l.row(r) {
                    assert_eq!(v, l.get(c, r), "asymmetric at ({r}, {c})");
                }
            }
        }
    }

    #[test]
    fn regular_grid_gives_the_five_point_stencil() {
        // On a grid of right isosceles triangles the diagonals are opposite right angles
        // (cot 90 = 0) and the axis edges are opposite two 45-degree angles (weight 1), so the
        // interior rows are the 5-point stencil [4; -1 x 4], whatever the spacing.
        let (nx, ny) = (6, 5);
        let m = shapes::grid(nx, ny, 0.25);
        let l = cotan_laplacian(&m);
        let id = |x: usize, y: usize| y * (nx + 1) + x;
        for y in 1..ny {
            for x in 1..nx {
                let r = id(x, y);
                assert!((l.get(r, r) - 4.0).abs() < 1e-12);
                for n in [id(x - 1, y), id(x + 1, y), id(x, y - 1), id(x, y + 1)] {
                    assert!((l.get(r, n) + 1.0).abs() < 1e-12);
                }
                let off: f64 = l.row(r).filter(|&(c, _)| c != r).map(|(_, v)| v).sum();
                assert!((off + 4.0).abs() < 1e-12, "only the four axis neighbours are non-zero");
            }
        }
    }

    #[test]
    fn laplacian_annihilates_linear_functions_inside_a_flat_mesh() {
        let (nx, ny) = (5, 5);
        let m = shapes::grid(nx, ny, 1.0);
        let l = cotan_laplacian(&m);
        let f: Vec<f64> = m.positions().iter().map(|p| 2.0 * p[0] - 3.0 * p[1] + 1.0).collect();
        let lf = l.mul_vec(&f);
        for y in 1..ny {
            for x in 1..nx {
                assert!(lf[y * (nx + 1) + x].abs() < 1e-12);
            }
        }
    }
}
