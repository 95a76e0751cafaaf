//! Procedural meshes: exact, closed-form shapes for tests, benchmarks and the demo in `data/`.

use crate::TriMesh;
use crate::math::{dot, norm, normalized, scale};

fn build(positions: Vec<[f64; 3]>, faces: Vec<[u32; 3]>) -> TriMesh {
    // The generators below only produce finite positions and in-range indices.
    match TriMesh::new(positions, faces) {
        Ok(m) => m,
        Err(e) => unreachable!("procedural mesh is invalid: {e}"),
    }
}

/// The regular octahedron with vertices at `+-e_k`, outward-facing.
pub fn octahedron() -> TriMesh {
    let p = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let f = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    build(p, f)
}

/// The axis-aligned cube `[-1, 1]^3` with each face split into `n x n` squares of two triangles.
pub fn cube(n: usize) -> TriMesh {
    let n = n.max(1);
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    let mut index = std::collections::BTreeMap::new();
    let mut vid = |p: [i64; 3], positions: &mut Vec<[f64; 3]>| -> u32 {
        *index.entry(p).or_insert_with(|| {
            positions.push(p.map(|c| 2.0 * c as f64 / n as f64 - 1.0));
            (positions.len() - 1) as u32
        })
    };
    let ni = n as i64;
    for axis in 0..3 {
        for side in [0, ni] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            for a in 0..ni {
                for b in 0..ni {
                    let corner = |da: i64, db: i64| {
                        let mut p = [0i64; 3];
                        p[axis] = side;
                        p[u] = a + da;
                        p[v] = b + db;
                        p
                    };
                    let q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                        .map(|c| vid(c, &mut positions));
                    // (u, v, axis) is right-handed, so (u, v) counter-clockwise faces +axis.
                    if side == ni {
                        faces.push([q[0], q[1], q[2]]);
                        faces.push([q[0], q[2], q[3]]);
                    } else {
                        faces.push([q[0], q[2], q[1]]);
                        faces.push([q[0], q[3], q[2]]);
                    }
                }
            }
        }
    }
    build(positions, faces)
}

/// A flat `nx x ny` grid of squares with side `spacing` in the plane `z = 0`, each square split
/// by the diagonal from its lower-left to its upper-right corner. Vertex `(x, y)` has index
/// `y * (nx + 1) + x`; faces point to `+z`.
pub fn grid(nx: usize, ny: usize, spacing: f64) -> TriMesh {
    let mut p = Vec::with_capacity((nx + 1) * (ny + 1));
    for y in 0..=ny {
        for x in 0..=nx {
            p.push([x as f64 * spacing, y as f64 * spacing, 0.0]);
        }
    }
    let id = |x: usize, y: usize| (y * (nx + 1) + x) as u32;
    let mut f = Vec::with_capacity(2 * nx * ny);
    for y in 0..ny {
        for x in 0..nx {
            f.push([id(x, y), id(x + 1, y), id(x + 1, y + 1)]);
            f.push([id(x, y), id(x + 1, y + 1), id(x, y + 1)]);
        }
    }
    build(p, f)
}

