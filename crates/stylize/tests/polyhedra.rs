//! Polyhedral targets and per-region frames: the cube as a special case, fixed points,
//! energy descent and rigid motions with region frames.

#![allow(clippy::unwrap_used)]

mod common;

use common::{ROUNDOFF, energies, max_dist, scaled};

use cubist_mesh::{CleanParams, TriMesh, Weld, clean, geometry, shapes};
use cubist_stylize::{Orientation, Params, Polyhedron, Region, Selection, stylize};

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    if d.abs() < 1e-9 {
        return None;
    }
    Some(std::array::from_fn(|c| {
        let mut mc = m;
        for row in 0..3 {
            mc[row][c] = r[row];
        }
        det(mc) / d
    }))
}

/// The polyhedron `{x : |b_j . x| <= 1}` as a closed triangle mesh: each face a fan around its
/// centre, each fan triangle split into `m x m`, welded.
fn polyhedron_mesh(p: &Polyhedron, m: usize) -> TriMesh {
    let b = p.normals().unwrap();
    let planes: Vec<[f64; 3]> = b.iter().flat_map(|&n| [n, n.map(|x| -x)]).collect();
    let mut corners: Vec<[f64; 3]> = Vec::new();
    for i in 0..planes.len() {
        for j in i + 1..planes.len() {
            for k in j + 1..planes.len() {
                let Some(x) = solve3([planes[i], planes[j], planes[k]], [1.0; 3]) else { continue };
                if planes.iter().all(|&n| dot(n, x) <= 1.0 + 1e-9)
                    && !corners.iter().any(|c| max_dist(&[*c], &[x]) < 1e-9)
                {
                    corners.push(x);
                }
            }
        }
    }
    let (mut pos, mut faces) = (Vec::new(), Vec::new());
    for n in &planes {
        let on: Vec<[f64; 3]> =
            corners.iter().copied().filter(|&c| (dot(*n, c) - 1.0).abs() < 1e-9).collect();
        let centre = [0, 1, 2].map(|a| on.iter().map(|c| c[a]).sum::<f64>() / on.len() as f64);
        // An in-plane basis (u, v) with (u, v, n) right-handed, to order the corners.
        let helper = if n[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        };
        let u = cross(helper, *n);
        let v = cross(*n, u);
        let mut ring = on.clone();
        let ang = |c: &[f64; 3]| {
            let d = [c[0] - centre[0], c[1] - centre[1], c[2] - centre[2]];
            dot(d, v).atan2(dot(d, u))
        };
        ring.sort_by(|a, c| ang(a).total_cmp(&ang(c)));
        for e in 0..ring.len() {
            let (a, c) = (ring[e], ring[(e + 1) % ring.len()]);
            // Barycentric grid on (centre, a, c).
            let base = pos.len() as u32;
            let mut idx = std::collections::BTreeMap::new();
            for i in 0..=m {
                for j in 0..=m - i {
                    let (s, t) = (i as f64 / m as f64, j as f64 / m as f64);
                    pos.push([0, 1, 2].map(|k| centre[k] + s * (a[k] - centre[k]) + t * (c[k] - centre[k])));
                    idx.insert((i, j), base + idx.len() as u32);
                }
            }
            for i in 0..m {
                for j in 0..m - i {
                    faces.push([idx[&(i, j)], idx[&(i + 1, j)], idx[&(i, j + 1)]]);
                    if j + 1 < m - i {
                        faces.push([idx[&(i + 1, j)], idx[&(i + 1, j + 1)], idx[&(i, j + 1)]]);
                    }
                }
            }
        }
    }
    let raw = TriMesh::new(pos, faces).unwrap();
    clean(&raw, &CleanParams { weld: Weld::Relative(1e-9) }).mesh
}

/// Twelve fixed, non-tight unit-ish normals (a seeded scatter).
fn twelve_normals() -> Vec<[f64; 3]> {
    let mut seed = 0x9e37_79b9_u64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    (0..12).map(|_| [next(), next(), next()]).collect()
}

#[test]
fn the_built_in_meshes_are_closed_and_flat_faced() {
    for p in Polyhedron::BUILT_IN {
        let mesh = polyhedron_mesh(&p, 2);
        let b = p.normals().unwrap();
        assert_eq!(
            mesh.n_vertices() as i64 - cubist_mesh::Edges::new(&mesh).len() as i64 + mesh.n_faces() as i64,
            2,
            "{p:?}: Euler"
        );
        for n in geometry::face_normals(&mesh) {
            assert!(
                b.iter().any(|bj| (dot(*bj, n).abs() - 1.0).abs() < 1e-9),
                "{p:?}: a face off its planes"
            );
        }
    }
}

