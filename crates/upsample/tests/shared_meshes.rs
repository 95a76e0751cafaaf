//! Identity and affine upsampling through real decimation histories (`cubist-decimate`) on
//! every mesh in `../shared/meshes`.

mod common;

use std::path::{Path, PathBuf};

use common::{diagonal, max_diff};
use cubist_mesh::TriMesh;
use cubist_upsample::{Params, upsample};

/// Relative tolerance of the exactness tests.
const EXACT_REL: f64 = 1e-9;
/// Meshes above this many faces are left to the bench and the ignored test below, to keep the
/// default suite fast.
const MAX_DEFAULT_FACES: usize = 100_000;

fn shared_meshes() -> Option<Vec<PathBuf>> {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/meshes"));
    let Ok(entries) = std::fs::read_dir(dir) else {
        cubist_mesh::shared_meshes::absent(dir);
        return None;
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("obj" | "ply" | "stl")))
        .collect();
    paths.sort();
    Some(paths)
}

fn check(full: &TriMesh, name: &str) {
    let params = cubist_decimate::Params::to_faces(2000.min(full.n_faces() / 4));
    let dec = cubist_decimate::decimate(full, &params, &mut |_, _| {}).expect(name);
    let coarse = &dec.coarse;
    let a = [[0.9, 0.3, -0.2], [-0.1, 1.4, 0.25], [0.35, 0.05, 0.7]];
    let b = [0.5, -2.0, 1.0];
    let map = |p: &[f64; 3]| [0, 1, 2].map(|r| a[r][0] * p[0] + a[r][1] * p[1] + a[r][2] * p[2] + b[r]);

    let out =
        upsample(&dec.history, coarse, coarse.positions(), &Params::default(), &mut |_, _| {}).expect(name);
    assert_eq!(out.faces, full.faces(), "{name}: faces");
    let err = max_diff(&out.positions, full.positions());
    assert!(err <= EXACT_REL * diagonal(full), "{name}: identity off by {err}");

    let deformed: Vec<[f64; 3]> = coarse.positions().iter().map(map).collect();
    let out = upsample(&dec.history, coarse, &deformed, &Params::default(), &mut |_, _| {}).expect(name);
    let expected: Vec<[f64; 3]> = full.positions().iter().map(map).collect();
    let scale = expected.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    let err = max_diff(&out.positions, &expected);
    assert!(err <= EXACT_REL * scale, "{name}: affine off by {err}");
    eprintln!("{name}: {} -> {} faces, {} splits ok", coarse.n_faces(), full.n_faces(), dec.history.len());
}

fn run(filter: impl Fn(&TriMesh) -> bool) {
    let Some(paths) = shared_meshes() else { return };
    for path in paths {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let full = cubist_io::read_mesh(&path).expect(&name);
        if filter(&full) {
            check(&full, &name);
        }
    }
}

#[test]
fn identity_and_affine_deformations_come_back_exactly_on_every_shared_mesh() {
    run(|m| m.n_faces() <= MAX_DEFAULT_FACES);
}

#[test]
#[ignore = "million-face mesh: run with --ignored (igea and igea-loop-1m, about a minute)"]
fn identity_and_affine_on_the_large_shared_meshes() {
    run(|m| m.n_faces() > MAX_DEFAULT_FACES);
}
