//! Stanford PLY: reading through ply-rs-bw's typed element readers, and writing.
//!
//! # What is accepted
//! - `ascii`, `binary_little_endian` and `binary_big_endian` files.
//! - A `vertex` element with scalar `x`, `y`, `z` of any type (`float` and `double` in
//!   practice); its other properties (normals, colours, quality) are skipped.
//! - Faces as a `face` element with a list property `vertex_indices` or `vertex_index` of any
//!   integer count and index type; polygons are fan-triangulated around their first corner.
//! - Faces as a `tristrips` element (list property `vertex_indices`, `-1` restarts a strip,
//!   every other triangle flips its corner order to keep one winding). Strips join their pieces
//!   with repeated indices; the zero-area triangles that produces are connectivity of the
//!   encoding, not of the surface, and are not emitted (see [`decode_strip`]).
//! - Any other element or property is skipped.
//!
//! # Untrusted counts
//! Header counts are checked against the bytes that follow before anything is allocated: each
//! element has a smallest possible encoded size (its scalars, plus the count fields of its
//! lists, in binary; two characters per property in ascii), and `count * size` must fit in what
//! is left. A header claiming billions of faces therefore fails at once, naming the element and
//! how many could fit, instead of reserving gigabytes. Buffers are then reserved only for what
//! the file can hold: positions for the vertices counted, triangles for as many as the bytes
//! left can encode (see `faces_to_reserve`).
//!
//! # Header caps
//! ply-rs-bw would parse any header it is given, and work per element grows with the number of
//! properties. Before it sees anything, one linear pass over the header lines finds
//! `end_header` and stops at the first of: [`MAX_HEADER_BYTES`] (1 MiB) of header without it,
//! more than [`MAX_PROPERTIES`] (1024) properties in one element, more than [`MAX_ELEMENTS`]
//! (1024) elements, or a name declared twice. ply-rs-bw then parses only the lines before that
//! point, so a malformed earlier line is still named first, and the cap's error names its line
//! (`scan.ply: line 1028: the vertex element has more than 1024 properties; is this a PLY
//! file?`). Real headers are a few kilobytes with a few dozen properties; with the caps, a
//! 40,000-property or 4.5 MB header fails in milliseconds instead of parsing for minutes.
//!
//! # Who decodes what
//! ply-rs-bw parses every header and every ascii payload, through typed [`PropertyAccess`]
//! records (one small record per element, straight into the flat buffers; its generic
//! `DefaultElement` maps are about ten times slower). Binary payloads are decoded directly
//! from the layout ply-rs-bw parsed (`BinaryLayout`): on the million-face benchmark mesh the
//! typed records cost about 35x the CPU time of a plain `fs::read` of the file here, against a
//! budget of 10x; the direct decoder reads it in about 8x. [`read_ply_reference`] keeps the
//! typed path for binary too, and the tests check both agree on every fixture and on every
//! mutated file of the property test.

use std::collections::{HashMap, HashSet};
use std::io::{Cursor, ErrorKind, Write};

use cubist_mesh::TriMesh;
use ply_rs_bw::parser::{ParseError, Parser, Reader};
use ply_rs_bw::ply::{
    BeginList, ElementDef, Encoding, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType,
};

use crate::error::lower_first;
use crate::text::is_blank;
use crate::{Error, Location, Problem};

/// Names under which a face element stores its corner list.
const INDEX_LIST_NAMES: [&str; 2] = ["vertex_indices", "vertex_index"];

/// Encoding of a written PLY file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlyEncoding {
    /// Human-readable text; positions with the shortest round-trip representation.
    Ascii,
    /// Binary, little-endian: the default, what nearly every tool writes and reads fastest.
    #[default]
    BinaryLittleEndian,
    /// Binary, big-endian (for old tools; read back as exactly as little-endian).
    BinaryBigEndian,
}

/// Reads a PLY file from memory. `name` is used in error messages.
///
/// # Errors
/// [`Error::Empty`] for an empty file; [`Error::Parse`] naming the header line or the element
/// (binary: with its byte offset, ascii: its line) for a malformed header, counts the data cannot
/// hold, truncated data, a non-numeric token, a non-finite coordinate, a face with fewer than
/// three corners or an index out of range.
pub fn read_ply(bytes: &[u8], name: &str) -> Result<TriMesh, Error> {
    read_ply_with(bytes, name, Decoder::Direct)
}

/// [`read_ply`] with ply-rs-bw's typed element readers for binary payloads too, instead of
/// the direct decoder. The same result, about five times slower; kept as the reference the
/// direct decoder is tested against and measured beside in the benchmark.
///
/// # Errors
/// As [`read_ply`].
#[doc(hidden)]
pub fn read_ply_reference(bytes: &[u8], name: &str) -> Result<TriMesh, Error> {
    read_ply_with(bytes, name, Decoder::Typed)
}

/// How binary payloads are decoded (ascii always goes through ply-rs-bw).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Decoder {
    /// [`BinaryLayout`]: the layout ply-rs-bw parsed, decoded straight from the bytes.
    Direct,
    /// ply-rs-bw's `read_*_endian_element` with [`VertexRecord`] and [`ListRecord`].
    Typed,
}

