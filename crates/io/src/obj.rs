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
//!   Every index, positive or negative, must name a vertex defined above its line, as the
//!   format counts them. One naming a vertex defined further down is "not yet defined"
//!   ([`Problem::IndexNotYetDefined`]); one past every vertex of the file is "out of range
//!   (file has N vertices)" ([`Problem::IndexOutOfRange`]), so the message says which mistake
//!   it is; one before the first is [`Problem::RelativeIndexBeforeStart`].
//! - The other statements of the OBJ specification are ignored: `vt`, `vn`, `l`, `p`,
//!   groups, smoothing groups, materials (`mtllib` files are never opened, so a missing one
//!   cannot fail the read), free-form curves and surfaces; so are comments from `#` to the end
//!   of a line. Line continuations (`\` at the end of a line) are not supported. A UTF-8 byte
//!   order mark at the start is skipped.
//!
//! # Telling OBJ from other bytes
//! OBJ ignores what it does not know, so without checks a binary PLY renamed `.obj`, a JPEG or
//! random bytes would read as an empty mesh without complaint. Two checks refuse them:
//! - The file must be text: a NUL byte anywhere, or bytes that are not UTF-8 outside a
//!   comment, fail at their line ([`Problem::NotText`]). Comments are exempt from UTF-8
//!   because old exporters write them in a Windows code page (a Latin-1 `©`).
//! - Lines must be OBJ statements, within a tolerance for the vendor extensions some exporters
//!   write: a file fails ([`Problem::UnknownStatements`], at its first unknown line) when
//!   more than 10 of its statement lines start with a word that is no OBJ statement and those
//!   are more than 1 % of its statement lines (blank lines and comments do not count), or
//!   when it has any such line and no vertex at all. A real file with a dozen extension lines
//!   among thousands passes; garbage, where nearly every line is unknown, does not.
//!
//! Both checks cost the valid files little: the text check is two passes at memory speed
//! (`memchr` for NUL, then UTF-8 validation), and statement words are compared only on the
//! lines that are not `v` or `f`. On the 59 MB OBJ of the million-face benchmark mesh the two
//! passes take about 7 ms of a read of 200 to 270 ms; the whole read stayed within this
//! machine's run-to-run noise of the reader without the checks (same process, alternated).

use std::io::Write;

use cubist_mesh::TriMesh;

use crate::error::token_text;
use crate::text::{is_blank, lines, parse_f64, parse_i64, tokens};
use crate::{Error, Location, Problem};

/// Statements of the OBJ specification (Wavefront's "Object Files (.obj)" appendix to the
/// Advanced Visualizer manual): vertex data, elements, grouping, display and render attributes,
/// free-form curves and surfaces, and the superseded statements it still lists (`bsp`, `bzp`,
/// `cdc`, `cdp`, `res`). Only `v` and `f` are read; the rest are known, so they are ignored
/// without counting against the file.
const STATEMENTS: [&[u8]; 44] = [
    b"v",
    b"vt",
    b"vn",
    b"vp",
    b"f",
    b"l",
    b"p",
    b"o",
    b"g",
    b"s",
    b"mg",
    b"usemtl",
    b"mtllib",
    b"maplib",
    b"usemap",
    b"lod",
    b"shadow_obj",
    b"trace_obj",
    b"ctech",
    b"stech",
    b"bevel",
    b"c_interp",
    b"d_interp",
    b"cstype",
    b"deg",
    b"bmat",
    b"step",
    b"curv",
    b"curv2",
    b"surf",
    b"parm",
    b"trim",
    b"hole",
    b"scrv",
    b"sp",
    b"end",
    b"con",
    b"call",
    b"csh",
    b"bsp",
    b"bzp",
    b"cdc",
    b"cdp",
    b"res",
];

/// Lines starting with an unknown word that are always tolerated, for the vendor extensions a
/// few exporters write (see the module doc).
const TOLERATED_UNKNOWN_LINES: usize = 10;

