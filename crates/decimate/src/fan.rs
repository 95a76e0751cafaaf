//! The small queries on a vertex's fan of faces the collapse loop makes. Whether a fan is one
//! manifold disk is `cubist_mesh::FanScratch::classify`, shared with the topology report.

use crate::branch_free::corner_of;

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
