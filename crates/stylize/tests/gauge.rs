//! [`Gauge`]: the translation of a component without a handle. The centroid gauge must be a
//! pure change of gauge (same iterations and energies, each free component translated as a
//! whole onto its rest area-weighted mean) and must leave components with handles alone.

#![allow(clippy::unwrap_used)]

mod common;

use std::ops::ControlFlow;

use common::{max_dist, scaled};

use cubist_mesh::{Components, TriMesh, geometry, shapes};
use cubist_stylize::{Gauge, Handle, Params, Stylized, Stylizer, stylize};

/// Two components far from the origin: a stretched sphere and a torus beside it. Neither is
/// symmetric about its first face's first corner, so its pinned and centroid placements differ.
fn two_components() -> TriMesh {
    let a = scaled(&shapes::icosphere(3), [1.0, 0.7, 0.8]);
    let b = shapes::torus(24, 12, 1.0, 0.4);
    let (mut p, mut f) = a.into_parts();
    let off = p.len() as u32;
    let (pb, fb) = b.into_parts();
    p.extend(pb.iter().map(|q| [q[0] + 3.5, q[1] + 1.0, q[2] + 10.0]));
    f.extend(fb.iter().map(|t| t.map(|v| v + off)));
    let p = p.iter().map(|q| [q[0] + 5.0, q[1] - 2.0, q[2]]).collect();
    TriMesh::new(p, f).unwrap()
}

/// Per component, `sum a_i p_i / sum a_i` with the rest barycentric areas of `mesh`.
fn component_means(mesh: &TriMesh, positions: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let comps = Components::new(mesh);
    let areas = geometry::barycentric_areas(mesh);
    let mut sums = vec![([0.0; 3], 0.0); comps.count];
    for (vi, c) in comps.vertex_component.iter().enumerate() {
        let s = &mut sums[c.unwrap() as usize];
        for k in 0..3 {
            s.0[k] += areas[vi] * positions[vi][k];
        }
        s.1 += areas[vi];
    }
    sums.iter().map(|(m, a)| m.map(|x| x / a)).collect()
}

/// The largest deviation of `b - a` from one translation per component, and those
/// translations (taken at each component's first vertex).
fn translation_per_component(mesh: &TriMesh, a: &[[f64; 3]], b: &[[f64; 3]]) -> (f64, Vec<[f64; 3]>) {
    let comps = Components::new(mesh);
    let mut t: Vec<Option<[f64; 3]>> = vec![None; comps.count];
    let mut dev = 0.0f64;
    for (vi, c) in comps.vertex_component.iter().enumerate() {
        let d = [0, 1, 2].map(|k| b[vi][k] - a[vi][k]);
        let t = t[c.unwrap() as usize].get_or_insert(d);
        dev = dev.max(max_dist(&[d], &[*t]));
    }
    (dev, t.into_iter().map(Option::unwrap).collect())
}

fn run(mesh: &TriMesh, params: &Params) -> Stylized {
    stylize(mesh, params).unwrap()
}

#[test]
fn the_centroid_gauge_only_translates_each_component() {
    let mesh = two_components();
    let pinned = run(&mesh, &Params { lambda: 0.5, ..Params::default() });
    let centred = run(&mesh, &Params { lambda: 0.5, gauge: Gauge::Centroid, ..Params::default() });
    // The iteration is the same one: same count, same energies to the bit.
    assert!(pinned.report.converged && centred.report.converged);
    assert_eq!(pinned.report.iterations, centred.report.iterations);
    assert_eq!(pinned.report.energy.to_bits(), centred.report.energy.to_bits());
    assert_eq!(pinned.report.energy_cubeness.to_bits(), centred.report.energy_cubeness.to_bits());
    // Each component moved as a whole, and by more than round-off (the test has teeth).
    let (dev, t) = translation_per_component(&mesh, &pinned.positions, &centred.positions);
    assert!(dev < 1e-12, "not a translation: deviation {dev}");
    assert_eq!(t.len(), 2);
    for tc in &t {
        assert!(max_dist(&[*tc], &[[0.0; 3]]) > 1e-3, "translation {tc:?} is round-off");
    }
    // ... onto the rest mean; the pinned gauge leaves it elsewhere.
    let rest = component_means(&mesh, mesh.positions());
    let got = component_means(&mesh, &centred.positions);
    assert!(max_dist(&rest, &got) < 1e-12, "{rest:?} vs {got:?}");
    assert!(max_dist(&rest, &component_means(&mesh, &pinned.positions)) > 1e-3);
    // The pinned gauge keeps the reference's pins at rest, bit for bit.
    let s = Stylizer::new(&mesh, &Params::default()).unwrap();
    for &p in s.pinned() {
        assert_eq!(pinned.positions[p as usize], mesh.positions()[p as usize]);
    }
}

#[test]
fn the_centroid_gauge_does_not_depend_on_the_thread_count() {
    // Large enough for the local step's chunks and the solve's two halves to run in parallel.
    let torus = scaled(&shapes::torus(96, 48, 1.0, 0.4), [1.0, 0.7, 0.9]);
    let mesh =
        torus.with_positions(torus.positions().iter().map(|p| [p[0] + 2.0, p[1], p[2]]).collect()).unwrap();
    let params = Params { gauge: Gauge::Centroid, ..Params::default() };
    let on = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run(&mesh, &params))
    };
    assert!(on(1).positions == on(3).positions, "positions differ");
}

#[test]
fn the_centroid_gauge_leaves_components_with_handles_alone() {
    let mesh = two_components();
    let n_sphere = shapes::icosphere(3).n_vertices();
    // A handle on the sphere: only the torus is free.
    let handle = 17;
    assert!(handle < n_sphere);
    let params = Params { lambda: 0.5, handles: vec![Handle::Vertex(handle)], ..Params::default() };
    let pinned = run(&mesh, &params);
    let centred = run(&mesh, &Params { gauge: Gauge::Centroid, ..params });
    assert_eq!(centred.positions[handle], mesh.positions()[handle], "the handle stays at rest");
    assert!(pinned.positions[..n_sphere] == centred.positions[..n_sphere], "the held sphere moved");
    let rest = component_means(&mesh, mesh.positions());
    let got = component_means(&mesh, &centred.positions);
    assert!(max_dist(&rest[1..], &got[1..]) < 1e-12, "the free torus is centred");
    let (dev, _) = translation_per_component(&mesh, &pinned.positions, &centred.positions);
    assert!(dev < 1e-12);
}

#[test]
fn a_warm_start_is_taken_up_to_its_translation() {
    let mesh = two_components();
    for gauge in [Gauge::PinnedVertex, Gauge::Centroid] {
        let params = Params { lambda: 0.5, gauge, max_iterations: 5, ..Params::default() };
        let s = Stylizer::new(&mesh, &params).unwrap();
        let go = |initial: &[[f64; 3]]| s.run(Some(initial), &mut |_| ControlFlow::Continue(())).unwrap();
        let start = run(&mesh, &params).positions;
        let moved: Vec<[f64; 3]> = start.iter().map(|p| [p[0] + 0.3, p[1] - 1.0, p[2] + 2.0]).collect();
        let (a, b) = (go(&start), go(&moved));
        assert_eq!(a.report.iterations, b.report.iterations, "{gauge:?}");
        assert!((a.report.reldv - b.report.reldv).abs() <= 1e-9 * a.report.reldv, "{gauge:?}");
        assert!(max_dist(&a.positions, &b.positions) < 1e-9, "{gauge:?}");
    }
}
