//! `phri.identify`, `phri.base_parameters`, `phri.fourier_trajectory` and their results.

use numpy::{PyArray1, PyArray2};
use phri_core::{
    FourierConfig, FourierTrajectory, Identification, IdentifyOptions, TorqueSignal, VelocitySource,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::arm::PyPlanarArm;
use crate::conv::{
    mat_out, read_count, read_per_joint, read_rows, read_scalar, read_str, read_vec, type_name,
    vec_out,
};
use crate::errors::{IntoPyResult, PhriError, ShapeError};
use crate::friction::PyJointFriction;

fn named<'py>(py: Python<'py>, names: &[String], values: &[f64]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in names.iter().zip(values) {
        d.set_item(k, *v)?;
    }
    Ok(d)
}

/// The result of `phri.identify`: base parameters and friction with their standard errors, the
/// fit's quality, and one physical arm with the identified dynamics.
#[pyclass(name = "Identification", module = "phri._core", frozen)]
pub struct PyIdentification {
    inner: Identification,
}

#[pymethods]
impl PyIdentification {
    /// One physical arm with the identified base parameters: the `masses` given to `identify`,
    /// or the model's scaled by `mass_scale` (see docs/identification.md).
    #[getter]
    fn arm(&self) -> PyPlanarArm {
        PyPlanarArm {
            inner: self.inner.arm.clone(),
        }
    }
    /// The common factor applied to the model's masses in `arm` (1 when they give a physical
    /// arm as they are; the masses are not identifiable).
    #[getter]
    fn mass_scale(&self) -> f64 {
        self.inner.mass_scale
    }
    /// The identified friction (estimates below their physical bound clamped; see `warnings`).
    #[getter]
    fn friction(&self) -> PyJointFriction {
        PyJointFriction {
            inner: self.inner.friction.clone(),
        }
    }
    /// `{"diag[a]": kg·m², "G[a]": kg·m}`: the identified base parameters.
    #[getter]
    fn base_parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.base.names, &self.inner.base.values)
    }
    /// Standard errors of `base_parameters` (same keys and units).
    #[getter]
    fn base_standard_errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.base.names, &self.inner.base_std)
    }
    /// `{"viscous[i]": N·m·s/rad, "coulomb[i]": N·m, ("static[i]": N·m)}`: the least-squares
    /// estimates before clamping.
    #[getter]
    fn friction_parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.friction_names, &self.inner.friction_values)
    }
    /// Standard errors of `friction_parameters`.
    #[getter]
    fn friction_standard_errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.friction_names, &self.inner.friction_std)
    }
    /// Condition number of the weighted, column-scaled regressor.
    #[getter]
    fn condition_number(&self) -> f64 {
        self.inner.condition_number
    }
    /// RMS of the (filtered) torque residual per joint over the rows used (N·m).
    #[getter]
    fn residual_rms<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.residual_rms)
    }
    /// The torque prediction error per joint on the held-out logs (N·m RMS, filtered torque);
    /// None without held-out logs.
    #[getter]
    fn holdout_rms<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.holdout_rms.as_ref().map(|v| vec_out(py, v))
    }
    /// Rows of the regression per joint.
    #[getter]
    fn rows(&self) -> Vec<usize> {
        self.inner.rows.clone()
    }
    /// Period of the grid the log was filtered on (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    /// Samples of that grid.
    #[getter]
    fn samples(&self) -> usize {
        self.inner.samples
    }
    /// Whether irregular timestamps made a resampling necessary.
    #[getter]
    fn resampled(&self) -> bool {
        self.inner.resampled
    }
    /// The row spacing used (samples).
    #[getter]
    fn decimation(&self) -> usize {
        self.inner.decimation
    }
    /// Things to know about the result (clamped estimates).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings.clone()
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        let fmt = |names: &[String], v: &[f64], s: &[f64]| {
            names
                .iter()
                .zip(v.iter().zip(s))
                .map(|(k, (v, s))| format!("{k}={v:.6e}±{s:.1e}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "Identification({}; {}; condition_number={:.3}, residual_rms={:?})",
            fmt(&r.base.names, &r.base.values, &r.base_std),
            fmt(&r.friction_names, &r.friction_values, &r.friction_std),
            r.condition_number,
            r.residual_rms
        )
    }
}

