//! `phri.ComputedTorque`, `phri.JointImpedance`, `phri.max_stable_kc`.

use numpy::PyArray1;
use phri_core::{ComputedTorque, JointImpedance};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arm::PyPlanarArm;
use crate::conv::{mat_out, read_per_joint, read_vec_into, vec_out};
use crate::errors::IntoPyResult;

fn opt_per_joint(
    obj: Option<&Bound<'_, PyAny>>,
    name: &'static str,
    n: usize,
) -> PyResult<Option<Vec<f64>>> {
    obj.map(|o| read_per_joint(o, name, n)).transpose()
}

#[doc = doc!(ComputedTorque)]
#[pyclass(name = "ComputedTorque", module = "phri._core")]
pub struct PyComputedTorque {
    inner: ComputedTorque,
    buf: [Vec<f64>; 5],
}

#[pymethods]
impl PyComputedTorque {
    #[new]
    #[pyo3(signature = (arm, kp, kd, torque_limit = None, **kwargs))]
    fn new(
        #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
        kp: &Bound<'_, PyAny>,
        kd: &Bound<'_, PyAny>,
        torque_limit: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("ComputedTorque", || {
            crate::entry::reject_unknown(kwargs, "ComputedTorque", None)?;
            let n = arm.inner.n();
            let kp = read_per_joint(kp, "kp", n)?;
            let kd = read_per_joint(kd, "kd", n)?;
            let limit = opt_per_joint(torque_limit, "torque_limit", n)?;
            let inner = ComputedTorque::try_new(&arm.inner, &kp, &kd, limit.as_deref()).py()?;
            Ok(Self {
                inner,
                buf: std::array::from_fn(|_| vec![0.0; n]),
            })
        })
    }

    #[doc = doc!(ComputedTorque.torque)]
    #[pyo3(signature = (q, qd, q_d, qd_d = None, qdd_d = None, **kwargs))]
    fn torque<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        q_d: &Bound<'py, PyAny>,
        qd_d: Option<&Bound<'py, PyAny>>,
        qdd_d: Option<&Bound<'py, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::entry::guard("ComputedTorque.torque", || {
            crate::entry::reject_unknown(kwargs, "ComputedTorque", Some("torque"))?;
            let [bq, bqd, bq_d, bqd_d, bqdd_d] = &mut self.buf;
            read_vec_into(q, "q", bq)?;
            read_vec_into(qd, "qd", bqd)?;
            read_vec_into(q_d, "q_d", bq_d)?;
            match qd_d {
                Some(v) => read_vec_into(v, "qd_d", bqd_d)?,
                None => bqd_d.fill(0.0),
            }
            match qdd_d {
                Some(v) => read_vec_into(v, "qdd_d", bqdd_d)?,
                None => bqdd_d.fill(0.0),
            }
            Ok(vec_out(
                py,
                self.inner.torque(bq, bqd, bq_d, bqd_d, bqdd_d).py()?,
            ))
        })
    }
}

#[doc = doc!(JointImpedance)]
#[pyclass(name = "JointImpedance", module = "phri._core")]
pub struct PyJointImpedance {
    inner: JointImpedance,
    buf: [Vec<f64>; 6],
}

#[pymethods]
impl PyJointImpedance {
    #[new]
    #[pyo3(signature = (arm, stiffness, damping, inertia = None, torque_limit = None, **kwargs))]
    fn new(
        #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
        stiffness: &Bound<'_, PyAny>,
        damping: &Bound<'_, PyAny>,
        inertia: Option<&Bound<'_, PyAny>>,
        torque_limit: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("JointImpedance", || {
            crate::entry::reject_unknown(kwargs, "JointImpedance", None)?;
            let n = arm.inner.n();
            let k = read_per_joint(stiffness, "stiffness", n)?;
            let b = read_per_joint(damping, "damping", n)?;
            let m = opt_per_joint(inertia, "inertia", n)?;
            let limit = opt_per_joint(torque_limit, "torque_limit", n)?;
            let inner =
                JointImpedance::try_new(&arm.inner, &k, &b, m.as_deref(), limit.as_deref()).py()?;
            Ok(Self {
                inner,
                buf: std::array::from_fn(|_| vec![0.0; n]),
            })
        })
    }

    #[doc = doc!(JointImpedance.torque)]
    #[pyo3(signature = (q, qd, q_d, qd_d = None, qdd_d = None, tau_ext_hat = None, **kwargs))]
    #[allow(clippy::too_many_arguments)]
    fn torque<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        q_d: &Bound<'py, PyAny>,
        qd_d: Option<&Bound<'py, PyAny>>,
        qdd_d: Option<&Bound<'py, PyAny>>,
        tau_ext_hat: Option<&Bound<'py, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::entry::guard("JointImpedance.torque", || {
            crate::entry::reject_unknown(kwargs, "JointImpedance", Some("torque"))?;
            let [bq, bqd, bq_d, bqd_d, bqdd_d, bth] = &mut self.buf;
            read_vec_into(q, "q", bq)?;
            read_vec_into(qd, "qd", bqd)?;
            read_vec_into(q_d, "q_d", bq_d)?;
            for (obj, name, buf) in [
                (qd_d, "qd_d", &mut *bqd_d),
                (qdd_d, "qdd_d", &mut *bqdd_d),
                (tau_ext_hat, "tau_ext_hat", &mut *bth),
            ] {
                match obj {
                    Some(v) => read_vec_into(v, name, buf)?,
                    None => buf.fill(0.0),
                }
            }
            Ok(vec_out(
                py,
                self.inner.torque(bq, bqd, bq_d, bqd_d, bqdd_d, bth).py()?,
            ))
        })
    }
}

