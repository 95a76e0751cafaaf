//! Wavefront OBJ: reading (`v` and `f` statements) and writing.
//!
//! # Why not tobj
//! The workspace planned to read OBJ through `tobj`. Measured against this crate's contract,
//! tobj 4 cannot be used for the reading itself, so this module parses OBJ with its own
//! validating pass and keeps tobj as an independent oracle in the tests
//! (`tests/oracles.rs`, which checks that both produce the same triangles):
//!
//! - tobj renumbers vertices per model in the order faces first use them and drops the
//!   vertices no face uses. `stanford-bunny.obj` stores 35,947 vertices of which 1,113 are
//!   unreferenced; tobj returns fewer, so the counts "as stored in the file" that
//!   `cubist info` reports, and a bit-identical write/read round trip, are impossible
//!   through it.
//! - It splits the file into one model per `o`/`g` statement, each with its own copy of the
//!   shared vertices, which breaks connectivity across groups.
//! - Its errors are bare kinds (`FaceParseError`, `FaceVertexOutOfBounds`) with no line.
//! - Without its `use_f64` feature it stores positions as `f32`; relative texture or normal
//!   indices before the start wrap to huge values whose index arithmetic can overflow
//!   (a panic in debug builds).
//!
//! # What is accepted
//! - `v x y z` with optional `w` (divided out, `w = 0` is an error) or trailing colour values
//!   (ignored); every value must be a number and the position finite.
//! - `f` with three or more corners `v`, `v/vt`, `v//vn`, `v/vt/vn`; positive (1-based) and
//!   negative (relative to the vertices defined so far) indices; polygons are fan-triangulated
//!   around their first corner, which is exact for the convex polygons exporters write.
//!   Positive indices may refer to vertices defined later in the file (they are checked once
//!   the file is read); relative ones cannot, by definition.
//! - Everything else is ignored: `vt`, `vn`, `l`, `p`, groups, smoothing groups, materials
//!   (`mtllib` files are never opened, so a missing one cannot fail the read), comments from
//!   `#` to the end of a line. Line continuations (`\` at the end of a line) are not supported.

use std::io::Write;

use cubist_mesh::TriMesh;

use crate::error::token_text;
use crate::text::{is_blank, lines, parse_f64, parse_i64, tokens};
use crate::{Error, Location, Problem};

/// Reads an OBJ file from memory. `name` is used in error messages.
///
/// # Errors
/// [`Error::Empty`] for an empty file; [`Error::Parse`] naming the line for a non-numeric
/// token, a non-finite coordinate, a face with fewer than three corners, index 0, an index past
/// the last vertex or a relative index before the first; [`Error::Mesh`] past `u32::MAX`
/// vertices.
pub fn read_obj(bytes: &[u8], name: &str) -> Result<TriMesh, Error> {
    if is_blank(bytes) {
        return Err(Error::Empty { file: name.to_owned() });
    }
    let err = |line: usize, problem: Problem| Error::parse(name, Location::Line(line), problem);

    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut corners: Vec<u32> = Vec::with_capacity(8);
    // Positive indices may point forward; the largest one (and its first line) is checked
    // against the final vertex count.
    let mut max_forward: Option<(i64, usize)> = None;

    for (line, text) in lines(bytes) {
        let mut toks = tokens(text).take_while(|t| !t.starts_with(b"#"));
        match toks.next() {
            Some(b"v") => {
                let mut values = [0.0f64; 4];
                let mut n = 0;
                for tok in toks {
                    let value = parse_f64(tok).ok_or_else(|| {
                        err(line, Problem::BadToken { expected: "a number", token: token_text(tok) })
                    })?;
                    if n < values.len() {
                        values[n] = value;
                    }
                    n += 1;
                }
                if n < 3 {
                    return Err(err(
                        line,
                        Problem::Missing { expected: "three vertex coordinates", what: "line" },
                    ));
                }
                let mut p = [values[0], values[1], values[2]];
                // Exactly four values: a homogeneous `w`; six or seven: colours (ignored).
                if n == 4 {
                    let w = values[3];
                    if w == 0.0 || !w.is_finite() {
                        return Err(err(
                            line,
                            Problem::Invalid(format!("vertex weight w = {w} cannot be divided out")),
                        ));
                    }
                    if w != 1.0 {
                        p = [p[0] / w, p[1] / w, p[2] / w];
                    }
                }
                if let Some(&value) = p.iter().find(|v| !v.is_finite()) {
                    return Err(err(line, Problem::NonFinite { value }));
                }
                positions.push(p);
            }
            Some(b"f") => {
                corners.clear();
                for tok in toks {
                    let index = corner_index(tok).map_err(|p| err(line, p))?;
                    let vi = resolve(index, positions.len()).map_err(|p| err(line, p))?;
                    if index > 0 && max_forward.is_none_or(|(max, _)| index > max) {
                        max_forward = Some((index, line));
                    }
                    corners.push(vi);
                }
                if corners.len() < 3 {
                    return Err(err(line, Problem::TooFewCorners { corners: corners.len() }));
                }
                for k in 1..corners.len() - 1 {
                    faces.push([corners[0], corners[k], corners[k + 1]]);
                }
            }
            _ => {}
        }
    }

    if let Some((index, line)) = max_forward
        && index as u64 > positions.len() as u64
    {
        return Err(err(line, Problem::IndexOutOfRange { index, n_vertices: positions.len() }));
    }
    TriMesh::new(positions, faces).map_err(|source| Error::Mesh { file: name.to_owned(), source })
}

