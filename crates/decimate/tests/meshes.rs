//! Decimation properties on every mesh in `../shared/meshes` (skipped with a note when the
//! directory is absent): manifoldness and topology kept, targets reached, no face turned past
//! the guard's threshold, exact replay both ways, levels of detail, the history file, scale
//! invariance and determinism.

use std::path::{Path, PathBuf};

use cubist_decimate::{Decimated, Params, StopReason, decimate};
use cubist_mesh::history::Level;
use cubist_mesh::math::{cross, dot, sub};
use cubist_mesh::{CleanParams, History, Topology, TriMesh, VertexFaces, clean};

const MESHES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/meshes");

/// Meshes for the default suite: all but the million-face benchmark (see `igea_loop_1m`).
fn fixtures() -> Vec<PathBuf> {
    let dir = Path::new(MESHES);
    let Ok(entries) = std::fs::read_dir(dir) else {
        cubist_mesh::shared_meshes::absent(dir);
        return Vec::new();
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("obj" | "ply")))
        .filter(|p| !p.file_name().is_some_and(|n| n.to_string_lossy().contains("1m")))
        .collect();
    paths.sort();
    paths
}

/// The cleaned fixtures with at most `max_faces` faces, with their file names.
fn fixtures_up_to(max_faces: usize) -> impl Iterator<Item = (String, TriMesh)> {
    fixtures().into_iter().filter_map(move |path| {
        let mesh = load_clean(&path);
        (mesh.n_faces() <= max_faces)
            .then(|| (path.file_name().expect("a fixture file").to_string_lossy().to_string(), mesh))
    })
}

