//! Shape-checked conversions between Python objects and flat `f64` buffers.
//!
//! Accepted wherever a vector is expected: a float64 numpy array (fast path, no copy until
//! the final `copy_from_slice`), a list or tuple of numbers, any other array-like numpy can
//! read, or a scalar (a length-1 vector). Errors are `ShapeError`/`PhriError` naming the
//! argument: `q: expected 2 values, got 3`.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyInt, PyList, PyTuple};

use crate::errors::{PhriError, ShapeError};

fn not_numeric(name: &str, obj: &Bound<'_, PyAny>) -> PyErr {
    let ty = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into());
    PhriError::new_err(format!("{name}: expected an array of numbers, got {ty}"))
}

/// Converts anything array-like into a float64 numpy array via `numpy.asarray`.
fn as_f64_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = PyModule::import(obj.py(), "numpy")?;
    let arr = np
        .getattr("asarray")?
        .call((obj, np.getattr("float64")?), None)
        .map_err(|_| not_numeric(name, obj))?;
    Ok(arr)
}

/// Reads a vector of exactly `out.len()` values into `out`, allocating nothing on the fast
/// paths (float64 arrays, lists, tuples). `out` is untouched on error.
pub fn read_vec_into(obj: &Bound<'_, PyAny>, name: &'static str, out: &mut [f64]) -> PyResult<()> {
    let n = out.len();
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        let ro = arr.readonly();
        let got = ro.len();
        if got != n {
            return Err(len_err(name, n, got));
        }
        match ro.as_slice() {
            Ok(s) => out.copy_from_slice(s),
            Err(_) => {
                let view = ro.as_array();
                for (o, v) in out.iter_mut().zip(view.iter()) {
                    *o = *v;
                }
            }
        }
        return Ok(());
    }
    if let Ok(list) = obj.cast::<PyList>() {
        if list.len() != n {
            return Err(len_err(name, n, list.len()));
        }
        let mut tmp = [0.0f64; 64];
        if n <= tmp.len() {
            for (i, item) in list.iter().enumerate() {
                tmp[i] = item
                    .extract::<f64>()
                    .map_err(|_| not_numeric(name, &item))?;
            }
            out.copy_from_slice(&tmp[..n]);
            return Ok(());
        }
    }
    if let Ok(tuple) = obj.cast::<PyTuple>() {
        if tuple.len() != n {
            return Err(len_err(name, n, tuple.len()));
        }
        let mut tmp = [0.0f64; 64];
        if n <= tmp.len() {
            for (i, item) in tuple.iter().enumerate() {
                tmp[i] = item
                    .extract::<f64>()
                    .map_err(|_| not_numeric(name, &item))?;
            }
            out.copy_from_slice(&tmp[..n]);
            return Ok(());
        }
    }
    let v = read_vec(obj, name)?;
    if v.len() != n {
        return Err(len_err(name, n, v.len()));
    }
    out.copy_from_slice(&v);
    Ok(())
}

fn len_err(name: &str, expected: usize, got: usize) -> PyErr {
    ShapeError::new_err(format!("{name}: expected {expected} values, got {got}"))
}

/// Reads a vector of any length (a scalar is a length-1 vector).
pub fn read_vec(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<Vec<f64>> {
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return Ok(vec![
            obj.extract::<f64>().map_err(|_| not_numeric(name, obj))?,
        ]);
    }
    let arr = as_f64_array(obj, name)?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    match ndim {
        0 => Ok(vec![arr.call_method0("item")?.extract::<f64>()?]),
        1 => {
            let a = arr
                .cast::<PyArray1<f64>>()
                .map_err(|_| not_numeric(name, obj))?;
            Ok(a.readonly().as_array().to_vec())
        }
        _ => {
            let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
            Err(ShapeError::new_err(format!(
                "{name}: expected a 1-D array, got shape {shape:?}"
            )))
        }
    }
}

/// Reads a scalar-or-per-joint gain and expands it to `n` values (not yet range-checked).
pub fn read_per_joint(obj: &Bound<'_, PyAny>, name: &'static str, n: usize) -> PyResult<Vec<f64>> {
    let v = read_vec(obj, name)?;
    phri_core::expand_per_joint(name, &v, n).map_err(crate::errors::to_py_err)
}

/// Reads a T×`cols` matrix (row-major, returned with T). A 1-D array of length `cols` is
/// not accepted: a log must be 2-D.
pub fn read_rows(
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    cols: usize,
) -> PyResult<(Vec<f64>, usize)> {
    let arr = as_f64_array(obj, name)?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != cols {
        return Err(ShapeError::new_err(format!(
            "{name}: expected an array of shape (T, {cols}), got shape {shape:?}"
        )));
    }
    let a = arr
        .cast::<PyArray2<f64>>()
        .map_err(|_| not_numeric(name, obj))?;
    let ro = a.readonly();
    let data: Vec<f64> = match ro.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => ro.as_array().iter().copied().collect(),
    };
    Ok((data, shape[0]))
}

/// A 1-D numpy array from a slice.
pub fn vec_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A 2-D numpy array from a row-major buffer.
pub fn mat_out<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, v).reshape([rows, cols])
}

/// A link index: an int `>= 0` (negative Python-style indices are refused by the core).
pub fn read_link(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<i64> {
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PhriError::new_err(format!(
            "{name}: expected an integer link index, got bool"
        )));
    }
    obj.extract::<i64>().map_err(|_| {
        PhriError::new_err(format!(
            "{name}: expected an integer link index, got {}",
            type_name(obj)
        ))
    })
}

/// A finite float scalar.
pub fn read_scalar(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<f64> {
    obj.extract::<f64>().map_err(|_| {
        PhriError::new_err(format!("{name}: expected a number, got {}", type_name(obj)))
    })
}

pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}