/// Parses one face corner `v`, `v/vt`, `v//vn` or `v/vt/vn` and returns the vertex index as
/// written. The texture and normal parts are checked to be integers (or empty) but not used.
fn corner_index(tok: &[u8]) -> Result<i64, Problem> {
    let mut parts = tok.split(|&b| b == b'/');
    let first = parts.next().unwrap_or_default();
    let index = parse_i64(first)
        .ok_or_else(|| Problem::BadToken { expected: "an integer vertex index", token: token_text(tok) })?;
    let mut n_parts = 1;
    for part in parts {
        n_parts += 1;
        if n_parts > 3 || (!part.is_empty() && parse_i64(part).is_none()) {
            return Err(Problem::BadToken {
                expected: "a face corner v, v/vt, v//vn or v/vt/vn",
                token: token_text(tok),
            });
        }
    }
    Ok(index)
}

/// Turns an OBJ index (1-based, or negative = relative to the `n_defined` vertices so far)
/// into a 0-based `u32`. Positive indices are range-checked by the caller at the end.
fn resolve(index: i64, n_defined: usize) -> Result<u32, Problem> {
    if index > 0 {
        // Past u32::MAX + 1 no file can be valid (the mesh core stores u32 indices); the
        // final check reports it against the real vertex count.
        Ok(u32::try_from(index - 1).unwrap_or(u32::MAX))
    } else if index < 0 {
        let n = n_defined as i64;
        let vi = n + index;
        if vi < 0 {
            return Err(Problem::RelativeIndexBeforeStart { index, n_defined });
        }
        // vi < n_defined; vertex counts past u32 fail in `TriMesh::new`.
        Ok(u32::try_from(vi).unwrap_or(u32::MAX))
    } else {
        Err(Problem::ZeroIndex)
    }
}

