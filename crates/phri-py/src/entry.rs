//! What every entry point of the module shares, so that only `phri.PhriError` (and
//! `KeyboardInterrupt`) leaves it:
//!
//! - [`guard`]: a Rust panic is caught at the boundary and raised as `PhriError` (pyo3 would
//!   raise its `PanicException`, a `BaseException` an `except ValueError` does not catch);
//! - [`reject_unknown`]: every entry takes `**kwargs` and refuses any name it does not know
//!   with a `PhriTypeError` (a `PhriError` and a `TypeError`) listing the names it takes;
//! - [`busy`]: the error of an object another thread is using (a `Controller` or `Plant` while
//!   `phri.simulate` or `Plant.run` runs with them, the GIL released).

use pyo3::PyClass;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::PhriError;

/// Runs an entry point's body; a panic inside becomes a `PhriError` naming the entry.
pub fn guard<T>(what: &'static str, body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)) {
        Ok(result) => result,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "no message".to_owned());
            Err(PhriError::new_err(format!(
                "{what}: internal error ({msg}); this is a bug in phri, please report it"
            )))
        }
    }
}

/// Refuses any keyword in `kwargs` (the entry's `**kwargs`, which only collects names its
/// signature does not have). `owner` is the class or function in `phri._core`, `method` the
/// method (None: the constructor or the function itself); their text signature lists the
/// names the entry takes.
pub fn reject_unknown(
    kwargs: Option<&Bound<'_, PyDict>>,
    owner: &'static str,
    method: Option<&'static str>,
) -> PyResult<()> {
    let Some(kwargs) = kwargs.filter(|k| !k.is_empty()) else {
        return Ok(());
    };
    let py = kwargs.py();
    let mut unknown: Vec<String> = kwargs
        .keys()
        .iter()
        .map(|k| k.str().map(|s| s.to_string()).unwrap_or_default())
        .collect();
    unknown.sort();
    let what = match method {
        Some(m) => format!("{owner}.{m}"),
        None => owner.to_owned(),
    };
    let names = accepted_names(py, owner, method);
    let quoted: Vec<String> = unknown.iter().map(|k| format!("{k:?}")).collect();
    let plural = if unknown.len() > 1 { "s" } else { "" };
    let takes = if names.is_empty() {
        "it takes no keyword arguments".to_owned()
    } else {
        format!("it takes {}", names.join(", "))
    };
    Err(crate::errors::type_error(
        &unknown[0],
        format!(
            "{}: unknown keyword argument{plural} to {what}; {takes}",
            quoted.join(", ")
        ),
    ))
}

/// The parameter names of `phri._core.owner[.method]`, read from its text signature.
fn accepted_names(py: Python<'_>, owner: &str, method: Option<&str>) -> Vec<String> {
    let signature = (|| -> PyResult<String> {
        let mut obj = PyModule::import(py, "phri._core")?.getattr(owner)?;
        if let Some(m) = method {
            obj = obj.getattr(m)?;
        }
        obj.getattr("__text_signature__")?.extract::<String>()
    })()
    .unwrap_or_default();
    let inner = signature
        .trim()
        .trim_start_matches('(')
        .trim_end_matches(')')
        .to_owned();
    let mut names = Vec::new();
    let mut depth = 0i32;
    let mut current = String::new();
    for ch in inner.chars().chain([',']) {
        match ch {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth -= 1,
            ',' if depth == 0 => {
                let name = current.split('=').next().unwrap_or("").trim().to_owned();
                current.clear();
                let skip = name.is_empty()
                    || name.starts_with('*')
                    || name == "/"
                    || name.starts_with('$')
                    || name == "self"
                    || name == "cls";
                if !skip {
                    names.push(name);
                }
                continue;
            }
            _ => {}
        }
        current.push(ch);
    }
    names
}

/// `slf` borrowed for reading, or [`busy`].
pub fn borrow<'py, T: PyClass>(slf: &Bound<'py, T>, what: &str) -> PyResult<PyRef<'py, T>> {
    slf.try_borrow().map_err(|_| busy(what))
}

/// `slf` borrowed for writing, or [`busy`].
pub fn borrow_mut<'py, T: PyClass<Frozen = pyo3::pyclass::boolean_struct::False>>(
    slf: &Bound<'py, T>,
    what: &str,
) -> PyResult<PyRefMut<'py, T>> {
    slf.try_borrow_mut().map_err(|_| busy(what))
}

/// The error of a `Controller` or `Plant` that another thread is using.
pub fn busy(what: &str) -> PyErr {
    PhriError::new_err(format!(
        "{what}: busy, in use by another thread (phri.simulate or Plant.run is running with it, the \
         GIL released); wait until that call returns, or give each thread its own {what}"
    ))
}

/// Runs `work` with the GIL released. `work` gets a `stop` callback (the core calls it every
/// few thousand ticks) that takes the GIL back and runs Python's signal handlers: Ctrl-C there
/// raises `KeyboardInterrupt`, `work` then ends with `Error::Interrupted`, and that exception is
/// raised here.
pub fn interruptible<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&mut dyn FnMut() -> bool) -> phri_core::Result<T> + Send,
) -> PyResult<T> {
    let mut pending: Option<PyErr> = None;
    let result = py.detach(|| {
        let mut stop = || {
            Python::attach(|py| match py.check_signals() {
                Ok(()) => false,
                Err(e) => {
                    pending = Some(e);
                    true
                }
            })
        };
        work(&mut stop)
    });
    match result {
        Ok(v) => Ok(v),
        Err(phri_core::Error::Interrupted { completed }) => {
            Err(pending.take().unwrap_or_else(|| {
                pyo3::exceptions::PyKeyboardInterrupt::new_err(format!(
                    "interrupted after {completed} ticks"
                ))
            }))
        }
        Err(e) => Err(crate::errors::to_py_err(e)),
    }
}
