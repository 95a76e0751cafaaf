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

use cubist_mesh::math::{add, sub};

use crate::rotation::{self, Mat3};

/// Marks a vertex whose component is not turned.
pub const FIXED: u32 = u32::MAX;

/// Turns each part of `out` about its pivot by the rotation that best maps the part's `from`
/// positions onto its `to` positions (least squares about the pivot, where both agree).
/// `part[i]` is vertex `i`'s part or [`FIXED`]; `pivots` yields each part's pinned vertex.
/// Returns whether any part turned. Sums run in vertex order: deterministic.
pub fn turn_like_last_step(
    part: &[u32],
    pivots: impl Iterator<Item = u32>,
    from: &[[f64; 3]],
    to: &[[f64; 3]],
    out: &mut [[f64; 3]],
) -> bool {
    let centre: Vec<[f64; 3]> = pivots.map(|p| to[p as usize]).collect();
    if centre.is_empty() {
        return false;
    }
    let mut cross: Vec<Mat3> = vec![[[0.0; 3]; 3]; centre.len()];
    for ((&g, &a), &b) in part.iter().zip(from).zip(to) {
        if g == FIXED {
            continue;
        }
        let c = centre[g as usize];
        let (a, b) = (sub(a, c), sub(b, c));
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
    for (&g, x) in part.iter().zip(out.iter_mut()) {
        if g == FIXED {
            continue;
        }
        let c = centre[g as usize];
        *x = add(rotation::mul_vec(&turns[g as usize], sub(*x, c)), c);
    }
    true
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
        let q = rot_z(0.1);
        let c = mesh.positions()[pivot as usize];
        let turn = |p: [f64; 3], r: &Mat3| add(rotation::mul_vec(r, sub(p, c)), c);
        let from = mesh.positions().to_vec();
        let to: Vec<[f64; 3]> =
            from.iter().enumerate().map(|(i, &p)| if i < moving { turn(p, &q) } else { p }).collect();
        let mut out = to.clone();
        assert!(turn_like_last_step(&part, [pivot].into_iter(), &from, &to, &mut out));
        let q2 = rot_z(0.2);
        for (i, (o, p)) in out.iter().zip(&from).enumerate() {
            let expect = if i < moving { turn(*p, &q2) } else { *p };
            for k in 0..3 {
                assert!((o[k] - expect[k]).abs() < 1e-12, "vertex {i}: {o:?} vs {expect:?}");
            }
        }
    }
}
