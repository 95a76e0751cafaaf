//! Against the authors' program: outer iterations within 10% and final energy within 1% of the
//! values in `shared/meshes/README.md` (lambda 0.2, reference defaults).

#![allow(clippy::unwrap_used)]

mod common;

use common::load_shared as load;
use cubist_stylize::{Params, stylize};

/// Iterations within 10% (the tolerance). With the reference's own ADMM start
/// ([`cubist_stylize::AdmmStart::Reference`], the default) spot.obj takes 115 iterations
/// against 126 and bumpy.obj 181 against 178; from zero they took 107-117 and 170 (spot's
/// count moved with round-off-level changes: near the end reldV falls by about 2% per
/// iteration, so the crossing of 1e-3 is sensitive).
const ITERATION_TOL: f64 = 0.10;
/// Final energy within 1%.
const ENERGY_TOL: f64 = 0.01;

fn check(name: &str, iterations: usize, energy: f64, iteration_tol: f64) {
    let Some(mesh) = load(name) else { return };
    let out = stylize(&mesh, &Params::default()).expect("stylizes");
    let r = &out.report;
    eprintln!("{name}: {r:#?}");
    assert!(r.converged);
    let di = (r.iterations as f64 - iterations as f64).abs() / iterations as f64;
    let de = (r.energy - energy).abs() / energy;
    assert!(di <= iteration_tol, "{name}: {} iterations vs the reference's {iterations}", r.iterations);
    assert!(de <= ENERGY_TOL, "{name}: energy {} vs the reference's {energy}", r.energy);
}

#[test]
fn spot_matches_the_reference() {
    check("spot.obj", 126, 0.5238, ITERATION_TOL);
}

#[test]
#[ignore = "a few seconds in the dev profile; spot covers the default run"]
fn bumpy_matches_the_reference() {
    check("bumpy.obj", 178, 0.4933, ITERATION_TOL);
}
