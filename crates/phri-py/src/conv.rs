//! Shape-checked conversions between Python objects and flat `f64` buffers.
//!
//! Accepted wherever a vector is expected: a float64 numpy array (fast path, no copy until
//! the final `copy_from_slice`), a list or tuple of numbers, any other array-like numpy can
//! read, or a scalar (a length-1 vector). Errors name the argument in their message and in
//! their `arg` attribute: `ShapeError` (`q: expected 2 values, got 3`), `DomainError`, or
//! `PhriTypeError` (also a `TypeError`) for an object of the wrong type.

use numpy::ndarray::Dimension;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyInt, PyList, PyTuple};

fn not_numeric(name: &str, obj: &Bound<'_, PyAny>) -> PyErr {
    let ty = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into());
    crate::errors::type_error(
        name,
        format!("{name}: expected an array of numbers, got {ty}"),
    )
}

/// Converts anything array-like into a float64 numpy array via `numpy.asarray`.
fn as_f64_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = PyModule::import(obj.py(), "numpy")?;
    // numpy would drop an imaginary part with only a warning.
    let complex: bool = np
        .getattr("iscomplexobj")?
        .call1((obj,))
        .and_then(|v| v.extract())
        .unwrap_or(false);
    if complex {
        return Err(crate::errors::type_error(
            name,
            format!("{name}: expected real numbers, got complex values"),
        ));
    }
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
    let items = if let Ok(list) = obj.cast::<PyList>() {
        Some((list.len(), copy_numbers(list.iter(), out)))
    } else if let Ok(tuple) = obj.cast::<PyTuple>() {
        Some((tuple.len(), copy_numbers(tuple.iter(), out)))
    } else {
        None
    };
    match items {
        Some((got, _)) if got != n => return Err(len_err(name, n, got)),
        Some((_, true)) => return Ok(()),
        // A non-number item (e.g. a nested list) falls through to the numpy path, which
        // reports the shape or the type precisely.
        _ => {}
    }
    let v = read_vec(obj, name)?;
    if v.len() != n {
        return Err(len_err(name, n, v.len()));
    }
    out.copy_from_slice(&v);
    Ok(())
}

/// Copies the items of a list or tuple into `out` if there are `out.len()` of them (at most 64)
/// and every one is a number; `out` is untouched otherwise. Allocation-free.
fn copy_numbers<'py>(
    items: impl ExactSizeIterator<Item = Bound<'py, PyAny>>,
    out: &mut [f64],
) -> bool {
    let n = out.len();
    let mut tmp = [0.0f64; 64];
    if items.len() != n || n > tmp.len() {
        return false;
    }
    let all_numbers = items
        .enumerate()
        .all(|(i, item)| item.extract::<f64>().map(|v| tmp[i] = v).is_ok());
    if all_numbers {
        out.copy_from_slice(&tmp[..n]);
    }
    all_numbers
}

/// Copies a numpy array of any size into `buf`, whose allocation is reused when it is large
/// enough (a caller that reads a table per call need not fault in fresh pages each time): one
/// pass over the memory when the array is contiguous (element by element through ndarray's
/// iterator costs ~1 ns a value). Refused with a `DomainError` naming the argument (not
/// aborted) when it is larger than `MAX_BUFFER_BYTES` or cannot be allocated: a strided view of
/// a few bytes may claim 10^12 elements. `buf` is left empty on error.
fn copy_array_into<D: Dimension>(
    name: &'static str,
    ro: &PyReadonlyArray<'_, f64, D>,
    buf: &mut Vec<f64>,
) -> PyResult<()> {
    buf.clear();
    if buf.capacity() < ro.len() {
        *buf = phri_core::try_capacity::<f64>(name, "a copy of the input", ro.len())
            .map_err(crate::errors::to_py_err)?;
    }
    // `as_slice` also accepts a Fortran-ordered array, whose memory order is not the rows'
    // order: only a C-ordered one is read as it lies.
    match ro.as_slice() {
        Ok(values) if ro.is_c_contiguous() => buf.extend_from_slice(values),
        _ => buf.extend(ro.as_array().iter().copied()),
    }
    Ok(())
}

/// [`copy_array_into`] a new buffer.
fn copy_array<D: Dimension>(
    name: &'static str,
    ro: &PyReadonlyArray<'_, f64, D>,
) -> PyResult<Vec<f64>> {
    let mut v = Vec::new();
    copy_array_into(name, ro, &mut v)?;
    Ok(v)
}

fn len_err(name: &str, expected: usize, got: usize) -> PyErr {
    crate::errors::shape_error(
        name,
        format!("{name}: expected {expected} values, got {got}"),
    )
}