/// Writes `v` lines with the shortest representation that reads back to the same `f64`
/// (Rust's `{}` formatting), then `f` lines with 1-based indices.
///
/// # Errors
/// The writer's error.
pub fn write_obj(w: &mut dyn Write, mesh: &TriMesh) -> std::io::Result<()> {
    writeln!(w, "# written by cubist-io: {} vertices, {} faces", mesh.n_vertices(), mesh.n_faces())?;
    // Formatting into one reused String keeps the per-line cost to the digits themselves
    // instead of one dynamic `write` call per argument.
    let mut buf = String::with_capacity(1 << 16);
    for p in mesh.positions() {
        use std::fmt::Write as _;
        // Writing to a String cannot fail.
        let _ = writeln!(buf, "v {} {} {}", p[0], p[1], p[2]);
        if buf.len() > (1 << 16) - 128 {
            w.write_all(buf.as_bytes())?;
            buf.clear();
        }
    }
    for f in mesh.faces() {
        use std::fmt::Write as _;
        let _ = writeln!(buf, "f {} {} {}", u64::from(f[0]) + 1, u64::from(f[1]) + 1, u64::from(f[2]) + 1);
        if buf.len() > (1 << 16) - 128 {
            w.write_all(buf.as_bytes())?;
            buf.clear();
        }
    }
    w.write_all(buf.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<TriMesh, Error> {
        read_obj(text.as_bytes(), "t.obj")
    }

    #[test]
    fn triangles_quads_polygons_and_relative_indices() {
        let m = read(
            "# comment\nmtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n\
             o a\nf 1/1/1 2/1/1 3/1/1\ng b\nf -4 -3 -2 -1\nf 1//1 2//1 3//1 4//1\nl 1 2\np 1\n",
        )
        .unwrap();
        assert_eq!(m.n_vertices(), 4);
        assert_eq!(m.faces(), &[[0, 1, 2], [0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn forward_references_and_w_and_colours() {
        let m = read("f 1 2 3\nv 0 0 0 2\nv 2 0 0 0.5 0.5 0.5\nv 0 2 0 # c\n").unwrap();
        assert_eq!(m.positions(), &[[0.0; 3], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]);
    }

    #[test]
    fn errors_name_the_line() {
        let cases = [
            (
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
                "t.obj: line 4: face index 4 out of range (file has 3 vertices)",
            ),
            (
                "v 0 0 0\nv 1 0 0\nf -1 -2 -3\n",
                "t.obj: line 3: relative face index -3 reaches before the first vertex (2 vertices defined so far)",
            ),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "t.obj: line 4: face has 2 corners, at least 3 needed"),
            ("v 0 0 0\nv 1 x 0\n", "t.obj: line 2: expected a number, found 'x'"),
            ("v 0 0 nan\n", "t.obj: line 1: non-finite coordinate NaN"),
            ("v 0 0 1e999\n", "t.obj: line 1: non-finite coordinate inf"),
            ("v 0 0\n", "t.obj: line 1: expected three vertex coordinates, found the end of the line"),
            ("v 0 0 0\nf 0 1 1\n", "t.obj: line 2: face index 0 is invalid (obj indices start at 1)"),
            ("v 0 0 0\nf 1 1 a\n", "t.obj: line 2: expected an integer vertex index, found 'a'"),
            (
                "v 0 0 0\nf 1 1 1/x\n",
                "t.obj: line 2: expected a face corner v, v/vt, v//vn or v/vt/vn, found '1/x'",
            ),
            ("  \n\n", "t.obj: the file is empty"),
        ];
        for (text, expected) in cases {
            let err = read(text).unwrap_err();
            assert_eq!(err.to_string(), expected);
        }
    }

    #[test]
    fn huge_indices_do_not_overflow() {
        let text = "v 0 0 0\nf 1 1 99999999999999999\n";
        assert!(read(text).unwrap_err().to_string().contains("out of range"));
        let text = "v 0 0 0\nf 1 1 -9223372036854775808\n";
        assert!(read(text).unwrap_err().to_string().contains("before the first vertex"));
        let text = "v 0 0 0\nf 1 1 99999999999999999999999\n";
        assert!(read(text).unwrap_err().to_string().contains("expected an integer"));
    }

    #[test]
    fn round_trip_is_bit_identical() {
        let positions = vec![
            [0.1, -0.0, 1e-300],
            [f64::MAX, f64::MIN_POSITIVE, 5e-324],
            [1.0 / 3.0, -2.5e17, 123456.789],
        ];
        let m = TriMesh::new(positions, vec![[0, 1, 2], [2, 1, 0]]).unwrap();
        let mut out = Vec::new();
        write_obj(&mut out, &m).unwrap();
        let back = read_obj(&out, "rt.obj").unwrap();
        for (a, b) in m.positions().iter().zip(back.positions()) {
            for k in 0..3 {
                assert_eq!(a[k].to_bits(), b[k].to_bits());
            }
        }
        assert_eq!(m.faces(), back.faces());
    }
}