/// Beyond [`TOLERATED_UNKNOWN_LINES`], the share of statement lines that may be unknown, in
/// percent: an extension written once per group or object stays far below it, garbage is near
/// 100.
const TOLERATED_UNKNOWN_PERCENT: usize = 1;

/// Reads an OBJ file from memory. `name` is used in error messages.
///
/// # Errors
/// [`Error::Empty`] for an empty file; [`Error::Parse`] naming the line for bytes that are not
/// text, too many lines that are not OBJ statements (see the module doc), a non-numeric token,
/// a non-finite coordinate, a face with fewer than three corners, index 0, an index naming a
/// vertex not defined above its line (past the last vertex of the file, or before the first);
/// [`Error::Mesh`] past `u32::MAX` vertices.
pub fn read_obj(bytes: &[u8], name: &str) -> Result<TriMesh, Error> {
    // A byte order mark (Notepad writes one) would otherwise hide the first statement's word.
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if is_blank(bytes) {
        return Err(Error::Empty { file: name.to_owned() });
    }
    let err = |line: usize, problem: Problem| Error::parse(name, Location::Line(line), problem);

    // Lines before the first one that is not text are read as usual, so that an earlier
    // problem is reported first; that line itself fails after them.
    let not_text = first_non_text(bytes);
    let body = not_text.as_ref().map_or(bytes, |nt| &bytes[..nt.line_start]);

    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut corners: Vec<u32> = Vec::with_capacity(8);
    let mut face_lines = 0usize;
    let mut other_lines = 0usize;
    let mut unknown_lines = 0usize;
    let mut first_unknown: Option<(usize, &[u8])> = None;

    for (line, text) in lines(body) {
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
                face_lines += 1;
                corners.clear();
                for tok in toks {
                    let index = corner_index(tok).map_err(|p| err(line, p))?;
                    let vi =
                        resolve(index, positions.len()).map_err(|p| err(line, past_the_file(p, body)))?;
                    corners.push(vi);
                }
                if corners.len() < 3 {
                    return Err(err(line, Problem::TooFewCorners { corners: corners.len() }));
                }
                for k in 1..corners.len() - 1 {
                    faces.push([corners[0], corners[k], corners[k + 1]]);
                }
            }
            Some(word) => {
                other_lines += 1;
                if !STATEMENTS.contains(&word) {
                    unknown_lines += 1;
                    first_unknown.get_or_insert((line, word));
                }
            }
            None => {}
        }
    }

    if let Some((line, word)) = first_unknown {
        let statement_lines = positions.len() + face_lines + other_lines;
        let too_many = unknown_lines > TOLERATED_UNKNOWN_LINES
            && unknown_lines.saturating_mul(100) > statement_lines.saturating_mul(TOLERATED_UNKNOWN_PERCENT);
        if too_many || positions.is_empty() {
            return Err(err(
                line,
                Problem::UnknownStatements {
                    token: token_text(word),
                    unknown: unknown_lines,
                    lines: statement_lines,
                },
            ));
        }
    }
    if let Some(nt) = not_text {
        return Err(err(nt.line, Problem::NotText { what: nt.what, column: nt.column }));
    }
    TriMesh::new(positions, faces).map_err(|source| Error::Mesh { file: name.to_owned(), source })
}

/// The first place where a buffer stops being text (see the module doc).
struct NotText {
    /// 1-based line number.
    line: usize,
    /// Offset of that line's first byte.
    line_start: usize,
    /// 1-based byte column of the offending byte.
    column: usize,
    /// What was found there.
    what: &'static str,
}

