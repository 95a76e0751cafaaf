//! Hand-made broken files (`tests/corpus/`): each must fail with a message naming the file, the
//! line or element, and the problem.

// Helpers outside `#[test]` functions panic on broken fixtures on purpose.
#![allow(clippy::unwrap_used)]

use std::path::Path;

use cubist_io::read_mesh;

const CORPUS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/corpus");

/// (file, the message after "<path>: ").
const CASES: &[(&str, &str)] = &[
    ("empty.obj", "the file is empty"),
    ("index-out-of-range.obj", "line 6: face index 40 out of range (file has 3 vertices)"),
    (
        "relative-before-start.obj",
        "line 5: relative face index -4 reaches before the first vertex (3 vertices defined so far)",
    ),
    ("two-corners.obj", "line 5: face has 2 corners, at least 3 needed"),
    ("non-numeric.obj", "line 2: expected a number, found 'zero'"),
    ("infinite.obj", "line 3: non-finite coordinate inf"),
    ("nan.obj", "line 2: non-finite coordinate NaN"),
    ("zero-index.obj", "line 2: face index 0 is invalid (obj indices start at 1)"),
    (
        "forward-reference.obj",
        "line 4: face index 4 refers to a vertex not yet defined (3 vertices defined so far)",
    ),
    (
        "binary-ply-renamed.obj",
        "line 1: 'ply' is not an OBJ statement (10 of 10 statement lines are not OBJ; is this an OBJ file?)",
    ),
    ("nul-byte.obj", "line 3: not text: a NUL byte at column 6"),
    ("latin1-name.obj", "line 2: not text: invalid utf-8 at column 11"),
    (
        "text-not-obj.obj",
        "line 1: 'Cubist' is not an OBJ statement (11 of 11 statement lines are not OBJ; is this an OBJ file?)",
    ),
    (
        "many-unknown-statements.obj",
        "line 5: 'vc' is not an OBJ statement (11 of 15 statement lines are not OBJ; is this an OBJ file?)",
    ),
    ("index-out-of-range-ascii.ply", "line 13: face index 3 out of range (file has 3 vertices)"),
    (
        "count-larger-than-data-ascii.ply",
        "line 3: header declares 4 vertex elements of at least 6 bytes each, but the 18 bytes of data hold at most 3",
    ),
    ("non-numeric-ascii.ply", "line 9: expected a number, found 'oops'"),
    ("two-corners-ascii.ply", "line 13: face has 2 corners, at least 3 needed"),
    ("nan-ascii.ply", "line 9: non-finite coordinate NaN"),
    (
        "billions.ply",
        "line 3: header declares 4000000000 vertex elements of at least 12 bytes each, but the 0 bytes of data hold at most 0",
    ),
    ("no-z.ply", "line 3: the vertex element has no property z"),
    ("no-end-header.ply", "line 7: couldn't parse line"),
    ("duplicate-property.ply", "line 5: property x is declared twice"),
    ("not-ply.ply", "line 1: expected magic number 'ply'"),
    (
        "truncated-binary.ply",
        "line 3: header declares 3 vertex elements of at least 12 bytes each, but the 30 bytes of data hold at most 2",
    ),
    (
        "truncated-face-list.ply",
        "face 0 (byte 205): unexpected end of data in face 0 (the header declares 1)",
    ),
    ("index-out-of-range-be.ply", "face 1 (byte 255): face index 7 out of range (file has 3 vertices)"),
    ("infinite-binary.ply", "vertex 1 (byte 181): non-finite coordinate inf"),
    ("strip-out-of-range.ply", "tristrips 0 (byte 208): face index 9 out of range (file has 3 vertices)"),
    ("non-numeric-ascii.stl", "line 12: expected a number, found 'x'"),
    ("two-corners-ascii.stl", "line 3: face has 2 corners, at least 3 needed"),
    ("truncated-ascii.stl", "line 7: expected 'endloop', found the end of the file"),
    (
        "too-short.stl",
        "byte 4: neither ascii stl (no 'solid' at the start) nor binary stl (needs at least 84 bytes)",
    ),
    (
        "count-larger-than-data.stl",
        "byte 80: header declares 1000 facet elements of at least 50 bytes each, but the 100 bytes of data hold at most 2",
    ),
    ("nan-binary.stl", "facet 1 (byte 134): non-finite coordinate NaN"),
];

#[test]
fn every_broken_file_names_the_place() {
    let mut failures = Vec::new();
    for (file, expected) in CASES {
        let path = Path::new(CORPUS).join(file);
        let message = match read_mesh(&path) {
            Ok(m) => format!("read {} vertices, {} faces", m.n_vertices(), m.n_faces()),
            Err(e) => e.to_string(),
        };
        let prefix = format!("{}: {expected}", path.display());
        println!("{file}: {}", message.strip_prefix(&format!("{}: ", path.display())).unwrap_or(&message));
        if !message.starts_with(&prefix) {
            failures.push(format!("{file}:\n  expected {prefix}\n  got      {message}"));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn corpus_has_a_case_for_every_file() {
    let mut files: Vec<String> = std::fs::read_dir(CORPUS)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let mut listed: Vec<String> = CASES.iter().map(|(f, _)| (*f).to_owned()).collect();
    listed.sort();
    assert_eq!(files, listed);
}