/// Identifies the base parameters and the joint friction of `arm`'s robot from a log of free
/// motion (no contact): `t` (s, shape (T,), strictly increasing), `q` (rad), `qd` (rad/s; may
/// be None unless `velocity="measured"`), `tau` (N·m), each (T, n). `torque` says what a
/// torque sample is: "held" (applied from t[k] to t[k+1]: a commanded torque, as phri's own
/// loop and simulation log it) or "sampled" (a measured torque at t[k]).
#[pyfunction]
#[pyo3(signature = (
    arm, t, q, qd, tau, *, torque, velocity = "position".to_owned(),
    cutoff_hz = phri_core::DEFAULT_CUTOFF_HZ, filter_order = phri_core::DEFAULT_FILTER_ORDER,
    smoothing_velocity = None, stribeck_velocity = None,
    min_speed = phri_core::DEFAULT_MIN_SPEED, decimation = None, masses = None,
    torque_noise = None, holdout = None, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn identify<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    t: &Bound<'py, PyAny>,
    q: &Bound<'py, PyAny>,
    qd: Option<&Bound<'py, PyAny>>,
    tau: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg_torque)] torque: String,
    #[pyo3(from_py_with = arg_velocity)] velocity: String,
    #[pyo3(from_py_with = arg_cutoff)] cutoff_hz: f64,
    #[pyo3(from_py_with = arg_filter_order)] filter_order: usize,
    smoothing_velocity: Option<&Bound<'_, PyAny>>,
    stribeck_velocity: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = arg_min_speed)] min_speed: f64,
    decimation: Option<&Bound<'_, PyAny>>,
    masses: Option<&Bound<'_, PyAny>>,
    torque_noise: Option<&Bound<'_, PyAny>>,
    holdout: Option<&Bound<'_, PyAny>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyIdentification> {
    crate::entry::guard("identify", || {
        crate::entry::reject_unknown(kwargs, "identify", None)?;
        let model = arm.inner.clone();
        let n = model.n();
        // A campaign: t, q, tau (and qd) are lists of one array per log.
        let campaign = (t.cast::<PyList>().is_ok() || t.cast::<PyTuple>().is_ok())
            && t.len().is_ok_and(|k| k > 0)
            && t.get_item(0).is_ok_and(|first| first.len().is_ok());
        let count = if campaign { t.len()? } else { 1 };
        let ts = log_items(Some(t), "t", count, campaign)?;
        let qs = log_items(Some(q), "q", count, campaign)?;
        let qds = log_items(qd, "qd", count, campaign)?;
        let taus = log_items(Some(tau), "tau", count, campaign)?;
        type Log = (Vec<f64>, Vec<f64>, Option<Vec<f64>>, Vec<f64>);
        let mut logs: Vec<Log> = Vec::with_capacity(count);
        for k in 0..count {
            let in_log = |e: PyErr| -> PyErr {
                if campaign {
                    let py = e.get_type(t.py());
                    let msg = format!("log {k}: {}", e.value(t.py()));
                    PyErr::from_type(py, msg)
                } else {
                    e
                }
            };
            let need = |v: &Option<Bound<'py, PyAny>>, name: &'static str| {
                v.clone().ok_or_else(|| {
                    in_log(ShapeError::new_err(format!(
                        "{name}: expected an array, got None"
                    )))
                })
            };
            let tk = read_vec(&need(&ts[k], "t")?, "t").map_err(in_log)?;
            let (qk, rows) = read_rows(&need(&qs[k], "q")?, "q", n).map_err(in_log)?;
            let (tauk, tau_rows) = read_rows(&need(&taus[k], "tau")?, "tau", n).map_err(in_log)?;
            let qdk = match &qds[k] {
                Some(v) => Some(read_rows(v, "qd", n).map_err(in_log)?),
                None => None,
            };
            for (name, r) in [("q", rows), ("tau", tau_rows)]
                .into_iter()
                .chain(qdk.as_ref().map(|(_, r)| ("qd", *r)))
            {
                if r != tk.len() {
                    return Err(in_log(ShapeError::new_err(format!(
                        "{name}: expected {} rows (the length of t), got {r}",
                        tk.len()
                    ))));
                }
            }
            logs.push((tk, qk, qdk.map(|(v, _)| v), tauk));
        }
        let mut opts = IdentifyOptions::new(TorqueSignal::from_name(&torque).py()?);
        opts.velocity = VelocitySource::from_name(&velocity).py()?;
        opts.cutoff_hz = cutoff_hz;
        opts.filter_order = filter_order;
        if let Some(v) = smoothing_velocity {
            opts.smoothing_velocity = read_per_joint(v, "smoothing_velocity", n)?;
        }
        opts.stribeck_velocity = stribeck_velocity
            .map(|v| read_per_joint(v, "stribeck_velocity", n))
            .transpose()?;
        opts.min_speed = min_speed;
        opts.decimation = decimation
            .map(|v| read_count(v, "decimation"))
            .transpose()?;
        opts.masses = masses.map(|v| read_vec(v, "masses")).transpose()?;
        opts.torque_noise = torque_noise
            .filter(|v| !v.is_none())
            .map(|v| read_per_joint(v, "torque_noise", n))
            .transpose()?;
        if let Some(h) = holdout.filter(|h| !h.is_none()) {
            let k = h.len().map_err(|_| {
                ShapeError::new_err("holdout: expected a list of log indices".to_owned())
            })?;
            opts.holdout = (0..k)
                .map(|i| read_count(&h.get_item(i)?, "holdout"))
                .collect::<PyResult<Vec<usize>>>()?;
        }
        let result = py
            .detach(|| {
                let refs: Vec<phri_core::LogRef<'_>> = logs
                    .iter()
                    .map(|(t, q, qd, tau)| phri_core::LogRef {
                        t,
                        q,
                        qd: qd.as_deref(),
                        tau,
                    })
                    .collect();
                phri_core::identify_logs(&model, &refs, &opts)
            })
            .py()?;
        Ok(PyIdentification { inner: result })
    })
}