fn read_ply_with(bytes: &[u8], name: &str, decoder: Decoder) -> Result<TriMesh, Error> {
    if is_blank(bytes) {
        return Err(Error::Empty { file: name.to_owned() });
    }
    // ply-rs-bw sees at most the header the scan accepted, so its work is bounded by the caps.
    let scan = HeaderLines::scan(bytes, name);
    let mut reader = Reader::new(Cursor::new(&bytes[..scan.limit]));
    let header = match Parser::<SkipRecord>::new().read_header(&mut reader) {
        Ok(header) => header,
        Err(e) => {
            return Err(match scan.stop {
                // Running out of the bytes it was given means the problem is where the scan
                // stopped; any other error is on an earlier line.
                Some(stop) if e.kind() == ErrorKind::UnexpectedEof => stop,
                _ => invalid(name, e.line().unwrap_or(1), describe(&e)),
            });
        }
    };
    // The scan stops before any `end_header`, so ply-rs-bw cannot have found one; should the two
    // ever disagree, the scan's finding still stands.
    if let Some(stop) = scan.stop {
        return Err(stop);
    }
    let header_lines = scan.lines;
    // The cursor stops right after `end_header\n`, inside `bytes`, so this fits a usize.
    let header_len = usize::try_from(reader.get_ref().position()).unwrap_or(bytes.len());
    let data = bytes.get(header_len..).unwrap_or_default();

    let Some(vertex_def) = header.elements.get("vertex") else {
        return Err(invalid(name, 1, "the header declares no vertex element".to_owned()));
    };
    for axis in ["x", "y", "z"] {
        match vertex_def.properties.get(axis).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(_)) => {}
            Some(PropertyType::List(..)) => {
                return Err(invalid(
                    name,
                    header_lines.element_line("vertex"),
                    format!("vertex property {axis} is a list, not a number"),
                ));
            }
            None => {
                return Err(invalid(
                    name,
                    header_lines.element_line("vertex"),
                    format!("the vertex element has no property {axis}"),
                ));
            }
        }
    }
    for def in header.elements.values() {
        if def.name == "face" || def.name == "tristrips" {
            check_index_list(def).map_err(|m| invalid(name, header_lines.element_line(&def.name), m))?;
        }
    }
    check_counts(&header.elements, header.encoding, data.len(), name, &header_lines)?;

    let n_vertices = vertex_def.count;
    let mut payload = Payload {
        name,
        data,
        header_len: header_len as u64,
        encoding: header.encoding,
        pos: 0,
        line: 1 + bytes[..header_len.min(bytes.len())].iter().filter(|&&b| b == b'\n').count(),
        element_start: 0,
        element_line: 0,
    };
    // Bounded by `check_counts`: the file holds at least this many vertices' bytes.
    let mut positions: Vec<[f64; 3]> = Vec::with_capacity(n_vertices);
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut corners: Vec<i64> = Vec::with_capacity(16);

    let direct = decoder == Decoder::Direct && header.encoding != Encoding::Ascii;
    for def in header.elements.values() {
        if direct {
            payload.decode_binary(def, n_vertices, &mut positions, &mut faces, &mut corners)?;
            continue;
        }
        match def.name.as_str() {
            "vertex" => {
                let parser = Parser::<VertexRecord>::new();
                for vi in 0..def.count {
                    let record = payload.read(&parser, def, vi)?;
                    if let Some(&value) = record.p.iter().find(|v| !v.is_finite()) {
                        return Err(payload.error(def, vi, Problem::NonFinite { value }));
                    }
                    positions.push(record.p);
                }
            }
            "face" | "tristrips" => {
                let strips = def.name == "tristrips";
                let parser = Parser::<ListRecord>::new();
                faces.reserve(faces_to_reserve(def, header.encoding, data.len().saturating_sub(payload.pos)));
                for fi in 0..def.count {
                    let record = payload.read(&parser, def, fi)?;
                    corners.clear();
                    record.extend_into(&mut corners);
                    let result = if strips {
                        decode_strip(&corners, n_vertices, &mut faces)
                    } else {
                        fan(&corners, n_vertices, &mut faces)
                    };
                    result.map_err(|problem| payload.error(def, fi, problem))?;
                }
            }
            _ => payload.skip(def)?,
        }
    }
    TriMesh::new(positions, faces).map_err(|source| Error::Mesh { file: name.to_owned(), source })
}

/// Fan-triangulates one polygon after checking its corners.
fn fan(corners: &[i64], n_vertices: usize, faces: &mut Vec<[u32; 3]>) -> Result<(), Problem> {
    if corners.len() < 3 {
        return Err(Problem::TooFewCorners { corners: corners.len() });
    }
    let c0 = vertex_index(corners[0], n_vertices)?;
    let mut prev = vertex_index(corners[1], n_vertices)?;
    for &c in &corners[2..] {
        let next = vertex_index(c, n_vertices)?;
        faces.push([c0, prev, next]);
        prev = next;
    }
    Ok(())
}

/// Decodes one triangle strip with `-1` restarts into faces.
///
/// Within a run `s`, triangle `k` is `(s[k], s[k+1], s[k+2])` for even `k` and
/// `(s[k+1], s[k], s[k+2])` for odd `k`, so all triangles share the first one's winding.
/// Triangles with a repeated index are skipped: strip encoders emit them to turn corners or join
/// runs without a restart, and they have zero area by construction. Runs shorter than three
/// indices encode nothing. Every index, `-1` aside, must be a vertex, also in such runs.
///
/// igea.ply's single strip (373,830 indices, 35,048 restarts) decodes to 268,686 triangles,
/// none degenerate, with one consistent orientation (`tests/real_meshes.rs`).
pub fn decode_strip(strip: &[i64], n_vertices: usize, faces: &mut Vec<[u32; 3]>) -> Result<(), Problem> {
    // Every index must be valid, also in runs too short to make a triangle.
    for &index in strip {
        if index != -1 {
            vertex_index(index, n_vertices)?;
        }
    }
    for run in strip.split(|&i| i == -1) {
        for k in 0..run.len().saturating_sub(2) {
            let a = vertex_index(run[k], n_vertices)?;
            let b = vertex_index(run[k + 1], n_vertices)?;
            let c = vertex_index(run[k + 2], n_vertices)?;
            if a == b || b == c || a == c {
                continue;
            }
            faces.push(if k % 2 == 0 { [a, b, c] } else { [b, a, c] });
        }
    }
    Ok(())
}

/// A 0-based PLY index checked against the vertex count.
fn vertex_index(index: i64, n_vertices: usize) -> Result<u32, Problem> {
    match u32::try_from(index) {
        Ok(vi) if (vi as usize) < n_vertices => Ok(vi),
        _ => Err(Problem::IndexOutOfRange { index, n_vertices }),
    }
}

/// Checks that a face or strip element has an integer corner list.
fn check_index_list(def: &ElementDef) -> Result<(), String> {
    let names: &[&str] = if def.name == "tristrips" { &INDEX_LIST_NAMES[..1] } else { &INDEX_LIST_NAMES };
    let Some(prop) = names.iter().find_map(|n| def.properties.get(*n)) else {
        return Err(format!("the {} element has no list property {}", def.name, names.join(" or ")));
    };
    match &prop.data_type {
        PropertyType::List(count, item) if is_integer(count) && is_integer(item) => Ok(()),
        other => {
            Err(format!("{} {} must be a list of integers, not {}", def.name, prop.name, type_name(other)))
        }
    }
}

fn is_integer(t: &ScalarType) -> bool {
    !matches!(t, ScalarType::Float | ScalarType::Double)
}

fn scalar_name(t: &ScalarType) -> &'static str {
    match t {
        ScalarType::Char => "char",
        ScalarType::UChar => "uchar",
        ScalarType::Short => "short",
        ScalarType::UShort => "ushort",
        ScalarType::Int => "int",
        ScalarType::UInt => "uint",
        ScalarType::Float => "float",
        ScalarType::Double => "double",
    }
}

fn type_name(t: &PropertyType) -> String {
    match t {
        PropertyType::Scalar(s) => scalar_name(s).to_owned(),
        PropertyType::List(c, i) => format!("list {} {}", scalar_name(c), scalar_name(i)),
    }
}

