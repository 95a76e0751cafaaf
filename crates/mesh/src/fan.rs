//! Fan classification: how the faces around one vertex hang together. The topology report
//! counts a vertex's fans (more than one: a "bowtie", sheets that touch at a point), and the
//! decimator locks a vertex whose fan is not one manifold disk or half-disk; both ask
//! [`FanScratch::classify`].
//!
//! Two faces of a vertex `v` belong to the same fan when they share an edge at `v`; a face
//! that repeats `v` is one face (one corner) of its fan, and its loop edge `(v, v)` is an edge
//! like any other, so the fans are exactly the classes of the corners of `v` joined across
//! shared edges.

/// What [`FanScratch::classify`] found around a vertex.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FanShape {
    /// Edge-connected fans of faces (0 for an unreferenced vertex).
    pub fans: usize,
    /// An edge at the vertex has more than two faces.
    pub non_manifold_edge: bool,
    /// An edge at the vertex has one face.
    pub boundary: bool,
}

impl FanShape {
    /// One disk or half-disk (or no face at all): at most one fan and no edge with more than
    /// two faces.
    pub fn is_manifold(&self) -> bool {
        self.fans <= 1 && !self.non_manifold_edge
    }
}

/// Reusable scratch of [`FanScratch::classify`]; after a call, [`FanScratch::edges`] lists the
/// vertex's edges.
#[derive(Debug, Default)]
pub struct FanScratch {
    /// `(neighbour, faces on the edge, first face's position in the fan)`, in order of first
    /// appearance.
    edges: Vec<(u32, u32, u32)>,
    /// Union-find over the fan's faces, joined across shared edges.
    parent: Vec<u32>,
}

impl FanScratch {
    /// Classifies the fan of `v`: `fan` its faces in `faces` (a face listed once per corner at
    /// `v`, as [`crate::VertexFaces`] lists them, counts once when the repeats are adjacent).
    pub fn classify(&mut self, v: u32, fan: &[u32], faces: &[[u32; 3]]) -> FanShape {
        self.edges.clear();
        self.parent.clear();
        self.parent.extend(0..fan.len() as u32);
        let mut distinct = 0;
        let mut unions = 0;
        for (li, &fi) in fan.iter().enumerate() {
            if li > 0 && fan[li - 1] == fi {
                continue;
            }
            distinct += 1;
            let f = faces[fi as usize];
            let mut seen = [u32::MAX; 3];
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                if a != v && b != v {
                    continue;
                }
                let u = if a == v { b } else { a };
                if seen.contains(&u) {
                    continue;
                }
                seen[k] = u;
                match self.edges.iter_mut().find(|e| e.0 == u) {
                    Some(e) => {
                        e.1 += 1;
                        if union(&mut self.parent, e.2, li as u32) {
                            unions += 1;
                        }
                    }
                    None => self.edges.push((u, 1, li as u32)),
                }
            }
        }
        FanShape {
            fans: distinct - unions,
            non_manifold_edge: self.edges.iter().any(|e| e.1 > 2),
            boundary: self.edges.iter().any(|e| e.1 == 1),
        }
    }

    /// The edges of the vertex last classified: `(neighbour, faces on the edge, position in
    /// the fan of the first of them)`, in order of first appearance.
    pub fn edges(&self) -> &[(u32, u32, u32)] {
        &self.edges
    }
}

/// Union of two fan faces; whether they were apart.
fn union(parent: &mut [u32], a: u32, b: u32) -> bool {
    let find = |p: &mut [u32], mut x: u32| {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    };
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra == rb {
        return false;
    }
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(faces: &[[u32; 3]]) -> FanShape {
        let fan: Vec<u32> = (0..faces.len() as u32).collect();
        FanScratch::default().classify(0, &fan, faces)
    }

    #[test]
    fn disks_half_disks_bowties_and_fins() {
        let disk = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]];
        assert_eq!(shape(&disk), FanShape { fans: 1, non_manifold_edge: false, boundary: false });
        let half = [[0, 1, 2], [0, 2, 3]];
        assert_eq!(shape(&half), FanShape { fans: 1, non_manifold_edge: false, boundary: true });
        // Two closed disks sharing the vertex.
        let bowtie = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 4, 5], [0, 5, 6], [0, 6, 4]];
        let s = shape(&bowtie);
        assert_eq!((s.fans, s.is_manifold()), (2, false));
        // A disk whose faces repeat a neighbour: edge (0, 1) has four faces.
        let fin = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 1, 4], [0, 4, 1]];
        let s = shape(&fin);
        assert_eq!((s.fans, s.non_manifold_edge, s.is_manifold()), (1, true, false));
        assert!(shape(&[]).is_manifold());
    }

    #[test]
    fn a_face_repeating_the_vertex_is_one_corner_joined_by_its_loop_edge() {
        // [0, 0, 5] listed twice (once per corner), as VertexFaces lists it; it shares edge
        // (0, 5) with nothing, so it is a fan of its own; [0, 0, 6] shares the loop edge.
        let faces = [[0, 1, 2], [0, 2, 1], [0, 0, 5], [0, 0, 6]];
        let s = FanScratch::default().classify(0, &[0, 1, 2, 2, 3, 3], &faces);
        assert_eq!(s.fans, 2, "{s:?}");
    }
}