fn load_clean(path: &Path) -> TriMesh {
    let raw = cubist_io::read_mesh(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    clean(&raw, &CleanParams::default()).mesh
}

fn run(mesh: &TriMesh, params: &Params) -> Decimated {
    decimate(mesh, params, &mut |_, _| {}).expect("decimation runs")
}

fn scaled(mesh: &TriMesh, s: f64) -> TriMesh {
    mesh.with_positions(mesh.positions().iter().map(|p| p.map(|x| x * s)).collect())
        .expect("same vertex count")
}

/// Replays `h` from `full` one collapse at a time and checks, independently of the decimator's
/// own bookkeeping, that every face touched by a collapse turns by at most the threshold and
/// does not become a sliver below `min_quality` unless it already was one.
fn check_every_step(full: &TriMesh, h: &History, params: &Params) {
    let cos_max = params.max_normal_turn_deg.to_radians().cos() - 1e-6;
    let vf = VertexFaces::new(full);
    let mut around: Vec<Vec<u32>> = (0..full.n_vertices()).map(|v| vf.faces_of(v).to_vec()).collect();
    let mut level = Level::full(h, full).expect("history fits the mesh");
    let normal = |l: &Level, fi: u32| {
        let f = l.faces()[fi as usize].map(|c| l.positions()[c as usize]);
        let n = cross(sub(f[1], f[0]), sub(f[2], f[0]));
        let sq = dot(sub(f[1], f[0]), sub(f[1], f[0]))
            + dot(sub(f[2], f[1]), sub(f[2], f[1]))
            + dot(sub(f[0], f[2]), sub(f[0], f[2]));
        (n, if sq > 0.0 { 2.0 * 3f64.sqrt() * dot(n, n).sqrt() / sq } else { 0.0 })
    };
    for i in 0..h.len() {
        let c = *h.collapse(i);
        let mut touched: Vec<u32> = around[c.kept as usize].clone();
        touched.extend(&around[c.removed as usize]);
        touched.retain(|&f| level.is_face_alive(f as usize));
        touched.sort_unstable();
        touched.dedup();
        let before: Vec<_> = touched.iter().map(|&f| normal(&level, f)).collect();
        level.collapse_next();
        let mut kept_faces = Vec::new();
        for (&f, (n0, q0)) in touched.iter().zip(before) {
            if !level.is_face_alive(f as usize) {
                continue;
            }
            kept_faces.push(f);
            let (n1, q1) = normal(&level, f);
            let (l0, l1) = (dot(n0, n0), dot(n1, n1));
            assert!(l1 > 0.0, "collapse {i} made face {f} degenerate");
            if l0 > 0.0 {
                assert!(dot(n0, n1) >= cos_max * (l0 * l1).sqrt(), "collapse {i} turned face {f} too far");
            }
            assert!(
                q1 >= params.min_quality * (1.0 - 1e-6) || q1 >= q0 * (1.0 - 1e-6),
                "collapse {i} made face {f} a sliver ({q0} -> {q1})"
            );
        }
        around[c.kept as usize] = kept_faces;
        around[c.removed as usize].clear();
    }
}

#[test]
fn every_fixture_decimates_manifold_and_replays_exactly() {
    for path in fixtures() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let mesh = load_clean(&path);
        let before = Topology::new(&mesh);
        let params = Params { target_ratio: Some(0.02), ..Params::default() };
        let out = run(&mesh, &params);
        let r = &out.report;
        eprintln!("{name}: {} -> {} faces, {:?}", mesh.n_faces(), r.faces, r);
        assert_eq!(r.stop, StopReason::TargetReached, "{name}: stopped at {} faces: {r:?}", r.faces);
        assert!(r.faces <= r.target_faces, "{name}");

        // Topology: nothing non-manifold added, every component, boundary loop and Euler
        // characteristic kept.
        let after = Topology::new(&out.coarse);
        assert!(after.non_manifold_edges <= before.non_manifold_edges, "{name}: {after:?}");
        assert!(after.non_manifold_vertices <= before.non_manifold_vertices, "{name}: {after:?}");
        assert_eq!(after.degenerate_faces, 0, "{name}");
        assert_eq!(after.duplicate_faces, 0, "{name}");
        assert_eq!(after.boundary_loops, before.boundary_loops, "{name}");
        assert_eq!(after.components.len(), before.components.len(), "{name}");
        for (a, b) in after.components.iter().zip(&before.components) {
            assert_eq!(a.euler_characteristic, b.euler_characteristic, "{name}");
        }

        // Replay: forward gives the coarse mesh, backward the full mesh, bit for bit.
        let h = &out.history;
        h.validate().unwrap();
        assert_eq!(h.len(), r.collapses);
        assert_eq!(h.coarse_mesh(&mesh).unwrap(), out.coarse, "{name}: forward replay");
        assert_eq!(h.full_mesh(&out.coarse).unwrap(), mesh, "{name}: backward replay");
        assert!((h.max_error().sqrt() - r.max_error_rel).abs() <= 1e-12);

        // Levels of detail.
        for n in [mesh.n_faces() / 2, mesh.n_faces() / 10, r.faces + 10] {
            let level = h.mesh_at(&mesh, n).unwrap();
            assert!(level.n_faces() <= n && level.n_faces() + 2 > n, "{name}: mesh_at({n})");
            assert_eq!(Topology::new(&level).non_manifold_edges, 0, "{name}: mesh_at({n})");
        }
        assert_eq!(h.mesh_at(&mesh, 0).unwrap(), out.coarse);

        // The file round trip.
        let mut bytes = Vec::new();
        h.write_to(&mut bytes).unwrap();
        assert_eq!(&History::read_from(&bytes[..]).unwrap(), h, "{name}: history file");

        if mesh.n_faces() <= 100_000 {
            // The guards hold at every collapse as the decimator made it; the polish then moves
            // the final positions (see `polish_fits_the_coarse_surface_closer_to_the_input`).
            let unpolished = run(&mesh, &Params { polish: false, ..params.clone() });
            check_every_step(&mesh, &unpolished.history, &params);
        }
    }
}