fn scalar_bytes(t: &ScalarType) -> u64 {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

/// Smallest number of bytes one element can occupy.
///
/// Binary: its scalars plus the count field of each list (a list may be empty). Ascii: each
/// property is at least one character followed by one separator (space or newline).
fn min_element_bytes(def: &ElementDef, encoding: Encoding) -> u64 {
    match encoding {
        Encoding::Ascii => 2 * def.properties.len() as u64,
        Encoding::BinaryBigEndian | Encoding::BinaryLittleEndian => def
            .properties
            .values()
            .map(|p| match &p.data_type {
                PropertyType::Scalar(s) => scalar_bytes(s),
                PropertyType::List(count, _) => scalar_bytes(count),
            })
            .sum(),
    }
}

/// How many triangles to reserve for a face element before reading it: its count, but no more
/// than the `remaining` bytes can hold as triangles.
///
/// [`check_counts`] bounds the count by the smallest element, and a face's smallest is an empty
/// list (its count field alone, one byte): reserving `count` triangles of 12 bytes would ask for
/// twelve times the file. A triangle also needs its three indices, so the reservation stays
/// below the file's size. Strips reserve nothing: an empty strip is valid and yields no
/// triangle, so their count says nothing about the faces, and growing as they decode costs
/// only amortised copies.
fn faces_to_reserve(def: &ElementDef, encoding: Encoding, remaining: usize) -> usize {
    if def.name == "tristrips" {
        return 0;
    }
    let corner_bytes = match encoding {
        // Each index is at least one digit and a separator.
        Encoding::Ascii => 2,
        Encoding::BinaryBigEndian | Encoding::BinaryLittleEndian => {
            let item = def.properties.values().find_map(|p| match &p.data_type {
                PropertyType::List(_, item) if is_index_list(&p.name) => Some(scalar_bytes(item)),
                _ => None,
            });
            item.unwrap_or(1)
        }
    };
    let triangle_bytes = (min_element_bytes(def, encoding) + 3 * corner_bytes).max(1);
    let fit = u64::try_from(remaining).unwrap_or(u64::MAX) / triangle_bytes;
    def.count.min(usize::try_from(fit).unwrap_or(usize::MAX))
}

/// Exact size of an element with only scalar properties (binary), for skipping it in one step.
fn fixed_element_bytes(def: &ElementDef) -> Option<u64> {
    def.properties
        .values()
        .map(|p| match &p.data_type {
            PropertyType::Scalar(s) => Some(scalar_bytes(s)),
            PropertyType::List(..) => None,
        })
        .sum()
}

/// Rejects header counts the data cannot hold, before any allocation (see the module doc).
fn check_counts(
    elements: &ply_rs_bw::ply::KeyMap<ElementDef>,
    encoding: Encoding,
    data_len: usize,
    name: &str,
    header_lines: &HeaderLines,
) -> Result<(), Error> {
    // An ascii file's last line may lack its newline.
    let slack = u64::from(encoding == Encoding::Ascii);
    let mut remaining = data_len as u64 + slack;
    for def in elements.values() {
        let min_bytes = min_element_bytes(def, encoding);
        let need = u128::from(min_bytes) * def.count as u128;
        if need > u128::from(remaining) {
            return Err(Error::parse(
                name,
                Location::Line(header_lines.element_line(&def.name)),
                Problem::CountExceedsData {
                    element: def.name.clone(),
                    declared: def.count as u64,
                    min_bytes,
                    remaining: remaining - slack.min(remaining),
                    max_fit: remaining / min_bytes.max(1),
                },
            ));
        }
        // need <= remaining, so it fits a u64.
        remaining -= need as u64;
    }
    Ok(())
}

/// Longest header read, in bytes, `end_header` line included. Real headers, comments and all,
/// are a few kilobytes (the 62 properties of a Gaussian-splat file take 1.5 KB); past this the
/// file is not a mesh a scanner wrote, and the cap keeps ply-rs-bw from parsing megabytes of it.
pub const MAX_HEADER_BYTES: usize = 1 << 20;
/// Most properties one element may declare. Real vertex elements carry a few dozen (position,
/// normal, colours, splat coefficients); each property costs work per element read, so a header
/// declaring tens of thousands is refused before it is parsed.
pub const MAX_PROPERTIES: usize = 1024;
/// Most elements a header may declare. Real files have two to five (`vertex`, `face`, `edge`,
/// `material`); like [`MAX_PROPERTIES`], this bounds the work a header can ask for.
pub const MAX_ELEMENTS: usize = 1024;

/// What [`HeaderLines::scan`] found before ply-rs-bw parses the header.
struct HeaderScan {
    lines: HeaderLines,
    /// How many bytes ply-rs-bw may parse: through the `end_header` line, or up to the line
    /// where the scan stopped.
    limit: usize,
    /// The problem the scan stopped at (a cap, a duplicate name). ply-rs-bw's own error for an
    /// earlier line comes first; this one is reported when it parses up to `limit` and finds
    /// nothing wrong there.
    stop: Option<Error>,
}

/// Line numbers of the header's `element` statements, and a check for duplicate names
/// (ply-rs-bw keeps elements and properties in maps, so a duplicate would silently shift the
/// binary layout instead of failing).
struct HeaderLines {
    /// Element name -> line of its `element` statement. A map for lookups only: nothing
    /// iterates it, so its order reaches no output.
    elements: HashMap<String, usize>,
}

impl HeaderLines {
    /// One pass over the header lines, linear in their length, stopping at `end_header` or at
    /// the first cap ([`MAX_HEADER_BYTES`], [`MAX_PROPERTIES`], [`MAX_ELEMENTS`]) or duplicate.
    fn scan(bytes: &[u8], name: &str) -> HeaderScan {
        let mut lines = HeaderLines { elements: HashMap::new() };
        let mut element = String::new();
        let mut properties: HashSet<Vec<u8>> = HashSet::new();
        let window = &bytes[..bytes.len().min(MAX_HEADER_BYTES + 1)];
        let mut start = 0;
        let mut line = 0;
        let stop = |limit: usize, line: usize, message: String, lines: HeaderLines| HeaderScan {
            lines,
            limit,
            stop: Some(invalid(name, line, message)),
        };
        while start < bytes.len() {
            line += 1;
            let end = match window[start.min(window.len())..].iter().position(|&b| b == b'\n') {
                Some(i) => start + i + 1,
                None => bytes.len(),
            };
            if end > MAX_HEADER_BYTES {
                if line == 1 {
                    // A first line that long cannot be the magic number; say so, as ply-rs-bw
                    // would once it had read the whole line.
                    return stop(0, 1, "expected magic number 'ply'".to_owned(), lines);
                }
                let message = format!(
                    "the header runs past {MAX_HEADER_BYTES} bytes without end_header; is this a PLY file?"
                );
                return stop(start, line, message, lines);
            }
            let mut toks = crate::text::tokens(&bytes[start..end]);
            match toks.next() {
                Some(b"end_header") => return HeaderScan { lines, limit: end, stop: None },
                Some(b"element") => {
                    element = String::from_utf8_lossy(toks.next().unwrap_or_default()).into_owned();
                    if lines.elements.contains_key(&element) {
                        return stop(start, line, format!("element {element} is declared twice"), lines);
                    }
                    if lines.elements.len() == MAX_ELEMENTS {
                        let message = format!(
                            "the header declares more than {MAX_ELEMENTS} elements; is this a PLY file?"
                        );
                        return stop(start, line, message, lines);
                    }
                    lines.elements.insert(element.clone(), line);
                    properties.clear();
                }
                Some(b"property") => {
                    let prop = toks.last().unwrap_or_default();
                    if properties.contains(prop) {
                        let message = format!("property {} is declared twice", String::from_utf8_lossy(prop));
                        return stop(start, line, message, lines);
                    }
                    if properties.len() == MAX_PROPERTIES {
                        let message = format!(
                            "the {element} element has more than {MAX_PROPERTIES} properties; is this a PLY file?"
                        );
                        return stop(start, line, message, lines);
                    }
                    properties.insert(prop.to_vec());
                }
                _ => {}
            }
            start = end;
        }
        // No end_header: ply-rs-bw reports where the file ends.
        HeaderScan { lines, limit: bytes.len(), stop: None }
    }

    fn element_line(&self, element: &str) -> usize {
        self.elements.get(element).copied().unwrap_or(1)
    }
}

/// The payload after the header, read one element at a time.
struct Payload<'a> {
    name: &'a str,
    data: &'a [u8],
    header_len: u64,
    encoding: Encoding,
    /// Offset of the next unread byte in `data`.
    pos: usize,
    /// Ascii: number of the next unread line of the file.
    line: usize,
    /// Offset in `data` of the element read last (binary error locations).
    element_start: usize,
    /// Ascii: line of the element read last.
    element_line: usize,
}