/// The logs' arrays of one argument: the object itself for one log, else its `count` items
/// (`None` for a missing argument or item).
fn log_items<'py>(
    obj: Option<&Bound<'py, PyAny>>,
    name: &'static str,
    count: usize,
    campaign: bool,
) -> PyResult<Vec<Option<Bound<'py, PyAny>>>> {
    match obj {
        None => Ok(vec![None; count]),
        Some(o) if o.is_none() => Ok(vec![None; count]),
        Some(o) if !campaign => Ok(vec![Some(o.clone())]),
        Some(o) => {
            let k = o.len().map_err(|_| {
                ShapeError::new_err(format!(
                    "{name}: expected a list of {count} arrays (one per log, as t)"
                ))
            })?;
            if k != count {
                return Err(ShapeError::new_err(format!(
                    "{name}: expected {count} logs (as t), got {k}"
                )));
            }
            (0..k)
                .map(|i| {
                    let item = o.get_item(i)?;
                    Ok(if item.is_none() { None } else { Some(item) })
                })
                .collect()
        }
    }
}

fn arg_torque(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    read_str(obj, "torque")
}
fn arg_velocity(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    read_str(obj, "velocity")
}
fn arg_cutoff(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    read_scalar(obj, "cutoff_hz")
}
fn arg_min_speed(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    read_scalar(obj, "min_speed")
}
fn arg_filter_order(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    read_count(obj, "filter_order")
}
fn arg_base_frequency(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    read_scalar(obj, "base_frequency")
}
fn arg_harmonics(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    read_count(obj, "harmonics")
}
fn arg_periods(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    read_count(obj, "periods")
}
fn arg_candidates(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    read_count(obj, "candidates")
}
fn arg_seed(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    read_count(obj, "seed")
}

