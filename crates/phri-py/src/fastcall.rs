//! `Controller.step_scalars`, the per-tick call from a Python loop, as a raw vectorcall
//! method: CPython hands it the argument array directly.
//!
//! Declared through `#[pymethods]`, the method paid for pyo3's general call layer on every
//! tick: the argument parser (slots, keywords, the tuple of a variadic signature), the type
//! check of `self` and the bookkeeping of the attached thread, ~30 ns of a ~120 ns two-link
//! call, where the hand-written C extension of the benchmarks pays none of it. Here the
//! interpreter's method descriptor checks the type of `self` and refuses keywords before the
//! call; what is left is reading the floats, taking the controller (`controller::lock`, which
//! still refuses a concurrent call) and the panic guard. Everything else is
//! `ControllerState::step_values`, safe Rust.
#![allow(unsafe_code)]

use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::ptr;

use pyo3::ffi;
use pyo3::prelude::*;
use pyo3::types::PyType;
use pyo3::{Borrowed, PyTypeInfo};

use crate::controller::PyController;
use crate::errors::PhriError;

/// The docstring (the stub's, `crate::docs`), after the signature `inspect.signature` reads
/// (`(*values)`).
const DOC: &CStr = match CStr::from_bytes_with_nul(
    concat!(
        "step_scalars($self, /, *values)\n--\n\n",
        doc!(Controller.step_scalars),
        "\0"
    )
    .as_bytes(),
) {
    Ok(doc) => doc,
    Err(_) => panic!("the docstring of step_scalars holds a NUL byte"),
};

/// The method's body, called by CPython as `METH_FASTCALL | METH_KEYWORDS` (so that a keyword
/// is refused with `PhriError`, as by every other entry, not with the interpreter's
/// `TypeError`).
///
/// # Safety
/// Called only by the interpreter through the descriptor `install` creates: the thread is
/// attached, `slf` is a `phri.Controller` (the descriptor checks it), `args` holds `nargs`
/// valid borrowed references and `kwnames` is null or a tuple of the keyword names.
unsafe extern "C" fn step_scalars(
    slf: *mut ffi::PyObject,
    args: *const *mut ffi::PyObject,
    nargs: ffi::Py_ssize_t,
    kwnames: *mut ffi::PyObject,
) -> *mut ffi::PyObject {
    // SAFETY: CPython calls a method on an attached thread.
    let py = unsafe { Python::assume_attached() };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the descriptor has checked the type of `slf`, a borrowed reference that
        // outlives the call.
        let ctl = unsafe { Borrowed::from_ptr(py, slf).cast_unchecked::<PyController>() };
        let ctl: &Bound<'_, PyController> = &ctl;
        if !kwnames.is_null() {
            // SAFETY: a non-null `kwnames` is a tuple of strings, borrowed for the call.
            let names = unsafe { Borrowed::from_ptr(py, kwnames) };
            let shown: Vec<String> = names
                .try_iter()
                .map(|it| {
                    it.filter_map(|k| k.ok().map(|k| format!("{:?}", k.to_string())))
                        .collect()
                })
                .unwrap_or_default();
            let names_first = shown.first().cloned().unwrap_or_default();
            let names_first = names_first.trim_matches('"').to_owned();
            let shown = shown.join(", ");
            return Err(crate::errors::type_error(
                names_first.as_str(),
                format!(
                    "{shown}: unknown keyword argument to Controller.step_scalars; it takes no \
                 keyword arguments"
                ),
            ));
        }
        let mut ctl = crate::controller::lock(ctl)?;
        let args: &[*mut ffi::PyObject] = match usize::try_from(nargs) {
            // SAFETY: CPython passes `nargs` valid pointers (and may pass a null one for none).
            Ok(len) if len > 0 => unsafe { std::slice::from_raw_parts(args, len) },
            _ => &[],
        };
        ctl.step_values(py, args.len(), |i| {
            // SAFETY: each entry is a borrowed reference valid for the call.
            let v = unsafe { Borrowed::from_ptr(py, args[i]) };
            v.extract::<f64>().ok()
        })
    }));
    match outcome {
        Ok(Ok(tuple)) => tuple.into_ptr(),
        Ok(Err(err)) => {
            err.restore(py);
            ptr::null_mut()
        }
        Err(_) => {
            PhriError::new_err("step_scalars: internal error (a Rust panic); please report it")
                .restore(py);
            ptr::null_mut()
        }
    }
}

/// Adds `step_scalars` to the `Controller` class (at module initialisation, once).
pub(crate) fn install(py: Python<'_>) -> PyResult<()> {
    let class: Bound<'_, PyType> = PyController::type_object(py);
    // The descriptor keeps a pointer to its definition for as long as the class lives: the
    // definition is leaked, once per import of the extension.
    let def = Box::leak(Box::new(ffi::PyMethodDef {
        ml_name: c"step_scalars".as_ptr(),
        ml_meth: ffi::PyMethodDefPointer {
            PyCFunctionFastWithKeywords: step_scalars,
        },
        ml_flags: ffi::METH_FASTCALL | ffi::METH_KEYWORDS,
        ml_doc: DOC.as_ptr() as *const c_char,
    }));
    // SAFETY: `class` is a live type object and `def` a valid definition that is never freed.
    let descr = unsafe {
        let raw = ffi::PyDescr_NewMethod(class.as_ptr().cast::<ffi::PyTypeObject>(), def);
        Bound::from_owned_ptr_or_err(py, raw)?
    };
    class.setattr("step_scalars", descr)
}
