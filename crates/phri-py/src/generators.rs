//! `phri.replay_residual`: the residual generators other than the momentum observer
//! (`docs/residuals.md`) over a whole log.

use numpy::PyArray2;
use phri_core::defaults::{DOB_BANDWIDTH, STA_K1, STA_K2, STA_T1, STA_T2};
use phri_core::{GeneratorSpec, ObserverOptions, SuperTwistingGains};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arm::PyPlanarArm;
use crate::conv::{mat_out, read_per_joint, read_rows, read_scalar, read_str};
use crate::errors::{IntoPyResult, PhriError};
use crate::observer::{read_friction, read_torque};

/// The residual names `replay_residual` accepts.
pub(crate) const GENERATOR_NAMES: [&str; 2] = ["dob", "super_twisting"];

/// Per-joint gains, or the default on every joint.
fn gains(
    obj: Option<&Bound<'_, PyAny>>,
    name: &'static str,
    n: usize,
    default: f64,
) -> PyResult<Vec<f64>> {
    match obj {
        Some(o) if !o.is_none() => read_per_joint(o, name, n),
        _ => Ok(vec![default; n]),
    }
}

#[doc = doc!(replay_residual)]
#[pyfunction]
#[pyo3(signature = (arm, kind, q, qd, tau, dt = None, *, bandwidth = None, k1 = None, k2 = None, t1 = None, t2 = None, torque = None, friction = None, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn replay_residual<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    kind: &Bound<'py, PyAny>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    dt: Option<&Bound<'py, PyAny>>,
    bandwidth: Option<&Bound<'py, PyAny>>,
    k1: Option<&Bound<'py, PyAny>>,
    k2: Option<&Bound<'py, PyAny>>,
    t1: Option<&Bound<'py, PyAny>>,
    t2: Option<&Bound<'py, PyAny>>,
    torque: Option<&Bound<'py, PyAny>>,
    friction: Option<&Bound<'py, PyAny>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    crate::entry::guard("replay_residual", || {
        crate::entry::reject_unknown(kwargs, "replay_residual", None)?;
        let n = arm.inner.n();
        let kind = read_str(kind, "kind")?;
        let dt = match dt {
            Some(d) if !d.is_none() => read_scalar(d, "dt")?,
            _ => phri_core::defaults::DT,
        };
        let spec = match kind.as_str() {
            "dob" => GeneratorSpec::Dob {
                bandwidth: gains(bandwidth, "bandwidth", n, DOB_BANDWIDTH)?,
            },
            "super_twisting" => GeneratorSpec::SuperTwisting(
                SuperTwistingGains::try_new(
                    n,
                    &gains(k1, "k1", n, STA_K1)?,
                    &gains(k2, "k2", n, STA_K2)?,
                    &gains(t1, "t1", n, STA_T1)?,
                    &gains(t2, "t2", n, STA_T2)?,
                    dt,
                )
                .py()?,
            ),
            other => {
                return Err(PhriError::new_err(format!(
                    "kind: expected one of {GENERATOR_NAMES:?}, got {other:?}"
                )));
            }
        };
        let (q, t) = read_rows(q, "q", n)?;
        let (qd, _) = read_rows(qd, "qd", n)?;
        let (tau, _) = read_rows(tau, "tau", n)?;
        let options = ObserverOptions {
            torque: read_torque(torque)?,
            friction: read_friction(friction)?,
        };
        let model = arm.inner.clone();
        let r = py
            .detach(|| phri_core::replay_generator(&model, &spec, &q, &qd, &tau, dt, &options))
            .py()?;
        mat_out(py, r, t, n)
    })
}