/// Mean distance from the input's vertices to the nearest face of `coarse` (brute force).
fn mean_distance_to(full: &TriMesh, coarse: &TriMesh) -> f64 {
    let tris: Vec<[[f64; 3]; 3]> = (0..coarse.n_faces()).map(|f| coarse.face_positions(f)).collect();
    let total: f64 = full
        .positions()
        .iter()
        .map(|&p| tris.iter().map(|&t| point_triangle_distance(p, t)).fold(f64::INFINITY, f64::min))
        .sum();
    total / full.n_vertices() as f64
}

/// Distance from `p` to triangle `[a, b, c]`: to the plane when the projection falls inside,
/// else to the nearest edge.
fn point_triangle_distance(p: [f64; 3], [a, b, c]: [[f64; 3]; 3]) -> f64 {
    let n = cross(sub(b, a), sub(c, a));
    let nn = dot(n, n);
    let inside = [(a, b), (b, c), (c, a)].iter().all(|&(u, v)| dot(cross(sub(v, u), sub(p, u)), n) >= 0.0);
    if nn > 0.0 && inside {
        return dot(sub(p, a), n).abs() / nn.sqrt();
    }
    let segment = |u: [f64; 3], v: [f64; 3]| {
        let (e, w) = (sub(v, u), sub(p, u));
        let t = if dot(e, e) > 0.0 { (dot(w, e) / dot(e, e)).clamp(0.0, 1.0) } else { 0.0 };
        let d = sub(w, [e[0] * t, e[1] * t, e[2] * t]);
        dot(d, d).sqrt()
    };
    segment(a, b).min(segment(b, c)).min(segment(c, a))
}

#[test]
fn polish_fits_the_coarse_surface_closer_to_the_input() {
    for (name, mesh) in fixtures_up_to(30_000) {
        let params = Params { target_ratio: Some(0.02), ..Params::default() };
        let polished = run(&mesh, &params);
        let plain = run(&mesh, &Params { polish: false, ..params.clone() });
        // The same collapses; only the last position of each surviving vertex differs.
        assert_eq!(polished.coarse.faces(), plain.coarse.faces(), "{name}");
        let pairs = |h: &History| h.collapses().iter().map(|c| (c.kept, c.removed)).collect::<Vec<_>>();
        assert_eq!(pairs(&polished.history), pairs(&plain.history), "{name}");
        // No face turns by more than the polish allows or becomes a new sliver.
        let cos_max = 20f64.to_radians().cos() - 1e-9;
        let normal = |t: [[f64; 3]; 3]| cross(sub(t[1], t[0]), sub(t[2], t[0]));
        let quality = |t: [[f64; 3]; 3]| {
            let e2: f64 = (0..3).map(|k| dot(sub(t[(k + 1) % 3], t[k]), sub(t[(k + 1) % 3], t[k]))).sum();
            2.0 * 3f64.sqrt() * dot(normal(t), normal(t)).sqrt() / e2
        };
        for f in 0..plain.coarse.n_faces() {
            let (p, q) = (plain.coarse.face_positions(f), polished.coarse.face_positions(f));
            let (n0, n1) = (normal(p), normal(q));
            assert!(dot(n0, n1) >= cos_max * (dot(n0, n0) * dot(n1, n1)).sqrt(), "{name}: face {f} turned");
            let (q0, q1) = (quality(p), quality(q));
            assert!(
                q1 >= params.min_quality * (1.0 - 1e-6) || q1 >= q0 * (1.0 - 1e-6),
                "{name}: face {f} {q0} -> {q1}"
            );
        }
        let (d_plain, d_polished) =
            (mean_distance_to(&mesh, &plain.coarse), mean_distance_to(&mesh, &polished.coarse));
        eprintln!("{name}: mean distance to the coarse surface {d_plain:.3e} -> {d_polished:.3e}");
        assert!(d_polished < 0.97 * d_plain, "{name}: {d_plain} -> {d_polished}");
    }
}

