//! PLY layouts other writers produce: every scalar type for coordinates and list counts and
//! indices, both list names, extra elements and properties, strips, all three encodings.

// Helpers outside `#[test]` functions panic on broken fixtures on purpose.
#![allow(clippy::unwrap_used)]

use cubist_io::ply::{read_ply, read_ply_reference};

/// Encodes a number of the named PLY type in binary.
fn encode(ty: &str, value: f64, big_endian: bool, out: &mut Vec<u8>) {
    macro_rules! put {
        ($t:ty) => {{
            let v = value as $t;
            out.extend_from_slice(&if big_endian { v.to_be_bytes() } else { v.to_le_bytes() });
        }};
    }
    match ty {
        "char" => put!(i8),
        "uchar" => put!(u8),
        "short" => put!(i16),
        "ushort" => put!(u16),
        "int" => put!(i32),
        "uint" => put!(u32),
        "float" => put!(f32),
        "double" => put!(f64),
        _ => unreachable!("{ty}"),
    }
}

const POSITIONS: [[f64; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.5]];

/// A file with an extra leading element, per-vertex normals and colour, and one quad.
fn file(encoding: &str, coord: &str, count: &str, index: &str, list_name: &str) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat {encoding} 1.0\ncomment made by a test\nobj_info nothing\nelement camera 2\nproperty float fx\n\
         property list uchar float k\nelement vertex 4\nproperty {coord} x\nproperty float nx\nproperty {coord} y\n\
         property {coord} z\nproperty uchar red\nelement face 2\nproperty uchar flags\nproperty list {count} {index} {list_name}\n\
         element edge 1\nproperty int a\nproperty int b\nend_header\n"
    )
    .into_bytes();
    let be = encoding == "binary_big_endian";
    if encoding == "ascii" {
        out.extend_from_slice(b"1.5 2 0.1 0.2\n2.5 0\n");
        for p in POSITIONS {
            out.extend_from_slice(format!("{} 0.5 {} {} 255\n", p[0], p[1], p[2]).as_bytes());
        }
        out.extend_from_slice(b"7 4 0 1 2 3\n0 3 0 2 3\n0 1\n");
    } else {
        for k in [2.0, 0.0] {
            encode("float", 1.5, be, &mut out);
            encode("uchar", k, be, &mut out);
            for _ in 0..k as usize {
                encode("float", 0.1, be, &mut out);
            }
        }
        for p in POSITIONS {
            encode(coord, p[0], be, &mut out);
            encode("float", 0.5, be, &mut out);
            encode(coord, p[1], be, &mut out);
            encode(coord, p[2], be, &mut out);
            encode("uchar", 255.0, be, &mut out);
        }
        for face in [&[0.0, 1.0, 2.0, 3.0][..], &[0.0, 2.0, 3.0][..]] {
            encode("uchar", 7.0, be, &mut out);
            encode(count, face.len() as f64, be, &mut out);
            for &i in face {
                encode(index, i, be, &mut out);
            }
        }
        encode("int", 0.0, be, &mut out);
        encode("int", 1.0, be, &mut out);
    }
    out
}

#[test]
fn every_layout_reads_the_same_mesh() {
    let encodings = ["ascii", "binary_little_endian", "binary_big_endian"];
    let integers = ["char", "uchar", "short", "ushort", "int", "uint"];
    for encoding in encodings {
        for coord in ["float", "double"] {
            for count in integers {
                for index in integers {
                    for list_name in ["vertex_indices", "vertex_index"] {
                        let bytes = file(encoding, coord, count, index, list_name);
                        let what = format!("{encoding} {coord} list {count} {index} {list_name}");
                        let mesh = read_ply(&bytes, "v.ply").unwrap_or_else(|e| panic!("{what}: {e}"));
                        assert_eq!(mesh.positions(), &POSITIONS, "{what}");
                        assert_eq!(mesh.faces(), &[[0, 1, 2], [0, 2, 3], [0, 2, 3]], "{what}");
                        assert_eq!(read_ply_reference(&bytes, "v.ply").unwrap(), mesh, "{what}");
                    }
                }
            }
        }
    }
}

#[test]
fn integer_coordinates_are_accepted() {
    let bytes = file("binary_little_endian", "short", "uchar", "int", "vertex_indices");
    assert_eq!(read_ply(&bytes, "v.ply").unwrap().positions()[2], [1.0, 1.0, 0.0]);
}

#[test]
fn float_index_list_is_refused_at_its_header_line() {
    let bytes = file("ascii", "float", "uchar", "float", "vertex_indices");
    let err = read_ply(&bytes, "v.ply").unwrap_err().to_string();
    assert_eq!(err, "v.ply: line 14: face vertex_indices must be a list of integers, not list uchar float");
}

#[test]
fn tristrips_with_restarts_and_ascii() {
    let text = "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n\
                element tristrips 1\nproperty list int int vertex_indices\nend_header\n\
                0 0 0\n1 0 0\n0 1 0\n1 1 0\n2 2 0\n7 0 1 2 3 -1 2 4\n";
    let mesh = read_ply(text.as_bytes(), "s.ply").unwrap();
    assert_eq!(mesh.faces(), &[[0, 1, 2], [2, 1, 3]]);
}

/// The fast path for faces that are only a `uchar`-counted `int`/`uint` list: polygons,
/// both byte orders, and an out-of-range index, against ply-rs-bw's typed records.
#[test]
fn simple_face_layout_fast_path() {
    for (format, index, big_endian) in
        [("binary_little_endian", "int", false), ("binary_big_endian", "uint", true)]
    {
        for bad in [false, true] {
            let mut out = format!(
                "ply\nformat {format} 1.0\nelement vertex 4\nproperty double x\nproperty double y\n\
                 property double z\nelement face 2\nproperty list uchar {index} vertex_indices\nend_header\n"
            )
            .into_bytes();
            // Face 1 starts after the header, four vertices of 24 bytes and the quad's 17.
            let face1_byte = out.len() + 4 * 24 + 17;
            for p in POSITIONS {
                for c in p {
                    encode("double", c, big_endian, &mut out);
                }
            }
            let last = if bad { 4.0 } else { 3.0 };
            for face in [&[0.0, 1.0, 2.0, 3.0][..], &[0.0, 2.0, last][..]] {
                encode("uchar", face.len() as f64, big_endian, &mut out);
                for &i in face {
                    encode(index, i, big_endian, &mut out);
                }
            }
            let direct = read_ply(&out, "f.ply");
            let reference = read_ply_reference(&out, "f.ply");
            if bad {
                let message = direct.unwrap_err().to_string();
                let expected = format!(
                    "f.ply: face 1 (byte {face1_byte}): face index 4 out of range (file has 4 vertices)"
                );
                assert_eq!(message, expected);
                assert_eq!(reference.unwrap_err().to_string(), message);
            } else {
                let mesh = direct.unwrap();
                assert_eq!(mesh.faces(), &[[0, 1, 2], [0, 2, 3], [0, 2, 3]]);
                assert_eq!(reference.unwrap(), mesh);
            }
        }
    }
}