#[doc = doc!(max_stable_kc)]
#[pyfunction]
#[pyo3(signature = (arm, observer_gain = None, dt = phri_core::defaults::DT, reaction_filter = 0.0, **kwargs))]
#[pyo3(text_signature = None)]
pub fn max_stable_kc(
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    observer_gain: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
    #[pyo3(from_py_with = crate::conv::args::reaction_filter)] reaction_filter: f64,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<f64> {
    crate::entry::guard("max_stable_kc", || {
        crate::entry::reject_unknown(kwargs, "max_stable_kc", None)?;
        let n = arm.inner.n();
        let gain = match observer_gain {
            Some(g) => read_per_joint(g, "observer_gain", n)?,
            None => vec![phri_core::defaults::OBSERVER_GAIN; n],
        };
        phri_core::check_positive("observer_gain", &gain).py()?;
        phri_core::check_positive_scalar("dt", dt).py()?;
        phri_core::check_non_negative("reaction_filter", &[reaction_filter]).py()?;
        phri_core::check_observer_gain("observer_gain", &gain, dt).py()?;
        let kc = phri_core::defaults::max_stable_kc(&arm.inner, &gain, dt, reaction_filter);
        // The bound grows as 1/dt: a dt far below any real period overflows it.
        if !kc.is_finite() {
            return Err(crate::errors::domain_error(
                "dt",
                format!(
                    "dt: {dt:?} s is too small: the stable K_C bound, which grows as 1/dt, overflows"
                ),
            ));
        }
        Ok(kc)
    })
}

#[doc = doc!(assigned_deflection)]
#[pyfunction]
#[pyo3(signature = (arm, q, tau_ext, kp, kc = None, **kwargs))]
pub fn assigned_deflection<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    q: &Bound<'py, PyAny>,
    tau_ext: &Bound<'py, PyAny>,
    kp: &Bound<'py, PyAny>,
    kc: Option<&Bound<'py, PyAny>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    crate::entry::guard("assigned_deflection", || {
        crate::entry::reject_unknown(kwargs, "assigned_deflection", None)?;
        let n = arm.inner.n();
        let kp = read_per_joint(kp, "kp", n)?;
        let kc = match kc {
            Some(k) => read_per_joint(k, "kc", n)?,
            None => vec![0.0; n],
        };
        let two_d = q
            .getattr("ndim")
            .and_then(|d| d.extract::<usize>())
            .unwrap_or(1)
            == 2;
        if two_d {
            let (qs, rows) = crate::conv::read_rows(q, "q", n)?;
            let (taus, rows_t) = crate::conv::read_rows(tau_ext, "tau_ext", n)?;
            if rows_t != rows {
                return Err(crate::errors::shape_error(
                    "tau_ext",
                    format!("tau_ext: expected {rows} rows like q, got {rows_t}"),
                ));
            }
            let mut out = Vec::with_capacity(rows * n);
            for r in 0..rows {
                let row = phri_core::assigned_deflection(
                    &arm.inner,
                    &qs[r * n..(r + 1) * n],
                    &taus[r * n..(r + 1) * n],
                    &kp,
                    &kc,
                )
                .py()?;
                out.extend_from_slice(&row);
            }
            return Ok(mat_out(py, out, rows, n)?.into_any());
        }
        let q = crate::conv::read_vec(q, "q")?;
        let tau = crate::conv::read_vec(tau_ext, "tau_ext")?;
        let x = phri_core::assigned_deflection(&arm.inner, &q, &tau, &kp, &kc).py()?;
        Ok(vec_out(py, &x).into_any())
    })
}

#[doc = doc!(replay_reaction_estimate)]
#[pyfunction]
#[pyo3(signature = (residual, detected, reaction_filter, dt = phri_core::defaults::DT, **kwargs))]
#[pyo3(text_signature = None)]
pub fn replay_reaction_estimate<'py>(
    py: Python<'py>,
    residual: &Bound<'py, PyAny>,
    detected: &Bound<'py, PyAny>,
    reaction_filter: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    crate::entry::guard("replay_reaction_estimate", || {
        crate::entry::reject_unknown(kwargs, "replay_reaction_estimate", None)?;
        let reaction_filter = crate::conv::read_scalar(reaction_filter, "reaction_filter")?;
        let n = residual
            .getattr("shape")
            .and_then(|s| s.extract::<(usize, usize)>())
            .map_err(|_| {
                crate::errors::shape_error(
                    "residual",
                    "residual: expected a (T, n) array".to_owned(),
                )
            })?
            .1;
        let (r, rows) = crate::conv::read_rows(residual, "residual", n)?;
        let det: Vec<bool> = crate::conv::read_vec(detected, "detected")?
            .iter()
            .map(|&v| v != 0.0)
            .collect();
        if det.len() != rows {
            return Err(crate::errors::shape_error(
                "detected",
                format!(
                    "detected: expected {rows} values like residual's rows, got {}",
                    det.len()
                ),
            ));
        }
        let mut out = vec![0.0; rows * n];
        phri_core::replay_reaction_estimate(n, &r, &det, reaction_filter, dt, &mut out).py()?;
        Ok(mat_out(py, out, rows, n)?.into_any())
    })
}
