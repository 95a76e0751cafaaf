//! Test helpers: a small greedy decimator that records a [`History`], independent of
//! `cubist-decimate`, so the upsampler's tests exercise long histories on procedural meshes.

#![allow(dead_code, clippy::unwrap_used)]

use cubist_mesh::math::{cross, dot, norm, sub};
use cubist_mesh::{Collapse, Edges, History, RemovedFace, TriMesh};

/// Collapses interior edges, shortest first, in rounds of independent collapses to the midpoint,
/// keeping the mesh manifold (link condition) and never turning a face by more than 60
/// degrees, until at most `target_faces` faces remain or nothing can collapse.
pub fn decimate(mesh: &TriMesh, target_faces: usize) -> History {
    let (mut p, mut f) = mesh.clone().into_parts();
    let nv = p.len();
    let mut history = History::new(nv, f.len());
    let mut face_alive = vec![true; f.len()];
    let mut vf: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (fi, face) in f.iter().enumerate() {
        for &c in face {
            vf[c as usize].push(fi as u32);
        }
    }
    // Vertices on a boundary or non-manifold edge never move.
    let edges = Edges::new(mesh);
    let mut locked = vec![false; nv];
    for ei in 0..edges.len() {
        if edges.n_faces_of(ei) != 2 {
            for v in edges.endpoints(ei) {
                locked[v as usize] = true;
            }
        }
    }
    let mut n_faces = f.len();
    loop {
        let alive_faces: Vec<[u32; 3]> =
            f.iter().zip(&face_alive).filter(|(_, a)| **a).map(|(x, _)| *x).collect();
        let mut candidates: Vec<(f64, u32, u32)> = Edges::from_faces(&alive_faces)
            .all_endpoints()
            .iter()
            .map(|&[a, b]| (norm(sub(p[a as usize], p[b as usize])), a, b))
            .collect();
        candidates.sort_by(|x, y| x.partial_cmp(y).unwrap());
        let mut touched = vec![false; nv];
        let mut any = false;
        for &(_, a, b) in &candidates {
            if n_faces <= target_faces {
                break;
            }
            let (ai, bi) = (a as usize, b as usize);
            if touched[ai] || touched[bi] || locked[ai] || locked[bi] {
                continue;
            }
            let shared: Vec<u32> = vf[ai].iter().copied().filter(|fi| f[*fi as usize].contains(&b)).collect();
            if shared.len() != 2 || !link_condition(&f, &vf, a, b, &shared) {
                continue;
            }
            let mid = [0, 1, 2].map(|k| 0.5 * (p[ai][k] + p[bi][k]));
            if flips(&p, &f, &vf, a, b, mid) {
                continue;
            }
            let mut renamed = Vec::new();
            let removed: Vec<RemovedFace> =
                shared.iter().map(|&fi| RemovedFace { face: fi, corners: f[fi as usize] }).collect();
            for &fi in &vf[bi] {
                if shared.contains(&fi) {
                    continue;
                }
                let k = f[fi as usize].iter().position(|&c| c == b).unwrap();
                f[fi as usize][k] = a;
                renamed.push(fi * 3 + k as u32);
            }
            for r in &removed {
                face_alive[r.face as usize] = false;
                for &c in &r.corners {
                    vf[c as usize].retain(|&x| x != r.face);
                }
            }
            let moved: Vec<u32> = std::mem::take(&mut vf[bi]);
            vf[ai].extend(moved);
            let c = Collapse {
                kept: a,
                removed: b,
                kept_before: p[ai],
                removed_position: p[bi],
                kept_after: mid,
                error: 0.0,
            };
            history.push(c, &removed, &renamed);
            p[ai] = mid;
            n_faces -= 2;
            any = true;
            touched[ai] = true;
            touched[bi] = true;
            for &fi in &vf[ai] {
                for c in f[fi as usize] {
                    touched[c as usize] = true;
                }
            }
        }
        if !any || n_faces <= target_faces {
            return history;
        }
    }
}

fn neighbours(f: &[[u32; 3]], vf: &[Vec<u32>], v: u32) -> Vec<u32> {
    let mut n: Vec<u32> = vf[v as usize].iter().flat_map(|&fi| f[fi as usize]).filter(|&c| c != v).collect();
    n.sort_unstable();
    n.dedup();
    n
}

/// The common neighbours of `a` and `b` are exactly the two opposite corners of the edge.
fn link_condition(f: &[[u32; 3]], vf: &[Vec<u32>], a: u32, b: u32, shared: &[u32]) -> bool {
    let na = neighbours(f, vf, a);
    let nb = neighbours(f, vf, b);
    let common = na.iter().filter(|x| nb.contains(x)).count();
    let opposite = shared.iter().flat_map(|&fi| f[fi as usize]).filter(|&c| c != a && c != b).count();
    // Valence 3 vertices on the edge's wings would become valence 2.
    common == opposite && na.len() > 3 && nb.len() > 3
}

fn flips(p: &[[f64; 3]], f: &[[u32; 3]], vf: &[Vec<u32>], a: u32, b: u32, mid: [f64; 3]) -> bool {
    for v in [a, b] {
        for &fi in &vf[v as usize] {
            let face = f[fi as usize];
            if face.contains(&a) && face.contains(&b) {
                continue;
            }
            let before = face.map(|c| p[c as usize]);
            let after = face.map(|c| if c == a || c == b { mid } else { p[c as usize] });
            let n0 = cross(sub(before[1], before[0]), sub(before[2], before[0]));
            let n1 = cross(sub(after[1], after[0]), sub(after[2], after[0]));
            if dot(n0, n1) <= 0.5 * norm(n0) * norm(n1) || norm(n1) <= 1e-3 * norm(n0) {
                return true;
            }
        }
    }
    false
}

/// Largest coordinate difference between two position buffers.
pub fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).flat_map(|(x, y)| (0..3).map(move |k| (x[k] - y[k]).abs())).fold(0.0, f64::max)
}

/// The bounding-box diagonal of `mesh`.
pub fn diagonal(mesh: &TriMesh) -> f64 {
    cubist_mesh::geometry::Aabb::of(mesh.positions()).map_or(0.0, |b| b.diagonal())
}
