//! Cleaning as an explicit step with a report: weld coincident vertices (optional), drop
//! degenerate and duplicate faces, drop unreferenced vertices.
//!
//! The steps run in that order because each can create work for the next: welding turns
//! slivers into faces with a repeated index and turns copies of a face into exact duplicates,
//! and dropping faces can orphan vertices. Kept faces and vertices stay in their input order.

use std::collections::HashMap;

/// A fast hasher with a fixed seed: the maps are only looked up, never iterated, so the seed
/// cannot leak into the output, but a fixed one keeps even the timing reproducible.
type Hasher = foldhash::fast::FixedState;

use crate::TriMesh;
use crate::geometry::{self, Aabb};
use crate::topology::UnionFind;

/// How to merge coincident vertices.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Weld {
    /// Leave vertices as they are (the default: a scan's vertices are already shared).
    #[default]
    Off,
    /// Merge vertices with bit-identical positions (triangle soups from STL exports).
    Exact,
    /// Merge vertices closer than this fraction of the bounding-box diagonal (e.g. `1e-6`).
    /// Closeness is transitive: chains of close vertices merge into one.
    Relative(f64),
}

/// What [`clean`] does.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CleanParams {
    /// Vertex welding; off by default.
    pub weld: Weld,
}

/// What [`clean`] changed.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct CleanReport {
    /// Vertices merged into another by welding.
    pub welded_vertices: usize,
    /// Faces dropped for a repeated index or zero area.
    pub degenerate_faces: usize,
    /// Faces dropped as a repeat of an earlier face with the same vertex set.
    pub duplicate_faces: usize,
    /// Vertices dropped because no face uses them.
    pub unreferenced_vertices: usize,
}

impl CleanReport {
    /// Whether cleaning changed nothing.
    pub fn is_noop(&self) -> bool {
        *self == Self::default()
    }
}

/// A cleaned mesh with its report and the map from input to output vertices.
#[derive(Debug, Clone)]
pub struct Cleaned {
    /// The cleaned mesh.
    pub mesh: TriMesh,
    /// What changed.
    pub report: CleanReport,
    /// For each input vertex, the output vertex it became (welded vertices map to their
    /// representative), or `None` when it was dropped.
    pub vertex_map: Vec<Option<u32>>,
}

/// Cleans `mesh` (see the module doc for the steps).
pub fn clean(mesh: &TriMesh, params: &CleanParams) -> Cleaned {
    let n = mesh.n_vertices();
    let mut report = CleanReport::default();

    // 1. Weld: every vertex points at its representative (the smallest index of its class).
    let representative = match params.weld {
        Weld::Off => (0..n as u32).collect(),
        Weld::Exact => weld_exact(mesh.positions()),
        Weld::Relative(tol) => {
            let diag = Aabb::of(mesh.positions()).map_or(0.0, |b| b.diagonal());
            weld_within(mesh.positions(), tol * diag)
        }
    };
    report.welded_vertices = representative.iter().enumerate().filter(|&(i, &r)| r as usize != i).count();
    let welded: Vec<[u32; 3]> = mesh.faces().iter().map(|f| f.map(|v| representative[v as usize])).collect();
    // Same positions, so this only re-validates what is already valid.
    let welded_mesh = TriMesh::new(mesh.positions().to_vec(), welded).unwrap_or_else(|_| mesh.clone());

    // 2. Degenerate faces and 3. duplicates (the same vertex set, whatever the order, as an
    // earlier face that is not degenerate).
    let degenerate: Vec<bool> =
        (0..welded_mesh.n_faces()).map(|fi| geometry::is_degenerate(&welded_mesh, fi)).collect();
    let repeated = crate::topology::repeated_faces(welded_mesh.faces(), n, |fi| !degenerate[fi]);
    let mut faces = Vec::with_capacity(welded_mesh.n_faces());
    for (fi, f) in welded_mesh.faces().iter().enumerate() {
        if degenerate[fi] {
            report.degenerate_faces += 1;
        } else if repeated[fi] {
            report.duplicate_faces += 1;
        } else {
            faces.push(*f);
        }
    }

    // 4. Unreferenced vertices, compacting the rest in input order.
    let mut used = vec![false; n];
    for f in &faces {
        for &v in f {
            used[v as usize] = true;
        }
    }
    let mut new_index = vec![u32::MAX; n];
    let mut positions = Vec::with_capacity(n);
    for vi in 0..n {
        if used[vi] {
            new_index[vi] = positions.len() as u32;
            positions.push(mesh.positions()[vi]);
        }
    }
    report.unreferenced_vertices = n - positions.len() - report.welded_vertices;
    for f in &mut faces {
        *f = f.map(|v| new_index[v as usize]);
    }
    let vertex_map = (0..n)
        .map(|vi| {
            let r = new_index[representative[vi] as usize];
            (r != u32::MAX).then_some(r)
        })
        .collect();
    let mesh =
        TriMesh::new(positions, faces).unwrap_or_else(|e| unreachable!("cleaning kept indices valid: {e}"));
    Cleaned { mesh, report, vertex_map }
}

