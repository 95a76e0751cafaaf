//! STL, binary and ascii: reading as a triangle soup, and writing.
//!
//! STL stores every facet with its own three corners, so a read mesh has `3 * facets`
//! vertices and no shared ones. That is what the file says; welding coincident corners is an
//! explicit cleaning step (`cubist_mesh::clean` with `Weld::Exact`), not something a reader
//! should do behind the caller's back.
//!
//! # Why not stl_io
//! The format is small enough that the reader here is shorter than the adapter around
//! `stl_io` would be, and it can name the facet, byte offset or line of a problem (stl_io
//! returns a bare `io::Error`), check the facet count against the file size before
//! iterating, and keep ascii coordinates in `f64`. stl_io remains an oracle in the tests.
//!
//! # Telling binary from ascii
//! A binary file is exactly `84 + 50 * n` bytes where `n` is the count at byte 80; many binary
//! exporters start their 80-byte header with `solid`, so the size decides first. Otherwise a
//! file starting with `solid` is ascii, and anything else of at least 84 bytes is binary (with
//! a count that does not match its size: an error if the facets do not fit, extra trailing
//! bytes are ignored as some exporters pad).

use std::io::Write;

use cubist_mesh::TriMesh;

use crate::error::token_text;
use crate::text::{is_blank, parse_f64};
use crate::{Error, Location, Problem};

/// Size of the binary header (80 bytes of free text and the `u32` facet count).
const HEADER_BYTES: usize = 84;
/// Size of one binary facet: normal and three corners as `f32`, and a `u16` attribute.
const FACET_BYTES: usize = 50;

/// Encoding of a written STL file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StlEncoding {
    /// Binary (the default): compact, and what every tool reads.
    #[default]
    Binary,
    /// Text, with `f32` values (STL's precision) in shortest round-trip form.
    Ascii,
}

/// Reads a binary or ascii STL file from memory as an unwelded triangle soup. `name` is used
/// in error messages.
///
/// # Errors
/// [`Error::Empty`]; [`Error::Parse`] naming the facet and byte (binary) or line (ascii) for
/// truncated data, a facet count the file cannot hold, a non-numeric token, a non-finite
/// coordinate, a loop with fewer than three vertices or broken keywords.
pub fn read_stl(bytes: &[u8], name: &str) -> Result<TriMesh, Error> {
    if is_blank(bytes) {
        return Err(Error::Empty { file: name.to_owned() });
    }
    let declared = declared_facets(bytes);
    let exact_binary =
        declared.is_some_and(|n| (HEADER_BYTES as u64 + FACET_BYTES as u64 * n) == bytes.len() as u64);
    let starts_solid = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .is_some_and(|i| bytes[i..].len() >= 5 && bytes[i..i + 5].eq_ignore_ascii_case(b"solid"));
    if exact_binary || (!starts_solid && declared.is_some()) {
        read_binary(bytes, name)
    } else if starts_solid {
        read_ascii(bytes, name)
    } else {
        Err(Error::parse(
            name,
            Location::Byte(bytes.len() as u64),
            Problem::Invalid(format!(
                "neither ascii stl (no 'solid' at the start) nor binary stl (needs at least {HEADER_BYTES} bytes)"
            )),
        ))
    }
}

fn declared_facets(bytes: &[u8]) -> Option<u64> {
    let count: [u8; 4] = bytes.get(80..84)?.try_into().ok()?;
    Some(u64::from(u32::from_le_bytes(count)))
}

fn read_binary(bytes: &[u8], name: &str) -> Result<TriMesh, Error> {
    let declared = declared_facets(bytes).unwrap_or(0);
    let data = &bytes[HEADER_BYTES.min(bytes.len())..];
    let fit = (data.len() / FACET_BYTES) as u64;
    if declared > fit {
        return Err(Error::parse(
            name,
            Location::Byte(80),
            Problem::CountExceedsData {
                element: "facet".to_owned(),
                declared,
                min_bytes: FACET_BYTES as u64,
                remaining: data.len() as u64,
                max_fit: fit,
            },
        ));
    }
    // declared <= data.len() / 50, so this fits a usize and the file holds it.
    let n = declared as usize;
    let mut positions = Vec::with_capacity(3 * n);
    let mut faces = Vec::with_capacity(n);
    for (fi, facet) in data.chunks_exact(FACET_BYTES).take(n).enumerate() {
        for corner in 0..3 {
            let mut p = [0.0f64; 3];
            for (axis, value) in p.iter_mut().enumerate() {
                let at = 12 + 12 * corner + 4 * axis;
                let raw: [u8; 4] = [facet[at], facet[at + 1], facet[at + 2], facet[at + 3]];
                *value = f64::from(f32::from_le_bytes(raw));
                if !value.is_finite() {
                    return Err(Error::parse(
                        name,
                        Location::Element {
                            element: "facet".to_owned(),
                            index: fi,
                            byte: (HEADER_BYTES + fi * FACET_BYTES) as u64,
                        },
                        Problem::NonFinite { value: *value },
                    ));
                }
            }
            positions.push(p);
        }
        let v0 = u32::try_from(3 * fi).unwrap_or(u32::MAX);
        faces.push([v0, v0 + 1, v0 + 2]);
    }
    TriMesh::new(positions, faces).map_err(|source| Error::Mesh { file: name.to_owned(), source })
}