impl<'a> Payload<'a> {
    /// Reads element `index` of `def` into a typed record.
    fn read<E: PropertyAccess>(
        &mut self,
        parser: &Parser<E>,
        def: &ElementDef,
        index: usize,
    ) -> Result<E, Error> {
        self.element_start = self.pos;
        match self.encoding {
            Encoding::Ascii => {
                let Some(text) = self.next_line() else {
                    self.element_line = self.line;
                    return Err(self.error(def, index, self.end_problem(def, index)));
                };
                let text = std::str::from_utf8(text).map_err(|_| {
                    self.error(def, index, Problem::Invalid("the line is not valid utf-8".to_owned()))
                })?;
                parser
                    .read_ascii_element(text, def)
                    .map_err(|e| self.error(def, index, diagnose_ascii(text, &e)))
            }
            Encoding::BinaryBigEndian | Encoding::BinaryLittleEndian => {
                let mut cur = Cursor::new(self.data.get(self.pos..).unwrap_or_default());
                let result = if self.encoding == Encoding::BinaryLittleEndian {
                    parser.read_little_endian_element(&mut cur, def)
                } else {
                    parser.read_big_endian_element(&mut cur, def)
                };
                match result {
                    Ok(record) => {
                        self.pos += cur.position() as usize;
                        Ok(record)
                    }
                    Err(e) if e.kind() == ErrorKind::UnexpectedEof => {
                        Err(self.error(def, index, self.end_problem(def, index)))
                    }
                    Err(e) => Err(self.error(def, index, Problem::Invalid(describe(&e)))),
                }
            }
        }
    }

    /// Decodes every element of `def` from binary data without ply-rs-bw's per-element calls.
    ///
    /// Why: through ply-rs-bw's typed records the million-face benchmark mesh read in about
    /// 30 times the time of a plain `fs::read` on this machine (one record built, one `Vec`
    /// allocated and every property name compared per element), against a budget of 10x. The
    /// layout is still the one ply-rs-bw parsed from the header; this only walks it.
    fn decode_binary(
        &mut self,
        def: &ElementDef,
        n_vertices: usize,
        positions: &mut Vec<[f64; 3]>,
        faces: &mut Vec<[u32; 3]>,
        corners: &mut Vec<i64>,
    ) -> Result<(), Error> {
        let layout = BinaryLayout::new(def, self.encoding == Encoding::BinaryBigEndian);
        let role = match def.name.as_str() {
            "vertex" => Role::Vertex,
            "face" => Role::Face,
            "tristrips" => Role::Strip,
            _ => Role::Skip,
        };
        if role == Role::Skip
            && let Some(size) = fixed_element_bytes(def)
        {
            // `check_counts` proved count * size bytes remain.
            let skip = usize::try_from(size * def.count as u64).unwrap_or(usize::MAX);
            self.pos = self.pos.saturating_add(skip).min(self.data.len());
            return Ok(());
        }
        if role == Role::Face || role == Role::Strip {
            faces.reserve(faces_to_reserve(def, self.encoding, self.data.len().saturating_sub(self.pos)));
        }
        if role == Role::Vertex && self.decode_fixed_vertices(def, &layout, positions)? {
            return Ok(());
        }
        if role == Role::Face && self.decode_simple_faces(def, &layout, n_vertices, faces, corners)? {
            return Ok(());
        }
        let mut p = [0.0f64; 3];
        for index in 0..def.count {
            self.element_start = self.pos;
            corners.clear();
            let data = self.data;
            let end = layout.decode(data, self.pos, &mut p, corners).map_err(|problem| {
                self.error(def, index, problem.unwrap_or_else(|| self.end_problem(def, index)))
            })?;
            self.pos = end;
            let result = match role {
                Role::Vertex => match p.iter().find(|v| !v.is_finite()) {
                    Some(&value) => Err(Problem::NonFinite { value }),
                    None => {
                        positions.push(p);
                        Ok(())
                    }
                },
                Role::Face => fan(corners, n_vertices, faces),
                Role::Strip => decode_strip(corners, n_vertices, faces),
                Role::Skip => Ok(()),
            };
            result.map_err(|problem| self.error(def, index, problem))?;
        }
        Ok(())
    }

