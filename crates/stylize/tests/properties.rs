//! Behaviour of cubic stylization on procedural meshes: energy descent, fixed points, rigid
//! motions and the artistic controls.

#![allow(clippy::unwrap_used)]

mod common;

use std::ops::ControlFlow;

use common::{ROUNDOFF, energies, max_dist, scaled};

use cubist_mesh::{TriMesh, geometry, shapes};
use cubist_stylize::{
    Acceleration, Error, GlobalSystem, Handle, Orientation, Params, Region, Selection, Stylizer, stylize,
};

/// With the consistent global system every step minimises the energy, so it never rises; the
/// reference's system minimises a different quadratic and only converges to about the same
/// energy (tests/reference.rs).
#[test]
fn energy_never_rises() {
    let meshes = [
        shapes::icosphere(3),
        shapes::torus(24, 12, 1.0, 0.4),
        scaled(&shapes::icosphere(2), [1.0, 0.6, 0.8]),
    ];
    for (mi, mesh) in meshes.iter().enumerate() {
        for lambda in [0.2, 1.0] {
            let params = Params { lambda, global_system: GlobalSystem::Consistent, ..Params::default() };
            let (e, out) = energies(mesh, &params);
            assert!(out.report.converged, "mesh {mi} lambda {lambda}");
            for w in e.windows(2) {
                assert!(
                    w[1] <= w[0] + ROUNDOFF * w[0].abs(),
                    "mesh {mi} lambda {lambda}: {} -> {}",
                    w[0],
                    w[1]
                );
            }
            assert!(e.last().unwrap() < e.first().unwrap());
        }
    }
}

#[test]
fn the_result_does_not_depend_on_the_thread_count() {
    // Large enough for the local step's chunks and the solve's two halves to run in parallel.
    let mesh = scaled(&shapes::torus(96, 48, 1.0, 0.4), [1.0, 0.7, 0.9]);
    let accelerated = Params { acceleration: Acceleration::Anderson { m: 5 }, ..Params::default() };
    for params in [Params::default(), accelerated] {
        let on = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| stylize(&mesh, &params).unwrap())
        };
        let (one, three) = (on(1), on(3));
        assert!(one.positions == three.positions, "positions differ");
        assert_eq!(one.report.iterations, three.report.iterations);
        assert_eq!(one.report.energy.to_bits(), three.report.energy.to_bits());
    }
}

#[test]
fn zero_lambda_leaves_the_mesh_in_place() {
    let mesh = scaled(&shapes::torus(20, 10, 2.0, 0.5), [3.0, 3.0, 3.0]);
    let out = stylize(&mesh, &Params { lambda: 0.0, ..Params::default() }).unwrap();
    assert!(out.report.converged);
    assert!(
        max_dist(&out.positions, mesh.positions()) < 1e-9,
        "{}",
        max_dist(&out.positions, mesh.positions())
    );
    assert!(out.report.energy.abs() < 1e-12);
}

#[test]
fn an_axis_aligned_cube_stays_a_cube() {
    let mesh = shapes::cube(4);
    let out = stylize(&mesh, &Params::default()).unwrap();
    assert!(out.report.converged);
    // Side 2: the corners and edges may settle by well under a percent of the side.
    let d = max_dist(&out.positions, mesh.positions());
    assert!(d < 1e-2, "cube moved by {d}");
    // Every face of the result still has an axis-aligned normal.
    let res = mesh.with_positions(out.positions).unwrap();
    for n in geometry::face_normals(&res) {
        let m = n.iter().map(|x| x.abs()).fold(0.0, f64::max);
        assert!(m > 0.999, "{n:?}");
    }
}

fn rotz(deg: f64) -> [[f64; 3]; 3] {
    Orientation::from_euler_deg([0.0, 0.0, deg]).unwrap().matrix()
}

fn apply(r: &[[f64; 3]; 3], t: [f64; 3], p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i])
}

