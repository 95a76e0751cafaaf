//! Mesh reading and writing for cubist: OBJ, PLY and STL in and out of a
//! [`cubist_mesh::TriMesh`], with errors that say which file, where, and what is wrong.
//!
//! This crate sits at the edge of the pipeline: the `cubist` binary reads a scan with
//! [`read_mesh`], the algorithm crates work on the [`TriMesh`], and [`write_mesh`] saves the
//! result. [`read_file`] is the one way every crate reads a file a user names (meshes, configs,
//! histories, label maps): regular files only, never more than their size. [`write_atomically`]
//! is shared by every crate that writes files (histories, caches), and
//! [`remove_stale_temporaries`] cleans up after writers that were killed mid-write.
//!
//! # Formats
//! The format is chosen by the extension, in any case ([`Format::from_path`]):
//!
//! | format | reads | writes |
//! |---|---|---|
//! | `.obj` | `v` and `f` (triangles, polygons fan-triangulated, `v/vt/vn` corners, negative relative indices; every index names a vertex defined above it); the other statements of the spec ignored; text only, and more than a few lines that are no OBJ statement refuse the file | `v` with shortest round-trip `f64` text, `f` |
//! | `.ply` | ascii and binary little/big-endian; `float`/`double` (any scalar) `x y z`; `face` lists `vertex_indices`/`vertex_index` of any integer type; `tristrips` with `-1` restarts; other elements and properties skipped; headers up to 1 MiB, 1024 elements and 1024 properties per element | binary little-endian by default, `double` coordinates, `list uchar uint`; ascii or big-endian on request |
//! | `.stl` | binary and ascii, as an unwelded triangle soup (weld with `cubist_mesh::clean`) | binary by default, ascii on request (`f32`, STL's only precision) |
//!
//! Positions and faces are kept exactly as stored: vertex order and count (unreferenced
//! vertices included) and face order. Writing OBJ or PLY and reading the file back gives
//! bit-identical positions and identical faces. Output bytes depend only on the mesh.
//!
//! Per-format modules ([`obj`], [`ply`], [`stl`]) read from bytes in memory and write to any
//! [`std::io::Write`], for tests and for callers that do not deal in files.
//!
//! # Errors
//! Nothing a file contains makes this crate panic or allocate more than the file can hold, and
//! no path makes it block or read without end: [`read_file`] refuses FIFOs, devices, sockets
//! and directories. Every malformed file gives an [`Error`] whose message starts with the file
//! name and the place (a line for text, an element and byte offset for binary data):
//!
//! ```text
//! stanford-bunny.obj: line 12: face index 40000 out of range (file has 35947 vertices)
//! t.obj: line 3: face index 3 refers to a vertex not yet defined (2 vertices defined so far)
//! scan.obj: line 1: 'ply' is not an OBJ statement (10 of 10 statement lines are not OBJ; is this an OBJ file?)
//! scan.obj: line 11: not text: a NUL byte at column 3
//! scan.ply: line 1028: the vertex element has more than 1024 properties; is this a PLY file?
//! scan.ply: face 17 (byte 2311): unexpected end of data in face 17 (the header declares 500)
//! scan.ply: line 4: header declares 4000000000 vertex elements of at least 12 bytes each, but the 1234 bytes of data hold at most 102
//! part.stl: line 9: expected a number, found '1.0.0'
//! missing.obj: cannot read: no such file or directory
//! pipe.obj: cannot read: it is not a regular file (a FIFO)
//! ```
//!
//! ```
//! use cubist_io::{obj, write_mesh, read_mesh, WriteOptions};
//!
//! let mesh = obj::read_obj(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4 3\n", "tet.obj")?;
//! assert_eq!((mesh.n_vertices(), mesh.n_faces()), (4, 3));
//!
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("tet.ply");
//! write_mesh(&path, &mesh, &WriteOptions::default())?;
//! assert_eq!(read_mesh(&path)?, mesh);
//!
//! let err = obj::read_obj(b"v 0 0 0\nf 1 1 3\n", "bad.obj").unwrap_err();
//! assert_eq!(err.to_string(), "bad.obj: line 2: face index 3 out of range (file has 1 vertices)");
//! let err = obj::read_obj(b"v 0 0 0\nf 1 1 2\nv 1 0 0\n", "late.obj").unwrap_err();
//! assert_eq!(
//!     err.to_string(),
//!     "late.obj: line 2: face index 2 refers to a vertex not yet defined (1 vertices defined so far)"
//! );
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod atomic;
mod error;
mod guard;
pub mod obj;
pub mod ply;
mod read;
pub mod stl;
mod text;

use std::path::Path;

pub use atomic::{remove_stale_temporaries, write_atomically};
use cubist_mesh::TriMesh;
pub use error::{Error, Location, Problem};
pub use guard::FilePlan;
pub use ply::PlyEncoding;
pub use read::read_file;
pub use stl::StlEncoding;