#[test]
fn identity_normals_give_the_cube_result_to_round_off() {
    let mesh = scaled(&shapes::icosphere(3), [1.0, 0.7, 0.85]);
    let cube = stylize(&mesh, &Params::default()).unwrap();
    let eye = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let general =
        stylize(&mesh, &Params { target: Polyhedron::Normals(eye.to_vec()), ..Params::default() }).unwrap();
    assert_eq!(general.report.iterations, cube.report.iterations);
    let d = max_dist(&general.positions, &cube.positions);
    assert!(d <= 1e-12, "B = I moved the result by {d}");
    assert!((general.report.energy - cube.report.energy).abs() <= 1e-12 * cube.report.energy);
}

#[test]
fn a_regular_polyhedron_is_a_fixed_point_of_its_own_stylization() {
    for p in Polyhedron::BUILT_IN {
        let mesh = polyhedron_mesh(&p, 3);
        let out = stylize(&mesh, &Params { target: p.clone(), ..Params::default() }).unwrap();
        assert!(out.report.converged, "{p:?}");
        // As for the cube in properties.rs, the corners may settle by a fraction of a percent
        // of the size (their area-weighted normals sit between faces); faces stay put.
        let diameter = 2.0 * mesh.positions().iter().map(|q| dot(*q, *q).sqrt()).fold(0.0, f64::max);
        let d = max_dist(&out.positions, mesh.positions());
        eprintln!(
            "{p:?}: moved {:.2e} of the diameter in {} iterations",
            d / diameter,
            out.report.iterations
        );
        assert!(d < 5e-3 * diameter, "{p:?} moved by {d} (diameter {diameter})");
    }
}

#[test]
fn energy_never_rises_for_any_target() {
    let meshes = [shapes::icosphere(3), scaled(&shapes::icosphere(2), [1.0, 0.6, 0.8])];
    let mut targets = Polyhedron::BUILT_IN.to_vec();
    targets.push(Polyhedron::Normals(twelve_normals()));
    for (mi, mesh) in meshes.iter().enumerate() {
        for t in &targets {
            // The consistent system: each step minimises the energy (see properties.rs).
            let params = Params {
                lambda: 0.5,
                target: t.clone(),
                global_system: cubist_stylize::GlobalSystem::Consistent,
                ..Params::default()
            };
            let (e, out) = energies(mesh, &params);
            for w in e.windows(2) {
                assert!(w[1] <= w[0] + ROUNDOFF * w[0].abs(), "mesh {mi} {t:?}: {} -> {}", w[0], w[1]);
            }
            assert!(e.last().unwrap() < e.first().unwrap(), "mesh {mi} {t:?}");
            assert!(out.positions.iter().flatten().all(|x| x.is_finite()));
        }
    }
}

/// Area-weighted mean of `|B n|_1` over the faces.
fn mean_penalty(mesh: &TriMesh, positions: Vec<[f64; 3]>, b: &[[f64; 3]]) -> f64 {
    let m = mesh.with_positions(positions).unwrap();
    let (mut s, mut a) = (0.0, 0.0);
    for (n, area) in geometry::face_normals(&m).iter().zip(geometry::face_areas(&m)) {
        s += area * b.iter().map(|bj| dot(*bj, *n).abs()).sum::<f64>();
        a += area;
    }
    s / a
}

#[test]
fn each_target_lowers_its_own_penalty() {
    let mesh = shapes::icosphere(3);
    let cube = stylize(&mesh, &Params { lambda: 0.5, ..Params::default() }).unwrap().positions;
    for p in &Polyhedron::BUILT_IN[1..] {
        let out = stylize(&mesh, &Params { lambda: 0.5, target: p.clone(), ..Params::default() }).unwrap();
        let b = p.normals().unwrap();
        let (before, after) = (
            mean_penalty(&mesh, mesh.positions().to_vec(), &b),
            mean_penalty(&mesh, out.positions.clone(), &b),
        );
        assert!(after < before, "{p:?}: {before} -> {after}");
        assert!(max_dist(&out.positions, &cube) > 1e-2, "{p:?}: the target made no difference");
    }
}

fn rotz(deg: f64) -> Orientation {
    Orientation::from_euler_deg([0.0, 0.0, deg]).unwrap()
}