/// Open edges that welding bit-identical positions would close: the mark of a triangle soup
/// (STL) or of a surface cut along seams (OBJ exports split vertices at texture seams). Such
/// a mesh decimates badly or not at all (every seam edge is a boundary the decimator keeps),
/// and stylizes into cracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Seams {
    /// Edges with exactly one face, as the mesh is.
    pub boundary_edges: usize,
    /// Of those, how many exact welding would close.
    pub closed_by_welding: usize,
    /// Vertices that share their position with an earlier vertex.
    pub coincident_vertices: usize,
}

impl Seams {
    /// Finds the seams of `mesh`; `None` when no two vertices share a position (one hash pass,
    /// the common case of a welded scan).
    pub fn find(mesh: &TriMesh) -> Option<Seams> {
        if !has_coincident_positions(mesh.positions()) {
            return None;
        }
        let rep = weld_exact(mesh.positions());
        let coincident_vertices = rep.iter().enumerate().filter(|&(vi, &r)| r as usize != vi).count();
        if coincident_vertices == 0 {
            return None;
        }
        let open = |faces: &[[u32; 3]]| {
            let edges = crate::Edges::from_faces(faces);
            (0..edges.len()).filter(|&e| edges.n_faces_of(e) == 1).count()
        };
        let boundary_edges = open(mesh.faces());
        let welded: Vec<[u32; 3]> = mesh.faces().iter().map(|f| f.map(|v| rep[v as usize])).collect();
        let after = open(&welded);
        Some(Seams {
            boundary_edges,
            closed_by_welding: boundary_edges.saturating_sub(after),
            coincident_vertices,
        })
    }

    /// Whether welding is the fix: it would close at least half of the open edges.
    pub fn should_weld(&self) -> bool {
        self.boundary_edges > 0 && 2 * self.closed_by_welding >= self.boundary_edges
    }

    /// The advice, as a predicate for "the input ...": what it looks like, the counts, and
    /// the fix.
    pub fn advice(&self) -> String {
        format!(
            "looks like a triangle soup or a surface split along seams: {} of its {} open edges \
             join vertices at identical positions ({} duplicated vertices); weld it \
             ([clean] weld = \"exact\", or `cubist convert --weld 0`)",
            self.closed_by_welding, self.boundary_edges, self.coincident_vertices
        )
    }
}

/// Whether two vertices share a position: sorted 64-bit fingerprints, about a fifth of the
/// hash map [`weld_exact`] builds (a scan almost never has any, so this is usually the whole
/// cost of [`Seams::find`]). A fingerprint collision only sends the caller to the exact check.
fn has_coincident_positions(positions: &[[f64; 3]]) -> bool {
    use std::hash::BuildHasher;
    let hasher = Hasher::default();
    let mut prints: Vec<u64> = positions
        .iter()
        .map(|p| hasher.hash_one(p.map(|c| if c == 0.0 { 0u64 } else { c.to_bits() })))
        .collect();
    prints.sort_unstable();
    prints.windows(2).any(|w| w[0] == w[1])
}

fn weld_exact(positions: &[[f64; 3]]) -> Vec<u32> {
    // Canonical bits: -0.0 and 0.0 are the same point.
    let key = |p: &[f64; 3]| p.map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
    let mut first: HashMap<[u64; 3], u32, Hasher> =
        HashMap::with_capacity_and_hasher(positions.len(), Hasher::default());
    positions.iter().enumerate().map(|(vi, p)| *first.entry(key(p)).or_insert(vi as u32)).collect()
}