    /// Fast path for vertices whose properties are all scalars (a fixed stride): the three
    /// coordinates are read at fixed offsets of each record. Returns `false` when the layout
    /// does not apply.
    fn decode_fixed_vertices(
        &mut self,
        def: &ElementDef,
        layout: &BinaryLayout,
        positions: &mut Vec<[f64; 3]>,
    ) -> Result<bool, Error> {
        let Some(stride) = fixed_element_bytes(def) else { return Ok(false) };
        let mut axes: [Option<(usize, FloatReader)>; 3] = [None; 3];
        let mut offset = 0usize;
        for field in &layout.fields {
            if let Field::Scalar { ty, axis } = field {
                if let Some(axis) = *axis {
                    axes[axis] = Some((offset, float_reader(ty, layout.big_endian)));
                }
                offset += scalar_bytes(ty) as usize;
            }
        }
        let [Some((ox, rx)), Some((oy, ry)), Some((oz, rz))] = axes else { return Ok(false) };
        let stride = stride as usize;
        // `check_counts` proved the bytes are there; `get` keeps it a checked fact.
        let Some(records) = self.data.get(self.pos..).and_then(|rest| rest.get(..stride * def.count)) else {
            return Ok(false);
        };
        let offsets = [ox, oy, oz];
        let types: Vec<&ScalarType> = ["x", "y", "z"]
            .iter()
            .filter_map(|a| match def.properties.get(*a).map(|p| &p.data_type) {
                Some(PropertyType::Scalar(ty)) => Some(ty),
                _ => None,
            })
            .collect();
        // The two layouts real scans use get a loop the compiler can inline; others read
        // through per-axis function pointers.
        let result = match (types.as_slice(), layout.big_endian) {
            ([ScalarType::Double, ScalarType::Double, ScalarType::Double], false) => {
                let read = |b: &[u8]| {
                    let mut raw = [0u8; 8];
                    raw.copy_from_slice(&b[..8]);
                    f64::from_le_bytes(raw)
                };
                fixed_records(records, stride, offsets, [read, read, read], positions)
            }
            ([ScalarType::Float, ScalarType::Float, ScalarType::Float], false) => {
                let read = |b: &[u8]| {
                    let mut raw = [0u8; 4];
                    raw.copy_from_slice(&b[..4]);
                    f64::from(f32::from_le_bytes(raw))
                };
                fixed_records(records, stride, offsets, [read, read, read], positions)
            }
            _ => fixed_records(records, stride, offsets, [rx, ry, rz], positions),
        };
        if let Err((vi, value)) = result {
            self.element_start = self.pos + vi * stride;
            return Err(self.error(def, vi, Problem::NonFinite { value }));
        }
        self.pos += stride * def.count;
        Ok(true)
    }

    /// Fast path for the layout nearly every writer uses: a face element with nothing but a
    /// `uchar`-counted list of `int` or `uint` corners. Returns `false` when it does not apply.
    fn decode_simple_faces(
        &mut self,
        def: &ElementDef,
        layout: &BinaryLayout,
        n_vertices: usize,
        faces: &mut Vec<[u32; 3]>,
        corners: &mut Vec<i64>,
    ) -> Result<bool, Error> {
        let read: fn(&[u8]) -> i64 = match layout.fields.as_slice() {
            [Field::List { count: ScalarType::UChar, item, corners: true }] => {
                match (item, layout.big_endian) {
                    (ScalarType::Int, false) => |b| i64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    (ScalarType::Int, true) => |b| i64::from(i32::from_be_bytes([b[0], b[1], b[2], b[3]])),
                    (ScalarType::UInt, false) => |b| i64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    (ScalarType::UInt, true) => |b| i64::from(u32::from_be_bytes([b[0], b[1], b[2], b[3]])),
                    _ => return Ok(false),
                }
            }
            _ => return Ok(false),
        };
        let data = self.data;
        let mut pos = self.pos;
        for fi in 0..def.count {
            self.element_start = pos;
            let n = match data.get(pos) {
                Some(&n) => usize::from(n),
                None => return Err(self.error(def, fi, self.end_problem(def, fi))),
            };
            let Some(list) = data.get(pos + 1..pos + 1 + 4 * n) else {
                return Err(self.error(def, fi, self.end_problem(def, fi)));
            };
            // Triangles in range take the short way; anything else (polygons, bad indices) goes
            // through `fan`, which also builds the error.
            let (a, b, c) =
                if n == 3 { (read(&list[0..]), read(&list[4..]), read(&list[8..])) } else { (-1, -1, -1) };
            let in_range = |i: i64| (0..n_vertices as i64).contains(&i);
            let result = if n == 3 && in_range(a) && in_range(b) && in_range(c) {
                // In range of a u32 vertex count, checked just above.
                faces.push([a as u32, b as u32, c as u32]);
                Ok(())
            } else {
                corners.clear();
                corners.extend(list.chunks_exact(4).map(read));
                fan(corners, n_vertices, faces)
            };
            result.map_err(|problem| self.error(def, fi, problem))?;
            pos += 1 + 4 * n;
        }
        self.pos = pos;
        Ok(true)
    }

    /// Skips every element of `def`.
    fn skip(&mut self, def: &ElementDef) -> Result<(), Error> {
        if def.properties.is_empty() {
            return Ok(());
        }
        match self.encoding {
            Encoding::Ascii => {
                for index in 0..def.count {
                    self.element_start = self.pos;
                    if self.next_line().is_none() {
                        self.element_line = self.line;
                        return Err(self.error(def, index, self.end_problem(def, index)));
                    }
                }
                Ok(())
            }
            Encoding::BinaryBigEndian | Encoding::BinaryLittleEndian => match fixed_element_bytes(def) {
                Some(size) => {
                    // `check_counts` proved count * size bytes remain.
                    let skip = usize::try_from(size * def.count as u64).unwrap_or(usize::MAX);
                    self.pos = self.pos.saturating_add(skip).min(self.data.len());
                    Ok(())
                }
                None => {
                    let parser = Parser::<SkipRecord>::new();
                    for index in 0..def.count {
                        self.read(&parser, def, index)?;
                    }
                    Ok(())
                }
            },
        }
    }

    /// Ascii: the next non-blank line, recording its number.
    fn next_line(&mut self) -> Option<&'a [u8]> {
        loop {
            let data: &'a [u8] = self.data;
            let rest = data.get(self.pos..).filter(|r| !r.is_empty())?;
            let (text, advance) = match rest.iter().position(|&b| b == b'\n') {
                Some(end) => (&rest[..end], end + 1),
                None => (rest, rest.len()),
            };
            self.pos += advance;
            self.element_line = self.line;
            self.line += 1;
            if !is_blank(text) {
                return Some(text);
            }
        }
    }

    fn end_problem(&self, def: &ElementDef, index: usize) -> Problem {
        Problem::UnexpectedEnd { element: def.name.clone(), index, declared: def.count }
    }

    /// An error located at element `index` of `def`, the one read last.
    fn error(&self, def: &ElementDef, index: usize, problem: Problem) -> Error {
        let at = match self.encoding {
            Encoding::Ascii => Location::Line(self.element_line.max(1)),
            Encoding::BinaryBigEndian | Encoding::BinaryLittleEndian => Location::Element {
                element: def.name.clone(),
                index,
                byte: self.header_len + self.element_start as u64,
            },
        };
        Error::parse(self.name, at, problem)
    }
}