/// Finds the first NUL byte, or the first bytes that are not UTF-8 outside a comment, whichever
/// comes first; `None` for text.
fn first_non_text(bytes: &[u8]) -> Option<NotText> {
    // `contains` on bytes runs memchr, so text (no NUL) costs one fast pass.
    let nul = if bytes.contains(&0) { bytes.iter().position(|&b| b == 0) } else { None };
    let end = nul.unwrap_or(bytes.len());
    let mut from = 0;
    let (at, what) = loop {
        let Err(e) = std::str::from_utf8(&bytes[from..end]) else {
            break (nul?, "a NUL byte");
        };
        let at = from + e.valid_up_to();
        let start = line_start(bytes, at);
        let stop = bytes[at..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |i| at + i);
        let in_comment = comment_start(&bytes[start..stop]).is_some_and(|c| start + c < at);
        if !in_comment {
            break (at, "invalid utf-8");
        }
        if stop >= end {
            // The rest of the text before the NUL (or the end) is this comment.
            break (nul?, "a NUL byte");
        }
        from = stop;
    };
    let start = line_start(bytes, at);
    let line = 1 + bytes[..start].iter().filter(|&&b| b == b'\n').count();
    Some(NotText { line, line_start: start, column: at - start + 1, what })
}

/// Offset of the first byte of the line holding offset `at`.
fn line_start(bytes: &[u8], at: usize) -> usize {
    bytes[..at].iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1)
}

/// Offset in `line` of the `#` that starts a comment: the first one beginning a token, as the
/// statement parser sees it.
fn comment_start(line: &[u8]) -> Option<usize> {
    (0..line.len()).find(|&i| line[i] == b'#' && (i == 0 || line[i - 1].is_ascii_whitespace()))
}

