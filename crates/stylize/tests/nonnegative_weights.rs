//! Negative cotangent weights (obtuse fans, common on decimated meshes): the consistent global
//! system is then indefinite, its ARAP energy unbounded below, and the stylization drives it
//! negative (found on the bunny decimated to 2k faces, with a spike). The reference's system
//! is positive semi-definite, but its local step still sees the signed weights, so on a
//! strongly obtuse mesh the ARAP energy can end below zero too, by less; `nonnegative_weights`
//! keeps it a sum of squares in every iteration, with either system.

#![allow(clippy::unwrap_used)]

mod common;

use std::ops::ControlFlow;

use cubist_mesh::{TriMesh, geometry, shapes};
use cubist_stylize::{GlobalSystem, Params, Stylizer};

/// An icosphere squashed to a thin lens: most faces get an obtuse angle, so many edges have
/// negative cotangent weights.
fn lens() -> TriMesh {
    let m = shapes::icosphere(2);
    let p = m.positions().iter().map(|&[x, y, z]| [x, 0.4 * y + 0.3 * x * x, 0.08 * z]).collect();
    m.with_positions(p).expect("finite positions")
}

/// The smallest ARAP energy over every iteration of a run, and whether every output
/// coordinate is finite.
fn lowest_arap(mesh: &TriMesh, params: &Params) -> (f64, bool) {
    let mut lowest = f64::INFINITY;
    let s = Stylizer::new(mesh, params).unwrap();
    let out = s
        .run(None, &mut |info| {
            lowest = lowest.min(info.energy_arap);
            ControlFlow::Continue(())
        })
        .unwrap();
    (lowest, out.positions.iter().flatten().all(|x| x.is_finite()))
}

#[test]
fn signed_weights_can_drive_the_arap_energy_negative_and_clamping_prevents_it() {
    let mesh = lens();
    let negative = geometry::cotangents(&mesh).iter().flatten().filter(|&&c| c < 0.0).count();
    assert!(negative > 0, "the fixture must have obtuse angles");
    let run = |global_system, nonnegative_weights| {
        lowest_arap(&mesh, &Params { lambda: 0.4, global_system, nonnegative_weights, ..Params::default() })
    };
    // The failure the flag prevents, worst with the consistent system.
    let (consistent, _) = run(GlobalSystem::Consistent, false);
    let (reference, _) = run(GlobalSystem::Reference, false);
    assert!(consistent < -1e-3, "lowest ARAP energy {consistent}");
    assert!(reference > 2.0 * consistent, "{reference} against {consistent}");
    for system in [GlobalSystem::Reference, GlobalSystem::Consistent] {
        let (lowest, finite) = run(system, true);
        assert!(lowest >= -1e-12, "{system:?}, clamped: ARAP energy {lowest}");
        assert!(finite);
    }
}

/// Several copies of the lens: one pinned vertex per component, and every component's block
/// of the reference's Laplacian is positive definite, so it factors and runs.
#[test]
fn a_mesh_of_several_obtuse_components_factors_and_runs() {
    let one = lens();
    let n = one.n_vertices() as u32;
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    for c in 0..3u32 {
        positions.extend(one.positions().iter().map(|p| [p[0] + 3.0 * f64::from(c), p[1], p[2]]));
        faces.extend(one.faces().iter().map(|f| f.map(|v| v + c * n)));
    }
    let mesh = TriMesh::new(positions, faces).unwrap();
    let params = Params { lambda: 0.4, nonnegative_weights: true, ..Params::default() };
    let (lowest, finite) = lowest_arap(&mesh, &params);
    assert!(lowest >= -1e-12 && finite, "ARAP energy {lowest}");
    let (_, finite) = lowest_arap(&mesh, &Params { lambda: 0.4, ..Params::default() });
    assert!(finite);
}

/// Degenerate parts: a zero-area face is refused by name (clean it first), and a component
/// that is a thin sliver still factors and leaves every output coordinate finite.
#[test]
fn degenerate_components_are_refused_by_name_or_stay_finite() {
    let sphere = shapes::icosphere(2);
    let n = sphere.n_vertices() as u32;
    let with = |extra: [[f64; 3]; 3]| {
        let mut positions = sphere.positions().to_vec();
        positions.extend(extra);
        let mut faces = sphere.faces().to_vec();
        faces.push([n, n + 1, n + 2]);
        TriMesh::new(positions, faces).unwrap()
    };
    let flat = with([[3.0, 0.0, 0.0], [4.0, 0.0, 0.0], [5.0, 0.0, 0.0]]);
    let err = Stylizer::new(&flat, &Params::default()).unwrap_err().to_string();
    assert!(err.contains(&format!("face {}", sphere.n_faces())), "{err}");
    let sliver = with([[3.0, 0.0, 0.0], [4.0, 0.0, 0.0], [5.0, 1e-6, 0.0]]);
    for system in [GlobalSystem::Reference, GlobalSystem::Consistent] {
        let (_, finite) = lowest_arap(&sliver, &Params { global_system: system, ..Params::default() });
        assert!(finite, "{system:?}");
    }
}