/// A clearer problem for an ascii element line ply-rs-bw refused: its grammar accepts only
/// numbers, so name the first token that is not one, or the first non-finite value (`nan` is a
/// number to Rust but not to the grammar), before falling back to its own message.
fn diagnose_ascii(text: &str, e: &ParseError) -> Problem {
    for token in crate::text::tokens(text.as_bytes()) {
        match crate::text::parse_f64(token) {
            None => {
                return Problem::BadToken { expected: "a number", token: crate::error::token_text(token) };
            }
            Some(value) if !value.is_finite() => return Problem::NonFinite { value },
            Some(_) => {}
        }
    }
    Problem::Invalid(describe(e))
}

/// Reads fixed-stride vertex records; `Err((vertex, value))` at the first non-finite coordinate.
#[inline]
fn fixed_records<R: Fn(&[u8]) -> f64>(
    records: &[u8],
    stride: usize,
    offsets: [usize; 3],
    read: [R; 3],
    positions: &mut Vec<[f64; 3]>,
) -> Result<(), (usize, f64)> {
    for (vi, record) in records.chunks_exact(stride).enumerate() {
        let p =
            [read[0](&record[offsets[0]..]), read[1](&record[offsets[1]..]), read[2](&record[offsets[2]..])];
        if !(p[0].is_finite() && p[1].is_finite() && p[2].is_finite()) {
            let value = p.iter().copied().find(|v| !v.is_finite()).unwrap_or(f64::NAN);
            return Err((vi, value));
        }
        positions.push(p);
    }
    Ok(())
}

/// Reads one scalar at the start of a slice as `f64`.
type FloatReader = fn(&[u8]) -> f64;

/// A reader of one scalar type at the start of a slice, as `f64` (for coordinates).
fn float_reader(ty: &ScalarType, big_endian: bool) -> FloatReader {
    macro_rules! reader {
        ($t:ty, $n:literal) => {
            if big_endian {
                |b: &[u8]| {
                    let mut raw = [0u8; $n];
                    raw.copy_from_slice(&b[..$n]);
                    <$t>::from_be_bytes(raw) as f64
                }
            } else {
                |b: &[u8]| {
                    let mut raw = [0u8; $n];
                    raw.copy_from_slice(&b[..$n]);
                    <$t>::from_le_bytes(raw) as f64
                }
            }
        };
    }
    match ty {
        ScalarType::Char => reader!(i8, 1),
        ScalarType::UChar => reader!(u8, 1),
        ScalarType::Short => reader!(i16, 2),
        ScalarType::UShort => reader!(u16, 2),
        ScalarType::Int => reader!(i32, 4),
        ScalarType::UInt => reader!(u32, 4),
        ScalarType::Float => reader!(f32, 4),
        ScalarType::Double => reader!(f64, 8),
    }
}

/// What an element is read for.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Role {
    Vertex,
    Face,
    Strip,
    Skip,
}

/// What to do with one property of a binary element.
enum Field {
    /// A scalar to skip, or coordinate `axis` when `Some`.
    Scalar { ty: ScalarType, axis: Option<usize> },
    /// A list; its items are the corners when `corners`.
    List { count: ScalarType, item: ScalarType, corners: bool },
}

/// The binary layout of one element, taken from ply-rs-bw's parsed header.
struct BinaryLayout {
    fields: Vec<Field>,
    big_endian: bool,
}

impl BinaryLayout {
    fn new(def: &ElementDef, big_endian: bool) -> Self {
        let vertex = def.name == "vertex";
        let fields = def
            .properties
            .values()
            .map(|p| match &p.data_type {
                PropertyType::Scalar(ty) => Field::Scalar {
                    ty: ty.clone(),
                    axis: if vertex { ["x", "y", "z"].iter().position(|a| *a == p.name) } else { None },
                },
                PropertyType::List(count, item) => Field::List {
                    count: count.clone(),
                    item: item.clone(),
                    corners: !vertex && is_index_list(&p.name),
                },
            })
            .collect();
        Self { fields, big_endian }
    }

    /// Decodes one element starting at `pos`; returns the offset after it. `Err(None)` when the
    /// data ends inside the element.
    #[inline]
    fn decode(
        &self,
        data: &[u8],
        mut pos: usize,
        p: &mut [f64; 3],
        corners: &mut Vec<i64>,
    ) -> Result<usize, Option<Problem>> {
        for field in &self.fields {
            match field {
                Field::Scalar { ty, axis } => {
                    let size = scalar_bytes(ty) as usize;
                    if let Some(axis) = *axis {
                        p[axis] = self.scalar(data, pos, ty).ok_or(None)?;
                    } else if data.len() < pos + size {
                        return Err(None);
                    }
                    pos += size;
                }
                Field::List { count, item, corners: is_corners } => {
                    let n = self.scalar(data, pos, count).ok_or(None)?;
                    pos += scalar_bytes(count) as usize;
                    if n < 0.0 {
                        return Err(Some(Problem::Invalid(format!("negative list length {n}"))));
                    }
                    // n is an integer below 2^32: exact in f64 and in usize on 64-bit targets.
                    let n = n as usize;
                    let size = scalar_bytes(item) as usize;
                    let end = n.checked_mul(size).and_then(|b| b.checked_add(pos)).ok_or(None)?;
                    if end > data.len() {
                        return Err(None);
                    }
                    if *is_corners {
                        for k in 0..n {
                            let value = self.scalar(data, pos + k * size, item).ok_or(None)?;
                            // Integer types only (checked in the header): exact.
                            corners.push(value as i64);
                        }
                    }
                    pos = end;
                }
            }
        }
        Ok(pos)
    }

    /// A scalar of type `ty` at `pos` as `f64` (exact for every PLY type), `None` past the end.
    #[inline]
    fn scalar(&self, data: &[u8], pos: usize, ty: &ScalarType) -> Option<f64> {
        macro_rules! get {
            ($t:ty, $n:literal) => {{
                let raw: [u8; $n] = data.get(pos..pos + $n)?.try_into().ok()?;
                if self.big_endian { <$t>::from_be_bytes(raw) } else { <$t>::from_le_bytes(raw) }
            }};
        }
        Some(match ty {
            ScalarType::Char => f64::from(get!(i8, 1)),
            ScalarType::UChar => f64::from(get!(u8, 1)),
            ScalarType::Short => f64::from(get!(i16, 2)),
            ScalarType::UShort => f64::from(get!(u16, 2)),
            ScalarType::Int => f64::from(get!(i32, 4)),
            ScalarType::UInt => f64::from(get!(u32, 4)),
            ScalarType::Float => f64::from(get!(f32, 4)),
            ScalarType::Double => get!(f64, 8),
        })
    }
}