/// Whitespace tokens of a text with their 1-based line numbers.
struct Tokens<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self) -> Option<(&'a [u8], usize)> {
        let bytes: &'a [u8] = self.bytes;
        while self.pos < bytes.len() && bytes[self.pos].is_ascii_whitespace() {
            if bytes[self.pos] == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
        if self.pos >= bytes.len() {
            return None;
        }
        let start = self.pos;
        while self.pos < bytes.len() && !bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        Some((&bytes[start..self.pos], self.line))
    }

    /// Skips the rest of the current line (a solid's name).
    fn skip_line(&mut self) {
        while self.pos < self.bytes.len() && self.bytes[self.pos] != b'\n' {
            self.pos += 1;
        }
    }
}

fn read_ascii(bytes: &[u8], name: &str) -> Result<TriMesh, Error> {
    let mut toks = Tokens { bytes, pos: 0, line: 1 };
    let err = |line: usize, problem: Problem| Error::parse(name, Location::Line(line), problem);
    let expect = |toks: &mut Tokens, keyword: &'static str, expected: &'static str| -> Result<(), Error> {
        match toks.next() {
            Some((t, _)) if t.eq_ignore_ascii_case(keyword.as_bytes()) => Ok(()),
            Some((t, line)) => Err(err(line, Problem::BadToken { expected, token: token_text(t) })),
            None => Err(err(toks.line, Problem::Missing { expected, what: "file" })),
        }
    };
    let number = |toks: &mut Tokens| -> Result<(f64, usize), Error> {
        match toks.next() {
            Some((t, line)) => match parse_f64(t) {
                Some(v) => Ok((v, line)),
                None => Err(err(line, Problem::BadToken { expected: "a number", token: token_text(t) })),
            },
            None => Err(err(toks.line, Problem::Missing { expected: "a number", what: "file" })),
        }
    };

    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut corners: Vec<[f64; 3]> = Vec::with_capacity(4);
    expect(&mut toks, "solid", "'solid'")?;
    toks.skip_line();
    while let Some((tok, line)) = toks.next() {
        if tok.eq_ignore_ascii_case(b"endsolid") {
            // Its name; a file may hold several solids, all read into one mesh.
            toks.skip_line();
            continue;
        }
        if tok.eq_ignore_ascii_case(b"solid") {
            toks.skip_line();
            continue;
        }
        if !tok.eq_ignore_ascii_case(b"facet") {
            return Err(err(
                line,
                Problem::BadToken { expected: "'facet' or 'endsolid'", token: token_text(tok) },
            ));
        }
        expect(&mut toks, "normal", "'normal'")?;
        // The stored normal is redundant with the winding; it is checked to be numbers only.
        for _ in 0..3 {
            number(&mut toks)?;
        }
        expect(&mut toks, "outer", "'outer'")?;
        expect(&mut toks, "loop", "'loop'")?;
        corners.clear();
        let loop_line = toks.line;
        loop {
            match toks.next() {
                Some((t, _)) if t.eq_ignore_ascii_case(b"vertex") => {
                    let mut p = [0.0; 3];
                    for value in &mut p {
                        let (v, vline) = number(&mut toks)?;
                        if !v.is_finite() {
                            return Err(err(vline, Problem::NonFinite { value: v }));
                        }
                        *value = v;
                    }
                    corners.push(p);
                }
                Some((t, _)) if t.eq_ignore_ascii_case(b"endloop") => break,
                Some((t, tline)) => {
                    return Err(err(
                        tline,
                        Problem::BadToken { expected: "'vertex' or 'endloop'", token: token_text(t) },
                    ));
                }
                None => return Err(err(toks.line, Problem::Missing { expected: "'endloop'", what: "file" })),
            }
        }
        if corners.len() < 3 {
            return Err(err(loop_line, Problem::TooFewCorners { corners: corners.len() }));
        }
        expect(&mut toks, "endfacet", "'endfacet'")?;
        // Fan-triangulate (nearly always exactly one triangle), each facet its own corners.
        for k in 1..corners.len() - 1 {
            let v0 = u32::try_from(positions.len()).unwrap_or(u32::MAX);
            positions.extend_from_slice(&[corners[0], corners[k], corners[k + 1]]);
            faces.push([v0, v0.saturating_add(1), v0.saturating_add(2)]);
        }
    }
    TriMesh::new(positions, faces).map_err(|source| Error::Mesh { file: name.to_owned(), source })
}