/// The joint velocity `phri.identify` uses by default (rad/s, shape (T, n)): the central
/// difference of the zero-phase Butterworth low-pass of `q` (rad, (T, n), sampled at `t` s),
/// at the times `t`. No estimator lag, but non-causal (a sudden change shows ~1/`cutoff_hz` s
/// early): for replaying logs offline, e.g. `replay_observer(arm, q, v, tau, gain)`.
#[pyfunction]
#[pyo3(signature = (t, q, *, cutoff_hz = phri_core::DEFAULT_CUTOFF_HZ, filter_order = phri_core::DEFAULT_FILTER_ORDER, **kwargs))]
pub fn zero_phase_velocity<'py>(
    py: Python<'py>,
    t: &Bound<'py, PyAny>,
    q: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = arg_cutoff)] cutoff_hz: f64,
    #[pyo3(from_py_with = arg_filter_order)] filter_order: usize,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    crate::entry::guard("zero_phase_velocity", || {
        crate::entry::reject_unknown(kwargs, "zero_phase_velocity", None)?;
        let t = read_vec(t, "t")?;
        let shape: Vec<usize> = PyModule::import(py, "numpy")?
            .getattr("shape")?
            .call1((q,))
            .and_then(|s| s.extract())
            .map_err(|_| {
                PhriError::new_err(format!(
                    "q: expected an array of numbers, got {}",
                    type_name(q)
                ))
            })?;
        let [_, n] = shape[..] else {
            return Err(ShapeError::new_err(format!(
                "q: expected an array of shape (T, n), got shape {shape:?}"
            )));
        };
        let (q, rows) = read_rows(q, "q", n)?;
        if rows != t.len() {
            return Err(ShapeError::new_err(format!(
                "q: expected {} rows (the length of t), got {rows}",
                t.len()
            )));
        }
        let v = py
            .detach(|| phri_core::zero_phase_velocity(&t, &q, n, cutoff_hz, filter_order))
            .py()?;
        mat_out(py, v, rows, n)
    })
}

/// The base parameters of `arm`, the quantities `phri.identify` estimates:
/// `{"diag[a]": I_a + m_a c_a² + l_a² Σ_{k>a} m_k (kg·m²), "G[a]": m_a c_a + l_a Σ_{k>a} m_k
/// (kg·m)}`, without G[0] in a horizontal plane (gravity 0), where it has no effect.
#[pyfunction]
#[pyo3(signature = (arm, **kwargs))]
pub fn base_parameters<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    crate::entry::guard("base_parameters", || {
        crate::entry::reject_unknown(kwargs, "base_parameters", None)?;
        let b = phri_core::base_parameters(&arm.inner);
        named(py, &b.names, &b.values)
    })
}

/// An exciting trajectory for identification: a finite Fourier series per joint, within the
/// joint limits, at rest (zero velocity and acceleration) at both ends.
#[pyclass(name = "FourierTrajectory", module = "phri._core", frozen)]
pub struct PyFourierTrajectory {
    inner: FourierTrajectory,
}

#[pymethods]
impl PyFourierTrajectory {
    /// Sample times (s), shape (T,), from 0 to `duration`.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.t)
    }
    /// Positions (rad), shape (T, n).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.q.clone(), r.t.len(), r.n)
    }
    /// Velocities (rad/s), shape (T, n).
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.qd.clone(), r.t.len(), r.n)
    }
    /// Accelerations (rad/s²), shape (T, n).
    #[getter]
    fn qdd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.qdd.clone(), r.t.len(), r.n)
    }
    /// q_i0 (rad), shape (n,).
    #[getter]
    fn offset<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.offset)
    }
    /// a_ik (rad/s), shape (n, H): the cosine coefficients of the velocity.
    #[getter]
    fn cos_coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.cos_coef.clone(), r.n, r.harmonics)
    }
    /// b_ik (rad/s), shape (n, H): the sine coefficients of the velocity.
    #[getter]
    fn sin_coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.sin_coef.clone(), r.n, r.harmonics)
    }
    /// Base frequency f (Hz).
    #[getter]
    fn base_frequency(&self) -> f64 {
        self.inner.base_frequency
    }
    /// Number of harmonics H.
    #[getter]
    fn harmonics(&self) -> usize {
        self.inner.harmonics
    }
    /// Number of periods.
    #[getter]
    fn periods(&self) -> usize {
        self.inner.periods
    }
    /// Sample period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    /// `periods / base_frequency` (s): the time of the last sample.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.periods as f64 / self.inner.base_frequency
    }
    /// Condition number of the column-scaled identification regressor on the trajectory.
    #[getter]
    fn condition_number(&self) -> f64 {
        self.inner.condition_number
    }
    /// The draw (0-based) that was kept.
    #[getter]
    fn candidate(&self) -> usize {
        self.inner.candidate
    }

    /// q (rad), qd (rad/s), qdd (rad/s²) at time(s) `t` (s): shape (n,) each for a number,
    /// (T, n) for an array of shape (T,).
    #[pyo3(signature = (t, **kwargs))]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        crate::entry::guard("FourierTrajectory.sample", || {
            crate::entry::reject_unknown(kwargs, "FourierTrajectory", Some("sample"))?;
            let r = &self.inner;
            let n = r.n;
            let scalar = t.extract::<f64>().is_ok() && !t.hasattr("__len__")?;
            let times = read_vec(t, "t")?;
            phri_core::check_finite("t", &times).py()?;
            let m = times.len();
            let (mut q, mut qd, mut qdd) = (vec![0.0; m * n], vec![0.0; m * n], vec![0.0; m * n]);
            for (j, &tj) in times.iter().enumerate() {
                let s = j * n..(j + 1) * n;
                r.sample_into(tj, &mut q[s.clone()], &mut qd[s.clone()], &mut qdd[s]);
            }
            if scalar {
                return Ok((
                    vec_out(py, &q).into_any(),
                    vec_out(py, &qd).into_any(),
                    vec_out(py, &qdd).into_any(),
                ));
            }
            Ok((
                mat_out(py, q, m, n)?.into_any(),
                mat_out(py, qd, m, n)?.into_any(),
                mat_out(py, qdd, m, n)?.into_any(),
            ))
        })
    }

    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "FourierTrajectory(n={}, base_frequency={}, harmonics={}, periods={}, dt={}, \
             condition_number={:.3}, candidate={})",
            r.n, r.base_frequency, r.harmonics, r.periods, r.dt, r.condition_number, r.candidate
        )
    }
}

