//! Per-vertex controls from the regions (\[LJ19\] section 5, "non-uniform cubeness" and
//! "local orientation"): each vertex's `lambda_i` and frame `Q_i`, blended across region
//! borders so that no seam appears.
//!
//! A region's weight starts as its selection's indicator `m_i` (1 inside, 0 outside) and is
//! smoothed by `rings` passes of `m_i <- (m_i + sum_{j ~ i} m_j) / (1 + deg_i)` over the edge
//! graph, so it ramps from 0 to 1 over about `rings` rings on either side of the border and
//! stays exactly 0 or 1 further away (each pass reaches one ring further). With `w_i = blend
//! m_i`:
//!
//! - `lambda_i <- (1 - w_i) lambda_i + w_i lambda_region`;
//! - `q_i <- normalise((1 - w_i) q_i + w_i s q_region)`, the frames as unit quaternions with
//!   the sign `s = +-1` that puts both in one hemisphere: the weighted chordal quaternion mean
//!   of two rotations, smooth in `w_i` and exact at `w_i = 0` and `1`.
//!
//! Frames are blended as rotations, not modulo the target's symmetry group: two frames that
//! differ by a symmetry of the cube (a quarter turn) describe the same cube but blend through
//! a half-way frame that does not. Give the region the nearest equivalent frame.
//!
//! Everything is equivariant under a rotation `P` of the input: with `P Q` for every
//! frame and a selection that moves with the vertices (indices or labels), every blended frame
//! becomes `P Q_i`, which the rigid-motion property test relies on.
//!
//! Cost: `rings` passes over the edges per region with an orientation or a `lambda`, once in
//! [`crate::Stylizer::new`].

use cubist_mesh::{Edges, TriMesh};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

use crate::Params;
use crate::rotation::Mat3;
use crate::target::Frames;

/// The per-vertex `lambda_i` and frames.
#[derive(Debug, Clone)]
pub struct VertexControls {
    /// `lambda_i`, one per vertex.
    pub lambda: Vec<f64>,
    /// `Q_i`.
    pub frames: Frames,
}

/// The controls of `params` on `mesh` (input frame: boxes select by input positions).
/// `params` must be valid (`labels`, when a region uses them, has one entry per vertex).
pub fn vertex_controls(mesh: &TriMesh, params: &Params) -> VertexControls {
    let n = mesh.n_vertices();
    let mut lambda: Vec<f64> = match &params.lambda_map {
        Some(map) => map.clone(),
        None => vec![params.lambda; n],
    };
    let global = params.orientation.matrix();
    let mut quats: Option<Vec<UnitQuaternion<f64>>> = None;
    let mut edges: Option<Edges> = None;
    for region in &params.regions {
        if region.lambda.is_none() && region.orientation.is_none() {
            continue;
        }
        let label = |vi: usize| params.labels.as_ref().and_then(|l| l.get(vi).copied());
        let mut weight: Vec<f64> = mesh
            .positions()
            .iter()
            .enumerate()
            .map(|(vi, p)| if region.select.contains(vi, *p, label(vi)) { 1.0 } else { 0.0 })
            .collect();
        if region.rings > 0 {
            smooth(edges.get_or_insert_with(|| Edges::new(mesh)), region.rings, &mut weight);
        }
        for w in &mut weight {
            *w *= region.blend;
        }
        if let Some(l) = region.lambda {
            for (li, w) in lambda.iter_mut().zip(&weight) {
                *li = (1.0 - w) * *li + w * l;
            }
        }
        if let Some(q) = region.orientation {
            let qs = quats.get_or_insert_with(|| vec![quaternion(&global); n]);
            let target = quaternion(&q.matrix());
            for (qi, &w) in qs.iter_mut().zip(&weight) {
                if w > 0.0 {
                    *qi = blend(qi, &target, w);
                }
            }
        }
    }
    let frames = match quats {
        None => Frames::global(global),
        Some(qs) => Frames::new(qs.iter().map(matrix).collect(), (0..n as u32).collect()),
    };
    VertexControls { lambda, frames }
}

