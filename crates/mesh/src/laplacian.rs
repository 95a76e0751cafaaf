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
    cotan_laplacian_with_face_entries(mesh).0
}

/// [`cotan_laplacian`], and for each face where its nine pairs of corners sit in the matrix:
/// `entries[f][a][b]` indexes `cols` and `values` at (corner `a`, corner `b`), so callers that
/// assemble more operators on the same pattern need no lookups of their own.
///
/// The pattern comes from a counting sort of every face's corner pairs by row and a sort of
/// each short row, not a sort of twelve triplets per face (most of the cost on the 1M-face
/// scan); each entry sums its faces' terms in face order, as the triplet assembly did.
pub fn cotan_laplacian_with_face_entries(mesh: &TriMesh) -> (CsrMatrix, Vec<[[u32; 3]; 3]>) {
    let n = mesh.n_vertices();
    let (offsets, cols) = one_ring_pattern(mesh);
    let entry = |r: usize, c: usize| -> u32 {
        let range = offsets[r]..offsets[r + 1];
        match cols[range.clone()].binary_search(&(c as u32)) {
            Ok(k) => (range.start + k) as u32,
            // Every pair of corners of a face is in the pattern by construction.
            Err(_) => unreachable!("pair ({r}, {c}) of a face is not in the pattern"),
        }
    };
    let at: Vec<[[u32; 3]; 3]> = mesh
        .faces()
        .iter()
        .map(|f| [0, 1, 2].map(|a| [0, 1, 2].map(|b| entry(f[a] as usize, f[b] as usize))))
        .collect();
    let mut values = vec![0.0; cols.len()];
    for (fi, at) in at.iter().enumerate() {
        let cot = geometry::face_cotangents(mesh, fi);
        for k in 0..3 {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let w = 0.5 * cot[k];
            values[at[i][j] as usize] -= w;
            values[at[j][i] as usize] -= w;
            values[at[i][i] as usize] += w;
            values[at[j][j] as usize] += w;
        }
    }
    (CsrMatrix { n, offsets, cols, values }, at)
}

/// The rows of the one-ring pattern: each vertex's neighbours and itself, columns sorted.
fn one_ring_pattern(mesh: &TriMesh) -> (Vec<usize>, Vec<u32>) {
    let n = mesh.n_vertices();
    let mut start = vec![0usize; n + 1];
    for f in mesh.faces() {
        for &a in f {
            start[a as usize + 1] += 3;
        }
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut pairs = vec![0u32; start[n]];
    for f in mesh.faces() {
        for &a in f {
            for &b in f {
                pairs[fill[a as usize]] = b;
                fill[a as usize] += 1;
            }
        }
    }
    let mut offsets = Vec::with_capacity(n + 1);
    let mut cols = Vec::with_capacity(pairs.len() / 2 + n);
    offsets.push(0);
    for i in 0..n {
        let row = &mut pairs[start[i]..start[i + 1]];
        row.sort_unstable();
        let mut last = None;
        for &c in row.iter() {
            if last != Some(c) {
                cols.push(c);
                last = Some(c);
            }
        }
        offsets.push(cols.len());
    }
    (offsets, cols)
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
