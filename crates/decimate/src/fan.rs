//! Fan classification: whether the faces around a vertex form one manifold fan, and whether
//! it lies on a boundary; and the small queries on a fan's faces the loop makes.

use crate::branch_free::corner_of;

/// Scratch for the analysis of one vertex's fan.
#[derive(Debug, Default)]
pub(crate) struct Fan {
    /// `(neighbour, faces on the edge, first face's position in the fan)`.
    pub(crate) edges: Vec<(u32, u32, u32)>,
    /// Union-find over the fan's faces, joined across shared edges.
    uf: Vec<u32>,
}

impl Fan {
    /// Counts the faces on each edge of `v` (`fan` = its faces) and whether they form one
    /// edge-connected fan (union-find over the faces, joined across shared edges); returns
    /// (manifold: no edge with more than two faces and one fan, boundary: an edge with one
    /// face).
    pub(crate) fn analyse(&mut self, v: usize, fan: &[u32], faces: &[[u32; 3]]) -> (bool, bool) {
        self.edges.clear();
        self.uf.clear();
        self.uf.extend(0..fan.len() as u32);
        let mut unions = 0;
        for (li, &fi) in fan.iter().enumerate() {
            for &u in &faces[fi as usize] {
                if u as usize == v {
                    continue;
                }
                match self.edges.iter_mut().find(|e| e.0 == u) {
                    Some(e) => {
                        e.1 += 1;
                        if e.1 == 2 && union(&mut self.uf, e.2, li as u32) {
                            unions += 1;
                        }
                    }
                    None => self.edges.push((u, 1, li as u32)),
                }
            }
        }
        let non_manifold_edge = self.edges.iter().any(|e| e.1 > 2);
        let boundary = self.edges.iter().any(|e| e.1 == 1);
        (fan.is_empty() || (!non_manifold_edge && fan.len() - unions == 1), boundary)
    }
}

/// The distinct neighbours of `v` above `v` (`fan` its faces), into `out`, in fan order (of
/// first appearance); returns how many.
#[inline]
pub(crate) fn neighbours_above(faces: &[[u32; 3]], fan: &[u32], v: u32, out: &mut Vec<u32>) -> usize {
    out.clear();
    for &fi in fan {
        for &u in &faces[fi as usize] {
            // A fan has a handful of neighbours, half of them above `v`: a linear search beats
            // marking them.
            if u > v && !out.contains(&u) {
                out.push(u);
            }
        }
    }
    out.len()
}

/// The corners after and before `v` in face `f` (which holds `v` once), in the face's
/// orientation, without a branch on the face's data.
#[inline]
pub(crate) fn around(f: [u32; 3], v: u32) -> (u32, u32) {
    // The tables give what `(at + 1) % 3` and `(at + 2) % 3` would, without the remainders.
    const NEXT: [usize; 4] = [1, 2, 0, 1];
    const PREV: [usize; 4] = [2, 0, 1, 2];
    let at = corner_of(f, v);
    (f[NEXT[at]], f[PREV[at]])
}

/// Union of two local fan faces; whether they were apart.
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

    #[test]
    fn fan_analysis_tells_disks_from_other_fans() {
        // Fans of vertex 0 that go around but are not one disk: two disks sharing the vertex
        // (a bowtie), and a disk whose faces repeat a neighbour (`n` = 1 twice, an edge with
        // four faces).
        let bowtie = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 4, 5], [0, 5, 6], [0, 6, 4]];
        let repeated = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 1, 4], [0, 4, 1]];
        let disk = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]];
        for (faces, closed) in [(&bowtie[..], false), (&repeated[..], false), (&disk[..], true)] {
            let fan: Vec<u32> = (0..faces.len() as u32).collect();
            let (manifold, boundary) = Fan::default().analyse(0, &fan, faces);
            assert_eq!(manifold && !boundary, closed, "{faces:?}");
        }
    }
}