#[test]
fn a_rigid_motion_moves_the_output_the_same_way() {
    // The reference normalisation divides by the largest bounding-box side, which a general
    // rotation changes; a shape elongated along z keeps it under rotations about z, so the
    // stylization must commute with them (and with any translation) exactly.
    let mesh = scaled(&shapes::icosphere(3), [0.5, 0.4, 1.0]);
    // Round-off differences between the two frames can flip a residual-balancing decision, and
    // then the two runs agree only to their stopping tolerance: tighten it.
    let base = Params {
        orientation: Orientation::from_euler_deg([0.0, 0.0, 10.0]).unwrap(),
        reldv_tolerance: 1e-6,
        ..Params::default()
    };
    let out = stylize(&mesh, &base).unwrap();
    let r = rotz(33.0);
    let t = [3.0, -1.0, 0.5];
    let moved = mesh.with_positions(mesh.positions().iter().map(|&p| apply(&r, t, p)).collect()).unwrap();
    let q = Orientation::from_matrix(r).unwrap();
    let params = Params { orientation: base.orientation.rotated_by(&q), ..base.clone() };
    let out2 = stylize(&moved, &params).unwrap();
    let expected: Vec<[f64; 3]> = out.positions.iter().map(|&p| apply(&r, t, p)).collect();
    let d = max_dist(&out2.positions, &expected);
    // 2.5e-4 of the shape's size 2: the two runs take different round-off paths to the same
    // minimiser and stop within their tolerance of it.
    assert!(d < 5e-4, "rigid motion changed the result by {d}");
}

#[test]
fn pinned_handles_stay_exactly_at_rest() {
    let mesh = shapes::icosphere(3);
    let target = [0.0, 0.0, 1.0];
    let params = Params {
        lambda: 0.5,
        handles: vec![Handle::Vertex(7), Handle::Nearest { nearest: target }],
        ..Params::default()
    };
    let s = Stylizer::new(&mesh, &params).unwrap();
    let nearest = mesh
        .positions()
        .iter()
        .enumerate()
        .min_by(|a, b| {
            let d = |p: &[f64; 3]| (0..3).map(|k| (p[k] - target[k]).powi(2)).sum::<f64>();
            d(a.1).total_cmp(&d(b.1))
        })
        .unwrap()
        .0;
    assert!(s.pinned().contains(&7) && s.pinned().contains(&(nearest as u32)));
    assert_eq!(s.pinned().len(), 2, "the handles pin the only component");
    let out = s.run(None, &mut |_| ControlFlow::Continue(())).unwrap();
    assert_eq!(out.positions[7], mesh.positions()[7]);
    assert_eq!(out.positions[nearest], mesh.positions()[nearest]);
    // The accelerated solver too: its rotation momentum only turns components without a
    // handle, and the energy still never rises.
    let accelerated = Params { acceleration: Acceleration::Anderson { m: 5 }, ..params.clone() };
    let (e, out) = energies(&mesh, &accelerated);
    for w in e.windows(2) {
        assert!(w[1] <= w[0] + ROUNDOFF * w[0].abs(), "{} -> {}", w[0], w[1]);
    }
    assert_eq!(out.positions[7], mesh.positions()[7]);
    assert_eq!(out.positions[nearest], mesh.positions()[nearest]);
    assert!(max_dist(&out.positions, mesh.positions()) > 1e-2, "the rest did deform");
    assert!(matches!(
        Stylizer::new(&mesh, &Params { handles: vec![Handle::Vertex(1 << 20)], ..Params::default() }),
        Err(Error::HandleOutOfRange { .. })
    ));
}

/// Area-weighted mean of `|Q^T n|_1` over the faces of `positions`: `1` for a mesh whose faces
/// all face `Q`'s axes, up to `sqrt(3)`.
fn cubeness_in(mesh: &TriMesh, positions: Vec<[f64; 3]>, q: &[[f64; 3]; 3]) -> f64 {
    let m = mesh.with_positions(positions).unwrap();
    let (mut s, mut a) = (0.0, 0.0);
    for (n, area) in geometry::face_normals(&m).iter().zip(geometry::face_areas(&m)) {
        let l1: f64 = (0..3).map(|k| (q[0][k] * n[0] + q[1][k] * n[1] + q[2][k] * n[2]).abs()).sum();
        s += l1 * area;
        a += area;
    }
    s / a
}

#[test]
fn orientation_rotates_the_dominant_normals() {
    let mesh = shapes::icosphere(3);
    let q45 = rotz(45.0);
    let id = rotz(0.0);
    let plain = stylize(&mesh, &Params { lambda: 0.5, ..Params::default() }).unwrap();
    let turned = stylize(
        &mesh,
        &Params { lambda: 0.5, orientation: Orientation::from_matrix(q45).unwrap(), ..Params::default() },
    )
    .unwrap();
    let (pp, pq) =
        (cubeness_in(&mesh, plain.positions.clone(), &id), cubeness_in(&mesh, plain.positions, &q45));
    let (tp, tq) =
        (cubeness_in(&mesh, turned.positions.clone(), &id), cubeness_in(&mesh, turned.positions, &q45));
    assert!(pp < pq && tq < tp, "plain {pp} {pq}, turned {tp} {tq}");
    assert!((pp - tq).abs() < 0.02, "the same cubeness in its own frame: {pp} vs {tq}");
}

