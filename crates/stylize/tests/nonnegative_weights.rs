//! Regression (found on the bunny decimated to 2k faces): negative cotangent weights make the
//! ARAP energy unbounded below, and the stylization drove it negative with a spike. With
//! `nonnegative_weights` the ARAP part stays a sum of squares.

use cubist_mesh::{TriMesh, geometry, shapes};
use cubist_stylize::{Params, stylize};

/// An icosphere squashed to a thin lens: most faces get an obtuse angle, so many edges have
/// negative cotangent weights.
fn lens() -> TriMesh {
    let m = shapes::icosphere(2);
    let p = m.positions().iter().map(|&[x, y, z]| [x, 0.4 * y + 0.3 * x * x, 0.08 * z]).collect();
    m.with_positions(p).expect("finite positions")
}

#[test]
fn clamped_weights_keep_the_arap_energy_non_negative() {
    let mesh = lens();
    let negative = geometry::cotangents(&mesh).iter().flatten().filter(|&&c| c < 0.0).count();
    assert!(negative > 0, "the fixture must have obtuse angles");
    let params = Params { nonnegative_weights: true, lambda: 0.4, ..Params::default() };
    let out = stylize(&mesh, &params).unwrap();
    assert!(out.report.energy_arap >= -1e-12, "ARAP energy {}", out.report.energy_arap);
    assert!(out.positions.iter().flatten().all(|x| x.is_finite()));
}
