//! `phri.Controller` (the whole 1 kHz cycle in one call) and `phri.simulate` (closed loop with
//! the exact plant).

use numpy::PyArray1;
use phri_core::defaults::{ControllerOptions, ReactionKind};
use phri_core::{
    AdaptiveLaw, ContactInput, Controller, DetectorConfig, EstimateStatus, EstimatorMethod,
    PointForce, Reaction, ResidualKind, Trajectory,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::arm::PyPlanarArm;
use crate::contact::PyContactEstimate;
use crate::conv::{
    mat_out, read_link, read_per_joint, read_rows_into, read_vec, read_vec_into, vec_out,
};
use crate::errors::IntoPyResult;
use crate::exclusive::{Exclusive, Guard};
use crate::plant::PyPlant;

fn per_joint_or(
    obj: Option<&Bound<'_, PyAny>>,
    name: &'static str,
    n: usize,
    default: impl FnOnce() -> Vec<f64>,
) -> PyResult<Vec<f64>> {
    match obj {
        Some(o) => read_per_joint(o, name, n),
        None => Ok(default()),
    }
}

#[doc = doc!(Controller)]
#[pyclass(name = "Controller", module = "phri._core", frozen)]
pub struct PyController {
    /// Everything, behind one busy flag (`crate::exclusive`: cheaper than pyo3's borrow flag
    /// on a call as short as a tick).
    state: Exclusive<ControllerState>,
}

/// The controller and the binding's buffers for its arguments.
pub(crate) struct ControllerState {
    inner: Controller,
    q: Vec<f64>,
    qd: Vec<f64>,
    extra: Vec<f64>,
    /// `state_row`'s buffer (4n + 14 values), reused.
    row: Vec<f64>,
    /// `simulate`'s copy of a force table, reused between calls up to `KEEP_FORCES` values.
    forces: Vec<f64>,
}

/// The largest force table (values) whose buffer a controller keeps for the next `simulate`
/// (1 MiB: 65,536 ticks); a longer one is freed after its run.
const KEEP_FORCES: usize = 1 << 17;

/// The controller for this call alone, or the "busy" error (another thread is running
/// `phri.simulate` with it, or the call re-entered through Python).
#[inline(always)]
pub(crate) fn lock<'a>(slf: &'a Bound<'_, PyController>) -> PyResult<Guard<'a, ControllerState>> {
    slf.get()
        .state
        .lock(slf.py())
        .ok_or_else(|| crate::entry::busy("Controller"))
}

impl ControllerState {
    /// The core controller, for the simulated world's tick (`crate::world`).
    pub(crate) fn core_mut(&mut self) -> &mut Controller {
        &mut self.inner
    }

    /// `step_scalars` once its `len` arguments are in hand (`crate::fastcall` reads them):
    /// `value(i)` is argument i as a float, None when it is not a number. The torque as a tuple
    /// of n floats. Nothing changes when the call is refused.
    pub(crate) fn step_values<'py>(
        &mut self,
        py: Python<'py>,
        len: usize,
        value: impl Fn(usize) -> Option<f64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.q.len();
        let with_applied = len == 3 * n;
        if len != 2 * n && !with_applied {
            return Err(crate::errors::shape_error(
                "step_scalars",
                format!(
                    "step_scalars: expected {} values (q then qd) or {} (q, qd, tau_applied), got {len}",
                    2 * n,
                    3 * n,
                ),
            ));
        }
        // The values land in the binding's buffers, which only the step reads: a refused call
        // leaves the controller as it was.
        let targets = self
            .q
            .iter_mut()
            .chain(self.qd.iter_mut())
            .chain(self.extra.iter_mut());
        let mut finite = true;
        for (i, slot) in targets.take(len).enumerate() {
            let x = value(i).ok_or_else(|| {
                crate::errors::arg_error(
                    "step_scalars",
                    format!("step_scalars: value {i} is not a number"),
                )
            })?;
            finite &= x.is_finite();
            *slot = x;
        }
        let tau = if with_applied {
            self.inner.step_with_applied(&self.q, &self.qd, &self.extra)
        } else if finite {
            // The values are checked as they are read: the lengths are right by construction.
            self.inner.step_unchecked(&self.q, &self.qd);
            Ok(self.inner.torque())
        } else {
            // The core's checks name the entry that is not finite.
            self.inner.step(&self.q, &self.qd)
        }
        .py()?;
        // Fixed-size tuples for the common arms: pyo3 builds them without the generic
        // iterator checks of `PyTuple::new`, which the stable ABI makes relatively costly.
        Ok(match *tau {
            [a, b] => (a, b).into_pyobject(py)?,
            [a, b, c] => (a, b, c).into_pyobject(py)?,
            _ => PyTuple::new(py, tau.iter().copied())?,
        })
    }
}