fn invalid(name: &str, line: usize, message: String) -> Error {
    Error::parse(name, Location::Line(line), Problem::Invalid(message))
}

/// ply-rs-bw's message in the crate's style: first line only, without its `Line N:` prefix
/// (the location is ours), lower-case, no final period.
fn describe(e: &ParseError) -> String {
    let text = e.to_string();
    let text = match text.strip_prefix("Line ").and_then(|rest| rest.split_once(": ")) {
        Some((_, message)) => message.to_owned(),
        None => text,
    };
    let first = text.lines().next().unwrap_or_default().trim();
    lower_first(first.trim_end_matches('.'))
}

/// A vertex: `x`, `y`, `z` of whatever scalar type the file uses, converted exactly to `f64`
/// (every PLY scalar type is a subset of `f64`).
#[derive(Default)]
struct VertexRecord {
    p: [f64; 3],
}

impl VertexRecord {
    fn set(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        let axis = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return PropertyAccessResult::Ignored,
        };
        self.p[axis] = value;
        PropertyAccessResult::Set
    }
}

impl PropertyAccess for VertexRecord {
    fn new() -> Self {
        Self::default()
    }
    fn set_char(&mut self, name: &str, value: i8) -> PropertyAccessResult {
        self.set(name, f64::from(value))
    }
    fn set_uchar(&mut self, name: &str, value: u8) -> PropertyAccessResult {
        self.set(name, f64::from(value))
    }
    fn set_short(&mut self, name: &str, value: i16) -> PropertyAccessResult {
        self.set(name, f64::from(value))
    }
    fn set_ushort(&mut self, name: &str, value: u16) -> PropertyAccessResult {
        self.set(name, f64::from(value))
    }
    fn set_int(&mut self, name: &str, value: i32) -> PropertyAccessResult {
        self.set(name, f64::from(value))
    }
    fn set_uint(&mut self, name: &str, value: u32) -> PropertyAccessResult {
        self.set(name, f64::from(value))
    }
    fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        self.set(name, f64::from(value))
    }
    fn set_double(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        self.set(name, value)
    }
}

/// The integer type of a corner list, to know which buffer of [`ListRecord`] holds it.
#[derive(Default, Clone, Copy)]
enum ListKind {
    #[default]
    None,
    Char,
    UChar,
    Short,
    UShort,
    Int,
    UInt,
}

/// A face or strip: its corner list, filled in place by the parser in the file's own integer
/// type (one buffer per type, since [`BeginList::Fill`] needs a `Vec` of exactly that type).
#[derive(Default)]
struct ListRecord {
    kind: ListKind,
    i8s: Vec<i8>,
    u8s: Vec<u8>,
    i16s: Vec<i16>,
    u16s: Vec<u16>,
    i32s: Vec<i32>,
    u32s: Vec<u32>,
}

impl ListRecord {
    fn extend_into(&self, out: &mut Vec<i64>) {
        match self.kind {
            ListKind::None => {}
            ListKind::Char => out.extend(self.i8s.iter().map(|&v| i64::from(v))),
            ListKind::UChar => out.extend(self.u8s.iter().map(|&v| i64::from(v))),
            ListKind::Short => out.extend(self.i16s.iter().map(|&v| i64::from(v))),
            ListKind::UShort => out.extend(self.u16s.iter().map(|&v| i64::from(v))),
            ListKind::Int => out.extend(self.i32s.iter().map(|&v| i64::from(v))),
            ListKind::UInt => out.extend(self.u32s.iter().map(|&v| i64::from(v))),
        }
    }
}

fn is_index_list(name: &str) -> bool {
    INDEX_LIST_NAMES.contains(&name)
}

impl PropertyAccess for ListRecord {
    fn new() -> Self {
        Self::default()
    }
    fn begin_list_char(&mut self, name: &str, _len: usize) -> BeginList<'_, i8> {
        if !is_index_list(name) {
            return BeginList::UseSetter;
        }
        self.kind = ListKind::Char;
        BeginList::Fill(&mut self.i8s)
    }
    fn begin_list_uchar(&mut self, name: &str, _len: usize) -> BeginList<'_, u8> {
        if !is_index_list(name) {
            return BeginList::UseSetter;
        }
        self.kind = ListKind::UChar;
        BeginList::Fill(&mut self.u8s)
    }
    fn begin_list_short(&mut self, name: &str, _len: usize) -> BeginList<'_, i16> {
        if !is_index_list(name) {
            return BeginList::UseSetter;
        }
        self.kind = ListKind::Short;
        BeginList::Fill(&mut self.i16s)
    }
    fn begin_list_ushort(&mut self, name: &str, _len: usize) -> BeginList<'_, u16> {
        if !is_index_list(name) {
            return BeginList::UseSetter;
        }
        self.kind = ListKind::UShort;
        BeginList::Fill(&mut self.u16s)
    }
    fn begin_list_int(&mut self, name: &str, _len: usize) -> BeginList<'_, i32> {
        if !is_index_list(name) {
            return BeginList::UseSetter;
        }
        self.kind = ListKind::Int;
        BeginList::Fill(&mut self.i32s)
    }
    fn begin_list_uint(&mut self, name: &str, _len: usize) -> BeginList<'_, u32> {
        if !is_index_list(name) {
            return BeginList::UseSetter;
        }
        self.kind = ListKind::UInt;
        BeginList::Fill(&mut self.u32s)
    }
}

/// Reads and drops every property (for elements this crate does not use).
struct SkipRecord;

impl PropertyAccess for SkipRecord {
    fn new() -> Self {
        SkipRecord
    }
}

