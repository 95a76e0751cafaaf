//! Derived connectivity, each built on demand as its own value: vertex->faces and the unique
//! edges with their faces.
//!
//! Both are compressed-sparse-row (CSR) tables built by counting sorts, so they cost O(F) time,
//! a few flat `Vec`s of memory, and their order depends only on the face buffer.

use crate::TriMesh;

/// Vertex -> incident faces, in CSR form: the faces of vertex `vi` are
/// `faces[offsets[vi]..offsets[vi + 1]]`, in increasing face order.
///
/// A face that repeats a vertex is listed once per repeated corner.
#[derive(Debug, Clone)]
pub struct VertexFaces {
    offsets: Vec<u32>,
    faces: Vec<u32>,
}

impl VertexFaces {
    /// Builds the table for `mesh`.
    pub fn new(mesh: &TriMesh) -> Self {
        Self::from_faces(mesh.n_vertices(), mesh.faces())
    }

    /// Builds the table from raw faces over `n_vertices` vertices (indices must be in range).
    pub fn from_faces(n_vertices: usize, faces: &[[u32; 3]]) -> Self {
        let mut offsets = vec![0u32; n_vertices + 1];
        for f in faces {
            for &v in f {
                offsets[v as usize + 1] += 1;
            }
        }
        for i in 0..n_vertices {
            offsets[i + 1] += offsets[i];
        }
        let mut cursor: Vec<u32> = offsets[..n_vertices].to_vec();
        let mut out = vec![0u32; offsets[n_vertices] as usize];
        for (fi, f) in faces.iter().enumerate() {
            for &v in f {
                let c = &mut cursor[v as usize];
                out[*c as usize] = fi as u32;
                *c += 1;
            }
        }
        Self { offsets, faces: out }
    }

    /// The faces around vertex `vi`.
    #[inline]
    pub fn faces_of(&self, vi: usize) -> &[u32] {
        &self.faces[self.offsets[vi] as usize..self.offsets[vi + 1] as usize]
    }

    /// Number of face corners at vertex `vi` (its valence in faces).
    #[inline]
    pub fn degree(&self, vi: usize) -> usize {
        (self.offsets[vi + 1] - self.offsets[vi]) as usize
    }

    /// Number of vertices the table covers.
    pub fn n_vertices(&self) -> usize {
        self.offsets.len() - 1
    }
}

/// The unique undirected edges of a mesh, with edge -> faces (CSR) and face -> edges.
///
/// Edges are sorted by `(min, max)` endpoint. Edge `face_edges[fi][k]` joins corners `k` and
/// `k + 1 (mod 3)` of face `fi`. A degenerate face with a repeated index has a loop edge
/// `(v, v)` which is kept, so every face has three edges.
#[derive(Debug, Clone)]
pub struct Edges {
    endpoints: Vec<[u32; 2]>,
    offsets: Vec<u32>,
    edge_faces: Vec<u32>,
    face_edges: Vec<[u32; 3]>,
}

impl Edges {
    /// Builds the edge table for `mesh`.
    pub fn new(mesh: &TriMesh) -> Self {
        Self::from_faces(mesh.faces())
    }

