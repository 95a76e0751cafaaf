//! Python values to and from JSON values, the common form through which keyword options
//! reach the crates' serde `Params` (the same field names as the TOML tables) and reports
//! come back as dicts.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;

use crate::errors::input_error;

/// `obj` as a JSON value: `None`, bools, ints, finite floats, strings, lists and tuples,
/// dicts with string keys, and numpy arrays and scalars (through `tolist()`). `name` names
/// the argument in messages.
pub fn to_json(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    // `bool` is a subclass of `int`: test it first.
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(Value::from(i));
        }
        if let Ok(u) = obj.extract::<u64>() {
            return Ok(Value::from(u));
        }
        return Err(input_error(format!("{name}: the integer {obj} is out of range")));
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        let x = f.value();
        return serde_json::Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| input_error(format!("{name} must be a finite number, got {x}")));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        for (k, v) in d.iter() {
            let key = k
                .cast::<PyString>()
                .map_err(|_| input_error(format!("{name}: dict keys must be strings, got {k}")))?
                .to_str()?
                .to_owned();
            let value = to_json(&format!("{name}.{key}"), &v)?;
            map.insert(key, value);
        }
        return Ok(Value::Object(map));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<Value>> =
            obj.try_iter()?.enumerate().map(|(i, item)| to_json(&format!("{name}[{i}]"), &item?)).collect();
        return Ok(Value::Array(items?));
    }
    // numpy arrays and scalars (numpy.int64 is no `int`).
    if obj.hasattr("tolist")? {
        let plain = obj.call_method0("tolist")?;
        if !plain.is(obj) {
            return to_json(name, &plain);
        }
    }
    let ty = obj.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
    Err(input_error(format!("{name}: unsupported value of type {ty}")))
}

/// A JSON value as plain Python objects (dicts, lists, floats, ints, strings, `None`).
pub fn to_py<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, to_py(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// Keyword options as a JSON object, keys as given.
pub fn options(what: &str, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<serde_json::Map<String, Value>> {
    let mut map = serde_json::Map::new();
    if let Some(d) = kwargs {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let value = to_json(&format!("{what} option {key}"), &v)?;
            map.insert(key, value);
        }
    }
    Ok(map)
}

/// Deserialises `T` from `map`, naming the option at fault: serde's message for a wrong type
/// does not say which field, so on failure each option is tried alone.
pub fn params<T: serde::de::DeserializeOwned>(
    what: &str,
    map: serde_json::Map<String, Value>,
) -> PyResult<T> {
    match serde_json::from_value::<T>(Value::Object(map.clone())) {
        Ok(p) => Ok(p),
        Err(whole) => {
            for (k, v) in &map {
                let alone = serde_json::Map::from_iter([(k.clone(), v.clone())]);
                if let Err(e) = serde_json::from_value::<T>(Value::Object(alone)) {
                    return Err(input_error(format!("{what} option {k}: {e}")));
                }
            }
            Err(input_error(format!("{what} options: {whole}")))
        }
    }
}
