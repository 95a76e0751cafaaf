//! `upsample`: a deformed coarse mesh carried back to every vertex of the full mesh.

use pyo3::prelude::*;

use crate::arrays::{Positions, faces_in, mesh_error, positions_in, positions_out};
use crate::decimate::History;
use crate::errors::{self, input_error};
use crate::interrupt::interruptible;
use crate::stylize::until_stopped;
use cubist_mesh::TriMesh;

/// Affine progressive-mesh upsampling [Manson and Schaefer 2011], as ``cubist upsample``:
/// undoes the collapses of ``history`` last to first, placing each split's two vertices with
/// the affine map that carries its stencil from ``coarse_V`` to ``deformed_V``.
///
/// ``coarse_V`` is the coarse mesh at rest (the ``V2`` that ``decimate`` returned; ``None``
/// takes the rest positions the history records), ``deformed_V`` its deformed copy (e.g. the
/// ``V2`` of ``stylize``), both float64 ``(n_coarse_vertices, 3)``. ``coarse_F`` is needed
/// only for a history read from a file (one from ``decimate`` holds its coarse faces).
/// ``refine`` full-resolution stylization iterations (cubeness weight ``lam``) follow the
/// upsampling, stopping early once reldV falls below ``refine_tolerance``.
///
/// Returns ``V_full``, float64 ``(n_full_vertices, 3)``, in the full mesh's vertex order (its
/// faces are the ``F`` given to ``decimate``). The GIL is released while it runs; Ctrl-C
/// stops the refinement at the next iteration and raises ``KeyboardInterrupt``.
#[pyfunction]
#[pyo3(signature = (history, coarse_V, deformed_V, coarse_F=None, *, refine=0, refine_tolerance=cubist_pipeline::spec::DEFAULT_REFINE_TOLERANCE, lam=0.2))]
#[allow(non_snake_case, clippy::too_many_arguments)]
pub fn upsample<'py>(
    py: Python<'py>,
    history: &Bound<'py, History>,
    coarse_V: Option<&Bound<'py, PyAny>>,
    deformed_V: &Bound<'py, PyAny>,
    coarse_F: Option<&Bound<'py, PyAny>>,
    refine: usize,
    refine_tolerance: f64,
    lam: f64,
) -> PyResult<Positions<'py>> {
    let history = history.get();
    let h = &history.inner;
    let rest = match coarse_V {
        Some(v) => positions_in("coarse_V", v)?,
        None => h
            .coarse_positions()
            .ok_or_else(|| input_error("coarse_V: the history records no coarse rest positions; pass them"))?
            .to_vec(),
    };
    let deformed = positions_in("deformed_V", deformed_V)?;
    for (name, n) in [("coarse_V", rest.len()), ("deformed_V", deformed.len())] {
        if n != h.n_coarse_vertices() {
            return Err(input_error(format!(
                "{name} has {n} vertices, but the history's coarse mesh has {}",
                h.n_coarse_vertices()
            )));
        }
    }
    let faces = match (coarse_F, &history.coarse_faces) {
        (Some(f), _) => faces_in("coarse_F", f, rest.len())?,
        (None, Some(f)) => f.clone(),
        (None, None) => {
            return Err(input_error(
                "coarse_F: a history read from a file holds no coarse faces; pass the F2 of the decimation",
            ));
        }
    };
    let coarse = TriMesh::new(rest, faces).map_err(|e| mesh_error("coarse_V", e))?;
    if let Some((vi, axis, x)) = deformed
        .iter()
        .enumerate()
        .find_map(|(vi, p)| p.iter().position(|x| !x.is_finite()).map(|axis| (vi, axis, p[axis])))
    {
        return Err(input_error(format!(
            "deformed_V: vertex {vi} has a non-finite coordinate {x} (axis {axis})"
        )));
    }
    if !(refine_tolerance.is_finite() && refine_tolerance > 0.0) {
        return Err(input_error(format!("refine_tolerance must be finite and > 0, got {refine_tolerance}")));
    }
    let out = py
        .detach(|| cubist_upsample::upsample(h, &coarse, &deformed, &Default::default(), &mut |_, _| {}))
        .map_err(errors::upsample)?;
    if refine == 0 {
        return positions_out(py, out.positions);
    }
    // The refinement as `cubist upsample --refine` and the pipeline's refine stage run it.
    let full_rest = h.full_mesh(&coarse).map_err(|e| input_error(format!("history: {e}")))?;
    let spec = cubist_pipeline::spec::RefineSpec { iterations: refine, tolerance: refine_tolerance };
    let params = spec.params(&cubist_stylize::Params { lambda: lam, ..cubist_stylize::Params::default() });
    let refined = interruptible(py, |stop| {
        cubist_pipeline::stages::refine(&full_rest, &out.positions, &params, &mut until_stopped(stop))
            .map_err(errors::stylize)
    })?;
    positions_out(py, refined.positions)
}
