//! numpy arrays in and out: `V` float64 `(n, 3)`, `F` integer `(m, 3)`, both C-contiguous.
//!
//! The crates own their buffers (`TriMesh` holds `Vec`s), so an input array is copied once,
//! with one `memcpy` for positions and one checked conversion for faces; nothing is copied
//! on the way out: a result's `Vec` becomes the array's memory.

use numpy::ndarray::Array2;
use numpy::{
    Element, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods, dtype,
};
use pyo3::prelude::*;

use crate::errors::input_error;
use cubist_mesh::TriMesh;

/// A float64 `(n, 3)` positions array handed to Python.
pub type Positions<'py> = Bound<'py, PyArray2<f64>>;
/// An int64 `(m, 3)` faces array handed to Python.
pub type Faces<'py> = Bound<'py, PyArray2<i64>>;

/// The array behind `obj`, checked to be two-dimensional with three columns and
/// C-contiguous; `what` names the argument and the expected dtype in messages.
fn table<'a, 'py>(
    name: &str,
    what: &str,
    obj: &'a Bound<'py, PyAny>,
) -> PyResult<&'a Bound<'py, PyUntypedArray>> {
    let array = obj.cast::<PyUntypedArray>().map_err(|_| {
        let ty = obj.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
        input_error(format!("{name} must be a numpy array of {what} with shape (n, 3), got a {ty}"))
    })?;
    if array.ndim() != 2 || array.shape()[1] != 3 {
        return Err(input_error(format!("{name} must have shape (n, 3), got shape {:?}", array.shape())));
    }
    if !array.is_c_contiguous() {
        return Err(input_error(format!(
            "{name} must be C-contiguous (pass numpy.ascontiguousarray({name}))"
        )));
    }
    Ok(array)
}

fn dtype_name(array: &Bound<'_, PyUntypedArray>) -> String {
    array.dtype().str().map_or_else(|_| "?".to_owned(), |s| s.to_string())
}

/// Positions from a float64 `(n, 3)` C-contiguous array (one copy).
pub fn positions_in(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    let array = table(name, "float64", obj)?;
    let py = obj.py();
    if !array.dtype().is_equiv_to(&dtype::<f64>(py)) {
        return Err(input_error(format!(
            "{name} must have dtype float64, got {} (pass {name}.astype(numpy.float64))",
            dtype_name(array)
        )));
    }
    let typed = array.cast::<PyArray2<f64>>()?;
    let view = typed.try_readonly().map_err(|e| input_error(format!("{name}: {e}")))?;
    let flat = view.as_slice().map_err(|e| input_error(format!("{name}: {e}")))?;
    let (rows, _) = flat.as_chunks::<3>();
    Ok(rows.to_vec())
}

/// Faces from an int32, int64, uint32 or uint64 `(m, 3)` C-contiguous array, every index
/// checked against `n_vertices`.
pub fn faces_in(name: &str, obj: &Bound<'_, PyAny>, n_vertices: usize) -> PyResult<Vec<[u32; 3]>> {
    let array = table(name, "int32 or int64", obj)?;
    let py = obj.py();
    let dt = array.dtype();
    if dt.is_equiv_to(&dtype::<i64>(py)) {
        faces_as::<i64>(name, array, n_vertices)
    } else if dt.is_equiv_to(&dtype::<i32>(py)) {
        faces_as::<i32>(name, array, n_vertices)
    } else if dt.is_equiv_to(&dtype::<u32>(py)) {
        faces_as::<u32>(name, array, n_vertices)
    } else if dt.is_equiv_to(&dtype::<u64>(py)) {
        faces_as::<u64>(name, array, n_vertices)
    } else {
        Err(input_error(format!(
            "{name} must have an integer dtype (int32 or int64), got {} (pass {name}.astype(numpy.int64))",
            dtype_name(array)
        )))
    }
}

fn faces_as<T>(name: &str, array: &Bound<'_, PyUntypedArray>, n_vertices: usize) -> PyResult<Vec<[u32; 3]>>
where
    T: Element + Copy + TryInto<u32> + std::fmt::Display,
{
    let typed = array.cast::<PyArray2<T>>()?;
    let view = typed.try_readonly().map_err(|e| input_error(format!("{name}: {e}")))?;
    let flat = view.as_slice().map_err(|e| input_error(format!("{name}: {e}")))?;
    let (rows, _) = flat.as_chunks::<3>();
    let mut faces = Vec::with_capacity(rows.len());
    for (fi, row) in rows.iter().enumerate() {
        let mut face = [0u32; 3];
        for (corner, &index) in face.iter_mut().zip(row) {
            match index.try_into() {
                Ok(i) if (i as usize) < n_vertices => *corner = i,
                _ => {
                    return Err(input_error(format!(
                        "{name}: face {fi} refers to vertex {index}, but there are {n_vertices} vertices (valid indices 0 to {})",
                        n_vertices as i64 - 1
                    )));
                }
            }
        }
        faces.push(face);
    }
    Ok(faces)
}

/// A mesh from `V` and `F` arrays, checked as [`TriMesh::new`] checks (finite coordinates),
/// with the arguments named in every message.
pub fn mesh_in(v_name: &str, v: &Bound<'_, PyAny>, f_name: &str, f: &Bound<'_, PyAny>) -> PyResult<TriMesh> {
    let positions = positions_in(v_name, v)?;
    let faces = faces_in(f_name, f, positions.len())?;
    TriMesh::new(positions, faces).map_err(|e| mesh_error(v_name, e))
}

/// A mesh crate error about the buffers of argument `v_name`.
pub fn mesh_error(v_name: &str, e: cubist_mesh::Error) -> PyErr {
    input_error(format!("{v_name}: {e}"))
}

/// Positions as a float64 `(n, 3)` array that takes over the buffer.
pub fn positions_out(py: Python<'_>, positions: Vec<[f64; 3]>) -> PyResult<Positions<'_>> {
    let n = positions.len();
    let array = Array2::from_shape_vec((n, 3), positions.into_flattened())
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, array))
}

/// Faces as an int64 `(m, 3)` array (numpy's and trimesh's index type; one conversion).
pub fn faces_out<'py>(py: Python<'py>, faces: &[[u32; 3]]) -> PyResult<Faces<'py>> {
    let flat: Vec<i64> = faces.as_flattened().iter().map(|&i| i64::from(i)).collect();
    let array = Array2::from_shape_vec((faces.len(), 3), flat)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, array))
}