fn weld_within(positions: &[[f64; 3]], tol: f64) -> Vec<u32> {
    if tol <= 0.0 {
        return weld_exact(positions);
    }
    // Uniform grid with cells of side `tol`: points closer than `tol` are in the same or
    // adjacent cells. The map is only looked up, never iterated, so its order cannot leak.
    let cell = |p: &[f64; 3]| p.map(|c| (c / tol).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<u32>, Hasher> = HashMap::default();
    for (vi, p) in positions.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(vi as u32);
    }
    let mut uf = UnionFind::new(positions.len());
    let tol2 = tol * tol;
    for (vi, p) in positions.iter().enumerate() {
        let c = cell(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                        continue;
                    };
                    for &vj in list {
                        if (vj as usize) < vi {
                            let q = positions[vj as usize];
                            let d = crate::math::sub(*p, q);
                            if crate::math::dot(d, d) <= tol2 {
                                uf.union(vi as u32, vj);
                            }
                        }
                    }
                }
            }
        }
    }
    (0..positions.len() as u32).map(|v| uf.find(v)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    fn soup(m: &TriMesh) -> TriMesh {
        let mut p = Vec::new();
        let mut f = Vec::new();
        for fi in 0..m.n_faces() {
            let c = m.face_positions(fi);
            let b = p.len() as u32;
            p.extend(c);
            f.push([b, b + 1, b + 2]);
        }
        TriMesh::new(p, f).unwrap()
    }

    #[test]
    fn exact_weld_rebuilds_a_triangle_soup() {
        let m = shapes::icosphere(1);
        let s = soup(&m);
        let c = clean(&s, &CleanParams { weld: Weld::Exact });
        assert_eq!(c.mesh.n_vertices(), m.n_vertices());
        assert_eq!(c.mesh.n_faces(), m.n_faces());
        assert_eq!(c.report.welded_vertices, s.n_vertices() - m.n_vertices());
        assert_eq!(c.report.unreferenced_vertices, 0);
        let t = crate::Topology::new(&c.mesh);
        assert_eq!(t.components[0].genus, Some(0));
    }

    #[test]
    fn tolerance_weld_merges_jittered_copies_at_any_scale() {
        for s in [1e-3, 1.0, 1e3] {
            let m = shapes::icosphere(1);
            let scaled: Vec<_> = m.positions().iter().map(|p| p.map(|c| c * s)).collect();
            let m = m.with_positions(scaled).unwrap();
            let sp = soup(&m);
            let jittered: Vec<_> = sp
                .positions()
                .iter()
                .enumerate()
                .map(|(i, p)| p.map(|c| c + s * 1e-9 * ((i % 7) as f64 - 3.0)))
                .collect();
            let sp = sp.with_positions(jittered).unwrap();
            assert!(clean(&sp, &CleanParams { weld: Weld::Exact }).mesh.n_vertices() > m.n_vertices());
            let c = clean(&sp, &CleanParams { weld: Weld::Relative(1e-6) });
            assert_eq!(c.mesh.n_vertices(), m.n_vertices(), "scale {s}");
        }
    }

    #[test]
    fn drops_degenerate_duplicate_faces_and_unreferenced_vertices() {
        let m = shapes::octahedron();
        let (mut p, mut f) = m.into_parts();
        p.push([9.0, 9.0, 9.0]); // unreferenced
        f.push([0, 0, 1]); // repeated index
        f.push([f[0][1], f[0][2], f[0][0]]); // duplicate (rotated)
        f.push([f[1][0], f[1][2], f[1][1]]); // duplicate (flipped)
        let c = clean(&TriMesh::new(p, f).unwrap(), &CleanParams::default());
        assert_eq!(
            c.report,
            CleanReport {
                welded_vertices: 0,
                degenerate_faces: 1,
                duplicate_faces: 2,
                unreferenced_vertices: 1
            }
        );
        assert_eq!(c.mesh, shapes::octahedron());
        assert_eq!(c.vertex_map[6], None);
        assert!(clean(&c.mesh, &CleanParams::default()).report.is_noop());
    }
}

#[cfg(test)]
mod seam_tests {
    use super::*;

    #[test]
    fn a_soup_is_recognised_and_a_welded_mesh_is_not() {
        let welded = crate::shapes::pebble(1);
        assert_eq!(Seams::find(&welded), None);
        // The same surface as a soup: three vertices of its own per face.
        let positions: Vec<[f64; 3]> =
            welded.faces().iter().flat_map(|f| f.map(|v| welded.positions()[v as usize])).collect();
        let faces: Vec<[u32; 3]> =
            (0..welded.n_faces() as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
        let soup = TriMesh::new(positions, faces).unwrap();
        let s = Seams::find(&soup).unwrap();
        assert_eq!(s.boundary_edges, 3 * welded.n_faces());
        assert_eq!(s.closed_by_welding, s.boundary_edges);
        assert!(s.should_weld());
        assert!(s.advice().contains("weld"), "{}", s.advice());
    }
}