/// The values of a list or tuple of at most 64 numbers, read as `read_vec_into` reads them
/// (`copy_numbers`); None for anything else, which numpy then converts.
fn small_sequence(obj: &Bound<'_, PyAny>) -> Option<Vec<f64>> {
    fn read<'py>(items: impl ExactSizeIterator<Item = Bound<'py, PyAny>>) -> Option<Vec<f64>> {
        if items.len() > 64 {
            return None;
        }
        let mut v = vec![0.0; items.len()];
        copy_numbers(items, &mut v).then_some(v)
    }
    if let Ok(list) = obj.cast::<PyList>() {
        read(list.iter())
    } else if let Ok(tuple) = obj.cast::<PyTuple>() {
        read(tuple.iter())
    } else {
        None
    }
}

/// Reads a vector of any length (a scalar is a length-1 vector).
pub fn read_vec(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<Vec<f64>> {
    // A 1-D float64 array is read directly: `numpy.asarray` would return it unchanged, after
    // two calls into numpy from here.
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        let ro = arr.readonly();
        return copy_array(name, &ro);
    }
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return Ok(vec![
            obj.extract::<f64>().map_err(|_| not_numeric(name, obj))?,
        ]);
    }
    // A short list or tuple of numbers is read directly, as `read_vec_into` reads it: two calls
    // into numpy cost ~2 µs, most of building a two-link arm. Anything else goes through
    // numpy, which decides what it means.
    if let Some(v) = small_sequence(obj) {
        return Ok(v);
    }
    let arr = as_f64_array(obj, name)?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    match ndim {
        0 => Ok(vec![arr.call_method0("item")?.extract::<f64>()?]),
        1 => {
            let a = arr
                .cast::<PyArray1<f64>>()
                .map_err(|_| not_numeric(name, obj))?;
            let ro = a.readonly();
            copy_array(name, &ro)
        }
        _ => {
            let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
            Err(crate::errors::shape_error(
                name,
                format!("{name}: expected a 1-D array, got shape {shape:?}"),
            ))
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
    let mut data = Vec::new();
    let rows = read_rows_into(obj, name, cols, &mut data)?;
    Ok((data, rows))
}

/// [`read_rows`] into `buf`, whose allocation is reused when it is large enough
/// ([`copy_array_into`]). Returns T; `buf` is left empty on error.
pub fn read_rows_into(
    obj: &Bound<'_, PyAny>,
    name: &'static str,
    cols: usize,
    buf: &mut Vec<f64>,
) -> PyResult<usize> {
    buf.clear();
    let arr = as_f64_array(obj, name)?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape.len() != 2 || shape[1] != cols {
        return Err(crate::errors::shape_error(
            name,
            format!("{name}: expected an array of shape (T, {cols}), got shape {shape:?}"),
        ));
    }
    let a = arr
        .cast::<PyArray2<f64>>()
        .map_err(|_| not_numeric(name, obj))?;
    copy_array_into(name, &a.readonly(), buf)?;
    Ok(shape[0])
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

/// A link index of an `n`-link arm: an int `>= 0` (negative Python-style indices are refused
/// by the core). An int too large for i64 is out of range, not "not an int".
pub fn read_link(obj: &Bound<'_, PyAny>, name: &'static str, n: usize) -> PyResult<i64> {
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(crate::errors::type_error(
            name,
            format!("{name}: expected an integer link index, got bool"),
        ));
    }
    if let Ok(v) = obj.extract::<i64>() {
        return Ok(v);
    }
    if obj.is_instance_of::<PyInt>() {
        let shown = obj.str().map(|s| s.to_string()).unwrap_or_default();
        return Err(crate::errors::domain_error(
            name,
            format!(
                "{name}: expected a link index in 0..={}, got {shown}",
                n.saturating_sub(1)
            ),
        ));
    }
    Err(crate::errors::type_error(
        name,
        format!(
            "{name}: expected an integer link index, got {}",
            type_name(obj)
        ),
    ))
}

/// A finite float scalar.
pub fn read_scalar(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<f64> {
    obj.extract::<f64>().map_err(|_| {
        crate::errors::type_error(
            name,
            format!("{name}: expected a number, got {}", type_name(obj)),
        )
    })
}

pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// An optional float scalar (`None` stays `None`).
pub fn read_opt_scalar(
    obj: Option<&Bound<'_, PyAny>>,
    name: &'static str,
) -> PyResult<Option<f64>> {
    match obj {
        Some(o) if !o.is_none() => read_scalar(o, name).map(Some),
        _ => Ok(None),
    }
}

/// A string option (e.g. `residual="momentum"`).
pub fn read_str(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<String> {
    obj.extract::<String>().map_err(|_| {
        crate::errors::type_error(
            name,
            format!("{name}: expected a string, got {}", type_name(obj)),
        )
    })
}

/// A bool flag (only `True`/`False`; numpy bools too).
pub fn read_bool(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<bool> {
    obj.extract::<bool>().map_err(|_| {
        crate::errors::type_error(
            name,
            format!("{name}: expected True or False, got {}", type_name(obj)),
        )
    })
}

/// A count `>= 0` (e.g. a number of steps).
pub fn read_count(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<usize> {
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(crate::errors::type_error(
            name,
            format!("{name}: expected an integer, got bool"),
        ));
    }
    match obj.extract::<i64>() {
        Ok(v) if v >= 0 => Ok(v as usize),
        Ok(v) => Err(crate::errors::domain_error(
            name,
            format!("{name}: must be >= 0, got {v}"),
        )),
        Err(_) if obj.is_instance_of::<PyInt>() => Err(crate::errors::domain_error(
            name,
            format!(
                "{name}: too large, got {}",
                obj.str().map(|s| s.to_string()).unwrap_or_default()
            ),
        )),
        Err(_) => Err(crate::errors::type_error(
            name,
            format!("{name}: expected an integer, got {}", type_name(obj)),
        )),
    }
}

/// The `phri.PlanarArm` argument of a constructor or function.
pub fn read_arm<'py>(
    obj: &Bound<'py, PyAny>,
    name: &'static str,
) -> PyResult<PyRef<'py, crate::arm::PyPlanarArm>> {
    obj.cast::<crate::arm::PyPlanarArm>()
        .map(|a| a.borrow())
        .map_err(|_| {
            crate::errors::type_error(
                name,
                format!("{name}: expected a phri.PlanarArm, got {}", type_name(obj)),
            )
        })
}

/// Extractors for `#[pyo3(from_py_with = ...)]`: each names its argument, so a wrong type is a
/// `PhriError` saying which argument and what was expected (pyo3's own extraction would raise a
/// `TypeError`, which is not part of phri's error contract).
pub mod args {
    use super::*;

    macro_rules! named {
        ($($fn:ident: $reader:ident($name:literal) -> $t:ty;)*) => {$(
            pub fn $fn(obj: &Bound<'_, PyAny>) -> PyResult<$t> {
                $reader(obj, $name)
            }
        )*};
    }
    macro_rules! named_opt {
        ($($fn:ident: $name:literal;)*) => {$(
            pub fn $fn(obj: &Bound<'_, PyAny>) -> PyResult<Option<f64>> {
                read_opt_scalar(Some(obj), $name)
            }
        )*};
    }

    named! {
        dt: read_scalar("dt") -> f64;
        gain: read_scalar("gain") -> f64;
        min_force: read_scalar("min_force") -> f64;
        estimator_gain: read_scalar("estimator_gain") -> f64;
        reflex_duration: read_scalar("reflex_duration") -> f64;
        brake_rate: read_scalar("brake_rate") -> f64;
        release_delay: read_scalar("release_delay") -> f64;
        t_on: read_scalar("t_on") -> f64;
        bias_window: read_scalar("bias_window") -> f64;
        reaction_filter: read_scalar("reaction_filter") -> f64;
        method: read_str("method") -> String;
        integrator: read_str("integrator") -> String;
        residual: read_str("residual") -> String;
        reaction: read_str("reaction") -> String;
        estimator: read_str("estimator") -> String;
        estimator_law: read_str("estimator_law") -> String;
        law: read_str("law") -> String;
        error_kd: read_bool("error_kd") -> bool;
        reset: read_bool("reset") -> bool;
        record: read_bool("record") -> bool;
        steps: read_count("steps") -> usize;
    }
    named_opt! {
        initial_distance: "initial_distance";
        norm_threshold: "norm_threshold";
        norm_release: "norm_release";
        distance: "distance";
        t_off: "t_off";
    }

    pub fn arm<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, crate::arm::PyPlanarArm>> {
        read_arm(obj, "arm")
    }
    pub fn controller<'py>(
        obj: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, crate::controller::PyController>> {
        // Taken for the call with `controller::lock` (it refuses a controller in use).
        obj.cast::<crate::controller::PyController>()
            .cloned()
            .map_err(|_| {
                crate::errors::type_error(
                    "controller",
                    format!(
                        "controller: expected a phri.Controller, got {}",
                        type_name(obj)
                    ),
                )
            })
    }
    pub fn plant<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRefMut<'py, crate::plant::PyPlant>> {
        obj.cast::<crate::plant::PyPlant>()
            .map_err(|_| {
                crate::errors::type_error(
                    "plant",
                    format!("plant: expected a phri.Plant, got {}", type_name(obj)),
                )
            })?
            .try_borrow_mut()
            .map_err(|_| crate::entry::busy("plant"))
    }
}
