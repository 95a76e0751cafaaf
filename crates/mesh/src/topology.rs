//! Topological measures: connected components, boundary loops, non-manifold edges and vertices,
//! Euler characteristic and genus per component.
//!
//! Everything here is combinatorial (positions are never read) and deterministic: loops and
//! components are numbered by their smallest vertex or face in index order.

use crate::{Edges, FanScratch, TriMesh, VertexFaces};

/// Disjoint-set forest with path halving and union by index (the smaller root wins, so the
/// result does not depend on the order of unions).
#[derive(Debug, Clone)]
pub(crate) struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    pub(crate) fn new(n: usize) -> Self {
        Self { parent: (0..n as u32).collect() }
    }

    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x
    }

    pub(crate) fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.parent[hi as usize] = lo;
        }
    }
}

/// Connected components of the vertices, joined through faces.
///
/// Unreferenced vertices form no component: their label is `None`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Components {
    /// Component of each vertex, numbered `0..count` by smallest vertex index.
    pub vertex_component: Vec<Option<u32>>,
    /// Component of each face.
    pub face_component: Vec<u32>,
    /// Number of components.
    pub count: usize,
}

impl Components {
    /// Labels the components of `mesh`.
    pub fn new(mesh: &TriMesh) -> Self {
        let mut uf = UnionFind::new(mesh.n_vertices());
        for f in mesh.faces() {
            uf.union(f[0], f[1]);
            uf.union(f[1], f[2]);
        }
        let mut referenced = vec![false; mesh.n_vertices()];
        for f in mesh.faces() {
            for &v in f {
                referenced[v as usize] = true;
            }
        }
        let mut label_of_root = vec![u32::MAX; mesh.n_vertices()];
        let mut vertex_component = vec![None; mesh.n_vertices()];
        let mut count = 0u32;
        for vi in 0..mesh.n_vertices() {
            if !referenced[vi] {
                continue;
            }
            let root = uf.find(vi as u32) as usize;
            if label_of_root[root] == u32::MAX {
                label_of_root[root] = count;
                count += 1;
            }
            vertex_component[vi] = Some(label_of_root[root]);
        }
        let face_component = mesh.faces().iter().map(|f| label_of_root[uf.find(f[0]) as usize]).collect();
        Self { vertex_component, face_component, count: count as usize }
    }
}

/// The boundary loops: each a closed chain of vertices along edges that have exactly one face,
/// walked in the direction of that face's orientation.
///
/// On a non-manifold boundary (a vertex where several loops touch) the walk takes the
/// lowest-numbered unused outgoing boundary edge, so every boundary edge is in exactly one loop.
pub fn boundary_loops(mesh: &TriMesh, edges: &Edges) -> Vec<Vec<u32>> {
    // Boundary half-edges (a -> b, oriented as in their only face), grouped by `a`.
    let mut half: Vec<(u32, u32)> = Vec::new();
    for ei in 0..edges.len() {
        if edges.n_faces_of(ei) != 1 {
            continue;
        }
        let fi = edges.faces_of(ei)[0] as usize;
        let f = mesh.faces()[fi];
        let k = (0..3).find(|&k| edges.of_face(fi)[k] as usize == ei).unwrap_or(0);
        half.push((f[k], f[(k + 1) % 3]));
    }
    half.sort_unstable();
    let mut used = vec![false; half.len()];
    let next_from = |a: u32, used: &[bool]| -> Option<usize> {
        let start = half.partition_point(|&(x, _)| x < a);
        (start..half.len()).take_while(|&i| half[i].0 == a).find(|&i| !used[i])
    };
    let mut loops = Vec::new();
    for start in 0..half.len() {
        if used[start] {
            continue;
        }
        let mut chain = vec![half[start].0];
        used[start] = true;
        let mut cur = half[start].1;
        while cur != half[start].0 {
            chain.push(cur);
            match next_from(cur, &used) {
                Some(i) => {
                    used[i] = true;
                    cur = half[i].1;
                }
                // Inconsistent orientation along the border: the chain is open; keep it as one.
                None => break,
            }
        }
        loops.push(chain);
    }
    loops
}

/// Vertices whose incident faces do not form a single edge-connected fan (a "bowtie" or a
/// vertex where separate sheets touch), in increasing order; see [`crate::fan`].
pub fn non_manifold_vertices(mesh: &TriMesh, vf: &VertexFaces) -> Vec<u32> {
    let mut scratch = FanScratch::default();
    (0..mesh.n_vertices() as u32)
        .filter(|&v| scratch.classify(v, vf.faces_of(v as usize), mesh.faces()).fans > 1)
        .collect()
}