#[test]
fn axis_weights_and_regions_control_the_cubeness() {
    let mesh = shapes::icosphere(3);
    let none = stylize(&mesh, &Params { axis_weights: [0.0; 3], ..Params::default() }).unwrap();
    assert!(max_dist(&none.positions, mesh.positions()) < 1e-9, "zero weights are lambda = 0");
    // lambda 0 painted on the upper half through a region: the upper half moves less.
    let region = Region {
        select: Selection::Box { min: [-2.0, -2.0, 0.2], max: [2.0, 2.0, 2.0] },
        lambda: Some(0.0),
        orientation: None,
        blend: 1.0,
        rings: 0,
    };
    let full = stylize(&mesh, &Params { lambda: 0.5, ..Params::default() }).unwrap();
    let half = stylize(&mesh, &Params { lambda: 0.5, regions: vec![region], ..Params::default() }).unwrap();
    let moved = |pos: &[[f64; 3]]| -> f64 {
        let upper: Vec<usize> = (0..mesh.n_vertices()).filter(|&i| mesh.positions()[i][2] > 0.5).collect();
        upper.iter().map(|&i| max_dist(&pos[i..i + 1], &mesh.positions()[i..i + 1])).sum::<f64>()
            / upper.len() as f64
    };
    assert!(
        moved(&half.positions) < 0.5 * moved(&full.positions),
        "{} vs {}",
        moved(&half.positions),
        moved(&full.positions)
    );
    let painted =
        stylize(&mesh, &Params { lambda_map: Some(vec![0.0; mesh.n_vertices()]), ..Params::default() })
            .unwrap();
    assert!(max_dist(&painted.positions, mesh.positions()) < 1e-9);
}

#[test]
fn refuses_unreferenced_vertices_and_degenerate_faces() {
    let mesh = shapes::octahedron();
    let (mut p, f) = mesh.clone().into_parts();
    p.push([5.0, 5.0, 5.0]);
    let m = TriMesh::new(p.clone(), f.clone()).unwrap();
    assert!(matches!(
        stylize(&m, &Params::default()),
        Err(Error::UnreferencedVertex { vertex: 6, count: 1 })
    ));
    let mut f2 = f.clone();
    f2.push([0, 0, 1]);
    let m = TriMesh::new(mesh.positions().to_vec(), f2).unwrap();
    assert!(matches!(stylize(&m, &Params::default()), Err(Error::DegenerateFace { face: 8, .. })));
    let empty = TriMesh::new(vec![[0.0; 3]], vec![]).unwrap();
    assert!(matches!(stylize(&empty, &Params::default()), Err(Error::EmptyMesh)));
}

#[test]
fn pins_one_vertex_per_component() {
    let a = shapes::icosphere(2);
    let (pa, fa) = a.clone().into_parts();
    let off = pa.len() as u32;
    let mut p = pa.clone();
    p.extend(pa.iter().map(|q| [q[0] + 3.0, q[1], q[2]]));
    let mut f = fa.clone();
    f.extend(fa.iter().map(|t| t.map(|v| v + off)));
    let two = TriMesh::new(p, f).unwrap();
    let s = Stylizer::new(&two, &Params::default()).unwrap();
    assert_eq!(s.pinned(), &[fa[0][0], fa[0][0] + off]);
    let out = s.run(None, &mut |_| ControlFlow::Continue(())).unwrap();
    assert!(out.report.converged);
    assert!(out.positions.iter().flatten().all(|x| x.is_finite()));
    // Accelerated, each component turns about its own pin: both pins stay at rest, the energy
    // never rises, and the run ends within 0.5% of the plain energy.
    let accelerated = Params { acceleration: Acceleration::Anderson { m: 5 }, ..Params::default() };
    let (e, acc) = energies(&two, &accelerated);
    for w in e.windows(2) {
        assert!(w[1] <= w[0] + ROUNDOFF * w[0].abs(), "{} -> {}", w[0], w[1]);
    }
    for pin in [fa[0][0], fa[0][0] + off] {
        assert_eq!(acc.positions[pin as usize], two.positions()[pin as usize]);
    }
    assert!(acc.report.converged);
    assert!((acc.report.energy - out.report.energy).abs() <= 5e-3 * out.report.energy.abs());
}

