//! Decimation of procedural shapes: guards, targets, parameters.

use cubist_decimate::{Error, Params, StopReason, decimate};
use cubist_mesh::{Topology, shapes};

#[test]
fn torus_keeps_its_genus() {
    let mesh = shapes::torus(48, 24, 2.0, 0.5);
    let out = decimate(&mesh, &Params::to_faces(100), &mut |_, _| {}).unwrap();
    let t = Topology::new(&out.coarse);
    assert_eq!(t.components[0].genus, Some(1));
    assert_eq!(t.non_manifold_edges + t.non_manifold_vertices, 0);
    assert!(out.coarse.n_faces() <= 100);
}

#[test]
fn a_closed_surface_never_collapses_past_a_tetrahedron() {
    let mesh = shapes::icosphere(2);
    let out = decimate(&mesh, &Params::to_faces(1), &mut |_, _| {}).unwrap();
    assert_eq!(out.report.stop, StopReason::NoValidCollapse);
    assert!(out.coarse.n_faces() >= 4, "{}", out.coarse.n_faces());
    // The miss is reported with its cause, never silently.
    assert!(out.report.missed_target());
    let why = out.report.shortfall().unwrap();
    assert!(why.contains("above its target of 1") && why.contains("fewer than 4 faces"), "{why}");
    // A target of zero faces cannot be meant.
    let zero = decimate(&mesh, &Params::to_faces(0), &mut |_, _| {});
    assert!(matches!(zero, Err(Error::InvalidParameter { name: "target_faces", .. })), "{zero:?}");
    let t = Topology::new(&out.coarse);
    assert_eq!(t.components[0].genus, Some(0));
    assert_eq!(t.duplicate_faces, 0);
    assert_eq!(out.history.full_mesh(&out.coarse).unwrap(), mesh);
}

#[test]
fn error_limit_bounds_every_collapse() {
    let mesh = shapes::icosphere(4);
    let limit = 2e-3;
    let params = Params { max_error_rel: Some(limit), ..Params::default() };
    let out = decimate(&mesh, &params, &mut |_, _| {}).unwrap();
    assert!(out.report.collapses > 0);
    assert!(out.report.max_error_rel <= limit);
    assert!(out.report.rejected.error_limit > 0);
    // A looser limit removes more.
    let looser = Params { max_error_rel: Some(4.0 * limit), ..Params::default() };
    let more = decimate(&mesh, &looser, &mut |_, _| {}).unwrap();
    assert!(more.coarse.n_faces() < out.coarse.n_faces());
}

#[test]
fn a_flat_grid_decimates_with_its_boundary_kept() {
    let mesh = shapes::grid(30, 20, 0.1);
    let out =
        decimate(&mesh, &Params { target_ratio: Some(0.1), ..Params::default() }, &mut |_, _| {}).unwrap();
    assert_eq!(out.report.stop, StopReason::TargetReached);
    let t = Topology::new(&out.coarse);
    assert_eq!(t.boundary_loops, 1);
    assert_eq!(t.non_manifold_vertices, 0);
    // A planar mesh decimates without error, and its corners stay put.
    assert!(out.report.max_error_rel < 1e-9);
    for corner in [[0.0, 0.0], [3.0, 0.0], [0.0, 2.0], [3.0, 2.0]] {
        assert!(
            out.coarse
                .positions()
                .iter()
                .any(|p| (p[0] - corner[0]).abs() < 1e-9 && (p[1] - corner[1]).abs() < 1e-9),
            "corner {corner:?} lost"
        );
    }
}

#[test]
fn progress_counts_up_to_the_collapses() {
    let mesh = shapes::icosphere(5);
    let mut calls = Vec::new();
    let out = decimate(&mesh, &Params::to_faces(1000), &mut |done, total| calls.push((done, total))).unwrap();
    let &(done, total) = calls.last().unwrap();
    assert_eq!(done, out.report.collapses);
    assert_eq!(total, (mesh.n_faces() - 1000) / 2);
    assert!(calls.windows(2).all(|w| w[0].0 <= w[1].0));
}

#[test]
fn params_come_from_toml_and_reject_unknown_keys() {
    let p: Params = toml::from_str("target_faces = 5000\nlock_boundary = true").unwrap();
    assert_eq!(p, Params { target_faces: Some(5000), lock_boundary: true, ..Params::default() });
    assert!(toml::from_str::<Params>("target_face = 5000").is_err());
    let mesh = shapes::octahedron();
    assert_eq!(decimate(&mesh, &Params::default(), &mut |_, _| {}).unwrap_err(), Error::NoTarget);
    let bad = Params { min_quality: 1.5, ..Params::to_faces(4) };
    assert!(matches!(
        decimate(&mesh, &bad, &mut |_, _| {}).unwrap_err(),
        Error::InvalidParameter { name: "min_quality", .. }
    ));
}
