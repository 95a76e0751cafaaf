//! Reads every mesh of the shared test folder and checks the counts its README records.
//!
//! The folder lives beside the repository (`../shared/meshes`); a fresh clone has none, so each
//! test prints a note and passes when it is absent.

// Helpers outside `#[test]` functions panic on broken fixtures on purpose.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use cubist_io::{Format, WriteOptions, read_mesh, write_mesh};

fn meshes_dir() -> Option<PathBuf> {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/meshes"));
    if dir.is_dir() {
        Some(dir.to_path_buf())
    } else {
        cubist_mesh::shared_meshes::absent(dir);
        None
    }
}

/// (file, vertices, faces) as recorded in `shared/meshes/README.md`. igea.ply's README count
/// is the number of triangles its strip encodes; see `igea_tristrip_decoding`.
const EXPECTED: [(&str, usize, usize); 9] = [
    ("spot.obj", 2_930, 5_856),
    ("cactus.obj", 5_261, 10_518),
    ("kleinBottle.obj", 2_240, 8_960),
    ("fandisk.obj", 6_475, 12_946),
    ("rocker-arm.obj", 10_044, 20_088),
    ("bumpy.obj", 19_970, 39_936),
    ("stanford-bunny.obj", 35_947, 69_451),
    ("igea.ply", 134_345, IGEA_FACES),
    ("igea-loop-1m.ply", 537_374, 1_074_744),
];

const IGEA_FACES: usize = 268_686;

#[test]
fn counts_match_the_readme() {
    let Some(dir) = meshes_dir() else { return };
    for (file, vertices, faces) in EXPECTED {
        let mesh = read_mesh(&dir.join(file)).unwrap_or_else(|e| panic!("{e}"));
        println!("{file}: {} vertices, {} faces", mesh.n_vertices(), mesh.n_faces());
        assert_eq!(mesh.n_vertices(), vertices, "{file} vertices");
        assert_eq!(mesh.n_faces(), faces, "{file} faces");
    }
}

#[test]
fn real_meshes_round_trip_through_every_format() {
    let Some(dir) = meshes_dir() else { return };
    let tmp = tempfile::tempdir().unwrap();
    for file in ["spot.obj", "stanford-bunny.obj", "igea.ply"] {
        let mesh = read_mesh(&dir.join(file)).unwrap();
        for ext in ["obj", "ply", "stl"] {
            let out = tmp.path().join(format!("out.{ext}"));
            write_mesh(&out, &mesh, &WriteOptions::default()).unwrap();
            let back = read_mesh(&out).unwrap();
            if Format::from_path(&out).unwrap() == Format::Stl {
                assert_eq!(back.n_faces(), mesh.n_faces());
                for fi in 0..mesh.n_faces() {
                    for (a, b) in mesh.face_positions(fi).iter().zip(back.face_positions(fi)) {
                        for k in 0..3 {
                            // STL is f32: half an f32 ulp of relative error at most.
                            assert!((a[k] - b[k]).abs() <= a[k].abs() * 6e-8, "{file} -> {ext}");
                        }
                    }
                }
            } else {
                assert_eq!(back, mesh, "{file} -> {ext}");
            }
        }
    }
}

#[test]
fn binary_ply_decoders_agree() {
    let Some(dir) = meshes_dir() else { return };
    for file in ["igea.ply", "igea-loop-1m.ply"] {
        let bytes = std::fs::read(dir.join(file)).unwrap();
        let direct = cubist_io::ply::read_ply(&bytes, file).unwrap();
        let reference = cubist_io::ply::read_ply_reference(&bytes, file).unwrap();
        assert_eq!(direct, reference, "{file}");
    }
}

/// igea.ply stores its faces as one `tristrips` element: a single list of 373,830 indices with
/// 35,048 `-1` restarts, so 35,049 runs. A run of `n` indices encodes `n - 2` triangles; the
/// runs encode 268,686 triangles in all, none of them degenerate (no repeated index inside a
/// window), which is the README's count. Reading the list as one strip and ignoring the
/// restarts would give 373,828.
#[test]
fn igea_tristrip_decoding() {
    let Some(dir) = meshes_dir() else { return };
    let mesh = read_mesh(&dir.join("igea.ply")).unwrap();
    assert_eq!(mesh.n_faces(), IGEA_FACES);
    assert!(mesh.faces().iter().all(|f| f[0] != f[1] && f[1] != f[2] && f[0] != f[2]));
    // The alternating winding gives one consistent orientation: a directed edge used twice
    // means two neighbours disagree.
    let mut directed: Vec<(u32, u32)> =
        mesh.faces().iter().flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])]).collect();
    directed.sort_unstable();
    let repeated = directed.windows(2).filter(|w| w[0] == w[1]).count();
    println!("igea.ply: {} faces, {repeated} directed edges used twice", mesh.n_faces());
    assert_eq!(repeated, 0);
}