#[test]
fn observer_can_stop_and_warm_start_resumes() {
    let mesh = shapes::icosphere(3);
    let s = Stylizer::new(&mesh, &Params::default()).unwrap();
    let part = s
        .run(None, &mut |info| {
            if info.iteration >= 5 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
        })
        .unwrap();
    assert_eq!(part.report.iterations, 5);
    assert!(part.report.stopped && !part.report.converged);
    let full = s.run(None, &mut |_| ControlFlow::Continue(())).unwrap();
    let warm = s.run(Some(&full.positions), &mut |_| ControlFlow::Continue(())).unwrap();
    assert!(
        warm.report.iterations < full.report.iterations / 2,
        "{} vs {}",
        warm.report.iterations,
        full.report.iterations
    );
    assert!((warm.report.energy - full.report.energy).abs() < 1e-2 * full.report.energy);
    assert!(matches!(
        s.run(Some(&full.positions[1..]), &mut |_| ControlFlow::Continue(())),
        Err(Error::LengthMismatch { .. })
    ));
}

#[test]
fn report_serialises_with_the_keys_the_cli_needs() {
    let out = stylize(&shapes::icosphere(2), &Params::default()).unwrap();
    let v: serde_json::Value = serde_json::to_value(&out.report).unwrap();
    for key in ["iterations", "energy", "energy_arap", "energy_cubeness", "reldv", "seconds"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
}

#[test]
fn anderson_reaches_the_same_energy() {
    let mesh = shapes::icosphere(3);
    let (e_plain, plain) = energies(&mesh, &Params::default());
    let (e_acc, acc) =
        energies(&mesh, &Params { acceleration: Acceleration::Anderson { m: 5 }, ..Params::default() });
    for w in e_acc.windows(2) {
        assert!(w[1] <= w[0] + ROUNDOFF * w[0].abs(), "{} -> {}", w[0], w[1]);
    }
    assert!(acc.report.converged);
    assert!(3 * e_acc.len() <= e_plain.len(), "{} vs {} iterations", e_acc.len(), e_plain.len());
    let rel = (acc.report.energy - plain.report.energy).abs() / plain.report.energy;
    assert!(rel < 5e-3, "energy {} vs {}", acc.report.energy, plain.report.energy);
    eprintln!(
        "anderson: {} iterations vs {} ({} accepted)",
        e_acc.len(),
        e_plain.len(),
        acc.report.accelerated_steps
    );
}

/// The area-weighted mean of `|n_k|` over the faces, per axis `k`, and the share of the area
/// whose normal lies within 5 degrees of `+-k`.
fn normal_stats(mesh: &TriMesh) -> ([f64; 3], [f64; 3]) {
    let (normals, areas) = (geometry::face_normals(mesh), geometry::face_areas(mesh));
    let total: f64 = areas.iter().sum();
    let cos5 = 5f64.to_radians().cos();
    let mean =
        [0, 1, 2].map(|k| normals.iter().zip(&areas).map(|(n, a)| n[k].abs() * a).sum::<f64>() / total);
    let near = [0, 1, 2].map(|k| {
        normals.iter().zip(&areas).filter(|(n, _)| n[k].abs() > cos5).map(|(_, a)| a).sum::<f64>() / total
    });
    (mean, near)
}

/// `axis_weights` does what its documentation says: a weight on x alone pushes normals off
/// x (nothing is left facing +-x, and the normals' x parts shrink below even the cube's),
/// while the cube's weights snap normals onto all three axes.
#[test]
fn an_axis_weight_pushes_normals_off_its_axis() {
    let mesh = scaled(&shapes::icosphere(3), [1.0, 0.8, 0.9]);
    let stats = |axis_weights: [f64; 3]| {
        let out = stylize(&mesh, &Params { lambda: 0.4, axis_weights, ..Params::default() }).unwrap();
        normal_stats(&mesh.with_positions(out.positions).unwrap())
    };
    let (round, _) = normal_stats(&mesh);
    let (cube_mean, cube_near) = stats([1.0; 3]);
    let (x_mean, x_near) = stats([1.0, 0.0, 0.0]);
    assert!(cube_near.iter().all(|&s| s > 0.05), "the cube faces every axis: {cube_near:?}");
    assert!(x_near[0] < 0.25 * cube_near[0], "+-x: {} against the cube's {}", x_near[0], cube_near[0]);
    assert!(x_mean[0] < cube_mean[0] && x_mean[0] < round[0], "{x_mean:?} {cube_mean:?} {round:?}");
}
