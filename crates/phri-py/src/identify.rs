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
use crate::errors::IntoPyResult;
use crate::friction::PyJointFriction;

fn named<'py>(py: Python<'py>, names: &[String], values: &[f64]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in names.iter().zip(values) {
        d.set_item(k, *v)?;
    }
    Ok(d)
}

#[doc = doc!(Identification)]
#[pyclass(name = "Identification", module = "phri._core", frozen)]
pub struct PyIdentification {
    inner: Identification,
}

#[pymethods]
impl PyIdentification {
    #[doc = doc!(Identification.arm)]
    #[getter]
    fn arm(&self) -> PyPlanarArm {
        PyPlanarArm {
            inner: self.inner.arm.clone(),
        }
    }
    #[doc = doc!(Identification.mass_scale)]
    #[getter]
    fn mass_scale(&self) -> f64 {
        self.inner.mass_scale
    }
    #[doc = doc!(Identification.friction)]
    #[getter]
    fn friction(&self) -> PyJointFriction {
        PyJointFriction {
            inner: self.inner.friction.clone(),
        }
    }
    #[doc = doc!(Identification.base_parameters)]
    #[getter]
    fn base_parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.base.names, &self.inner.base.values)
    }
    #[doc = doc!(Identification.base_standard_errors)]
    #[getter]
    fn base_standard_errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.base.names, &self.inner.base_std)
    }
    #[doc = doc!(Identification.friction_parameters)]
    #[getter]
    fn friction_parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.friction_names, &self.inner.friction_values)
    }
    #[doc = doc!(Identification.friction_standard_errors)]
    #[getter]
    fn friction_standard_errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.friction_names, &self.inner.friction_std)
    }
    #[doc = doc!(Identification.condition_number)]
    #[getter]
    fn condition_number(&self) -> f64 {
        self.inner.condition_number
    }
    #[doc = doc!(Identification.residual_rms)]
    #[getter]
    fn residual_rms<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.residual_rms)
    }
    #[doc = doc!(Identification.holdout_rms)]
    #[getter]
    fn holdout_rms<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.holdout_rms.as_ref().map(|v| vec_out(py, v))
    }
    #[doc = doc!(Identification.rows)]
    #[getter]
    fn rows(&self) -> Vec<usize> {
        self.inner.rows.clone()
    }
    #[doc = doc!(Identification.dt)]
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    #[doc = doc!(Identification.samples)]
    #[getter]
    fn samples(&self) -> usize {
        self.inner.samples
    }
    #[doc = doc!(Identification.resampled)]
    #[getter]
    fn resampled(&self) -> bool {
        self.inner.resampled
    }
    #[doc = doc!(Identification.decimation)]
    #[getter]
    fn decimation(&self) -> usize {
        self.inner.decimation
    }
    #[doc = doc!(Identification.warnings)]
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

#[doc = doc!(identify)]
#[pyfunction]
#[pyo3(signature = (
    arm, t, q, qd, tau, *, torque, velocity = "position".to_owned(),
    cutoff_hz = phri_core::DEFAULT_CUTOFF_HZ, filter_order = phri_core::DEFAULT_FILTER_ORDER,
    smoothing_velocity = None, stribeck_velocity = None,
    min_speed = phri_core::DEFAULT_MIN_SPEED, decimation = None, masses = None,
    torque_noise = None, holdout = None, **kwargs))]
