//! `stylize`: cubic stylization with every control of the `[stylize]` table as a keyword.

use std::ops::ControlFlow;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;

use crate::arrays::{Positions, mesh_in, positions_out};
use crate::convert;
use crate::errors::{self, Failure, input_error};
use crate::interrupt::{Stop, interruptible};

/// The observer of a stylization from Python: it stops the run at the end of the first
/// iteration after Ctrl-C.
pub fn until_stopped(stop: &Stop) -> impl FnMut(&cubist_stylize::IterationInfo) -> ControlFlow<()> + '_ {
    move |_| if stop.requested() { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
}

/// Cubic stylization [Liu and Jacobson 2019]: deforms the mesh so that it looks cubic while
/// keeping its details, as ``cubist stylize`` does, with the same defaults (the authors'
/// program's, ``cubist_stylize::Params::default()``).
///
/// ``V`` float64 ``(n, 3)`` and ``F`` int32 or int64 ``(m, 3)``, C-contiguous, a clean mesh
/// (no unreferenced vertices or degenerate faces; see ``clean``). ``lam`` is the cubeness
/// weight lambda, ``>= 0`` (useful 0 to about 1). Every other field of the ``[stylize]``
/// table is a keyword with the same name and form as in TOML, for example
/// ``axis_weights=[1, 1, 0.5]``, ``orientation={"euler_deg": [0, 0, 45]}`` (or a 3x3
/// rotation matrix), ``target="icosahedron"``, ``handles=[0, {"nearest": [x, y, z]}]``,
/// ``regions=[{"select": {"box": {"min": [...], "max": [...]}}, "lambda": 0.0}]``,
/// ``acceleration={"anderson": {"m": 5}}``, ``nonnegative_weights=True`` (recommended on
/// decimated meshes), ``max_iterations``, ``reldv_tolerance``; ``lambda_map`` is a per-vertex
/// lambda (an array of ``n`` values) and ``labels`` per-vertex region labels (``n``
/// non-negative integers).
///
/// Returns ``(V2, report)``: the deformed positions (same vertex order and faces as the
/// input) and a dict of iterations, energies, timings and ``warnings`` (also issued as
/// ``UserWarning``s). The GIL is released while it runs; Ctrl-C stops it at the next
/// iteration and raises ``KeyboardInterrupt``.
#[pyfunction]
#[pyo3(signature = (V, F, lam=0.2, **options))]
#[allow(non_snake_case)]
pub fn stylize<'py>(
    py: Python<'py>,
    V: &Bound<'py, PyAny>,
    F: &Bound<'py, PyAny>,
    lam: f64,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<(Positions<'py>, Bound<'py, PyAny>)> {
    let params = params(lam, options)?;
    params.validate().map_err(errors::stylize)?;
    let mesh = mesh_in("V", V, "F", F)?;
    let out = interruptible(py, |stop| {
        let stylizer = cubist_stylize::Stylizer::new(&mesh, &params).map_err(errors::stylize)?;
        stylizer.run(None, &mut until_stopped(stop)).map_err(errors::stylize)
    })?;
    let mut warnings = params.warnings();
    warnings.extend(out.report.warnings(&params));
    for w in &warnings {
        crate::warn(py, w)?;
    }
    let mut report = serde_json::to_value(&out.report).map_err(|e| Failure::Compute(e.to_string()))?;
    report["warnings"] = serde_json::json!(warnings);
    Ok((positions_out(py, out.positions)?, convert::to_py(py, &report)?))
}

/// `cubist_stylize::Params` from `lam` and the keyword options.
pub fn params(lam: f64, options: Option<&Bound<'_, PyDict>>) -> PyResult<cubist_stylize::Params> {
    let mut map = convert::options("stylize", options)?;
    if map.contains_key("lambda") {
        return Err(input_error("stylize option lambda: pass it as lam= (lambda is a Python keyword)"));
    }
    if !lam.is_finite() {
        return Err(input_error(format!("lam must be a finite number >= 0, got {lam}")));
    }
    map.insert("lambda".into(), Value::from(lam));
    matrix_form(map.get_mut("orientation"));
    if let Some(Value::Array(regions)) = map.get_mut("regions") {
        for region in regions {
            matrix_form(region.get_mut("orientation"));
        }
    }
    convert::params("stylize", map)
}

/// An orientation given as a matrix (an array or nested lists) in the TOML form
/// `{ matrix = [...] }`.
fn matrix_form(orientation: Option<&mut Value>) {
    if let Some(o) = orientation
        && o.is_array()
    {
        *o = serde_json::json!({ "matrix": o.take() });
    }
}
