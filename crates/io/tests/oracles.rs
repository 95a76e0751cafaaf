//! Cross-checks against independent readers: tobj for OBJ, stl_io for STL.

// Helpers outside `#[test]` functions panic on broken fixtures on purpose.
#![allow(clippy::unwrap_used)]

use std::path::Path;

use cubist_io::{StlEncoding, read_mesh, stl};
use cubist_mesh::TriMesh;

fn shared(file: &str) -> Option<std::path::PathBuf> {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/meshes")).join(file);
    if path.exists() {
        Some(path)
    } else {
        cubist_mesh::shared_meshes::absent(&path);
        None
    }
}

/// Corner positions of every face, in order: what two readers must agree on even when they
/// number vertices differently.
fn corner_positions(mesh: &TriMesh) -> Vec<[f64; 3]> {
    (0..mesh.n_faces()).flat_map(|fi| mesh.face_positions(fi)).collect()
}

#[test]
fn obj_triangles_match_tobj() {
    let options =
        tobj::LoadOptions { triangulate: true, single_index: false, ignore_points: true, ignore_lines: true };
    for file in ["spot.obj", "fandisk.obj", "stanford-bunny.obj", "kleinBottle.obj"] {
        let Some(path) = shared(file) else { return };
        let ours = read_mesh(&path).unwrap();
        let (models, _) = tobj::load_obj(&path, &options).unwrap();
        let mut theirs = Vec::new();
        let mut tobj_vertices = 0;
        for model in &models {
            let m = &model.mesh;
            tobj_vertices += m.positions.len() / 3;
            for &i in &m.indices {
                let i = i as usize;
                theirs.push([m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]]);
            }
        }
        assert_eq!(corner_positions(&ours), theirs, "{file}");
        println!("{file}: cubist-io {} vertices, tobj {tobj_vertices}", ours.n_vertices());
        if file == "stanford-bunny.obj" {
            // tobj drops the 1,113 unreferenced vertices: why it cannot report stored counts.
            assert_eq!(ours.n_vertices() - tobj_vertices, 1_113);
        }
    }
}

#[test]
fn stl_matches_stl_io() {
    let mesh = cubist_mesh::shapes::torus(24, 12, 1.0, 0.3);
    for encoding in [StlEncoding::Binary, StlEncoding::Ascii] {
        let mut bytes = Vec::new();
        stl::write_stl(&mut bytes, &mesh, encoding).unwrap();
        let ours = stl::read_stl(&bytes, "torus.stl").unwrap();
        let theirs = stl_io::read_stl(&mut std::io::Cursor::new(&bytes)).unwrap();
        assert_eq!(theirs.faces.len(), ours.n_faces());
        for (fi, face) in theirs.faces.iter().enumerate() {
            for (corner, &vi) in face.vertices.iter().enumerate() {
                let v = theirs.vertices[vi];
                let p = ours.face_positions(fi)[corner];
                assert_eq!([p[0] as f32, p[1] as f32, p[2] as f32], [v[0], v[1], v[2]]);
            }
        }
    }
}