#[test]
fn scale_and_thread_count_do_not_change_the_result_and_runs_repeat_exactly() {
    for (name, mesh) in fixtures_up_to(100_000) {
        let params = Params { target_ratio: Some(0.05), ..Params::default() };
        let base = run(&mesh, &params);
        // The set-up runs on the thread pool: one thread and three must agree with the default.
        let on_threads = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| run(&mesh, &params))
        };
        let again = on_threads(1);
        assert_eq!(on_threads(3).history, base.history, "{name}: three threads' history differs");
        assert_eq!(again.coarse, base.coarse, "{name}: second run differs");
        assert_eq!(again.history, base.history, "{name}: second run's history differs");
        let (mut b1, mut b2) = (Vec::new(), Vec::new());
        base.history.write_to(&mut b1).unwrap();
        again.history.write_to(&mut b2).unwrap();
        assert!(b1 == b2, "{name}: history bytes differ");
        for s in [1e-3, 1e3] {
            let other = run(&scaled(&mesh, s), &params);
            assert_eq!(other.coarse.faces(), base.coarse.faces(), "{name}: at {s}x the faces differ");
            let pairs = |h: &History| h.collapses().iter().map(|c| (c.kept, c.removed)).collect::<Vec<_>>();
            assert_eq!(pairs(&other.history), pairs(&base.history), "{name}: at {s}x the collapses differ");
        }
    }
}

#[test]
fn raw_klein_bottle_with_doubled_faces_is_locked_not_a_crash() {
    let path = Path::new(MESHES).join("kleinBottle.obj");
    if !path.exists() {
        cubist_mesh::shared_meshes::absent(&path);
        return;
    }
    let raw = cubist_io::read_mesh(&path).unwrap();
    let out = run(&raw, &Params { target_ratio: Some(0.1), ..Params::default() });
    assert_eq!(out.report.stop, StopReason::NoValidCollapse);
    assert_eq!(out.report.locked_vertices, raw.n_vertices());
    assert_eq!(out.coarse, raw);
    assert_eq!(out.history.full_mesh(&out.coarse).unwrap(), raw);
}

#[test]
fn bunny_holes_stay_open_and_locked_boundaries_stay_put() {
    let path = Path::new(MESHES).join("stanford-bunny.obj");
    if !path.exists() {
        cubist_mesh::shared_meshes::absent(&path);
        return;
    }
    let mesh = load_clean(&path);
    let params = Params { target_ratio: Some(0.05), lock_boundary: true, ..Params::default() };
    let out = run(&mesh, &params);
    let before = Topology::new(&mesh);
    let after = Topology::new(&out.coarse);
    assert_eq!(after.boundary_edges, before.boundary_edges, "no boundary edge collapses");
    assert_eq!(after.boundary_loops, before.boundary_loops);
    // Every boundary vertex survives at its input position.
    let coarse_of = out.history.coarse_vertices();
    let edges = cubist_mesh::Edges::new(&mesh);
    for ei in 0..edges.len() {
        if edges.n_faces_of(ei) == 1 {
            for v in edges.endpoints(ei) {
                let ci = coarse_of.binary_search(&v).expect("boundary vertex kept");
                assert_eq!(out.coarse.positions()[ci], mesh.positions()[v as usize]);
            }
        }
    }
}

/// The benchmark mesh (slow in the dev profile): `cargo test -p cubist-decimate --release -- --ignored`.
#[test]
#[ignore]
fn igea_loop_1m() {
    let path = Path::new(MESHES).join("igea-loop-1m.ply");
    let mesh = load_clean(&path);
    let out = run(&mesh, &Params::to_faces(5000));
    assert_eq!(out.report.stop, StopReason::TargetReached);
    let t = Topology::new(&out.coarse);
    assert_eq!((t.non_manifold_edges, t.non_manifold_vertices), (0, 0));
    assert_eq!(out.history.coarse_mesh(&mesh).unwrap(), out.coarse);
    assert_eq!(out.history.full_mesh(&out.coarse).unwrap(), mesh);
}