/// Writes `mesh` as PLY: `double` coordinates (no precision lost) and faces as
/// `list uchar uint vertex_indices`, in the given encoding. The output depends only on the mesh.
///
/// # Errors
/// The writer's error.
pub fn write_ply(w: &mut dyn Write, mesh: &TriMesh, encoding: PlyEncoding) -> std::io::Result<()> {
    let format = match encoding {
        PlyEncoding::Ascii => "ascii",
        PlyEncoding::BinaryLittleEndian => "binary_little_endian",
        PlyEncoding::BinaryBigEndian => "binary_big_endian",
    };
    write!(
        w,
        "ply\nformat {format} 1.0\ncomment written by cubist-io\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\nelement face {}\n\
         property list uchar uint vertex_indices\nend_header\n",
        mesh.n_vertices(),
        mesh.n_faces()
    )?;
    // Records are assembled in a 64 KiB chunk and handed over in one call each.
    const CHUNK: usize = 1 << 16;
    let mut buf: Vec<u8> = Vec::with_capacity(CHUNK + 64);
    let flush = |w: &mut dyn Write, buf: &mut Vec<u8>| -> std::io::Result<()> {
        if buf.len() >= CHUNK {
            w.write_all(buf)?;
            buf.clear();
        }
        Ok(())
    };
    match encoding {
        PlyEncoding::Ascii => {
            for p in mesh.positions() {
                writeln!(buf, "{} {} {}", p[0], p[1], p[2])?;
                flush(w, &mut buf)?;
            }
            for f in mesh.faces() {
                writeln!(buf, "3 {} {} {}", f[0], f[1], f[2])?;
                flush(w, &mut buf)?;
            }
        }
        PlyEncoding::BinaryLittleEndian | PlyEncoding::BinaryBigEndian => {
            let le = encoding == PlyEncoding::BinaryLittleEndian;
            for p in mesh.positions() {
                for &c in p {
                    buf.extend_from_slice(&if le { c.to_le_bytes() } else { c.to_be_bytes() });
                }
                flush(w, &mut buf)?;
            }
            for f in mesh.faces() {
                buf.push(3);
                for &i in f {
                    buf.extend_from_slice(&if le { i.to_le_bytes() } else { i.to_be_bytes() });
                }
                flush(w, &mut buf)?;
            }
        }
    }
    w.write_all(&buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_decoding_alternates_and_restarts() {
        let mut faces = Vec::new();
        decode_strip(&[0, 1, 2, 3, -1, 4, 5, 6], 7, &mut faces).unwrap();
        assert_eq!(faces, vec![[0, 1, 2], [2, 1, 3], [4, 5, 6]]);
        // A repeated index joins runs without a restart; its triangles are skipped.
        faces.clear();
        decode_strip(&[0, 1, 2, 2, 3, 3, 4, 5, 6], 7, &mut faces).unwrap();
        assert_eq!(faces, vec![[0, 1, 2], [4, 3, 5], [4, 5, 6]]);
        assert!(decode_strip(&[0, 1, 7], 7, &mut faces).is_err());
        assert!(decode_strip(&[0, 1, -2], 7, &mut faces).is_err());
    }

    /// An ascii header with `n` extra scalar properties on the vertex element, and one vertex.
    fn wide_vertex_file(n: usize) -> Vec<u8> {
        let mut text = String::from("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n");
        text.push_str("property float y\nproperty float z\n");
        for k in 0..n {
            text.push_str(&format!("property uchar extra{k}\n"));
        }
        text.push_str("end_header\n1 2 3");
        text.push_str(&" 0".repeat(n));
        text.push('\n');
        text.into_bytes()
    }

    #[test]
    fn headers_below_the_caps_parse() {
        // 1,000 properties, near the cap: parsed in linear time (cap^2 = 10^6 steps at worst).
        let m = read_ply(&wide_vertex_file(MAX_PROPERTIES - 3), "wide.ply").unwrap();
        assert_eq!(m.positions(), &[[1.0, 2.0, 3.0]]);
    }

    #[test]
    fn headers_past_the_caps_fail_fast() {
        // 40,000 properties: refused at the first past the cap, before ply-rs-bw sees them.
        let err = read_ply(&wide_vertex_file(40_000), "scan.ply").unwrap_err().to_string();
        assert_eq!(
            err,
            "scan.ply: line 1028: the vertex element has more than 1024 properties; is this a PLY file?"
        );
        // A 4.5 MB header of comments without end_header.
        let mut text = String::from("ply\nformat ascii 1.0\n");
        while text.len() < 4_500_000 {
            text.push_str("comment a scanner would never write this much\n");
        }
        let err = read_ply(text.as_bytes(), "scan.ply").unwrap_err().to_string();
        assert_eq!(
            err,
            "scan.ply: line 22797: the header runs past 1048576 bytes without end_header; is this a PLY file?"
        );
        // The same 4.5 MB as one line: too long for the magic number it should start with.
        let err = read_ply(&vec![b'p'; 4_500_000], "scan.ply").unwrap_err().to_string();
        assert_eq!(err, "scan.ply: line 1: expected magic number 'ply'");
        // 40,000 elements.
        let mut text = String::from("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n");
        for k in 0..40_000 {
            text.push_str(&format!("element extra{k} 0\n"));
        }
        let err = read_ply(text.as_bytes(), "scan.ply").unwrap_err().to_string();
        assert_eq!(
            err,
            "scan.ply: line 1028: the header declares more than 1024 elements; is this a PLY file?"
        );
        // A malformed line before the cap is still named first.
        let mut text = String::from("ply\nformat ascii 1.0\nelement vertex 1\nproperty floot x\n");
        text.push_str(&"property float p\n".repeat(2000));
        let err = read_ply(text.as_bytes(), "scan.ply").unwrap_err().to_string();
        assert_eq!(err, "scan.ply: line 4: couldn't parse line");
    }

    #[test]
    fn face_reservation_is_bounded_by_the_bytes() {
        use ply_rs_bw::ply::{Addable, PropertyDef};
        let mut def = ElementDef::new("face".to_owned());
        def.count = 1_000_000;
        def.properties.add(PropertyDef::new(
            "vertex_indices".to_owned(),
            PropertyType::List(ScalarType::UChar, ScalarType::UInt),
        ));
        // A triangle takes a count byte and three 4-byte indices in binary, 8 characters in ascii.
        assert_eq!(faces_to_reserve(&def, Encoding::BinaryLittleEndian, 1300), 100);
        assert_eq!(faces_to_reserve(&def, Encoding::Ascii, 800), 100);
        assert_eq!(faces_to_reserve(&def, Encoding::BinaryBigEndian, usize::MAX), 1_000_000);
        // Empty strips are valid and yield nothing, so their count reserves nothing.
        def.name = "tristrips".to_owned();
        assert_eq!(faces_to_reserve(&def, Encoding::BinaryLittleEndian, 1300), 0);
    }

    #[test]
    fn round_trip_every_encoding() {
        let m = TriMesh::new(
            vec![[0.1, -0.0, 1e-300], [f64::MAX, 5e-324, 2.0], [1.0 / 3.0, -2.5e17, 7.0]],
            vec![[0, 1, 2], [2, 1, 0]],
        )
        .unwrap();
        for encoding in [PlyEncoding::Ascii, PlyEncoding::BinaryLittleEndian, PlyEncoding::BinaryBigEndian] {
            let mut out = Vec::new();
            write_ply(&mut out, &m, encoding).unwrap();
            let back = read_ply(&out, "rt.ply").unwrap();
            let bits = |m: &TriMesh| m.positions().iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&m), bits(&back), "{encoding:?}");
            assert_eq!(m.faces(), back.faces(), "{encoding:?}");
        }
    }
}
