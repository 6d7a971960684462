//! `phri.MomentumObserver`, `phri.error_residual`, `phri.replay_observer`.

use numpy::{PyArray1, PyArray2};
use phri_core::{JointFriction, MomentumObserver, ObserverOptions, Sampling, TorqueSignal};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arm::PyPlanarArm;
use crate::conv::{
    mat_out, read_per_joint, read_rows, read_scalar, read_str, read_vec, read_vec_into, type_name,
    vec_out,
};
use crate::errors::IntoPyResult;
use crate::friction::PyJointFriction;

/// A `friction=` argument: a `phri.JointFriction` or None.
pub(crate) fn read_friction(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<JointFriction>> {
    match obj {
        None => Ok(None),
        Some(o) if o.is_none() => Ok(None),
        Some(o) => o
            .cast::<PyJointFriction>()
            .map(|f| Some(f.get().inner.clone()))
            .map_err(|_| {
                crate::errors::type_error(
                    "friction",
                    format!(
                        "friction: expected a phri.JointFriction or None, got {}",
                        type_name(o)
                    ),
                )
            }),
    }
}

/// A `torque=` argument: "held" or "sampled".
pub(crate) fn read_torque(obj: Option<&Bound<'_, PyAny>>) -> PyResult<TorqueSignal> {
    match obj {
        None => Ok(TorqueSignal::Held),
        Some(o) => TorqueSignal::from_name(&read_str(o, "torque")?).py(),
    }
}

#[doc = doc!(MomentumObserver)]
#[pyclass(name = "MomentumObserver", module = "phri._core")]
pub struct PyMomentumObserver {
    inner: MomentumObserver,
    buf: [Vec<f64>; 3],
}

#[pymethods]
impl PyMomentumObserver {
    #[new]
    #[pyo3(signature = (arm, gain, dt = phri_core::defaults::DT, *, torque = None, friction = None, **kwargs))]
    #[pyo3(text_signature = None)]
    fn new(
        #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
        gain: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
        torque: Option<&Bound<'_, PyAny>>,
        friction: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("MomentumObserver", || {
            crate::entry::reject_unknown(kwargs, "MomentumObserver", None)?;
            let n = arm.inner.n();
            let gain = read_per_joint(gain, "gain", n)?;
            let options = ObserverOptions {
                torque: read_torque(torque)?,
                friction: read_friction(friction)?,
            };
            let inner = MomentumObserver::try_with_options(&arm.inner, &gain, dt, options).py()?;
            Ok(Self {
                inner,
                buf: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            })
        })
    }

    #[doc = doc!(MomentumObserver.reset)]
    #[pyo3(signature = (q, qd, tau = None, **kwargs))]
    fn reset(
        &mut self,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        tau: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        crate::entry::guard("MomentumObserver.reset", || {
            crate::entry::reject_unknown(kwargs, "MomentumObserver", Some("reset"))?;
            let [bq, bqd, btau] = &mut self.buf;
            read_vec_into(q, "q", bq)?;
            read_vec_into(qd, "qd", bqd)?;
            match tau {
                Some(t) if !t.is_none() => {
                    read_vec_into(t, "tau", btau)?;
                    self.inner.reset_with_torque(bq, bqd, btau).py()
                }
                _ => self.inner.reset(bq, bqd).py(),
            }
        })
    }

    #[doc = doc!(MomentumObserver.update)]
    #[pyo3(signature = (q, qd, tau, dt = None, **kwargs))]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        dt: Option<&Bound<'py, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::entry::guard("MomentumObserver.update", || {
            crate::entry::reject_unknown(kwargs, "MomentumObserver", Some("update"))?;
            let dt = match dt {
                Some(d) if !d.is_none() => read_scalar(d, "dt")?,
                _ => self.inner.dt(),
            };
            let [bq, bqd, btau] = &mut self.buf;
            read_vec_into(q, "q", bq)?;
            read_vec_into(qd, "qd", bqd)?;
            read_vec_into(tau, "tau", btau)?;
            Ok(vec_out(py, self.inner.update_dt(bq, bqd, btau, dt).py()?))
        })
    }

    #[doc = doc!(MomentumObserver.residual)]
    #[getter]
    fn residual<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.residual())
    }
    #[doc = doc!(MomentumObserver.gain)]
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.gain())
    }
    #[doc = doc!(MomentumObserver.dt)]
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    #[doc = doc!(MomentumObserver.torque)]
    #[getter]
    fn torque(&self) -> &'static str {
        self.inner.torque_signal().name()
    }
    #[doc = doc!(MomentumObserver.friction)]
    #[getter]
    fn friction(&self) -> Option<PyJointFriction> {
        self.inner
            .friction()
            .map(|f| PyJointFriction { inner: f.clone() })
    }
}