/// Whether every edge with two faces is traversed in opposite directions by them (a
/// consistently oriented surface), per component.
fn oriented_consistently(mesh: &TriMesh, edges: &Edges, comps: &Components) -> Vec<bool> {
    let mut ok = vec![true; comps.count];
    for ei in 0..edges.len() {
        let fs = edges.faces_of(ei);
        if fs.len() != 2 {
            continue;
        }
        let [a, b] = edges.endpoints(ei);
        let dir = |fi: u32| -> bool {
            let f = mesh.faces()[fi as usize];
            (0..3).any(|k| f[k] == a && f[(k + 1) % 3] == b)
        };
        if dir(fs[0]) == dir(fs[1]) {
            ok[comps.face_component[fs[0] as usize] as usize] = false;
        }
    }
    ok
}

/// For each face, whether its vertex set repeats an earlier face's, among the faces `consider`
/// accepts (the others are never marked and never matched). Two faces with the same set share
/// their smallest vertex, so the faces are bucketed by it (a counting sort, in face order) and
/// only each bucket is sorted and compared: O(F) with small sorts, where a hash set of every
/// face was half of the clean stage on the million-face scan (a cache miss per face).
pub(crate) fn repeated_faces(
    faces: &[[u32; 3]],
    n_vertices: usize,
    consider: impl Fn(usize) -> bool,
) -> Vec<bool> {
    let key = |f: &[u32; 3]| {
        let mut k = *f;
        k.sort_unstable();
        k
    };
    let mut start = vec![0u32; n_vertices + 1];
    for (fi, f) in faces.iter().enumerate() {
        if consider(fi) {
            start[key(f)[0] as usize + 1] += 1;
        }
    }
    for v in 0..n_vertices {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut bucket = vec![0u32; start[n_vertices] as usize];
    for (fi, f) in faces.iter().enumerate() {
        if consider(fi) {
            let slot = &mut fill[key(f)[0] as usize];
            bucket[*slot as usize] = fi as u32;
            *slot += 1;
        }
    }
    let mut repeated = vec![false; faces.len()];
    let mut entries: Vec<([u32; 2], u32)> = Vec::new();
    for v in 0..n_vertices {
        let b = &bucket[start[v] as usize..start[v + 1] as usize];
        if b.len() < 2 {
            continue;
        }
        entries.clear();
        entries.extend(b.iter().map(|&fi| {
            let k = key(&faces[fi as usize]);
            ([k[1], k[2]], fi)
        }));
        // By set, then face index: the first of each run is the earliest face, kept.
        entries.sort_unstable();
        for w in entries.windows(2) {
            if w[0].0 == w[1].0 {
                repeated[w[1].1 as usize] = true;
            }
        }
    }
    repeated
}

/// Topology of one connected component.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ComponentTopology {
    /// Vertices in the component.
    pub vertices: usize,
    /// Unique edges in the component.
    pub edges: usize,
    /// Faces in the component.
    pub faces: usize,
    /// Boundary loops in the component.
    pub boundary_loops: usize,
    /// Euler characteristic `V - E + F`.
    pub euler_characteristic: i64,
    /// Whether every edge has one or two faces and every vertex a single fan.
    pub manifold: bool,
    /// Whether the faces are consistently oriented.
    pub oriented: bool,
    /// Genus `(2 - chi - b) / 2`, defined for a consistently oriented manifold component.
    pub genus: Option<i64>,
}

/// A summary of a mesh's topology and defects, as `cubist info` prints it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Topology {
    /// Vertex count.
    pub vertices: usize,
    /// Face count.
    pub faces: usize,
    /// Unique edge count.
    pub edges: usize,
    /// Edges with exactly one face.
    pub boundary_edges: usize,
    /// Edges with more than two faces.
    pub non_manifold_edges: usize,
    /// Vertices with more than one fan of faces.
    pub non_manifold_vertices: usize,
    /// Vertices no face uses.
    pub unreferenced_vertices: usize,
    /// Faces with a repeated index or zero area (see [`crate::geometry::is_degenerate`]).
    pub degenerate_faces: usize,
    /// Faces that repeat another face's vertex set (any order), counted beyond the first.
    pub duplicate_faces: usize,
    /// Number of boundary loops.
    pub boundary_loops: usize,
    /// Per-component topology, numbered by smallest vertex.
    pub components: Vec<ComponentTopology>,
}

