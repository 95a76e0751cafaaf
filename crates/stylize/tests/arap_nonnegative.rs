//! The ARAP energy on the shared meshes (lambda 0.2, the reference's system). Its local step
//! sees signed cotangent weights, as the reference's does, so the energy is not a sum of
//! squares by construction: it ends non-negative on every mesh, and in every iteration but the
//! bunny's first two (-1e-3, from rest, where a vertex's fitted rotation gains more cubeness
//! than its obtuse spokes cost). With `nonnegative_weights` it is non-negative in every
//! iteration. The runs stop early: full runs would take minutes in the dev profile.

#![allow(clippy::unwrap_used)]

mod common;

use std::ops::ControlFlow;

use common::load_shared;
use cubist_stylize::{Params, Stylizer};

/// The ARAP energy of every iteration and whether every output coordinate is finite.
fn arap_energies(name: &str, params: &Params) -> Option<(Vec<f64>, bool)> {
    let mesh = load_shared(name)?;
    let mut e = Vec::new();
    let out = Stylizer::new(&mesh, params)
        .unwrap()
        .run(None, &mut |info| {
            e.push(info.energy_arap);
            ControlFlow::Continue(())
        })
        .unwrap();
    Some((e, out.positions.iter().flatten().all(|x| x.is_finite())))
}

fn check(name: &str, iterations: usize, dips: usize) {
    let signed = Params { max_iterations: iterations, ..Params::default() };
    let Some((e, finite)) = arap_energies(name, &signed) else { return };
    assert!(finite, "{name}");
    assert!(e.iter().skip(dips).all(|&x| x >= 0.0), "{name}: {:?}", &e[..e.len().min(8)]);
    let clamped = Params { nonnegative_weights: true, ..signed };
    let (e, finite) = arap_energies(name, &clamped).unwrap();
    assert!(finite && e.iter().all(|&x| x >= 0.0), "{name}, clamped: {:?}", &e[..e.len().min(8)]);
}

#[test]
fn the_arap_energy_is_not_negative_on_the_shared_meshes() {
    for name in ["spot.obj", "cactus.obj", "kleinBottle.obj", "fandisk.obj", "rocker-arm.obj", "bumpy.obj"] {
        check(name, 60, 0);
    }
    check("stanford-bunny.obj", 60, 2);
}

#[test]
#[ignore = "igea's precomputation and iterations take about a minute in the dev profile"]
fn the_arap_energy_is_not_negative_on_the_scans() {
    check("igea.ply", 30, 0);
    check("igea-loop-1m.ply", 5, 0);
}
