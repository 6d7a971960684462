//! The constructors' `__new__` with a docstring of their own.
//!
//! CPython gives the `__new__` of every extension type one fixed text ("Create and return a new
//! object. See help(type) for accurate signature."), which is all `help(phri.PlanarArm)` said
//! about construction. At import, each class's `__new__` is replaced by the same C function
//! (CPython's `tp_new_wrapper`, bound to the class) under a method definition whose docstring
//! points to the class's signature and docstring, where the arguments are documented.
//! CPython recognises that function when the attribute is set and keeps the class's own
//! constructor slot (`update_one_slot` in `typeobject.c`), so construction is unchanged: the
//! same code, at the same speed; only the text differs.
#![allow(unsafe_code)]

use std::ffi::CString;
use std::ptr;

use pyo3::ffi;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};

/// Replaces the `__new__` of `class` (one it defines itself, CPython's wrapper) with one that
/// has a docstring; a class without its own `__new__` is left alone.
fn document(class: &Bound<'_, PyType>) -> PyResult<()> {
    let py = class.py();
    let name = class.name()?.to_string();
    let own = class.getattr("__dict__")?;
    let Ok(new) = own.get_item("__new__") else {
        return Ok(());
    };
    // SAFETY: `new` is a live object; the checks and getters below only read it.
    let (function, flags, bound) = unsafe {
        let raw = new.as_ptr();
        if ffi::PyCFunction_CheckExact(raw) == 0 {
            return Ok(());
        }
        let Some(function) = ffi::PyCFunction_GetFunction(raw) else {
            return Ok(());
        };
        (
            function,
            ffi::PyCFunction_GetFlags(raw),
            ffi::PyCFunction_GetSelf(raw),
        )
    };
    if bound != class.as_ptr() {
        return Ok(());
    }
    let doc = CString::new(format!(
        "__new__($type, *args, **kwargs)\n--\n\nConstructs a {name}: the arguments are those of \
         the class's signature, documented in its docstring (help(phri.{name}))."
    ))
    .map_err(|_| crate::errors::arg_error("__new__", "a NUL byte in a class name".to_owned()))?;
    // The function object keeps a pointer to its definition for as long as the class lives: the
    // definition (and its docstring) is leaked, once per class and import of the extension.
    let def = Box::leak(Box::new(ffi::PyMethodDef {
        ml_name: c"__new__".as_ptr(),
        ml_meth: ffi::PyMethodDefPointer {
            PyCFunction: function,
        },
        ml_flags: flags,
        ml_doc: Box::leak(doc.into_boxed_c_str()).as_ptr(),
    }));
    // SAFETY: `def` is a valid definition that is never freed, `class` a live type object.
    let replacement = unsafe {
        let raw = ffi::PyCFunction_NewEx(def, class.as_ptr(), ptr::null_mut());
        Bound::from_owned_ptr_or_err(py, raw)?
    };
    class.setattr("__new__", replacement)
}

/// Documents the `__new__` of every class the module defines.
pub(crate) fn install(module: &Bound<'_, PyModule>) -> PyResult<()> {
    let items = module.getattr("__dict__")?.cast_into::<PyDict>()?;
    for (_, value) in items.iter() {
        if let Ok(class) = value.cast::<PyType>() {
            let defined_here = class
                .getattr("__module__")
                .and_then(|m| m.extract::<String>())
                .is_ok_and(|m| m == "phri._core");
            if defined_here {
                document(class)?;
            }
        }
    }
    Ok(())
}
