//! `phri.MomentumObserver`, `phri.error_residual`, `phri.replay_observer`.

use numpy::{PyArray1, PyArray2};
use phri_core::MomentumObserver;
use pyo3::prelude::*;

use crate::arm::PyPlanarArm;
use crate::conv::{mat_out, read_per_joint, read_rows, read_vec, read_vec_into, vec_out};
use crate::errors::IntoPyResult;

/// The momentum observer (`docs/residuals.md`): r → tau_ext through a first-order lag of time constant
/// 1/gain. `gain` K_I (1/s): one value or one per joint; `dt` (s).
#[pyclass(name = "MomentumObserver", module = "phri._core")]
pub struct PyMomentumObserver {
    inner: MomentumObserver,
    buf: [Vec<f64>; 3],
}

#[pymethods]
impl PyMomentumObserver {
    #[new]
    #[pyo3(signature = (arm, gain, dt = phri_core::defaults::DT))]
    fn new(
        #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
        gain: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
    ) -> PyResult<Self> {
        let n = arm.inner.n();
        let gain = read_per_joint(gain, "gain", n)?;
        let inner = MomentumObserver::try_new(&arm.inner, &gain, dt).py()?;
        Ok(Self {
            inner,
            buf: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        })
    }

    /// Starts at (q, qd): p_0 = M(q) qd, integral and r cleared.
    fn reset(&mut self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<()> {
        let [bq, bqd, _] = &mut self.buf;
        read_vec_into(q, "q", bq)?;
        read_vec_into(qd, "qd", bqd)?;
        self.inner.reset(bq, bqd).py()
    }

    /// One update with the new (q, qd) and `tau`, the torque applied over the period that
    /// just ended (N·m). Returns r (N·m), shape (n,).
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let [bq, bqd, btau] = &mut self.buf;
        read_vec_into(q, "q", bq)?;
        read_vec_into(qd, "qd", bqd)?;
        read_vec_into(tau, "tau", btau)?;
        Ok(vec_out(py, self.inner.update(bq, bqd, btau).py()?))
    }

    /// The current residual r (N·m).
    #[getter]
    fn residual<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.residual())
    }
    /// K_I (1/s).
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.gain())
    }
    /// The period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
}

/// `M(q) [K_P (q − q_ref) + K_D (qd − qd_ref)]` (N·m), `docs/residuals.md`, with the sign of `docs/conventions.md`; `kd=None` is
/// the paper's K_P-only form. Gains: one value or one per joint.
#[pyfunction]
#[pyo3(signature = (arm, q, qd, q_ref, qd_ref, kp, kd = None))]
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
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let kd = kd.map(|k| read_vec(k, "kd")).transpose()?;
    let r = phri_core::error_residual(
        &arm.inner,
        &read_vec(q, "q")?,
        &read_vec(qd, "qd")?,
        &read_vec(q_ref, "q_ref")?,
        &read_vec(qd_ref, "qd_ref")?,
        &read_vec(kp, "kp")?,
        kd.as_deref(),
    )
    .py()?;
    Ok(vec_out(py, &r))
}

/// Runs the momentum observer over a whole log: `q`, `qd`, `tau` of shape (T, n), `tau[k]` the
/// torque applied from sample k to k+1. Returns r, shape (T, n), r[0] = 0.
#[pyfunction]
#[pyo3(signature = (arm, q, qd, tau, gain, dt = phri_core::defaults::DT))]
pub fn replay_observer<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    gain: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = arm.inner.n();
    let (q, t) = read_rows(q, "q", n)?;
    let (qd, _) = read_rows(qd, "qd", n)?;
    let (tau, _) = read_rows(tau, "tau", n)?;
    let gain = read_per_joint(gain, "gain", n)?;
    let model = arm.inner.clone();
    let r = py
        .detach(|| phri_core::replay_observer(&model, &q, &qd, &tau, &gain, dt))
        .py()?;
    mat_out(py, r, t, n)
}
