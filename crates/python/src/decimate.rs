//! `decimate` and the `History` it returns.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};

use crate::arrays::{Faces, Positions, faces_out, mesh_in, positions_out};
use crate::convert;
use crate::errors::{self, Failure, input_error};

/// The Python argument that sets the decimation parameter `name` (the others keep the
/// parameter's own name).
pub fn argument(name: &str) -> &str {
    match name {
        "target_faces" => "faces",
        "target_ratio" => "ratio",
        "max_error_rel" => "max_error",
        other => other,
    }
}

/// The collapse history of a decimation: every edge collapse in order, enough to carry a
/// deformation of the coarse mesh back to every vertex of the full one (``upsample``).
///
/// ``len(history)`` is the number of collapses. A history made by ``decimate`` also holds the
/// coarse faces and the decimation report; one read by ``History.load`` holds neither (the
/// file records the coarse rest positions, not the faces), so ``upsample`` then needs the
/// coarse faces passed in.
#[pyclass(module = "cubist", frozen, name = "History")]
pub struct History {
    pub(crate) inner: cubist_mesh::History,
    pub(crate) coarse_faces: Option<Vec<[u32; 3]>>,
    report: Option<serde_json::Value>,
}

#[pymethods]
impl History {
    /// Writes the history to ``path`` in the binary format of ``cubist decimate --history``
    /// (versioned, checksummed), through a temporary file renamed into place.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| {
            cubist_io::write_atomically(&path, |w| self.inner.write_to(w).map_err(std::io::Error::other))
                .map_err(|e| Failure::File(format!("{}: cannot write the history: {e}", path.display())))
        })?;
        Ok(())
    }

    /// Reads a history written by ``History.save`` or ``cubist decimate --history``; it is
    /// validated, so a history that loads is safe to replay.
    #[classmethod]
    fn load(_cls: &Bound<'_, PyType>, py: Python<'_>, path: PathBuf) -> PyResult<History> {
        let inner = py.detach(|| {
            let bytes = cubist_io::read_file(&path).map_err(errors::io)?;
            cubist_mesh::History::from_bytes(&bytes)
                .map_err(|e| Failure::File(format!("{}: {e}", path.display())))
        })?;
        Ok(History { inner, coarse_faces: None, report: None })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Vertices of the full mesh (the one decimated).
    #[getter]
    fn n_full_vertices(&self) -> usize {
        self.inner.n_full_vertices()
    }

    /// Faces of the full mesh.
    #[getter]
    fn n_full_faces(&self) -> usize {
        self.inner.n_full_faces()
    }

    /// Vertices of the coarse mesh (after every collapse).
    #[getter]
    fn n_coarse_vertices(&self) -> usize {
        self.inner.n_coarse_vertices()
    }

    /// Faces of the coarse mesh.
    #[getter]
    fn n_coarse_faces(&self) -> usize {
        self.inner.n_coarse_faces()
    }

    /// The coarse mesh's rest positions, float64 ``(n_coarse_vertices, 3)``, or ``None`` when
    /// the history does not record them.
    #[getter]
    fn coarse_positions<'py>(&self, py: Python<'py>) -> PyResult<Option<Positions<'py>>> {
        self.inner.coarse_positions().map(|p| positions_out(py, p.to_vec())).transpose()
    }

    /// The coarse mesh's faces, int64 ``(n_coarse_faces, 3)``, or ``None`` for a history read
    /// from a file.
    #[getter]
    fn coarse_faces<'py>(&self, py: Python<'py>) -> PyResult<Option<Faces<'py>>> {
        self.coarse_faces.as_deref().map(|f| faces_out(py, f)).transpose()
    }

    /// The decimation report (a dict, as ``cubist decimate --report`` writes), or ``None`` for
    /// a history read from a file.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.report.as_ref().map(|r| convert::to_py(py, r)).transpose()
    }

    fn __repr__(&self) -> String {
        format!(
            "History({} collapses: {} vertices, {} faces -> {} vertices, {} faces)",
            self.inner.len(),
            self.inner.n_full_vertices(),
            self.inner.n_full_faces(),
            self.inner.n_coarse_vertices(),
            self.inner.n_coarse_faces()
        )
    }
}

/// Quadric edge-collapse decimation [Garland and Heckbert 1997] with ``cubist decimate``'s
/// guards, recording every collapse.
///
/// ``V`` float64 ``(n, 3)`` and ``F`` int32 or int64 ``(m, 3)``, C-contiguous. Stops at
/// whichever target comes first: ``faces`` (a face count), ``ratio`` (a fraction of the
/// input's faces, in ``(0, 1]``) or ``max_error`` (refuse collapses whose error exceeds this
/// fraction of the bounding-box diagonal); at least one is needed. The other options are the
/// fields of the ``[decimate]`` table, with its defaults: ``lock_boundary=False``,
/// ``boundary_weight=2.0``, ``optimal_placement=True``, ``max_normal_turn_deg=60.0``,
/// ``min_quality=0.1``, ``polish=True``, ``exact_greedy=False``.
///
/// The mesh is decimated as given (``cubist decimate --no-clean``; run ``clean`` first on a
/// mesh with degenerate or duplicate faces), so the history's full mesh is ``(V, F)``.
///
/// Returns ``(V2, F2, history)``: the coarse mesh and its ``History``. A target missed
/// (decimation stopped above it) is a ``UserWarning`` and in ``history.report``.
/// The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (V, F, faces=None, ratio=None, max_error=None, **options))]
#[allow(non_snake_case)]
pub fn decimate<'py>(
    py: Python<'py>,
    V: &Bound<'py, PyAny>,
    F: &Bound<'py, PyAny>,
    faces: Option<usize>,
    ratio: Option<f64>,
    max_error: Option<f64>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<(Positions<'py>, Faces<'py>, History)> {
    let mut map = convert::options("decimate", options)?;
    for long in ["target_faces", "target_ratio", "max_error_rel"] {
        if map.contains_key(long) {
            return Err(input_error(format!("decimate option {long}: pass it as {}=", argument(long))));
        }
    }
    let params = cubist_decimate::Params {
        target_faces: faces,
        target_ratio: ratio,
        max_error_rel: max_error,
        ..convert::params("decimate", std::mem::take(&mut map))?
    };
    params.validate().map_err(errors::decimate)?;
    let mesh = mesh_in("V", V, "F", F)?;
    let mut out =
        py.detach(|| cubist_decimate::decimate(&mesh, &params, &mut |_, _| {})).map_err(errors::decimate)?;
    // With the coarse rest positions a saved history is enough for `cubist upsample`, as the
    // command line's.
    out.history.set_coarse_positions(out.coarse.positions()).map_err(|e| Failure::Compute(e.to_string()))?;
    let shortfall = out.report.shortfall_on(&mesh);
    let mut report = serde_json::to_value(&out.report).map_err(|e| Failure::Compute(e.to_string()))?;
    report["warnings"] = serde_json::json!(shortfall.iter().collect::<Vec<_>>());
    if let Some(s) = &shortfall {
        crate::warn(py, s)?;
    }
    let (positions, coarse_faces) = out.coarse.into_parts();
    let f2 = faces_out(py, &coarse_faces)?;
    let history = History { inner: out.history, coarse_faces: Some(coarse_faces), report: Some(report) };
    Ok((positions_out(py, positions)?, f2, history))
}
