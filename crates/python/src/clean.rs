//! `clean`: the cleaning `cubist decimate` and `cubist stylize` apply to what they read.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{Faces, Positions, faces_out, mesh_in, positions_out};
use crate::convert;

/// Drops degenerate faces, duplicate faces and unreferenced vertices, as the ``cubist``
/// command line does before decimating or stylizing (``stylize`` needs a clean mesh; the
/// functions of this module never clean on their own, so that results stay numbered as the
/// arrays given).
///
/// Returns ``(V2, F2, report)``, ``report`` a dict with the counts removed
/// (``degenerate_faces``, ``duplicate_faces``, ``unreferenced_vertices``, ``welded_vertices``).
#[pyfunction]
#[pyo3(signature = (V, F))]
#[allow(non_snake_case)]
pub fn clean<'py>(
    py: Python<'py>,
    V: &Bound<'py, PyAny>,
    F: &Bound<'py, PyAny>,
) -> PyResult<(Positions<'py>, Faces<'py>, Bound<'py, PyDict>)> {
    let mesh = mesh_in("V", V, "F", F)?;
    let cleaned = py.detach(|| cubist_mesh::clean(&mesh, &cubist_mesh::CleanParams::default()));
    let report = serde_json::to_value(&cleaned.report)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    let report = convert::to_py(py, &report)?.cast_into::<PyDict>()?;
    let (positions, faces) = cleaned.mesh.into_parts();
    Ok((positions_out(py, positions)?, faces_out(py, &faces)?, report))
}