/// A torus around the z axis with `n_major x n_minor` quads split in two, radii `major` and
/// `minor`, outward-facing.
pub fn torus(n_major: usize, n_minor: usize, major: f64, minor: f64) -> TriMesh {
    let mut p = Vec::with_capacity(n_major * n_minor);
    for i in 0..n_major {
        let u = std::f64::consts::TAU * i as f64 / n_major as f64;
        for j in 0..n_minor {
            let v = std::f64::consts::TAU * j as f64 / n_minor as f64;
            let r = major + minor * v.cos();
            p.push([r * u.cos(), r * u.sin(), minor * v.sin()]);
        }
    }
    let id = |i: usize, j: usize| ((i % n_major) * n_minor + (j % n_minor)) as u32;
    let mut f = Vec::with_capacity(2 * n_major * n_minor);
    for i in 0..n_major {
        for j in 0..n_minor {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    build(p, f)
}

/// The unit icosphere: an icosahedron whose faces are split into four `subdivisions` times,
/// with the new vertices pushed onto the unit sphere. `20 * 4^s` faces.
pub fn icosphere(subdivisions: usize) -> TriMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut p: Vec<[f64; 3]> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|&v| normalized(v).unwrap_or(v))
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid = std::collections::BTreeMap::new();
        let mut midpoint = |a: u32, b: u32, p: &mut Vec<[f64; 3]>| -> u32 {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                let m = crate::math::add(p[a as usize], p[b as usize]);
                p.push(normalized(m).unwrap_or(scale(m, 0.5)));
                (p.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(f.len() * 4);
        for &[a, b, c] in &f {
            let ab = midpoint(a, b, &mut p);
            let bc = midpoint(b, c, &mut p);
            let ca = midpoint(c, a, &mut p);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    build(p, f)
}

/// The demo "pebble": an icosphere with `subdivisions` levels, stretched to an ellipsoid with
/// semi-axes (1.3, 1.0, 0.8) and displaced along the radius by a few smooth lobes, so it has
/// round regions, saddles and no symmetry a cube could snap to trivially. `subdivisions = 5`
/// gives the 20,480-face mesh shipped as `data/pebble.ply`.
pub fn pebble(subdivisions: usize) -> TriMesh {
    let sphere = icosphere(subdivisions);
    let positions = sphere
        .positions()
        .iter()
        .map(|&[x, y, z]| {
            let r = 1.0
                + 0.12 * (3.0 * x).sin() * (2.0 * y + 1.0).sin()
                + 0.08 * (4.0 * z + x).cos()
                + 0.04 * (7.0 * x + 5.0 * y).sin();
            [1.3 * r * x, r * y, 0.8 * r * z]
        })
        .collect();
    let (_, faces) = sphere.into_parts();
    build(positions, faces)
}

/// The demo "creature": a four-legged animal with a head, ears and a tail, made from an
/// icosphere with `subdivisions` levels by pushing each vertex out along its direction by a
/// sum of smooth bumps (one per limb) over an ellipsoidal body. It is star-shaped by
/// construction, so it is always a closed genus-0 manifold, and its limbs, saddles and round
/// body show what cubic stylization does to a real shape. `subdivisions = 5` gives the
/// 20,480-face mesh shipped as `data/creature.ply`.
pub fn creature(subdivisions: usize) -> TriMesh {
    // (direction, height, width): a bump `height * exp((d . c - 1) / width)` on the unit sphere.
    const LIMBS: [([f64; 3], f64, f64); 8] = [
        ([0.6, -1.0, 0.6], 0.4, 0.025),
        ([0.6, -1.0, -0.6], 0.4, 0.025),
        ([-0.6, -1.0, 0.6], 0.4, 0.025),
        ([-0.6, -1.0, -0.6], 0.4, 0.025),
        ([1.0, 0.5, 0.0], 0.4, 0.2),
        ([0.6, 1.0, 0.35], 0.25, 0.01),
        ([0.6, 1.0, -0.35], 0.25, 0.01),
        ([-1.0, 0.4, 0.0], 0.35, 0.008),
    ];
    let limbs = LIMBS.map(|(c, h, w)| (scale(c, 1.0 / norm(c)), h, w));
    let sphere = icosphere(subdivisions);
    let positions = sphere
        .positions()
        .iter()
        .map(|&d| {
            let bumps: f64 = limbs.iter().map(|&(c, h, w)| h * ((dot(d, c) - 1.0) / w).exp()).sum();
            let r = 1.0 + bumps + 0.03 * (5.0 * d[0] + 3.0 * d[2]).sin() * (4.0 * d[1]).cos();
            [0.85 * r * d[0], 0.9 * r * d[1], 0.9 * r * d[2]]
        })
        .collect();
    let (_, faces) = sphere.into_parts();
    build(positions, faces)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Topology;

    #[test]
    fn shapes_are_closed_manifolds_of_the_right_genus() {
        for (m, genus) in [
            (octahedron(), 0),
            (cube(3), 0),
            (icosphere(2), 0),
            (torus(9, 6, 2.0, 0.5), 1),
            (pebble(2), 0),
            (creature(3), 0),
        ] {
            let t = Topology::new(&m);
            assert_eq!(t.boundary_edges, 0);
            assert_eq!(t.non_manifold_edges + t.non_manifold_vertices, 0);
            assert_eq!(t.components.len(), 1);
            assert!(t.components[0].oriented);
            assert_eq!(t.components[0].genus, Some(genus));
        }
        assert_eq!(icosphere(3).n_faces(), 20 * 64);
        assert_eq!(cube(2).n_faces(), 6 * 8);
    }

    #[test]
    fn cube_faces_point_outwards() {
        let m = cube(2);
        for (fi, n) in crate::geometry::face_normals(&m).iter().enumerate() {
            let c = m.face_positions(fi);
            let centroid = [0, 1, 2].map(|k| (c[0][k] + c[1][k] + c[2][k]) / 3.0);
            assert!(crate::math::dot(*n, centroid) > 0.0);
        }
    }
}
