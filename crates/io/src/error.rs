//! The crate's error type: every failure names the file, where in it, and what is wrong.

use std::fmt;
use std::path::PathBuf;

/// Where in a file a problem was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// A line of a text format (OBJ, ascii PLY, ascii STL, any PLY header), 1-based.
    Line(usize),
    /// An element of a binary format: element name (`vertex`, `face`, `facet`), its 0-based
    /// index, and the byte offset in the file where it starts.
    Element {
        /// Element name as in the file (`vertex`, `face`, `tristrips`, `facet`).
        element: String,
        /// 0-based index of the element within its kind.
        index: usize,
        /// Byte offset of the element's first byte in the file.
        byte: u64,
    },
    /// A byte offset in the file (binary headers).
    Byte(u64),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(line) => write!(f, "line {line}"),
            Location::Element { element, index, byte } => {
                write!(f, "{element} {index} (byte {byte})")
            }
            Location::Byte(byte) => write!(f, "byte {byte}"),
        }
    }
}

/// What is wrong at a [`Location`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Problem {
    /// A face refers to a vertex past the last one.
    #[error("face index {index} out of range (file has {n_vertices} vertices)")]
    IndexOutOfRange {
        /// The index as written in the file (1-based for OBJ, 0-based for PLY).
        index: i64,
        /// Number of vertices in the file.
        n_vertices: usize,
    },
    /// A negative (relative) OBJ index that points before the first vertex.
    #[error(
        "relative face index {index} reaches before the first vertex ({n_defined} vertices defined so far)"
    )]
    RelativeIndexBeforeStart {
        /// The negative index as written.
        index: i64,
        /// Vertices defined before this line.
        n_defined: usize,
    },
    /// An OBJ face index that names a vertex defined only further down the file: OBJ indices
    /// count the vertices defined above the face, as relative ones do by definition.
    #[error("face index {index} refers to a vertex not yet defined ({n_defined} vertices defined so far)")]
    IndexNotYetDefined {
        /// The index as written.
        index: i64,
        /// Vertices defined before this line.
        n_defined: usize,
    },
    /// Bytes no text file holds, in a text format: the file is binary, or not what its
    /// extension says.
    #[error("not text: {what} at column {column}")]
    NotText {
        /// `a NUL byte` or `invalid utf-8`.
        what: &'static str,
        /// 1-based byte column of the first such byte in its line.
        column: usize,
    },
    /// More OBJ lines than the tolerance start with a word that is no OBJ statement: the file
    /// is not OBJ, even if it is text. Located at the first such line.
    #[error(
        "'{token}' is not an OBJ statement ({unknown} of {lines} statement lines are not OBJ; is this an OBJ file?)"
    )]
    UnknownStatements {
        /// The first line's first word, shortened to 40 characters.
        token: String,
        /// Lines whose first word is not an OBJ statement.
        unknown: usize,
        /// Lines holding a statement (neither blank nor comment), known or not.
        lines: usize,
    },
    /// OBJ indices start at 1; 0 means nothing.
    #[error("face index 0 is invalid (obj indices start at 1)")]
    ZeroIndex,
    /// A face with one or two corners.
    #[error("face has {corners} corners, at least 3 needed")]
    TooFewCorners {
        /// Number of corners found.
        corners: usize,
    },
    /// A NaN or infinite coordinate (also `1e999`, which overflows to infinity).
    #[error("non-finite coordinate {value}")]
    NonFinite {
        /// The value as parsed.
        value: f64,
    },
    /// A token that is not what the grammar needs there.
    #[error("expected {expected}, found '{token}'")]
    BadToken {
        /// What was expected (`a number`, `an integer index`, `'endloop'`).
        expected: &'static str,
        /// The token found, shortened to 40 characters.
        token: String,
    },
    /// A line or file that ends where more was needed.
    #[error("expected {expected}, found the end of the {what}")]
    Missing {
        /// What was expected.
        expected: &'static str,
        /// `line` or `file`.
        what: &'static str,
    },
    /// The data ends inside an element the header declared.
    #[error("unexpected end of data in {element} {index} (the header declares {declared})")]
    UnexpectedEnd {
        /// Element name.
        element: String,
        /// Index of the element being read.
        index: usize,
        /// Count declared by the header.
        declared: usize,
    },
    /// A header count that the remaining bytes cannot possibly hold; found before anything is
    /// allocated for it.
    #[error(
        "header declares {declared} {element} elements of at least {min_bytes} bytes each, but the \
         {remaining} bytes of data hold at most {max_fit}"
    )]
    CountExceedsData {
        /// Element name.
        element: String,
        /// Count declared by the header.
        declared: u64,
        /// Smallest possible size of one element in bytes.
        min_bytes: u64,
        /// Bytes left in the file for this element and those after it.
        remaining: u64,
        /// How many elements could fit: the index at which reading would run out.
        max_fit: u64,
    },
    /// Anything else, in words (header grammar errors, unsupported layouts).
    #[error("{0}")]
    Invalid(String),
}