#[doc = doc!(error_residual)]
#[pyfunction]
#[pyo3(signature = (arm, q, qd, q_ref, qd_ref, kp, kd = None, *, friction = None, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn error_residual<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    q_ref: &Bound<'py, PyAny>,
    qd_ref: &Bound<'py, PyAny>,
    kp: &Bound<'py, PyAny>,
    kd: Option<&Bound<'py, PyAny>>,
    friction: Option<&Bound<'py, PyAny>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    crate::entry::guard("error_residual", || {
        crate::entry::reject_unknown(kwargs, "error_residual", None)?;
        let kd = kd.map(|k| read_vec(k, "kd")).transpose()?;
        let friction = read_friction(friction)?;
        let r = phri_core::error_residual_with(
            &arm.inner,
            &read_vec(q, "q")?,
            &read_vec(qd, "qd")?,
            &read_vec(q_ref, "q_ref")?,
            &read_vec(qd_ref, "qd_ref")?,
            &read_vec(kp, "kp")?,
            kd.as_deref(),
            friction.as_ref(),
        )
        .py()?;
        Ok(vec_out(py, &r))
    })
}

#[doc = doc!(replay_observer)]
#[pyfunction]
#[pyo3(signature = (arm, q, qd, tau, gain, dt = None, *, time = None, torque = None, friction = None, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn replay_observer<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    gain: &Bound<'py, PyAny>,
    dt: Option<&Bound<'py, PyAny>>,
    time: Option<&Bound<'py, PyAny>>,
    torque: Option<&Bound<'py, PyAny>>,
    friction: Option<&Bound<'py, PyAny>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    crate::entry::guard("replay_observer", || {
        crate::entry::reject_unknown(kwargs, "replay_observer", None)?;
        let n = arm.inner.n();
        let dt = match dt {
            Some(d) if !d.is_none() => Some(read_scalar(d, "dt")?),
            _ => None,
        };
        let time = match time {
            Some(t) if !t.is_none() => Some(read_vec(t, "time")?),
            _ => None,
        };
        if dt.is_some() && time.is_some() {
            return Err(crate::errors::arg_error(
                "dt",
                "dt: give dt (a fixed period) or time (one time stamp per sample), not both"
                    .to_owned(),
            ));
        }
        let (q, t) = read_rows(q, "q", n)?;
        let (qd, _) = read_rows(qd, "qd", n)?;
        let (tau, _) = read_rows(tau, "tau", n)?;
        if let Some(stamps) = &time
            && stamps.len() != t
        {
            return Err(crate::errors::shape_error(
                "time",
                format!(
                    "time: expected {t} values (the rows of q), got {}",
                    stamps.len()
                ),
            ));
        }
        let gain = read_per_joint(gain, "gain", n)?;
        let options = ObserverOptions {
            torque: read_torque(torque)?,
            friction: read_friction(friction)?,
        };
        let model = arm.inner.clone();
        let r = py
            .detach(|| {
                let sampling = match &time {
                    Some(stamps) => Sampling::Times(stamps),
                    None => Sampling::Period(dt.unwrap_or(phri_core::defaults::DT)),
                };
                phri_core::replay_observer_with(&model, &q, &qd, &tau, &gain, sampling, &options)
            })
            .py()?;
        mat_out(py, r, t, n)
    })
}