#[pymethods]
impl PyController {
    #[new]
    #[pyo3(signature = (
        arm, *, dt = phri_core::defaults::DT, kp = None, kd = None, residual = "error".to_owned(), observer_gain = None,
        threshold = None, release = None, norm_threshold = None, norm_release = None,
        reaction = "none".to_owned(), kc = None, stiffness = None, damping = None, reflex_gain = None,
        reflex_duration = phri_core::defaults::REFLEX_DURATION, torque_limit = None, estimator = "adaptive".to_owned(), estimator_gain = phri_core::defaults::ESTIMATOR_GAIN,
        min_force = phri_core::defaults::MIN_FORCE, initial_distance = None, error_kd = false, contact_threshold = None,
        threshold_velocity_gain = None, bias_window = 0.0, friction = None,
        reaction_filter = phri_core::defaults::REACTION_FILTER, estimator_law = "ratio".to_owned(),
        brake_rate = phri_core::defaults::BRAKE_RATE, release_delay = phri_core::defaults::RELEASE_DELAY,
        bandwidth = None, k1 = None, k2 = None, t1 = None, t2 = None,
        **kwargs
    ))]
    #[pyo3(text_signature = None)]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
        #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
        kp: Option<&Bound<'_, PyAny>>,
        kd: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::conv::args::residual)] residual: String,
        observer_gain: Option<&Bound<'_, PyAny>>,
        threshold: Option<&Bound<'_, PyAny>>,
        release: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::conv::args::norm_threshold)] norm_threshold: Option<f64>,
        #[pyo3(from_py_with = crate::conv::args::norm_release)] norm_release: Option<f64>,
        #[pyo3(from_py_with = crate::conv::args::reaction)] reaction: String,
        kc: Option<&Bound<'_, PyAny>>,
        stiffness: Option<&Bound<'_, PyAny>>,
        damping: Option<&Bound<'_, PyAny>>,
        reflex_gain: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::conv::args::reflex_duration)] reflex_duration: f64,
        torque_limit: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::conv::args::estimator)] estimator: String,
        #[pyo3(from_py_with = crate::conv::args::estimator_gain)] estimator_gain: f64,
        #[pyo3(from_py_with = crate::conv::args::min_force)] min_force: f64,
        #[pyo3(from_py_with = crate::conv::args::initial_distance)] initial_distance: Option<f64>,
        #[pyo3(from_py_with = crate::conv::args::error_kd)] error_kd: bool,
        contact_threshold: Option<&Bound<'_, PyAny>>,
        threshold_velocity_gain: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::conv::args::bias_window)] bias_window: f64,
        friction: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::conv::args::reaction_filter)] reaction_filter: f64,
        #[pyo3(from_py_with = crate::conv::args::estimator_law)] estimator_law: String,
        #[pyo3(from_py_with = crate::conv::args::brake_rate)] brake_rate: f64,
        #[pyo3(from_py_with = crate::conv::args::release_delay)] release_delay: f64,
        bandwidth: Option<&Bound<'_, PyAny>>,
        k1: Option<&Bound<'_, PyAny>>,
        k2: Option<&Bound<'_, PyAny>>,
        t1: Option<&Bound<'_, PyAny>>,
        t2: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("Controller", || {
            crate::entry::reject_unknown(kwargs, "Controller", None)?;
            let a = &arm.inner;
            let n = a.n();
            let joints = |o: Option<&Bound<'_, PyAny>>, name: &'static str| {
                o.map(|v| read_per_joint(v, name, n)).transpose()
            };
            let estimator = EstimatorMethod::parse(&estimator).map_err(|_| {
                crate::errors::arg_error(
                    "estimator",
                    format!("estimator: expected \"direct\" or \"adaptive\", got {estimator:?}"),
                )
            })?;
            let options = ControllerOptions {
                dt: Some(dt),
                kp: joints(kp, "kp")?,
                kd: joints(kd, "kd")?,
                residual: Some(ResidualKind::parse(&residual).py()?),
                observer_gain: joints(observer_gain, "observer_gain")?,
                bandwidth: joints(bandwidth, "bandwidth")?,
                k1: joints(k1, "k1")?,
                k2: joints(k2, "k2")?,
                t1: joints(t1, "t1")?,
                t2: joints(t2, "t2")?,
                threshold: joints(threshold, "threshold")?,
                release: joints(release, "release")?,
                norm_threshold,
                norm_release,
                release_delay: Some(release_delay),
                contact_threshold: joints(contact_threshold, "contact_threshold")?,
                threshold_velocity_gain: joints(
                    threshold_velocity_gain,
                    "threshold_velocity_gain",
                )?,
                reaction: Some(ReactionKind::parse(&reaction).py()?),
                kc: joints(kc, "kc")?,
                stiffness: joints(stiffness, "stiffness")?,
                damping: joints(damping, "damping")?,
                reflex_gain: joints(reflex_gain, "reflex_gain")?,
                reflex_duration: Some(reflex_duration),
                brake_rate: Some(brake_rate),
                torque_limit: joints(torque_limit, "torque_limit")?,
                estimator: Some(estimator),
                estimator_gain: Some(estimator_gain),
                min_force: Some(min_force),
                initial_distance,
                error_kd: Some(error_kd),
                bias_window: Some(bias_window),
                reaction_filter: Some(reaction_filter),
                estimator_law: Some(AdaptiveLaw::parse(&estimator_law).map_err(|_| {
                    crate::errors::arg_error("estimator_law", format!(
                        "estimator_law: expected \"ratio\" or \"normalised\", got {estimator_law:?}"
                    ))
                })?),
                friction: crate::observer::read_friction(friction)?,
            };
            let cfg = options.resolve(a).py()?;
            let inner = Controller::try_new(a, cfg).py()?;
            Ok(Self {
                state: Exclusive::new(ControllerState {
                    inner,
                    q: vec![0.0; n],
                    qd: vec![0.0; n],
                    extra: vec![0.0; n],
                    row: Vec::with_capacity(phri_world::controller_width(n)),
                    forces: Vec::new(),
                }),
            })
        })
    }

    #[doc = doc!(Controller.reset)]
    #[pyo3(signature = (q, qd, **kwargs))]
    fn reset(
        slf: &Bound<'_, Self>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        crate::entry::guard("Controller.reset", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("reset"))?;
            let mut this = lock(slf)?;
            let this = &mut *this;
            read_vec_into(q, "q", &mut this.q)?;
            read_vec_into(qd, "qd", &mut this.qd)?;
            this.inner.reset(&this.q, &this.qd).py()
        })
    }

    #[doc = doc!(Controller.resume)]
    #[pyo3(signature = (**kwargs))]
    fn resume(slf: &Bound<'_, Self>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        crate::entry::guard("Controller.resume", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("resume"))?;
            let mut this = lock(slf)?;
            let this = &mut *this;
            this.inner.resume();
            Ok(())
        })
    }

    #[doc = doc!(Controller.capture_bias)]
    #[pyo3(signature = (**kwargs))]
    fn capture_bias(slf: &Bound<'_, Self>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        crate::entry::guard("Controller.capture_bias", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("capture_bias"))?;
            let mut this = lock(slf)?;
            let this = &mut *this;
            this.inner.capture_bias();
            Ok(())
        })
    }
    #[doc = doc!(Controller.bias)]
    #[getter]
    fn bias<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.bias()))
    }
    #[doc = doc!(Controller.capturing_bias)]
    #[getter]
    fn capturing_bias(slf: &Bound<'_, Self>) -> PyResult<bool> {
        let this = lock(slf)?;
        Ok(this.inner.is_capturing_bias())
    }
    #[doc = doc!(Controller.contact)]
    #[getter]
    fn contact(slf: &Bound<'_, Self>) -> PyResult<bool> {
        let this = lock(slf)?;
        Ok(this.inner.is_contact())
    }

    #[doc = doc!(Controller.set_reference)]
    #[pyo3(signature = (q_d, qd_d = None, qdd_d = None, **kwargs))]
    fn set_reference(
        slf: &Bound<'_, Self>,
        q_d: &Bound<'_, PyAny>,
        qd_d: Option<&Bound<'_, PyAny>>,
        qdd_d: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        crate::entry::guard("Controller.set_reference", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("set_reference"))?;
            let mut this = lock(slf)?;
            let this = &mut *this;
            let q_d = read_vec(q_d, "q_d")?;
            let qd_d = qd_d.map(|v| read_vec(v, "qd_d")).transpose()?;
            let qdd_d = qdd_d.map(|v| read_vec(v, "qdd_d")).transpose()?;
            this.inner
                .set_reference(&q_d, qd_d.as_deref(), qdd_d.as_deref())
                .py()
        })
    }

    #[doc = doc!(Controller.set_sinusoid)]
    #[pyo3(signature = (offset, amplitude, frequency, phase = None, **kwargs))]
    fn set_sinusoid(
        slf: &Bound<'_, Self>,
        offset: &Bound<'_, PyAny>,
        amplitude: &Bound<'_, PyAny>,
        frequency: &Bound<'_, PyAny>,
        phase: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        crate::entry::guard("Controller.set_sinusoid", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("set_sinusoid"))?;
            let mut this = lock(slf)?;
            let this = &mut *this;
            let n = this.inner.arm().n();
            let traj = Trajectory::Sinusoid {
                offset: read_per_joint(offset, "offset", n)?,
                amplitude: read_per_joint(amplitude, "amplitude", n)?,
                frequency: read_per_joint(frequency, "frequency", n)?,
                phase: per_joint_or(phase, "phase", n, || vec![0.0; n])?,
            };
            this.inner.set_trajectory(traj).py()
        })
    }

    #[doc = doc!(Controller.set_thresholds)]
    #[pyo3(signature = (threshold, release = None, norm_threshold = None, norm_release = None, **kwargs))]
    fn set_thresholds(
        slf: &Bound<'_, Self>,
        threshold: &Bound<'_, PyAny>,
        release: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::conv::args::norm_threshold)] norm_threshold: Option<f64>,
        #[pyo3(from_py_with = crate::conv::args::norm_release)] norm_release: Option<f64>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        crate::entry::guard("Controller.set_thresholds", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("set_thresholds"))?;
            let mut this = lock(slf)?;
            let this = &mut *this;
            let n = this.inner.arm().n();
            let t = read_per_joint(threshold, "threshold", n)?;
            let r = release
                .map(|r| read_per_joint(r, "release", n))
                .transpose()?;
            let delay = this.inner.config().detector.release_delay;
            let cfg = DetectorConfig::try_new(
                n,
                &t,
                r.as_deref(),
                norm_threshold.map(|x| (x, norm_release)),
            )
            .and_then(|c| c.with_release_delay(delay))
            .py()?;
            this.inner.set_detector(cfg).py()
        })
    }

    #[doc = doc!(Controller.step)]
    #[pyo3(signature = (q, qd, tau_applied = None, **kwargs))]
    fn step<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau_applied: Option<&Bound<'py, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::entry::guard("Controller.step", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("step"))?;
            let mut this = lock(slf)?;
            let this = &mut *this;
            read_vec_into(q, "q", &mut this.q)?;
            read_vec_into(qd, "qd", &mut this.qd)?;
            let tau = match tau_applied {
                None => this.inner.step(&this.q, &this.qd).py()?,
                Some(t) => {
                    read_vec_into(t, "tau_applied", &mut this.extra)?;
                    this.inner
                        .step_with_applied(&this.q, &this.qd, &this.extra)
                        .py()?
                }
            };
            Ok(vec_out(py, tau))
        })
    }

    #[doc = doc!(Controller.state_row)]
    #[pyo3(signature = (**kwargs))]
    fn state_row<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        crate::entry::guard("Controller.state_row", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("state_row"))?;
            let mut this = lock(slf)?;
            let this = &mut *this;
            crate::world::state_row(&this.inner, &mut this.row);
            PyTuple::new(py, &this.row)
        })
    }
    #[doc = doc!(Controller.state_layout)]
    #[getter]
    fn state_layout(slf: &Bound<'_, Self>) -> PyResult<Vec<String>> {
        let this = lock(slf)?;
        Ok({
            let n = this.inner.arm().n();
            let joints = |name: &'static str| (0..n).map(move |i| format!("{name}[{i}]"));
            joints("r_momentum")
                .chain(joints("r_error"))
                .chain(joints("r_reaction"))
                .chain(["active".into(), "link".into(), "confirmed_link".into()])
                .chain(joints("reference"))
                .chain(
                    [
                        "contact",
                        "est_link",
                        "est_force[0]",
                        "est_force[1]",
                        "est_normal_force",
                        "est_distance",
                        "est_point[0]",
                        "est_point[1]",
                        "est_moment",
                        "est_valid",
                        "est_status",
                    ]
                    .map(String::from),
                )
                .collect()
        })
    }
    #[doc = doc!(Controller.estimate_reasons)]
    #[staticmethod]
    #[pyo3(signature = (**kwargs))]
    fn estimate_reasons(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<&'static str>> {
        crate::entry::guard("Controller.estimate_reasons", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("estimate_reasons"))?;
            Ok(EstimateStatus::ALL.iter().map(|s| s.reason()).collect())
        })
    }

    #[doc = doc!(Controller.n)]
    #[getter]
    fn n(slf: &Bound<'_, Self>) -> PyResult<usize> {
        let this = lock(slf)?;
        Ok(this.inner.arm().n())
    }
    #[doc = doc!(Controller.dt)]
    #[getter]
    fn dt(slf: &Bound<'_, Self>) -> PyResult<f64> {
        let this = lock(slf)?;
        Ok(this.inner.config().dt)
    }
    #[doc = doc!(Controller.residual_kind)]
    #[getter]
    fn residual_kind(slf: &Bound<'_, Self>) -> PyResult<&'static str> {
        let this = lock(slf)?;
        Ok(residual_name(this.inner.config().residual))
    }
    #[doc = doc!(Controller.reaction)]
    #[getter]
    fn reaction(slf: &Bound<'_, Self>) -> PyResult<&'static str> {
        let this = lock(slf)?;
        Ok(ReactionKind::of(&this.inner.config().reaction).name())
    }
    #[doc = doc!(Controller.settings)]
    #[getter]
    fn settings<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let this = lock(slf)?;
        let c = this.inner.config();
        let d = PyDict::new(py);
        d.set_item("dt", c.dt)?;
        d.set_item("kp", c.kp.clone())?;
        d.set_item("kd", c.kd.clone())?;
        d.set_item("residual", residual_name(c.residual))?;
        d.set_item("observer_gain", c.observer_gain.clone())?;
        d.set_item("bandwidth", c.dob_bandwidth.clone())?;
        d.set_item("k1", c.super_twisting.k1.clone())?;
        d.set_item("k2", c.super_twisting.k2.clone())?;
        d.set_item("t1", c.super_twisting.t1.clone())?;
        d.set_item("t2", c.super_twisting.t2.clone())?;
        d.set_item("error_kd", c.error_kd)?;
        d.set_item("threshold", c.detector.threshold.clone())?;
        d.set_item("release", c.detector.release.clone())?;
        d.set_item("norm_threshold", c.detector.norm_threshold.map(|t| t.0))?;
        d.set_item("norm_release", c.detector.norm_threshold.map(|t| t.1))?;
        d.set_item("release_delay", c.detector.release_delay)?;
        d.set_item("contact_threshold", c.detector.contact.clone())?;
        d.set_item("threshold_velocity_gain", c.detector.velocity_gain.clone())?;
        d.set_item("reaction", ReactionKind::of(&c.reaction).name())?;
        match &c.reaction {
            Reaction::None | Reaction::Stop => {}
            Reaction::Strategy { kc } => d.set_item("kc", kc.clone())?,
            Reaction::Impedance { stiffness, damping } => {
                d.set_item("stiffness", stiffness.clone())?;
                d.set_item("damping", damping.clone())?;
            }
            Reaction::Reflex { gain, duration } => {
                d.set_item("reflex_gain", gain.clone())?;
                d.set_item("reflex_duration", *duration)?;
            }
            Reaction::Brake { rate } => d.set_item("brake_rate", *rate)?,
        }
        d.set_item("torque_limit", c.torque_limit.clone())?;
        d.set_item(
            "estimator",
            match c.estimator.method {
                EstimatorMethod::Direct => "direct",
                EstimatorMethod::Adaptive => "adaptive",
            },
        )?;
        d.set_item("estimator_gain", c.estimator.gain)?;
        d.set_item("min_force", c.estimator.min_force)?;
        d.set_item("initial_distance", c.estimator.initial_distance)?;
        d.set_item("bias_window", c.bias_window)?;
        d.set_item("reaction_filter", c.reaction_filter)?;
        d.set_item("estimator_law", c.estimator.law.name())?;
        d.set_item(
            "friction",
            c.friction
                .clone()
                .map(|f| crate::friction::PyJointFriction { inner: f }),
        )?;
        Ok(d)
    }
    #[doc = doc!(Controller.kc)]
    #[getter]
    fn kc(slf: &Bound<'_, Self>) -> PyResult<Option<Vec<f64>>> {
        let this = lock(slf)?;
        Ok({
            match &this.inner.config().reaction {
                Reaction::Strategy { kc } => Some(kc.clone()),
                _ => None,
            }
        })
    }
    #[doc = doc!(Controller.threshold)]
    #[getter]
    fn threshold(slf: &Bound<'_, Self>) -> PyResult<Vec<f64>> {
        let this = lock(slf)?;
        Ok(this.inner.config().detector.threshold.clone())
    }
    #[doc = doc!(Controller.release)]
    #[getter]
    fn release(slf: &Bound<'_, Self>) -> PyResult<Vec<f64>> {
        let this = lock(slf)?;
        Ok(this.inner.config().detector.release.clone())
    }
    #[doc = doc!(Controller.momentum_residual)]
    #[getter]
    fn momentum_residual<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.momentum_residual()))
    }
    #[doc = doc!(Controller.error_residual)]
    #[getter]
    fn error_residual<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.error_residual()))
    }
    #[doc = doc!(Controller.reaction_estimate)]
    #[getter]
    fn reaction_estimate<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        let this = lock(slf)?;
        Ok(this.inner.reaction_estimate().map(|v| vec_out(py, v)))
    }
    #[doc = doc!(Controller.residual)]
    #[getter]
    fn residual<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.residual()))
    }
    #[doc = doc!(Controller.torque)]
    #[getter]
    fn torque<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.torque()))
    }
    #[doc = doc!(Controller.active)]
    #[getter]
    fn active(slf: &Bound<'_, Self>) -> PyResult<bool> {
        let this = lock(slf)?;
        Ok(this.inner.is_active())
    }
    #[doc = doc!(Controller.latched)]
    #[getter]
    fn latched(slf: &Bound<'_, Self>) -> PyResult<bool> {
        let this = lock(slf)?;
        Ok(this.inner.is_latched())
    }
    #[doc = doc!(Controller.link)]
    #[getter]
    fn link(slf: &Bound<'_, Self>) -> PyResult<Option<usize>> {
        let this = lock(slf)?;
        Ok(this.inner.link())
    }
    #[doc = doc!(Controller.onset_link)]
    #[getter]
    fn onset_link(slf: &Bound<'_, Self>) -> PyResult<Option<usize>> {
        let this = lock(slf)?;
        Ok(this.inner.detector().onset_link())
    }
    #[doc = doc!(Controller.confirmed_link)]
    #[getter]
    fn confirmed_link(slf: &Bound<'_, Self>) -> PyResult<Option<usize>> {
        let this = lock(slf)?;
        Ok(this.inner.detector().confirmed_link())
    }
    #[doc = doc!(Controller.detection_time)]
    #[getter]
    fn detection_time(slf: &Bound<'_, Self>) -> PyResult<Option<f64>> {
        let this = lock(slf)?;
        Ok(this.inner.detector().detection_time())
    }
    #[doc = doc!(Controller.detections)]
    #[getter]
    fn detections(slf: &Bound<'_, Self>) -> PyResult<u64> {
        let this = lock(slf)?;
        Ok(this.inner.detector().detections())
    }
    #[doc = doc!(Controller.estimate)]
    #[getter]
    fn estimate(slf: &Bound<'_, Self>) -> PyResult<PyContactEstimate> {
        let this = lock(slf)?;
        Ok({
            PyContactEstimate {
                inner: *this.inner.estimate(),
            }
        })
    }
    #[doc = doc!(Controller.reference)]
    #[getter]
    fn reference<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.reference()))
    }
    #[doc = doc!(Controller.desired)]
    #[getter]
    fn desired<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.desired()))
    }
    #[doc = doc!(Controller.time)]
    #[getter]
    fn time(slf: &Bound<'_, Self>) -> PyResult<f64> {
        let this = lock(slf)?;
        Ok(this.inner.time())
    }
    #[doc = doc!(Controller.steps)]
    #[getter]
    fn steps(slf: &Bound<'_, Self>) -> PyResult<u64> {
        let this = lock(slf)?;
        Ok(this.inner.steps())
    }

    #[doc = doc!(Controller.__reduce__)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, pyo3::types::PyBytes>,))> {
        let blob = {
            let this = lock(slf)?;
            crate::state::encode(crate::state::Kind::Controller, &this.inner).py()?
        };
        let from_state = slf.get_type().getattr("_from_state")?;
        Ok((from_state, (pyo3::types::PyBytes::new(slf.py(), &blob),)))
    }

    #[doc = doc!(Controller._from_state)]
    #[classmethod]
    fn _from_state(_cls: &Bound<'_, pyo3::types::PyType>, state: &[u8]) -> PyResult<Self> {
        let inner = crate::state::decode(crate::state::Kind::Controller, state).py()?;
        Ok(Self::from_core(inner))
    }

    #[doc = doc!(Controller.__copy__)]
    fn __copy__(slf: &Bound<'_, Self>) -> PyResult<Self> {
        let this = lock(slf)?;
        Ok(Self::from_core(this.inner.clone()))
    }

    #[doc = doc!(Controller.__deepcopy__)]
    fn __deepcopy__(slf: &Bound<'_, Self>, memo: &Bound<'_, PyAny>) -> PyResult<Self> {
        let _ = memo;
        Self::__copy__(slf)
    }
}

