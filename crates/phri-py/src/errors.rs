//! The exception tree (`phri.PhriError` and its subclasses) and the mapping from core errors.
//! The orphan rule forbids `impl From<phri_core::Error> for PyErr` here, so it is a function.

use phri_core::Error;
use pyo3::PyErr;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;

create_exception!(
    phri,
    PhriError,
    PyValueError,
    "Every bad input to phri raises this (a ValueError); the message names the argument."
);
create_exception!(
    phri,
    ShapeError,
    PhriError,
    "An argument has the wrong length or shape."
);
create_exception!(
    phri,
    DomainError,
    PhriError,
    "A value is NaN/inf, not positive, or outside its allowed range (including link indices \
     and sizes), or so large that a result overflows."
);
create_exception!(
    phri,
    StabilityError,
    PhriError,
    "A configuration (e.g. reaction gains with the momentum residual) would be unstable."
);
create_exception!(
    phri,
    SingularityError,
    PhriError,
    "A matrix that must be invertible is singular."
);

/// Maps a core error onto the exception tree, keeping the core's message.
pub fn to_py_err(e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Length { .. } | Error::PerJointLength { .. } | Error::Empty { .. } => {
            ShapeError::new_err(msg)
        }
        Error::NotFinite { .. }
        | Error::NotFiniteAt { .. }
        | Error::NotPositive { .. }
        | Error::OutOfRange { .. }
        | Error::LinkOutOfRange { .. }
        | Error::Overflow { .. }
        | Error::Diverged { .. }
        | Error::Row { .. }
        | Error::TooLarge { .. } => DomainError::new_err(msg),
        Error::UnstableReaction { .. } => StabilityError::new_err(msg),
        Error::Singular { .. } => SingularityError::new_err(msg),
        _ => PhriError::new_err(msg),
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
