//! The accelerated solver on shared meshes: Anderson reaches the plain run's final
//! energy (within 0.5%) in at least 3x fewer outer iterations.

#![allow(clippy::unwrap_used)]

mod common;

use common::load_shared as load;
use cubist_stylize::{Acceleration, Params, stylize};

fn check(name: &str) {
    let Some(mesh) = load(name) else { return };
    let plain = stylize(&mesh, &Params::default()).unwrap().report;
    let params = Params { acceleration: Acceleration::Anderson { m: 5 }, ..Params::default() };
    let acc = stylize(&mesh, &params).unwrap().report;
    eprintln!(
        "{name}: {} vs {} iterations, energy {} vs {}, {} accelerated steps",
        acc.iterations, plain.iterations, acc.energy, plain.energy, acc.accelerated_steps
    );
    assert!(plain.converged && acc.converged);
    assert!(acc.accelerated_steps > 0);
    assert!(3 * acc.iterations <= plain.iterations, "{name}: {} vs {}", acc.iterations, plain.iterations);
    let rel = (acc.energy - plain.energy) / plain.energy;
    assert!(rel.abs() <= 5e-3, "{name}: energy {} vs {}", acc.energy, plain.energy);
}

#[test]
fn anderson_takes_three_times_fewer_iterations_on_spot() {
    check("spot.obj");
}

#[test]
fn anderson_takes_three_times_fewer_iterations_on_fandisk() {
    check("fandisk.obj");
}

/// Non-orientable and self-intersecting; its slow mode is a rigid rotation of the whole
/// shape, which the rotation momentum follows (2.1x fewer iterations without it).
#[test]
fn anderson_takes_three_times_fewer_iterations_on_the_klein_bottle() {
    check("kleinBottle.obj");
}