#[pyo3(text_signature = None)]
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
                    in_log(crate::errors::shape_error(
                        name,
                        format!("{name}: expected an array, got None"),
                    ))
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
                    return Err(in_log(crate::errors::shape_error(
                        name,
                        format!(
                            "{name}: expected {} rows (the length of t), got {r}",
                            tk.len()
                        ),
                    )));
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
                crate::errors::shape_error(
                    "holdout",
                    "holdout: expected a list of log indices".to_owned(),
                )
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
                crate::errors::shape_error(
                    name,
                    format!("{name}: expected a list of {count} arrays (one per log, as t)"),
                )
            })?;
            if k != count {
                return Err(crate::errors::shape_error(
                    name,
                    format!("{name}: expected {count} logs (as t), got {k}"),
                ));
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

#[doc = doc!(zero_phase_velocity)]
#[pyfunction]
#[pyo3(signature = (t, q, *, cutoff_hz = phri_core::DEFAULT_CUTOFF_HZ, filter_order = phri_core::DEFAULT_FILTER_ORDER, **kwargs))]
#[pyo3(text_signature = None)]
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
                crate::errors::type_error(
                    "q",
                    format!("q: expected an array of numbers, got {}", type_name(q)),
                )
            })?;
        let [_, n] = shape[..] else {
            return Err(crate::errors::shape_error(
                "q",
                format!("q: expected an array of shape (T, n), got shape {shape:?}"),
            ));
        };
        let (q, rows) = read_rows(q, "q", n)?;
        if rows != t.len() {
            return Err(crate::errors::shape_error(
                "q",
                format!("q: expected {} rows (the length of t), got {rows}", t.len()),
            ));
        }
        let v = py
            .detach(|| phri_core::zero_phase_velocity(&t, &q, n, cutoff_hz, filter_order))
            .py()?;
        mat_out(py, v, rows, n)
    })
}

#[doc = doc!(base_parameters)]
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

#[doc = doc!(FourierTrajectory)]
#[pyclass(name = "FourierTrajectory", module = "phri._core", frozen)]
pub struct PyFourierTrajectory {
    inner: FourierTrajectory,
}

#[pymethods]
impl PyFourierTrajectory {
    #[doc = doc!(FourierTrajectory.t)]
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.t)
    }
    #[doc = doc!(FourierTrajectory.q)]
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.q.clone(), r.t.len(), r.n)
    }
    #[doc = doc!(FourierTrajectory.qd)]
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.qd.clone(), r.t.len(), r.n)
    }
    #[doc = doc!(FourierTrajectory.qdd)]
    #[getter]
    fn qdd<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.qdd.clone(), r.t.len(), r.n)
    }
    #[doc = doc!(FourierTrajectory.offset)]
    #[getter]
    fn offset<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.offset)
    }
    #[doc = doc!(FourierTrajectory.cos_coefficients)]
    #[getter]
    fn cos_coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.cos_coef.clone(), r.n, r.harmonics)
    }
    #[doc = doc!(FourierTrajectory.sin_coefficients)]
    #[getter]
    fn sin_coefficients<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let r = &self.inner;
        mat_out(py, r.sin_coef.clone(), r.n, r.harmonics)
    }
    #[doc = doc!(FourierTrajectory.base_frequency)]
    #[getter]
    fn base_frequency(&self) -> f64 {
        self.inner.base_frequency
    }
    #[doc = doc!(FourierTrajectory.harmonics)]
    #[getter]
    fn harmonics(&self) -> usize {
        self.inner.harmonics
    }
    #[doc = doc!(FourierTrajectory.periods)]
    #[getter]
    fn periods(&self) -> usize {
        self.inner.periods
    }
    #[doc = doc!(FourierTrajectory.dt)]
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    #[doc = doc!(FourierTrajectory.duration)]
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.periods as f64 / self.inner.base_frequency
    }
    #[doc = doc!(FourierTrajectory.condition_number)]
    #[getter]
    fn condition_number(&self) -> f64 {
        self.inner.condition_number
    }
    #[doc = doc!(FourierTrajectory.candidate)]
    #[getter]
    fn candidate(&self) -> usize {
        self.inner.candidate
    }

    #[doc = doc!(FourierTrajectory.sample)]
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
        crate::errors::type_error(
            "position_limits",
            format!(
                "position_limits: expected (lower, upper), each one value or {n}, got {}",
                type_name(obj)
            ),
        )
    };
    if obj.len().map_err(|_| pair())? != 2 {
        return Err(pair());
    }
    let lower = read_per_joint(&obj.get_item(0)?, "position_limits", n)?;
    let upper = read_per_joint(&obj.get_item(1)?, "position_limits", n)?;
    Ok((lower, upper))
}

#[doc = doc!(fourier_trajectory)]
#[pyfunction]
#[pyo3(signature = (
    arm, *, position_limits, velocity_limits, acceleration_limits,
    base_frequency = phri_core::DEFAULT_BASE_FREQUENCY, harmonics = phri_core::DEFAULT_HARMONICS,
    periods = 1, dt = phri_core::defaults::DT, candidates = phri_core::DEFAULT_CANDIDATES, seed = 0, **kwargs))]
#[pyo3(text_signature = None)]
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
