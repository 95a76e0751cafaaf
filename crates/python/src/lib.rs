//! `cubist` for Python: the decimation, stylization, upsampling and pipeline crates called
//! in-process on numpy arrays, with no file round-trips.
//!
//! Built with maturin (`pip install ./crates/python`); the module's reference is its stub
//! `cubist.pyi`, and its tests are `tests/` (pytest), which compare every function with the
//! `cubist` command line's output for the same input and parameters.
//!
//! Each function is a thin layer: arrays in (`arrays`), keyword options through the crates'
//! own serde `Params` with the TOML tables' field names (`convert`), the crate call with the
//! GIL released, errors mapped onto the module's exceptions (`errors`), arrays and dicts out.
//!
//! ```python
//! import cubist
//! V, F = cubist.load("scan.ply")
//! V2, F2, history = cubist.decimate(V, F, faces=5000)
//! S, report = cubist.stylize(V2, F2, lam=0.3, nonnegative_weights=True)
//! cubist.save("cubic.ply", cubist.upsample(history, V2, S), F)
//! ```

mod arrays;
mod clean;
mod convert;
mod decimate;
mod errors;
mod files;
mod interrupt;
mod run;
mod stylize;
mod upsample;

use std::ffi::CString;

use pyo3::exceptions::PyUserWarning;
use pyo3::prelude::*;

/// The `cubist` binary's allocator, so that the module's calls cost what the command line's
/// do (the workspace's `Cargo.toml` has the measurements); Python's own objects keep
/// Python's allocator.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Issues `message` as a `UserWarning` attributed to the caller.
fn warn(py: Python<'_>, message: &str) -> PyResult<()> {
    let text = CString::new(message.replace('\0', " "))?;
    PyErr::warn(py, &py.get_type::<PyUserWarning>(), &text, 1)
}

/// Cubic stylization of 3D meshes (Liu and Jacobson 2019), hierarchical through progressive
/// meshes: decimate, stylize the coarse mesh, carry the result back to every vertex.
#[pymodule]
#[pyo3(name = "cubist")]
fn cubist_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<decimate::History>()?;
    m.add_function(wrap_pyfunction!(files::load, m)?)?;
    m.add_function(wrap_pyfunction!(files::save, m)?)?;
    m.add_function(wrap_pyfunction!(clean::clean, m)?)?;
    m.add_function(wrap_pyfunction!(decimate::decimate, m)?)?;
    m.add_function(wrap_pyfunction!(stylize::stylize, m)?)?;
    m.add_function(wrap_pyfunction!(upsample::upsample, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    Ok(())
}