/// A mesh file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Wavefront OBJ (`.obj`).
    Obj,
    /// Stanford PLY (`.ply`).
    Ply,
    /// STL (`.stl`).
    Stl,
}

impl Format {
    /// The format named by the path's extension, ignoring case.
    ///
    /// # Errors
    /// [`Error::UnknownFormat`] for a missing or other extension.
    pub fn from_path(path: &Path) -> Result<Format, Error> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Ok(Format::Obj),
            Some("ply") => Ok(Format::Ply),
            Some("stl") => Ok(Format::Stl),
            _ => Err(Error::UnknownFormat { path: path.to_path_buf() }),
        }
    }

    /// Parses a file's bytes in this format; `name` is used in error messages.
    ///
    /// # Errors
    /// See [`obj::read_obj`], [`ply::read_ply`], [`stl::read_stl`].
    pub fn read(self, bytes: &[u8], name: &str) -> Result<TriMesh, Error> {
        match self {
            Format::Obj => obj::read_obj(bytes, name),
            Format::Ply => ply::read_ply(bytes, name),
            Format::Stl => stl::read_stl(bytes, name),
        }
    }

    /// Writes `mesh` in this format.
    ///
    /// # Errors
    /// The writer's error.
    pub fn write(
        self,
        w: &mut dyn std::io::Write,
        mesh: &TriMesh,
        opts: &WriteOptions,
    ) -> std::io::Result<()> {
        match self {
            Format::Obj => obj::write_obj(w, mesh),
            Format::Ply => ply::write_ply(w, mesh, opts.ply_encoding),
            Format::Stl => stl::write_stl(w, mesh, opts.stl_encoding),
        }
    }
}

/// How [`write_mesh`] encodes the formats that have a choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriteOptions {
    /// PLY encoding; default [`PlyEncoding::BinaryLittleEndian`].
    pub ply_encoding: PlyEncoding,
    /// STL encoding; default [`StlEncoding::Binary`].
    pub stl_encoding: StlEncoding,
}

/// Reads a mesh, choosing the format by the extension.
///
/// The whole file is read into memory first, through [`read_file`]: one `read` call is faster
/// than buffered small reads, and the PLY reader needs the file size to check header counts.
///
/// # Errors
/// [`Error::UnknownFormat`] for an unknown extension (checked before the file is opened);
/// [`Error::Io`] for a missing path, a directory, anything else that is not a regular file
/// (FIFO, device, socket) or a read failure; otherwise the format's parse errors, named with
/// `path` as given.
pub fn read_mesh(path: &Path) -> Result<TriMesh, Error> {
    let format = Format::from_path(path)?;
    let bytes = read_file(path)?;
    format.read(&bytes, &path.display().to_string())
}

/// Checks that `mesh`, read from `path`, has faces: every command but `info` needs a surface,
/// and an empty result must never be written as if it were one.
///
/// # Errors
/// [`Error::NoFaces`] naming the file and what the caller would have done (`action`).
pub fn require_faces(mesh: &TriMesh, path: &Path, action: &'static str) -> Result<(), Error> {
    if mesh.n_faces() == 0 {
        return Err(Error::NoFaces { path: path.to_path_buf(), action });
    }
    Ok(())
}

/// Writes a mesh atomically (see [`write_atomically`]), choosing the format by the extension.
///
/// # Errors
/// [`Error::UnknownFormat`] for an unknown extension (nothing is written); [`Error::Io`] when
/// the file cannot be created, written or renamed.
pub fn write_mesh(path: &Path, mesh: &TriMesh, opts: &WriteOptions) -> Result<(), Error> {
    let format = Format::from_path(path)?;
    write_atomically(path, |w| format.write(w, mesh, opts))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_by_extension_any_case() {
        assert_eq!(Format::from_path(Path::new("a/b.OBJ")).unwrap(), Format::Obj);
        assert_eq!(Format::from_path(Path::new("b.Ply")).unwrap(), Format::Ply);
        assert_eq!(Format::from_path(Path::new("b.stl")).unwrap(), Format::Stl);
        let err = Format::from_path(Path::new("b.off")).unwrap_err();
        assert_eq!(err.to_string(), "b.off: unknown mesh format (expected a .obj, .ply or .stl extension)");
        assert!(Format::from_path(Path::new("noext")).is_err());
    }

    #[test]
    fn missing_path_and_directory() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope.obj");
        let err = read_mesh(&missing).unwrap_err().to_string();
        assert!(err.ends_with("nope.obj: cannot read: no such file or directory"), "{err}");
        let sub = dir.path().join("sub.ply");
        std::fs::create_dir(&sub).unwrap();
        let err = read_mesh(&sub).unwrap_err().to_string();
        assert!(err.ends_with("sub.ply: cannot read: it is a directory"), "{err}");
    }
}
