//! Helpers shared by the stylizer's integration tests.

#![allow(dead_code, clippy::unwrap_used)]

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use cubist_mesh::{CleanParams, TriMesh, clean};
use cubist_stylize::{Params, Stylized, Stylizer};

/// Reads and cleans a mesh of `shared/meshes`, or `None` (with a note) when the directory is
/// absent (a fresh clone without the shared meshes).
pub fn load_shared(name: &str) -> Option<TriMesh> {
    let path = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/meshes")).join(name);
    if !Path::new(&path).exists() {
        cubist_mesh::shared_meshes::absent(&path);
        return None;
    }
    let mesh = cubist_io::read_mesh(&path).expect("readable mesh");
    Some(clean(&mesh, &CleanParams::default()).mesh)
}

/// Relative round-off allowed when the energy is compared between iterations.
pub const ROUNDOFF: f64 = 1e-12;

/// The largest distance between corresponding points.
pub fn max_dist(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max)
}

/// `mesh` scaled per axis.
pub fn scaled(mesh: &TriMesh, s: [f64; 3]) -> TriMesh {
    let p = mesh.positions().iter().map(|p| [p[0] * s[0], p[1] * s[1], p[2] * s[2]]).collect();
    mesh.with_positions(p).unwrap()
}

/// Stylizes `mesh` and records the energy after every outer iteration.
pub fn energies(mesh: &TriMesh, params: &Params) -> (Vec<f64>, Stylized) {
    let mut e = Vec::new();
    let out = Stylizer::new(mesh, params)
        .unwrap()
        .run(None, &mut |info| {
            e.push(info.energy);
            ControlFlow::Continue(())
        })
        .unwrap();
    (e, out)
}