/// Error of every reading and writing function of this crate.
///
/// Messages are lower-case without a final period and start with the file, then the place,
/// then the problem: `stanford-bunny.obj: line 12: face index 40000 out of range (file has
/// 35947 vertices)`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be opened, read, created or renamed (missing path, a directory,
    /// permissions, disk full).
    #[error("{}: cannot {action}: {}", .path.display(), io_reason(.source))]
    Io {
        /// The path given by the caller.
        path: PathBuf,
        /// What was attempted: `read`, `write`, `create a temporary file beside`, `replace`.
        action: &'static str,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The extension is none of `.obj`, `.ply`, `.stl` (any case).
    #[error("{}: unknown mesh format (expected a .obj, .ply or .stl extension)", .path.display())]
    UnknownFormat {
        /// The path given by the caller.
        path: PathBuf,
    },
    /// The file has no bytes (or only whitespace).
    #[error("{file}: the file is empty")]
    Empty {
        /// File name used in messages.
        file: String,
    },
    /// The content is malformed.
    #[error("{file}: {at}: {problem}")]
    Parse {
        /// File name used in messages.
        file: String,
        /// Where.
        at: Location,
        /// What.
        problem: Problem,
    },
    /// A command would write over a file it reads or over another file it writes (see
    /// [`crate::FilePlan`]).
    #[error("{}: refusing to write the {role} over the {other_role}{} (the same file)", .path.display(),
        if .path == .other { String::new() } else { format!(" {}", .other.display()) })]
    Clobber {
        /// The file that would be written, as given.
        path: PathBuf,
        /// What it would be written as (`report`, `output mesh`).
        role: String,
        /// What the same file already is to the command (`input mesh`, `history`).
        other_role: String,
        /// That file's path as given.
        other: PathBuf,
    },
    /// The file holds no faces, and the command needs a surface (`cubist info` still reports
    /// such a file).
    #[error("{}: the mesh has no faces, so there is nothing to {action}", .path.display())]
    NoFaces {
        /// The file, as given.
        path: PathBuf,
        /// What the command would do with the faces (`decimate`, `stylize`, `draw`).
        action: &'static str,
    },
    /// The buffers were read but the mesh core refused them (more than `u32::MAX` vertices).
    #[error("{file}: {source}")]
    Mesh {
        /// File name used in messages.
        file: String,
        /// The mesh core's error.
        source: cubist_mesh::Error,
    },
}

impl Error {
    /// Builds a [`Error::Parse`].
    pub(crate) fn parse(file: &str, at: Location, problem: Problem) -> Self {
        Error::Parse { file: file.to_owned(), at, problem }
    }

    /// The [`Location`] of a parse error, if this is one (used by tests and tools that point
    /// an editor at the line).
    pub fn location(&self) -> Option<&Location> {
        match self {
            Error::Parse { at, .. } => Some(at),
            _ => None,
        }
    }

    /// The [`Problem`] of a parse error, if this is one.
    pub fn problem(&self) -> Option<&Problem> {
        match self {
            Error::Parse { problem, .. } => Some(problem),
            _ => None,
        }
    }
}

/// The operating system's message in the crate's style: lower-case, without "(os error N)".
fn io_reason(e: &std::io::Error) -> String {
    use std::io::ErrorKind;
    match e.kind() {
        ErrorKind::NotFound => return "no such file or directory".to_owned(),
        ErrorKind::IsADirectory => return "it is a directory".to_owned(),
        ErrorKind::PermissionDenied => return "permission denied".to_owned(),
        _ => {}
    }
    let text = e.to_string();
    let text = match text.find(" (os error") {
        Some(i) => &text[..i],
        None => &text,
    };
    lower_first(text.trim_end_matches('.'))
}

/// Lower-cases the first character, leaving acronyms after it alone.
pub(crate) fn lower_first(s: &str) -> String {
    let mut chars = s.chars();
    match chars.next() {
        Some(c) => c.to_lowercase().chain(chars).collect(),
        None => String::new(),
    }
}

/// A token for an error message: lossy UTF-8, at most 40 characters.
pub(crate) fn token_text(token: &[u8]) -> String {
    let text = String::from_utf8_lossy(token);
    if text.chars().count() > 40 {
        let mut short: String = text.chars().take(40).collect();
        short.push_str("...");
        short
    } else {
        text.into_owned()
    }
}