/// The unit normal of a face in `f32`, or zero for a degenerate face.
fn facet_normal(p: [[f64; 3]; 3]) -> [f32; 3] {
    let u = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
    let v = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
    let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 && len.is_finite() {
        [(n[0] / len) as f32, (n[1] / len) as f32, (n[2] / len) as f32]
    } else {
        [0.0; 3]
    }
}

/// Writes `mesh` as STL. Positions are rounded to `f32`, STL's only precision (the nearest
/// `f32`; values beyond its range become infinite, which the reader then rejects).
///
/// # Errors
/// The writer's error; [`std::io::ErrorKind::InvalidInput`] for more than `u32::MAX` faces in
/// binary.
pub fn write_stl(w: &mut dyn Write, mesh: &TriMesh, encoding: StlEncoding) -> std::io::Result<()> {
    match encoding {
        StlEncoding::Binary => {
            let count = u32::try_from(mesh.n_faces()).map_err(|_| {
                std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "binary stl holds at most u32::MAX facets",
                )
            })?;
            let mut header = [b' '; 80];
            let title = b"binary stl written by cubist-io";
            header[..title.len()].copy_from_slice(title);
            w.write_all(&header)?;
            w.write_all(&count.to_le_bytes())?;
            let mut buf: Vec<u8> = Vec::with_capacity(FACET_BYTES * 1024);
            for fi in 0..mesh.n_faces() {
                let p = mesh.face_positions(fi);
                for c in facet_normal(p) {
                    buf.extend_from_slice(&c.to_le_bytes());
                }
                for corner in p {
                    for c in corner {
                        buf.extend_from_slice(&(c as f32).to_le_bytes());
                    }
                }
                buf.extend_from_slice(&[0, 0]);
                if buf.len() >= FACET_BYTES * 1023 {
                    w.write_all(&buf)?;
                    buf.clear();
                }
            }
            w.write_all(&buf)
        }
        StlEncoding::Ascii => {
            let mut buf: Vec<u8> = Vec::with_capacity(1 << 16);
            writeln!(buf, "solid cubist")?;
            for fi in 0..mesh.n_faces() {
                let p = mesh.face_positions(fi);
                let n = facet_normal(p);
                writeln!(buf, "facet normal {} {} {}\n outer loop", n[0], n[1], n[2])?;
                for c in p {
                    writeln!(buf, "  vertex {} {} {}", c[0] as f32, c[1] as f32, c[2] as f32)?;
                }
                writeln!(buf, " endloop\nendfacet")?;
                if buf.len() >= (1 << 16) - 512 {
                    w.write_all(&buf)?;
                    buf.clear();
                }
            }
            writeln!(buf, "endsolid cubist")?;
            w.write_all(&buf)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> TriMesh {
        TriMesh::new(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        )
        .unwrap()
    }

    #[test]
    fn round_trip_both_encodings_is_a_soup() {
        let m = tetra();
        for encoding in [StlEncoding::Binary, StlEncoding::Ascii] {
            let mut out = Vec::new();
            write_stl(&mut out, &m, encoding).unwrap();
            let back = read_stl(&out, "t.stl").unwrap();
            assert_eq!(back.n_faces(), 4);
            assert_eq!(back.n_vertices(), 12);
            for fi in 0..4 {
                assert_eq!(back.face_positions(fi), m.face_positions(fi));
            }
        }
    }

    #[test]
    fn binary_starting_with_solid_is_binary() {
        let mut out = Vec::new();
        write_stl(&mut out, &tetra(), StlEncoding::Binary).unwrap();
        out[..5].copy_from_slice(b"solid");
        assert_eq!(read_stl(&out, "t.stl").unwrap().n_faces(), 4);
    }

    #[test]
    fn truncated_binary_names_the_count() {
        let mut out = Vec::new();
        write_stl(&mut out, &tetra(), StlEncoding::Binary).unwrap();
        out.truncate(84 + 50 * 2 + 7);
        let err = read_stl(&out, "t.stl").unwrap_err().to_string();
        assert_eq!(
            err,
            "t.stl: byte 80: header declares 4 facet elements of at least 50 bytes each, but the 107 bytes of data hold at most 2"
        );
    }
}
