//! The module's exceptions and how each crate's errors map onto them.
//!
//! `CubistError` is the base of everything the module raises on its own account;
//! `InputError` is also a `ValueError` (a bad array or parameter, the message naming the
//! argument) and `FileError` also an `OSError` (a file that cannot be read, parsed or
//! written, the message naming the file). PyO3's `create_exception!` takes one base, so the
//! two classes with two bases are made with `type(name, bases, namespace)` when the module
//! initialises.

use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

static CUBIST_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INPUT_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static FILE_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// A failure computed without the GIL, turned into a Python exception once it is held again.
#[derive(Debug)]
pub enum Failure {
    /// A bad array or parameter: `InputError` (a `ValueError`).
    Input(String),
    /// A file that cannot be read, parsed or written: `FileError` (an `OSError`).
    File(String),
    /// A computation that failed on valid input: `CubistError`.
    Compute(String),
    /// An exception raised by Python itself (a `KeyboardInterrupt` seen between iterations).
    Python(PyErr),
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> PyErr {
        match f {
            Failure::Input(m) => raise(&INPUT_ERROR, m),
            Failure::File(m) => raise(&FILE_ERROR, m),
            Failure::Compute(m) => raise(&CUBIST_ERROR, m),
            Failure::Python(e) => e,
        }
    }
}

/// `InputError(message)`.
pub fn input_error(message: impl Into<String>) -> PyErr {
    Failure::Input(message.into()).into()
}

fn raise(class: &PyOnceLock<Py<PyType>>, message: String) -> PyErr {
    Python::attach(|py| match class.get(py) {
        Some(c) => PyErr::from_type(c.bind(py).clone(), message),
        // Only reachable before the module finished initialising.
        None => PyException::new_err(message),
    })
}

/// Creates the exception classes and adds them to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let base = class(
        py,
        "CubistError",
        PyTuple::new(py, [py.get_type::<PyException>()])?,
        "Base class of the errors cubist raises.",
    )?;
    let input = class(
        py,
        "InputError",
        PyTuple::new(py, [base.clone(), py.get_type::<PyValueError>()])?,
        "A bad array or parameter; the message names the argument. Also a ValueError.",
    )?;
    let file = class(
        py,
        "FileError",
        PyTuple::new(py, [base.clone(), py.get_type::<PyOSError>()])?,
        "A file that cannot be read, parsed or written; the message names the file. Also an OSError.",
    )?;
    for (name, cell, c) in [
        ("CubistError", &CUBIST_ERROR, base),
        ("InputError", &INPUT_ERROR, input),
        ("FileError", &FILE_ERROR, file),
    ] {
        m.add(name, &c)?;
        // A second initialisation (a re-import in a sub-interpreter) keeps the first classes.
        let _ = cell.set(py, c.unbind());
    }
    Ok(())
}

fn class<'py>(
    py: Python<'py>,
    name: &str,
    bases: Bound<'py, PyTuple>,
    doc: &str,
) -> PyResult<Bound<'py, PyType>> {
    let namespace = PyDict::new(py);
    namespace.set_item("__module__", "cubist")?;
    namespace.set_item("__doc__", doc)?;
    Ok(py.get_type::<PyType>().call1((name, bases, namespace))?.cast_into::<PyType>()?)
}

/// A reader's or writer's error: a path with an unknown extension is a bad argument, anything
/// else is about the file.
pub fn io(e: cubist_io::Error) -> Failure {
    match e {
        cubist_io::Error::UnknownFormat { .. } => Failure::Input(e.to_string()),
        other => Failure::File(other.to_string()),
    }
}

/// A decimation error, with the parameters named as the Python arguments.
pub fn decimate(e: cubist_decimate::Error) -> Failure {
    match e {
        cubist_decimate::Error::NoTarget => {
            Failure::Input("no decimation target: pass faces, ratio or max_error".into())
        }
        cubist_decimate::Error::InvalidParameter { name, value, range } => Failure::Input(format!(
            "{} = {value} is out of range (expected {range})",
            crate::decimate::argument(name)
        )),
        other => Failure::Input(other.to_string()),
    }
}

/// A stylization error: the mesh or the parameters are at fault, except for a factorisation
/// or a non-finite value met during the iteration.
pub fn stylize(e: cubist_stylize::Error) -> Failure {
    use cubist_stylize::Error as E;
    match e {
        E::Factorization(_) | E::NonFinite { .. } => Failure::Compute(format!("stylize: {e}")),
        other => Failure::Input(format!("stylize: {other}")),
    }
}

/// An upsampling error: the history, arrays or parameters do not fit together.
pub fn upsample(e: cubist_upsample::Error) -> Failure {
    Failure::Input(format!("upsample: {e}"))
}

/// A pipeline error, by where it comes from.
pub fn pipeline(e: cubist_pipeline::Error) -> Failure {
    use cubist_pipeline::Error as E;
    match e {
        E::ReadConfig { .. } | E::Io { .. } => Failure::File(e.to_string()),
        E::Mesh(io_error) => io(io_error),
        E::Config { .. } | E::Options(_) => Failure::Input(e.to_string()),
        other => Failure::Compute(other.to_string()),
    }
}