/// `rings` passes of neighbour averaging over the edge graph (see the module doc).
fn smooth(edges: &Edges, rings: usize, m: &mut [f64]) {
    let n = m.len();
    let mut degree = vec![1.0f64; n];
    for &[a, b] in edges.all_endpoints() {
        degree[a as usize] += 1.0;
        degree[b as usize] += 1.0;
    }
    let mut sum = vec![0.0; n];
    for _ in 0..rings {
        sum.copy_from_slice(m);
        for &[a, b] in edges.all_endpoints() {
            sum[a as usize] += m[b as usize];
            sum[b as usize] += m[a as usize];
        }
        for ((mi, s), d) in m.iter_mut().zip(&sum).zip(&degree) {
            *mi = s / d;
        }
    }
}

/// The weighted chordal mean of two unit quaternions, `w` the weight of `b`.
fn blend(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, w: f64) -> UnitQuaternion<f64> {
    let (qa, mut qb) = (a.into_inner(), b.into_inner());
    if qa.coords.dot(&qb.coords) < 0.0 {
        qb = -qb;
    }
    UnitQuaternion::new_normalize(qa * (1.0 - w) + qb * w)
}

fn quaternion(m: &Mat3) -> UnitQuaternion<f64> {
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_fn(|i, j| m[i][j]));
    UnitQuaternion::from_rotation_matrix(&r)
}

fn matrix(q: &UnitQuaternion<f64>) -> Mat3 {
    let r = q.to_rotation_matrix();
    std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Orientation, Region, Selection};
    use cubist_mesh::shapes;

    fn region(select: Selection, rings: usize, deg: f64) -> Region {
        Region {
            select,
            lambda: Some(1.0),
            orientation: Some(Orientation::from_euler_deg([0.0, 0.0, deg]).unwrap()),
            blend: 1.0,
            rings,
        }
    }

    #[test]
    fn weights_ramp_over_the_rings_and_stay_hard_far_away() {
        // A 40 x 1 strip of squares: vertex (x, y) = y * 41 + x; select x < 20.
        let mesh = shapes::grid(40, 1, 1.0);
        let select = Selection::Box { min: [-1.0, -1.0, -1.0], max: [19.5, 2.0, 1.0] };
        let params = Params { lambda: 0.0, regions: vec![region(select, 4, 40.0)], ..Params::default() };
        let c = vertex_controls(&mesh, &params);
        let l = |x: usize| c.lambda[x];
        assert_eq!(l(0), 1.0);
        assert_eq!(l(40), 0.0);
        assert!(l(10) == 1.0 && l(30) == 0.0, "beyond the rings nothing changes");
        for x in 12..28 {
            assert!(l(x + 1) <= l(x), "monotone ramp at {x}: {} {}", l(x), l(x + 1));
        }
        let jump = (0..40).map(|x| l(x) - l(x + 1)).fold(0.0, f64::max);
        assert!(jump < 0.35, "largest step {jump}: the border is spread out");
        // The frame's angle follows the same ramp, between 0 and 40 degrees.
        let angle = |vi: usize| {
            let q = c.frames.to_input(vi, [1.0, 0.0, 0.0]);
            q[1].atan2(q[0]).to_degrees()
        };
        assert!((angle(0) - 40.0).abs() < 1e-9 && angle(40).abs() < 1e-9);
        for x in 0..40 {
            assert!(angle(x + 1) <= angle(x) + 1e-12);
        }
    }

    #[test]
    fn hard_regions_and_no_regions() {
        let mesh = shapes::icosphere(1);
        let plain = vertex_controls(&mesh, &Params::default());
        assert!(plain.lambda.iter().all(|&l| l == 0.2));
        let params =
            Params { regions: vec![region(Selection::Vertices(vec![[0, 5]]), 0, 90.0)], ..Params::default() };
        let c = vertex_controls(&mesh, &params);
        for vi in 0..mesh.n_vertices() {
            let x = c.frames.to_input(vi, [1.0, 0.0, 0.0]);
            let expected = if vi < 5 { [0.0, 1.0, 0.0] } else { [1.0, 0.0, 0.0] };
            assert!((0..3).all(|k| (x[k] - expected[k]).abs() < 1e-12), "{vi}: {x:?}");
            assert_eq!(c.lambda[vi], if vi < 5 { 1.0 } else { 0.2 });
        }
    }
}