impl PyController {
    /// A Python controller around `inner`, with fresh argument buffers.
    fn from_core(inner: Controller) -> Self {
        let n = inner.arm().n();
        Self {
            state: Exclusive::new(ControllerState {
                inner,
                q: vec![0.0; n],
                qd: vec![0.0; n],
                extra: vec![0.0; n],
                row: Vec::with_capacity(phri_world::controller_width(n)),
                forces: Vec::new(),
            }),
        }
    }
}

fn residual_name(kind: ResidualKind) -> &'static str {
    kind.name()
}

#[doc = doc!(simulate)]
#[pyfunction]
#[pyo3(signature = (controller, plant, steps, *, force = None, link = None, distance = None, t_on = 0.0, t_off = None, forces = None, reset = true, record = true, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::controller)] controller: Bound<'py, PyController>,
    #[pyo3(from_py_with = crate::conv::args::plant)] mut plant: PyRefMut<'_, PyPlant>,
    #[pyo3(from_py_with = crate::conv::args::steps)] steps: usize,
    force: Option<&Bound<'py, PyAny>>,
    link: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::conv::args::distance)] distance: Option<f64>,
    #[pyo3(from_py_with = crate::conv::args::t_on)] t_on: f64,
    #[pyo3(from_py_with = crate::conv::args::t_off)] t_off: Option<f64>,
    forces: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::conv::args::reset)] reset: bool,
    #[pyo3(from_py_with = crate::conv::args::record)] record: bool,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    crate::entry::guard("simulate", || {
        crate::entry::reject_unknown(kwargs, "simulate", None)?;
        let mut controller = lock(&controller)?;
        let state = &mut *controller;
        let link = link
            .map(|l| read_link(l, "link", plant.inner().arm().n()))
            .transpose()?;
        let contact = match (force, forces) {
            (None, None) => {
                if link.is_some() || distance.is_some() {
                    return Err(crate::errors::arg_error(
                        "force",
                        "force: link/distance given without force or forces".to_owned(),
                    ));
                }
                ContactInput::None
            }
            (Some(_), Some(_)) => {
                return Err(crate::errors::arg_error(
                    "force",
                    "force: give force or forces, not both".to_owned(),
                ));
            }
            (Some(f), None) => {
                let (Some(l), Some(d)) = (link, distance) else {
                    return Err(crate::errors::arg_error(
                        "force",
                        "force: needs link and distance".to_owned(),
                    ));
                };
                let mut fv = [0.0; 2];
                read_vec_into(f, "force", &mut fv)?;
                let pf = PointForce::try_new(plant.inner().arm(), l, d, fv).py()?;
                ContactInput::Window {
                    force: pf,
                    t_on,
                    t_off: t_off.unwrap_or(f64::INFINITY),
                }
            }
            (None, Some(f)) => {
                let (Some(l), Some(d)) = (link, distance) else {
                    return Err(crate::errors::arg_error(
                        "forces",
                        "forces: needs link and distance".to_owned(),
                    ));
                };
                let k = plant.inner().arm().check_point(l, d).py()?;
                let rows = read_rows_into(f, "forces", 2, &mut state.forces)?;
                if rows != steps {
                    state.forces = Vec::new();
                    return Err(crate::errors::shape_error(
                        "forces",
                        format!("forces: expected {steps} rows, got {rows}"),
                    ));
                }
                ContactInput::Table {
                    link: k,
                    distance: d,
                    forces: &state.forces,
                }
            }
        };
        let ctl = &mut state.inner;
        let pl = plant.inner_mut();
        let log = crate::entry::interruptible(py, |stop| {
            phri_core::run_closed_loop_interruptible(ctl, pl, steps, contact, reset, record, stop)
        });
        if state.forces.capacity() > KEEP_FORCES {
            state.forces = Vec::new();
        }
        let log = log?;
        let (t, n) = (log.steps, log.n);
        let d = PyDict::new(py);
        d.set_item("time", PyArray1::from_vec(py, log.time))?;
        d.set_item("q", mat_out(py, log.q, t, n)?)?;
        d.set_item("qd", mat_out(py, log.qd, t, n)?)?;
        d.set_item("tau", mat_out(py, log.tau, t, n)?)?;
        d.set_item("r_momentum", mat_out(py, log.r_momentum, t, n)?)?;
        d.set_item("r_error", mat_out(py, log.r_error, t, n)?)?;
        d.set_item("tau_ext", mat_out(py, log.tau_ext, t, n)?)?;
        d.set_item("q_ref", mat_out(py, log.q_ref, t, n)?)?;
        d.set_item("active", PyArray1::from_vec(py, log.active))?;
        d.set_item("contact", PyArray1::from_vec(py, log.contact))?;
        d.set_item("link", PyArray1::from_vec(py, log.link))?;
        d.set_item("est_force", mat_out(py, log.est_force, t, 2)?)?;
        d.set_item(
            "est_normal_force",
            PyArray1::from_vec(py, log.est_normal_force),
        )?;
        d.set_item("est_distance", PyArray1::from_vec(py, log.est_distance))?;
        d.set_item("est_moment", PyArray1::from_vec(py, log.est_moment))?;
        d.set_item("est_valid", PyArray1::from_vec(py, log.est_valid))?;
        Ok(d)
    })
}

