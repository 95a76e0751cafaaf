//! Mutates valid files at random (truncate, flip bytes, splice ranges) and feeds the result to
//! every reader: the only allowed outcomes are `Ok` and `Err`, never a panic. Seeded, so a run
//! is reproducible; 400 cases keep it to about a second.

// Helpers outside `#[test]` functions panic on broken fixtures on purpose.
#![allow(clippy::unwrap_used)]

use cubist_io::{Format, PlyEncoding, StlEncoding, WriteOptions};
use cubist_mesh::TriMesh;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// A small mesh with a quad and a pentagon in OBJ, so fan triangulation is exercised too.
fn small_mesh() -> TriMesh {
    cubist_mesh::shapes::icosphere(1)
}

/// The valid inputs the mutations start from.
fn seeds() -> Vec<Vec<u8>> {
    let mesh = small_mesh();
    let mut seeds = Vec::new();
    let encodings = [
        (Format::Obj, WriteOptions::default()),
        (Format::Ply, WriteOptions::default()),
        (Format::Ply, WriteOptions { ply_encoding: PlyEncoding::Ascii, ..WriteOptions::default() }),
        (Format::Ply, WriteOptions { ply_encoding: PlyEncoding::BinaryBigEndian, ..WriteOptions::default() }),
        (Format::Stl, WriteOptions::default()),
        (Format::Stl, WriteOptions { stl_encoding: StlEncoding::Ascii, ..WriteOptions::default() }),
    ];
    for (format, opts) in encodings {
        let mut bytes = Vec::new();
        format.write(&mut bytes, &mesh, &opts).unwrap();
        seeds.push(bytes);
    }
    seeds.push(b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1\nvt 0 0\nf 1/1 2/1 3/1 4/1\nf -1 -2 -3\n".to_vec());
    let mut strips = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n\
        property float y\nproperty float z\nproperty uchar red\nelement tristrips 1\n\
        property list int int vertex_indices\nend_header\n"
        .to_vec();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]] {
        for c in v {
            strips.extend_from_slice(&c.to_le_bytes());
        }
        strips.push(255);
    }
    for i in [6i32, 0, 1, 2, 3, -1, 2] {
        strips.extend_from_slice(&i.to_le_bytes());
    }
    seeds.push(strips);
    seeds
}

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    Flip { at: usize, value: u8 },
    Splice { from: usize, len: usize, to: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any::<u8>()).prop_map(|(at, value)| Mutation::Flip { at, value }),
        (any::<usize>(), 0usize..64, any::<usize>()).prop_map(|(from, len, to)| Mutation::Splice {
            from,
            len,
            to
        }),
    ]
}

fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    if bytes.is_empty() {
        return;
    }
    let n = bytes.len();
    match *m {
        Mutation::Truncate(len) => bytes.truncate(len % n),
        Mutation::Flip { at, value } => bytes[at % n] = value,
        Mutation::Splice { from, len, to } => {
            let from = from % n;
            let piece: Vec<u8> = bytes[from..(from + len).min(n)].to_vec();
            let to = to % (n + 1);
            bytes.splice(to..to, piece);
        }
    }
}

proptest! {
    #![proptest_config(Config {
        cases: 400,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(0x0c0b_1570),
        ..Config::default()
    })]

    #[test]
    fn mutated_files_never_panic(seed in 0usize..8, mutations in prop::collection::vec(mutation(), 1..5)) {
        let seeds = seeds();
        let mut bytes = seeds[seed % seeds.len()].clone();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        for format in [Format::Obj, Format::Ply, Format::Stl] {
            // Ok or Err are both fine; a panic fails the test.
            let _ = format.read(&bytes, "mutated");
        }
        // The direct binary PLY decoder and ply-rs-bw's typed records agree on what is valid.
        let direct = cubist_io::ply::read_ply(&bytes, "mutated");
        let reference = cubist_io::ply::read_ply_reference(&bytes, "mutated");
        prop_assert_eq!(direct.is_ok(), reference.is_ok(), "{:?} vs {:?}", direct.err(), reference.err());
        if let (Ok(a), Ok(b)) = (direct, reference) {
            prop_assert_eq!(a, b);
        }
    }
}

#[test]
fn seeds_are_valid() {
    let formats = [
        Format::Obj,
        Format::Ply,
        Format::Ply,
        Format::Ply,
        Format::Stl,
        Format::Stl,
        Format::Obj,
        Format::Ply,
    ];
    for (bytes, format) in seeds().iter().zip(formats) {
        let mesh = format.read(bytes, "seed").unwrap();
        assert!(mesh.n_faces() > 0);
    }
}
