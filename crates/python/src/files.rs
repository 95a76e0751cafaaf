//! `load` and `save`: the command line's mesh readers and writers (`cubist-io`).

use std::path::PathBuf;

use pyo3::prelude::*;

use crate::arrays::{Faces, Positions, faces_out, mesh_in, positions_out};
use crate::errors;

/// Reads a mesh file (OBJ, PLY or STL, chosen by the extension) with the readers of the
/// ``cubist`` command line.
///
/// Returns ``(V, F)``: ``V`` float64 of shape ``(n, 3)``, ``F`` int64 of shape ``(m, 3)``,
/// faces counter-clockwise, numbered as in the file (nothing is cleaned or welded).
///
/// Raises ``FileError`` (an ``OSError``) when the file cannot be read or parsed, naming the
/// file and the line or element, and ``InputError`` for an unknown extension.
#[pyfunction]
#[pyo3(signature = (path))]
pub fn load(py: Python<'_>, path: PathBuf) -> PyResult<(Positions<'_>, Faces<'_>)> {
    let mesh = py.detach(|| cubist_io::read_mesh(&path)).map_err(errors::io)?;
    let (positions, faces) = mesh.into_parts();
    Ok((positions_out(py, positions)?, faces_out(py, &faces)?))
}

/// Writes ``V`` (float64, ``(n, 3)``) and ``F`` (int32 or int64, ``(m, 3)``) to a mesh file,
/// the format chosen by the extension (``.obj``, ``.ply`` binary with double coordinates,
/// ``.stl`` binary), as the ``cubist`` command line writes it: to a temporary file renamed
/// into place, so that a failure leaves no half-written file.
///
/// Raises ``InputError`` (a ``ValueError``) for bad arrays or an unknown extension and
/// ``FileError`` (an ``OSError``) when the file cannot be written.
#[pyfunction]
#[pyo3(signature = (path, V, F))]
#[allow(non_snake_case)]
pub fn save(py: Python<'_>, path: PathBuf, V: &Bound<'_, PyAny>, F: &Bound<'_, PyAny>) -> PyResult<()> {
    let mesh = mesh_in("V", V, "F", F)?;
    py.detach(|| cubist_io::write_mesh(&path, &mesh, &cubist_io::WriteOptions::default()))
        .map_err(errors::io)?;
    Ok(())
}