/// Turns "not yet defined" into "out of range" when the index is past every vertex of the
/// file, not just those above the face: the two mistakes want different fixes. Only runs on
/// the error path, where counting the file's vertices again costs nothing that matters.
fn past_the_file(problem: Problem, text: &[u8]) -> Problem {
    let Problem::IndexNotYetDefined { index, .. } = problem else { return problem };
    let n_vertices = lines(text)
        .filter(|(_, l)| tokens(l).take_while(|t| !t.starts_with(b"#")).next() == Some(b"v"))
        .count();
    if index as u64 > n_vertices as u64 { Problem::IndexOutOfRange { index, n_vertices } } else { problem }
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
/// into a 0-based `u32`, checking that it names one of those vertices.
fn resolve(index: i64, n_defined: usize) -> Result<u32, Problem> {
    if index > 0 {
        if index as u64 > n_defined as u64 {
            return Err(Problem::IndexNotYetDefined { index, n_defined });
        }
        // index <= n_defined; vertex counts past u32 fail in `TriMesh::new`.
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
    fn w_and_colours() {
        let m = read("v 0 0 0 2\nv 2 0 0 0.5 0.5 0.5\nv 0 2 0 # c\nf 1 2 3\n").unwrap();
        assert_eq!(m.positions(), &[[0.0; 3], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]);
        assert_eq!(m.faces(), &[[0, 1, 2]]);
    }

    #[test]
    fn indices_name_vertices_defined_above() {
        let cases = [
            (
                "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n",
                "t.obj: line 1: face index 1 refers to a vertex not yet defined (0 vertices defined so far)",
            ),
            (
                "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n",
                "t.obj: line 3: face index 3 refers to a vertex not yet defined (2 vertices defined so far)",
            ),
            // Past every vertex of the file, not only those above: the other mistake.
            (
                "v 0 0 0\nv 1 0 0\nf 1 2 4\nv 0 1 0\n",
                "t.obj: line 3: face index 4 out of range (file has 3 vertices)",
            ),
            // A commented-out vertex line is no vertex.
            (
                "v 0 0 0\nv 1 0 0\nf 1 2 3\n# v 0 1 0\n",
                "t.obj: line 3: face index 3 out of range (file has 2 vertices)",
            ),
        ];
        for (text, expected) in cases {
            assert_eq!(read(text).unwrap_err().to_string(), expected);
        }
    }

    #[test]
    fn binary_bytes_are_not_text() {
        let cases: [(&[u8], &str); 4] = [
            (b"v 0 0 0\nv 1 0\x00 0\n", "t.obj: line 2: not text: a NUL byte at column 6"),
            (b"v 0 0 0\ng caf\xe9\n", "t.obj: line 2: not text: invalid utf-8 at column 6"),
            // NUL is refused in comments too: no text file holds one.
            (b"v 0 0 0 # \x00\n", "t.obj: line 1: not text: a NUL byte at column 11"),
            // A JPEG's first bytes.
            (b"\xff\xd8\xff\xe0\x00\x10JFIF\x00\x01", "t.obj: line 1: not text: invalid utf-8 at column 1"),
        ];
        for (bytes, expected) in cases {
            assert_eq!(read_obj(bytes, "t.obj").unwrap_err().to_string(), expected);
        }
        // Latin-1 in comments (old exporters' copyright signs) is accepted, and so is a BOM.
        let m = read_obj(
            b"\xef\xbb\xbfv 0 0 0\n# (c) \xa9 caf\xe9\nv 1 0 0\nv 0 1 0\nf 1 2 3 # \xe9t\xe9\n",
            "t.obj",
        )
        .unwrap();
        assert_eq!((m.n_vertices(), m.n_faces()), (3, 1));
    }

    /// `n` bytes of a fixed xorshift sequence, mapped through `pick`.
    fn random_bytes(n: usize, pick: impl Fn(u8) -> u8) -> Vec<u8> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                pick((state >> 56) as u8)
            })
            .collect()
    }

    #[test]
    fn random_bytes_are_refused() {
        let raw = random_bytes(4096, |b| b);
        assert_eq!(
            read_obj(&raw, "t.obj").unwrap_err().to_string(),
            "t.obj: line 1: not text: invalid utf-8 at column 2"
        );
        // Printable text with line breaks: valid UTF-8, so the statement check must catch it.
        let printable = random_bytes(4096, |b| if b % 16 == 0 { b'\n' } else { b' ' + b % 95 });
        assert_eq!(
            read_obj(&printable, "t.obj").unwrap_err().to_string(),
            "t.obj: line 1: '@FU#N,' is not an OBJ statement (217 of 219 statement lines are not OBJ; is this an OBJ file?)"
        );
    }

    #[test]
    fn unknown_statements_within_the_tolerance() {
        let triangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        // Ten vendor lines are always fine.
        let text = format!("{}{triangle}", "vendor_ext 1\n".repeat(10));
        assert_eq!(read(&text).unwrap().n_faces(), 1);
        // Eleven among 1,100 statement lines are 1 %, still fine; among fewer they are not.
        let text = format!("{}{triangle}{}", "vendor_ext 1\n".repeat(11), "vt 0 0\n".repeat(1100 - 15));
        assert_eq!(read(&text).unwrap().n_faces(), 1);
        let text = format!("{triangle}{}{}", "vt 0 0\n".repeat(1099 - 15), "vendor_ext 1\n".repeat(11));
        assert_eq!(
            read(&text).unwrap_err().to_string(),
            "t.obj: line 1089: 'vendor_ext' is not an OBJ statement (11 of 1099 statement lines are not OBJ; is this an OBJ file?)"
        );
        // Any unknown line in a file without a vertex: nothing suggests it is OBJ.
        assert_eq!(
            read("# notes\n\nhello world\n").unwrap_err().to_string(),
            "t.obj: line 3: 'hello' is not an OBJ statement (1 of 1 statement lines are not OBJ; is this an OBJ file?)"
        );
        // Every statement of the specification is known, free-form geometry included.
        let spec = "vp 0 0\ncstype bspline\ndeg 3\ncurv 0 1 1 2 3 4\nparm u 0 1\nend\nmg 1\nlod 1\n\
                    usemap m\nmaplib a b\nshadow_obj s\ntrace_obj t\nctech cparm 1\nstech cparma 1 1\n\
                    bevel on\nc_interp on\nd_interp on\nbmat u 1\nstep 1\ncurv2 1 2\nsurf 0 1 0 1 1\n\
                    trim 0 1 1\nhole 0 1 1\nscrv 0 1 1\nsp 1\ncon 1 0 1 1 2 0 1 1\ncall a.obj\ncsh -c ls\n";
        assert_eq!(read(&format!("{spec}{triangle}")).unwrap().n_faces(), 1);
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