/// A (lower, upper) pair of per-joint limits.
fn read_limits(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let pair = || {
        PhriError::new_err(format!(
            "position_limits: expected (lower, upper), each one value or {n}, got {}",
            type_name(obj)
        ))
    };
    if obj.len().map_err(|_| pair())? != 2 {
        return Err(pair());
    }
    let lower = read_per_joint(&obj.get_item(0)?, "position_limits", n)?;
    let upper = read_per_joint(&obj.get_item(1)?, "position_limits", n)?;
    Ok((lower, upper))
}

/// An exciting trajectory for `arm` (Swevers et al. 1997): per joint
/// `qd_i = Σ_k a_ik cos(2πkft) + b_ik sin(2πkft)`, k = 1..`harmonics`, over `periods` periods of
/// 1/`base_frequency` (Hz) sampled every `dt` (s); at rest at both ends; within
/// `position_limits` = (lower, upper) (rad), `velocity_limits` (rad/s) and
/// `acceleration_limits` (rad/s²), each one value or one per joint; the best-conditioned of
/// `candidates` draws from `seed`.
#[pyfunction]
#[pyo3(signature = (
    arm, *, position_limits, velocity_limits, acceleration_limits,
    base_frequency = phri_core::DEFAULT_BASE_FREQUENCY, harmonics = phri_core::DEFAULT_HARMONICS,
    periods = 1, dt = phri_core::defaults::DT, candidates = phri_core::DEFAULT_CANDIDATES, seed = 0, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn fourier_trajectory(
    py: Python<'_>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    position_limits: &Bound<'_, PyAny>,
    velocity_limits: &Bound<'_, PyAny>,
    acceleration_limits: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = arg_base_frequency)] base_frequency: f64,
    #[pyo3(from_py_with = arg_harmonics)] harmonics: usize,
    #[pyo3(from_py_with = arg_periods)] periods: usize,
    #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
    #[pyo3(from_py_with = arg_candidates)] candidates: usize,
    #[pyo3(from_py_with = arg_seed)] seed: usize,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyFourierTrajectory> {
    crate::entry::guard("fourier_trajectory", || {
        crate::entry::reject_unknown(kwargs, "fourier_trajectory", None)?;
        let model = arm.inner.clone();
        let n = model.n();
        let (lower, upper) = read_limits(position_limits, n)?;
        let mut cfg = FourierConfig::new(
            &lower,
            &upper,
            &read_per_joint(velocity_limits, "velocity_limits", n)?,
            &read_per_joint(acceleration_limits, "acceleration_limits", n)?,
        );
        cfg.base_frequency = base_frequency;
        cfg.harmonics = harmonics;
        cfg.periods = periods;
        cfg.dt = dt;
        cfg.candidates = candidates;
        cfg.seed = seed as u64;
        let inner = py
            .detach(|| phri_core::fourier_trajectory(&model, &cfg))
            .py()?;
        Ok(PyFourierTrajectory { inner })
    })
}
