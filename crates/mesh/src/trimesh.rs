//! [`TriMesh`]: the flat, validated triangle mesh every stage works on.

use crate::Error;

/// A triangle mesh as two flat buffers: positions and counter-clockwise faces.
///
/// Invariants, checked by [`TriMesh::new`] and kept by every method: every coordinate is finite,
/// every face index is `< positions.len()`, and the vertex count fits a `u32`. Nothing else is
/// assumed: faces may be degenerate, duplicated or non-manifold, and vertices may be
/// unreferenced. Those are what [`crate::clean()`] removes and [`crate::Topology`] reports.
///
/// Derived data (adjacency, edges, normals) is never cached in here; build it with
/// [`crate::VertexFaces::new`], [`crate::Edges::new`] and the functions of [`crate::geometry`].
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    positions: Vec<[f64; 3]>,
    faces: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Validates and wraps the buffers.
    ///
    /// # Errors
    /// [`Error::NonFiniteCoordinate`] for a NaN or infinite coordinate,
    /// [`Error::FaceIndexOutOfRange`] for a face corner past the last vertex,
    /// [`Error::TooManyVertices`] past `u32::MAX` vertices.
    pub fn new(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>) -> Result<Self, Error> {
        if positions.len() > u32::MAX as usize {
            return Err(Error::TooManyVertices { n_vertices: positions.len() });
        }
        check_finite(&positions)?;
        let n = positions.len();
        for (fi, f) in faces.iter().enumerate() {
            for &index in f {
                if index as usize >= n {
                    return Err(Error::FaceIndexOutOfRange { face: fi, index, n_vertices: n });
                }
            }
        }
        Ok(Self { positions, faces })
    }

    /// Vertex positions.
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// Faces as vertex index triples, counter-clockwise seen from outside.
    pub fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }

    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }

    /// Number of faces.
    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// The same connectivity with new positions (a deformed copy).
    ///
    /// # Errors
    /// [`Error::PositionCountMismatch`] when the length differs, [`Error::NonFiniteCoordinate`]
    /// for a non-finite coordinate.
    pub fn with_positions(&self, positions: Vec<[f64; 3]>) -> Result<Self, Error> {
        if positions.len() != self.positions.len() {
            return Err(Error::PositionCountMismatch {
                expected: self.positions.len(),
                got: positions.len(),
            });
        }
        check_finite(&positions)?;
        Ok(Self { positions, faces: self.faces.clone() })
    }

    /// Gives the buffers back.
    pub fn into_parts(self) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        (self.positions, self.faces)
    }

    /// The three corner positions of face `fi`.
    #[inline]
    pub fn face_positions(&self, fi: usize) -> [[f64; 3]; 3] {
        let f = self.faces[fi];
        [self.positions[f[0] as usize], self.positions[f[1] as usize], self.positions[f[2] as usize]]
    }
}

fn check_finite(positions: &[[f64; 3]]) -> Result<(), Error> {
    for (vi, p) in positions.iter().enumerate() {
        for (axis, &value) in p.iter().enumerate() {
            if !value.is_finite() {
                return Err(Error::NonFiniteCoordinate { vertex: vi, axis, value });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_out_of_range_index() {
        let err = TriMesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 3]]).unwrap_err();
        assert_eq!(err, Error::FaceIndexOutOfRange { face: 0, index: 3, n_vertices: 3 });
    }

    #[test]
    fn rejects_nan() {
        let err = TriMesh::new(vec![[0.0, f64::NAN, 0.0]], vec![]).unwrap_err();
        assert!(matches!(err, Error::NonFiniteCoordinate { vertex: 0, axis: 1, .. }));
    }

    #[test]
    fn with_positions_checks_length() {
        let m = TriMesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 2]]).unwrap();
        assert!(m.with_positions(vec![[1.0; 3]; 2]).is_err());
        assert_eq!(m.with_positions(vec![[1.0; 3]; 3]).unwrap().positions()[2], [1.0; 3]);
    }
}