fn apply(r: &[[f64; 3]; 3], t: [f64; 3], p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + t[i])
}

#[test]
fn per_region_frames_rotate_with_the_input() {
    // Elongated along z, so the reference normalisation commutes with rotations about z (see
    // properties.rs); regions select by index, so they move with the vertices. Tight ADMM and
    // outer tolerances so that the two runs stop at the same point, not merely near it.
    let mesh = scaled(&shapes::icosphere(2), [0.5, 0.4, 1.0]);
    let n = mesh.n_vertices();
    for target in [Polyhedron::Cube, Polyhedron::Icosahedron] {
        let regions = vec![
            Region {
                select: Selection::Vertices(vec![[0, n / 3]]),
                lambda: Some(0.4),
                orientation: Some(Orientation::from_euler_deg([20.0, 0.0, 35.0]).unwrap()),
                blend: 1.0,
                rings: 2,
            },
            Region {
                select: Selection::Vertices(vec![[n / 2, n]]),
                lambda: None,
                orientation: Some(rotz(-25.0)),
                blend: 0.8,
                rings: 1,
            },
        ];
        let base = Params {
            orientation: rotz(10.0),
            regions,
            target: target.clone(),
            reldv_tolerance: 1e-8,
            abstol: 1e-9,
            reltol: 1e-7,
            max_admm_iterations: 1000,
            ..Params::default()
        };
        let out = stylize(&mesh, &base).unwrap();
        let p = rotz(33.0);
        let r = p.matrix();
        let t = [3.0, -1.0, 0.5];
        let moved = mesh.with_positions(mesh.positions().iter().map(|&x| apply(&r, t, x)).collect()).unwrap();
        let mut turned = base.clone();
        turned.orientation = base.orientation.rotated_by(&p);
        for reg in &mut turned.regions {
            reg.orientation = reg.orientation.map(|q| q.rotated_by(&p));
        }
        let out2 = stylize(&moved, &turned).unwrap();
        let expected: Vec<[f64; 3]> = out.positions.iter().map(|&x| apply(&r, t, x)).collect();
        let d = max_dist(&out2.positions, &expected);
        eprintln!("{target:?}: rigid motion moved the result by {d:.2e}");
        // With tight tolerances the icosahedron's runs agree to round-off (1e-10 measured).
        // The cube's shrink produces exact zeros, so some residual-balancing and safeguard
        // decisions compare round-off against zero and flip between the two frames; its runs
        // then meet only to about 6e-5 of the size 2 (measured), as in properties.rs.
        let tol = if target == Polyhedron::Cube { 2e-4 } else { 1e-8 };
        assert!(d < tol, "{target:?}: rigid motion changed the result by {d}");
        assert!(max_dist(&out.positions, mesh.positions()) > 1e-2, "it did deform");
    }
}

#[test]
fn a_blended_border_leaves_no_crease() {
    // Two halves of a sphere with frames 40 degrees apart: with a hard border the result has a
    // crease where the frames switch; blended over rings, the largest dihedral angle between
    // neighbouring faces along the border drops.
    let mesh = shapes::icosphere(4);
    let upper = Selection::Box { min: [-2.0, -2.0, 0.0], max: [2.0, 2.0, 2.0] };
    let crease = |rings: usize| {
        let region =
            Region { select: upper.clone(), lambda: None, orientation: Some(rotz(40.0)), blend: 1.0, rings };
        let out =
            stylize(&mesh, &Params { lambda: 0.6, regions: vec![region], ..Params::default() }).unwrap();
        let m = mesh.with_positions(out.positions).unwrap();
        let normals = geometry::face_normals(&m);
        let edges = cubist_mesh::Edges::new(&m);
        let mut worst = 0.0f64;
        for ei in 0..edges.len() {
            let [a, b] = edges.endpoints(ei);
            let near = |v: u32| mesh.positions()[v as usize][2].abs() < 0.15;
            if let [f, g] = edges.faces_of(ei)
                && near(a)
                && near(b)
            {
                worst = worst.max(dot(normals[*f as usize], normals[*g as usize]).clamp(-1.0, 1.0).acos());
            }
        }
        worst.to_degrees()
    };
    let (hard, soft) = (crease(0), crease(4));
    eprintln!("crease at the border: hard {hard:.1} deg, 4 rings {soft:.1} deg");
    assert!(soft < hard, "hard {hard} vs blended {soft}");
}