impl Topology {
    /// Analyses `mesh`.
    pub fn new(mesh: &TriMesh) -> Self {
        let edges = Edges::new(mesh);
        let comps = Components::new(mesh);
        let loops = boundary_loops(mesh, &edges);
        let vf = VertexFaces::new(mesh);
        let nm_vertices = non_manifold_vertices(mesh, &vf);
        let oriented = oriented_consistently(mesh, &edges, &comps);

        let mut per: Vec<ComponentTopology> = (0..comps.count)
            .map(|_| ComponentTopology {
                vertices: 0,
                edges: 0,
                faces: 0,
                boundary_loops: 0,
                euler_characteristic: 0,
                manifold: true,
                oriented: true,
                genus: None,
            })
            .collect();
        for vi in 0..mesh.n_vertices() {
            if let Some(c) = comps.vertex_component[vi] {
                per[c as usize].vertices += 1;
            }
        }
        for &c in &comps.face_component {
            per[c as usize].faces += 1;
        }
        let mut boundary_edges = 0;
        let mut non_manifold_edges = 0;
        for ei in 0..edges.len() {
            let c = comps.face_component[edges.faces_of(ei)[0] as usize] as usize;
            per[c].edges += 1;
            match edges.n_faces_of(ei) {
                1 => boundary_edges += 1,
                2 => {}
                _ => {
                    non_manifold_edges += 1;
                    per[c].manifold = false;
                }
            }
        }
        for &v in &nm_vertices {
            if let Some(c) = comps.vertex_component[v as usize] {
                per[c as usize].manifold = false;
            }
        }
        for l in &loops {
            if let Some(c) = comps.vertex_component[l[0] as usize] {
                per[c as usize].boundary_loops += 1;
            }
        }
        for (c, t) in per.iter_mut().enumerate() {
            t.oriented = oriented[c];
            t.euler_characteristic = t.vertices as i64 - t.edges as i64 + t.faces as i64;
            let twice = 2 - t.euler_characteristic - t.boundary_loops as i64;
            t.genus = (t.manifold && t.oriented && twice >= 0 && twice % 2 == 0).then_some(twice / 2);
        }

        let unreferenced_vertices = (0..mesh.n_vertices()).filter(|&v| vf.degree(v) == 0).count();
        let degenerate_faces =
            (0..mesh.n_faces()).filter(|&fi| crate::geometry::is_degenerate(mesh, fi)).count();
        let duplicate_faces =
            repeated_faces(mesh.faces(), mesh.n_vertices(), |_| true).iter().filter(|&&r| r).count();

        Self {
            vertices: mesh.n_vertices(),
            faces: mesh.n_faces(),
            edges: edges.len(),
            boundary_edges,
            non_manifold_edges,
            non_manifold_vertices: nm_vertices.len(),
            unreferenced_vertices,
            degenerate_faces,
            duplicate_faces,
            boundary_loops: loops.len(),
            components: per,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    #[test]
    fn closed_sphere_like_mesh_is_genus_zero() {
        let m = shapes::octahedron();
        let t = Topology::new(&m);
        assert_eq!(t.components.len(), 1);
        assert_eq!(t.components[0].euler_characteristic, 2);
        assert_eq!(t.components[0].genus, Some(0));
        assert_eq!(t.boundary_loops, 0);
        assert_eq!(t.non_manifold_edges + t.non_manifold_vertices, 0);
    }

    #[test]
    fn torus_is_genus_one() {
        let m = shapes::torus(12, 8, 1.0, 0.3);
        let t = Topology::new(&m);
        assert_eq!(t.components[0].euler_characteristic, 0);
        assert_eq!(t.components[0].genus, Some(1));
    }

    #[test]
    fn open_grid_has_one_boundary_loop_of_its_perimeter() {
        let m = shapes::grid(4, 3, 1.0);
        let e = Edges::new(&m);
        let loops = boundary_loops(&m, &e);
        assert_eq!(loops.len(), 1);
        assert_eq!(loops[0].len(), 2 * (4 + 3));
        let t = Topology::new(&m);
        assert_eq!(t.components[0].genus, Some(0));
        assert_eq!(t.boundary_edges, 14);
    }

    #[test]
    fn bowtie_vertex_is_non_manifold_and_two_meshes_are_two_components() {
        // Two triangles sharing only vertex 0.
        let m = TriMesh::new(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [-1.0, -1.0, 0.0]],
            vec![[0, 1, 2], [0, 3, 4]],
        )
        .unwrap();
        let vf = VertexFaces::new(&m);
        assert_eq!(non_manifold_vertices(&m, &vf), vec![0]);
        let t = Topology::new(&m);
        assert_eq!(t.components.len(), 1);
        assert!(!t.components[0].manifold);

        let mut p = shapes::octahedron().into_parts();
        let n = p.0.len() as u32;
        let o2 = shapes::octahedron();
        p.0.extend(o2.positions().iter().map(|q| [q[0] + 5.0, q[1], q[2]]));
        p.1.extend(o2.faces().iter().map(|f| [f[0] + n, f[1] + n, f[2] + n]));
        let two = TriMesh::new(p.0, p.1).unwrap();
        assert_eq!(Components::new(&two).count, 2);
    }

    #[test]
    fn doubled_faces_make_non_manifold_edges_and_duplicates() {
        let m = shapes::octahedron();
        let (p, mut f) = m.into_parts();
        let copy: Vec<_> = f.iter().map(|x| [x[0], x[2], x[1]]).collect();
        f.extend(copy);
        let t = Topology::new(&TriMesh::new(p, f).unwrap());
        assert_eq!(t.non_manifold_edges, 12);
        assert_eq!(t.duplicate_faces, 8);
    }
}