    /// Builds the edge table from raw faces.
    pub fn from_faces(faces: &[[u32; 3]]) -> Self {
        // Half-edges bucketed by their smaller endpoint with a counting sort, then each small
        // bucket sorted by (larger endpoint, half-edge id): the same order as one global sort of
        // (min, max, id) keys, at O(F) plus tiny sorts instead of an O(F log F) sort of 3F keys.
        let n_vertices = faces.iter().flatten().map(|&v| v as usize + 1).max().unwrap_or(0);
        let mut bucket = vec![0u32; n_vertices + 1];
        for f in faces {
            for k in 0..3 {
                bucket[f[k].min(f[(k + 1) % 3]) as usize + 1] += 1;
            }
        }
        for i in 0..n_vertices {
            bucket[i + 1] += bucket[i];
        }
        let mut cursor = bucket.clone();
        let mut entries = vec![(0u32, 0u32); faces.len() * 3];
        for (fi, f) in faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                let c = &mut cursor[a.min(b) as usize];
                entries[*c as usize] = (a.max(b), (fi * 3 + k) as u32);
                *c += 1;
            }
        }
        let mut endpoints = Vec::with_capacity(faces.len() * 3 / 2 + 1);
        let mut offsets = Vec::with_capacity(faces.len() * 3 / 2 + 2);
        let mut edge_faces = Vec::with_capacity(entries.len());
        let mut face_edges = vec![[0u32; 3]; faces.len()];
        for lo in 0..n_vertices {
            let group = &mut entries[bucket[lo] as usize..bucket[lo + 1] as usize];
            group.sort_unstable();
            let mut prev = u32::MAX;
            for &(hi, he) in group.iter() {
                if hi != prev {
                    offsets.push(edge_faces.len() as u32);
                    endpoints.push([lo as u32, hi]);
                    prev = hi;
                }
                let ei = (endpoints.len() - 1) as u32;
                let (fi, k) = (he as usize / 3, he as usize % 3);
                face_edges[fi][k] = ei;
                edge_faces.push(fi as u32);
            }
        }
        offsets.push(edge_faces.len() as u32);
        Self { endpoints, offsets, edge_faces, face_edges }
    }

    /// Number of unique edges.
    pub fn len(&self) -> usize {
        self.endpoints.len()
    }

    /// Whether there are no edges.
    pub fn is_empty(&self) -> bool {
        self.endpoints.is_empty()
    }

    /// The endpoints `[min, max]` of edge `ei`.
    #[inline]
    pub fn endpoints(&self, ei: usize) -> [u32; 2] {
        self.endpoints[ei]
    }

    /// All edges' endpoints.
    pub fn all_endpoints(&self) -> &[[u32; 2]] {
        &self.endpoints
    }

    /// The faces containing edge `ei` (a face counted once per occurrence).
    #[inline]
    pub fn faces_of(&self, ei: usize) -> &[u32] {
        &self.edge_faces[self.offsets[ei] as usize..self.offsets[ei + 1] as usize]
    }

    /// The three edges of face `fi`; entry `k` joins corners `k` and `k + 1`.
    #[inline]
    pub fn of_face(&self, fi: usize) -> [u32; 3] {
        self.face_edges[fi]
    }

    /// Number of faces on edge `ei`: 1 on a boundary, 2 inside a manifold, more when non-manifold.
    #[inline]
    pub fn n_faces_of(&self, ei: usize) -> usize {
        (self.offsets[ei + 1] - self.offsets[ei]) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_triangles() -> TriMesh {
        TriMesh::new(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap()
    }

    #[test]
    fn vertex_faces_lists_incident_faces() {
        let vf = VertexFaces::new(&two_triangles());
        assert_eq!(vf.faces_of(0), &[0, 1]);
        assert_eq!(vf.faces_of(1), &[0]);
        assert_eq!(vf.faces_of(2), &[0, 1]);
        assert_eq!(vf.faces_of(3), &[1]);
    }

    #[test]
    fn edges_are_unique_with_their_faces() {
        let m = two_triangles();
        let e = Edges::new(&m);
        assert_eq!(e.len(), 5);
        let diag = (0..e.len()).find(|&ei| e.endpoints(ei) == [0, 2]).unwrap();
        assert_eq!(e.faces_of(diag), &[0, 1]);
        for fi in 0..m.n_faces() {
            for k in 0..3 {
                let f = m.faces()[fi];
                let [a, b] = e.endpoints(e.of_face(fi)[k] as usize);
                let (x, y) = (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3]));
                assert_eq!([a, b], [x, y]);
            }
        }
        let boundary = (0..e.len()).filter(|&ei| e.n_faces_of(ei) == 1).count();
        assert_eq!(boundary, 4);
    }
}
