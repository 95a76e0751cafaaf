//! Rotation momentum for the accelerated solver: after Anderson's step, each connected
//! component is turned once more by the rigid rotation its last plain step made.
//!
//! Why: one slow mode of the local-global iteration is a rigid rotation of a whole component
//! towards the axes. The cubeness term drives it, the ARAP energy does not resist it (it is
//! invariant under a rotation of the positions and rotations together), and each iteration
//! turns the shape only by a fraction of a degree. On kleinBottle.obj, 90% of the
//! displacement between iterations 50 and 300 of the plain run is one rigid rotation (14
//! degrees over iterations 150-300). Anderson extrapolates positions linearly, which cannot
//! follow a rotation (it shrinks the shape), so its steps there were rejected and it saved
//! only half the iterations. Extrapolating the rotation on SO(3) instead takes kleinBottle
//! from 432 iterations to 54 at the same energy.
//!
//! Only the components without a handle are turned, each about the vertex pinned to fix its
//! translation, so that the iterate still satisfies the pins. The driver's energy safeguard
//! rejects the step like any other accelerated iterate.

use crate::rotation::{self, Mat3};

/// Marks a vertex whose component is not turned.
pub const FIXED: u32 = u32::MAX;

/// The components that can turn, each about its one pinned vertex.
#[derive(Debug, Clone)]
pub struct RigidParts {
    /// Part of each vertex, or [`FIXED`].
    part: Vec<u32>,
    /// The pinned vertex of each part.
    pivot: Vec<u32>,
}

impl RigidParts {
    /// The parts: `part[i]` is vertex `i`'s part or [`FIXED`], `pivot[g]` part `g`'s pinned
    /// vertex.
    pub fn new(part: Vec<u32>, pivot: Vec<u32>) -> Self {
        Self { part, pivot }
    }

    /// Turns each part of `out` about its pivot by the rotation that best maps the part's
    /// `from` positions onto its `to` positions (least squares about the pivot, where both
    /// agree). Returns whether any part turned. Sums run in vertex order: deterministic.
    pub fn extrapolate(&self, from: &[[f64; 3]], to: &[[f64; 3]], out: &mut [[f64; 3]]) -> bool {
        if self.pivot.is_empty() {
            return false;
        }
        let centre: Vec<[f64; 3]> = self.pivot.iter().map(|&p| to[p as usize]).collect();
        let mut cross: Vec<Mat3> = vec![[[0.0; 3]; 3]; self.pivot.len()];
        for ((&g, a), b) in self.part.iter().zip(from).zip(to) {
            if g == FIXED {
                continue;
            }
            let c = centre[g as usize];
            let (a, b) = ([a[0] - c[0], a[1] - c[1], a[2] - c[2]], [b[0] - c[0], b[1] - c[1], b[2] - c[2]]);
            // tr(Q S) with S = sum a b^T is sum b . (Q a).
            let s = &mut cross[g as usize];
            for (k, row) in s.iter_mut().enumerate() {
                for (l, x) in row.iter_mut().enumerate() {
                    *x += a[k] * b[l];
                }
            }
        }
        let turns: Vec<Mat3> = cross.iter().map(rotation::fit_rotation).collect();
        if turns.iter().all(|q| *q == rotation::IDENTITY) {
            return false;
        }
        for (&g, x) in self.part.iter().zip(out.iter_mut()) {
            if g == FIXED {
                continue;
            }
            let c = centre[g as usize];
            let d = rotation::mul_vec(&turns[g as usize], [x[0] - c[0], x[1] - c[1], x[2] - c[2]]);
            *x = [d[0] + c[0], d[1] + c[1], d[2] + c[2]];
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot_z(angle: f64) -> Mat3 {
        let (s, c) = angle.sin_cos();
        [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    }

    /// A part that turned rigidly by `Q` about its pivot turns by `Q` again; a vertex marked
    /// [`FIXED`] stays where it is.
    #[test]
    fn repeats_the_last_rigid_rotation_about_the_pivot() {
        let mesh = cubist_mesh::shapes::icosphere(1);
        let n = mesh.n_vertices();
        let moving = n - 5;
        let pivot = 3u32;
        let part: Vec<u32> = (0..n).map(|i| if i < moving { 0 } else { FIXED }).collect();
        let parts = RigidParts::new(part, vec![pivot]);
        let q = rot_z(0.1);
        let c = mesh.positions()[pivot as usize];
        let turn = |p: [f64; 3], r: &Mat3| {
            let d = rotation::mul_vec(r, [p[0] - c[0], p[1] - c[1], p[2] - c[2]]);
            [d[0] + c[0], d[1] + c[1], d[2] + c[2]]
        };
        let from = mesh.positions().to_vec();
        let to: Vec<[f64; 3]> =
            from.iter().enumerate().map(|(i, &p)| if i < moving { turn(p, &q) } else { p }).collect();
        let mut out = to.clone();
        assert!(parts.extrapolate(&from, &to, &mut out));
        let q2 = rot_z(0.2);
        for (i, (o, p)) in out.iter().zip(&from).enumerate() {
            let expect = if i < moving { turn(*p, &q2) } else { *p };
            for k in 0..3 {
                assert!((o[k] - expect[k]).abs() < 1e-12, "vertex {i}: {o:?} vs {expect:?}");
            }
        }
    }
}