#[doc = doc!(reaction_stability)]
#[pyfunction]
#[pyo3(signature = (controller, q, link, distance, stiffness, damping, normal = None, **kwargs))]
#[allow(clippy::too_many_arguments)]
pub fn reaction_stability<'py>(
    py: Python<'py>,
    controller: &Bound<'_, PyController>,
    q: &Bound<'_, PyAny>,
    link: &Bound<'_, PyAny>,
    distance: &Bound<'_, PyAny>,
    stiffness: &Bound<'_, PyAny>,
    damping: &Bound<'_, PyAny>,
    normal: Option<&Bound<'_, PyAny>>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    crate::entry::guard("reaction_stability", || {
        crate::entry::reject_unknown(kwargs, "reaction_stability", None)?;
        let (arm, cfg) = {
            let this = lock(controller)?;
            (this.inner.arm().clone(), this.inner.config().clone())
        };
        let n = arm.n();
        let mut qv = vec![0.0; n];
        crate::conv::read_vec_into(q, "q", &mut qv)?;
        let link = crate::conv::read_link(link, "link", n)?;
        let distance = crate::conv::read_scalar(distance, "distance")?;
        let stiffness = crate::conv::read_scalar(stiffness, "stiffness")?;
        let damping = crate::conv::read_scalar(damping, "damping")?;
        let normal = match normal {
            Some(v) => {
                let mut out = [0.0; 2];
                crate::conv::read_vec_into(v, "normal", &mut out)?;
                out
            }
            None => {
                let angle: f64 = qv[..=(link as usize).min(n - 1)].iter().sum();
                [-angle.sin(), angle.cos()]
            }
        };
        let contact = phri_core::ContactSpring {
            link: link as usize,
            distance,
            normal,
            stiffness,
            damping,
        };
        let verdict = phri_core::reaction_stability(&arm, &cfg, &qv, &contact).py()?;
        let d = PyDict::new(py);
        d.set_item("spectral_radius", verdict.spectral_radius)?;
        d.set_item("gain_margin", verdict.gain_margin)?;
        d.set_item("gain_margin_db", 20.0 * verdict.gain_margin.log10())?;
        d.set_item("neutral_modes", verdict.neutral_modes)?;
        Ok(d)
    })
}
