//! The exception tree (`phri.PhriError` and its subclasses, defined in `phri._errors` so that
//! the Python package raises the same classes) and the mapping from core errors, which carries
//! the core's structure into the exception's attributes (`arg`, `index`, `value`). The orphan
//! rule forbids `impl From<phri_core::Error> for PyErr` here, so it is a function.

use phri_core::Error;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3::{PyErr, PyTypeInfo};

pyo3::import_exception!(phri._errors, PhriError);
pyo3::import_exception!(phri._errors, ShapeError);
pyo3::import_exception!(phri._errors, DomainError);
pyo3::import_exception!(phri._errors, StabilityError);
pyo3::import_exception!(phri._errors, SingularityError);
pyo3::import_exception!(phri._errors, PhriTypeError);
pyo3::import_exception!(phri._errors, PhriFileNotFoundError);

/// What an error blames, as the exception's attributes.
#[derive(Default)]
pub struct Blame {
    pub arg: Option<String>,
    pub index: Option<usize>,
    pub value: Option<f64>,
}

impl Blame {
    pub fn arg(arg: &str) -> Self {
        Self {
            arg: Some(arg.to_owned()),
            ..Self::default()
        }
    }
}

/// An exception of class `E` with `message` and the attributes of `blame`.
pub fn raise<E: PyTypeInfo>(message: String, blame: Blame) -> PyErr {
    Python::attach(|py| {
        let build = || -> PyResult<PyErr> {
            let kwargs = PyDict::new(py);
            if let Some(arg) = &blame.arg {
                kwargs.set_item("arg", arg)?;
            }
            if let Some(index) = blame.index {
                kwargs.set_item("index", index)?;
            }
            if let Some(value) = blame.value {
                kwargs.set_item("value", value)?;
            }
            let exc = E::type_object(py).call((message.as_str(),), Some(&kwargs))?;
            Ok(PyErr::from_value(exc))
        };
        build().unwrap_or_else(|e| e)
    })
}

/// A `PhriError` blaming `arg`.
pub fn arg_error(arg: &str, message: String) -> PyErr {
    raise::<PhriError>(message, Blame::arg(arg))
}

/// A `PhriTypeError` (also a `TypeError`) blaming `arg`: an argument of the wrong type, or an
/// unknown keyword.
pub fn type_error(arg: &str, message: String) -> PyErr {
    raise::<PhriTypeError>(message, Blame::arg(arg))
}

/// A `ShapeError` blaming `arg`.
pub fn shape_error(arg: &str, message: String) -> PyErr {
    raise::<ShapeError>(message, Blame::arg(arg))
}

/// A `DomainError` blaming `arg`.
pub fn domain_error(arg: &str, message: String) -> PyErr {
    raise::<DomainError>(message, Blame::arg(arg))
}

/// Maps a core error onto the exception tree, keeping the core's message and its structure.
pub fn to_py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    let blame = Blame {
        arg: e.arg().map(str::to_owned),
        index: e.index(),
        value: e.value(),
    };
    match e {
        Error::Length { .. } | Error::PerJointLength { .. } | Error::Empty { .. } => {
            raise::<ShapeError>(msg, blame)
        }
        Error::NotFinite { .. }
        | Error::NotFiniteAt { .. }
        | Error::NotPositive { .. }
        | Error::OutOfRange { .. }
        | Error::LinkOutOfRange { .. }
        | Error::Overflow { .. }
        | Error::Diverged { .. }
        | Error::Row { .. }
        | Error::TooLarge { .. } => raise::<DomainError>(msg, blame),
        Error::UnstableReaction { .. } => raise::<StabilityError>(msg, blame),
        Error::Singular { .. } => raise::<SingularityError>(msg, blame),
        _ => raise::<PhriError>(msg, blame),
    }
}

/// `Result<T, phri_core::Error>` → `PyResult<T>`.
pub trait IntoPyResult<T> {
    fn py(self) -> pyo3::PyResult<T>;
}

impl<T> IntoPyResult<T> for phri_core::Result<T> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(to_py_err)
    }
}
