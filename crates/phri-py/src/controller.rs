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
use crate::errors::{IntoPyResult, PhriError, ShapeError};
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

/// The whole 1 kHz cycle (`docs/residuals.md` to `docs/contact-estimation.md`) in one Rust call per tick: both residuals → detection
/// and isolation → contact estimation → nominal or reaction control → saturated torque.
///
/// Keyword settings (per-joint ones take one value or one per joint):
/// `dt` (s); `kp` (1/s², default 500 on joint 0 and 100 elsewhere), `kd` (1/s, 50 and 10);
/// `residual` "error" (eq. 7) or "momentum"; `observer_gain` K_I (1/s, 200);
/// `threshold`, `release` (N·m; calibrate them: `docs/calibration.md`; release default half the
/// threshold); `norm_threshold`, `norm_release`; `release_delay` (s, default 0.05: how long every
/// residual stays below release before a collision ends);
/// `reaction` "none", "stop", "strategy" (the paper's, with `kc`: default 5, or 80 % of the
/// stability bound with the momentum residual when that is lower), "impedance"
/// (`stiffness` N·m/rad, `damping` N·m·s/rad), "reflex" (`reflex_gain`, `reflex_duration` s) or
/// "brake" (τ = g − `brake_rate` · M q̇, 1/s, default 100: the recommended reaction, stable with
/// any passive contact; latched like a stop, `docs/reaction.md`);
/// `reaction_filter` (1/s, default 20, 0 = none): the bandwidth of the strategy's estimate;
/// `torque_limit` (N·m, None = unlimited); `estimator` "adaptive" or "direct",
/// `estimator_law` "ratio" (the paper's eq. 23) or "normalised", `estimator_gain` k_a (1/s),
/// `min_force` (N), `initial_distance` (m); `error_kd` adds the K_D term to the error residual;
/// `friction` (a `phri.JointFriction`) is subtracted from the torque in the observer and
/// compensated in the computed-torque feed-forward.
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
    /// `state_row`'s buffer (3n + 13 values), reused.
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
            return Err(ShapeError::new_err(format!(
                "step_scalars: expected {} values (q then qd) or {} (q, qd, tau_applied), got {len}",
                2 * n,
                3 * n,
            )));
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
                PhriError::new_err(format!("step_scalars: value {i} is not a number"))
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
        **kwargs
    ))]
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
                PhriError::new_err(format!(
                    "estimator: expected \"direct\" or \"adaptive\", got {estimator:?}"
                ))
            })?;
            let options = ControllerOptions {
                dt: Some(dt),
                kp: joints(kp, "kp")?,
                kd: joints(kd, "kd")?,
                residual: Some(ResidualKind::parse(&residual).py()?),
                observer_gain: joints(observer_gain, "observer_gain")?,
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
                    PhriError::new_err(format!(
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

    /// Starts over at the measured state: observer (p_0), detector, estimator, clock.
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

    /// Clears a latched reaction (stop, reflex hold, brake, impedance): the nominal reference is
    /// tracked again from the next tick.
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

    /// Starts a bias capture of `bias_window` s (arm at rest, free): detection is off meanwhile
    /// and the mean residual over the window is subtracted afterwards.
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
    /// The bias subtracted from the residual in use (N·m).
    #[getter]
    fn bias<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.bias()))
    }
    /// Whether a bias capture is in progress.
    #[getter]
    fn capturing_bias(slf: &Bound<'_, Self>) -> PyResult<bool> {
        let this = lock(slf)?;
        Ok(this.inner.is_capturing_bias())
    }
    /// Whether some residual is above its contact level (flag only) or a collision is on.
    #[getter]
    fn contact(slf: &Bound<'_, Self>) -> PyResult<bool> {
        let this = lock(slf)?;
        Ok(this.inner.is_contact())
    }

    /// A fixed reference q_d (rad) with velocity and acceleration (default 0).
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

    /// The controller generates `q_d = offset + amplitude sin(2π frequency t + phase)` itself
    /// (rad, rad, Hz, rad; per joint), sampled at its clock t = steps · dt.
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

    /// Replaces the detection thresholds (N·m), e.g. after a calibration run.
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

    /// One tick with the measured q (rad), qd (rad/s); returns the saturated torque (N·m).
    /// The observer integrates the torque commanded at the previous tick; pass `tau_applied`
    /// when the motors delivered something else.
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

    /// Everything a loop records after a step, in one call (getters cost ~0.1 µs each): a tuple
    /// of floats laid out as `state_layout` names them — r_momentum (n), r_error (n), r_reaction
    /// (n: the estimate the reaction acts on), active, link (−1: none), reference (n), contact, est_link (−1), est_force (2), est_normal_force,
    /// est_distance, est_point (2), est_moment, est_valid, est_status (an index into
    /// `estimate_reasons`).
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
    /// The names of `state_row`'s entries (per-joint ones as name[i]).
    #[getter]
    fn state_layout(slf: &Bound<'_, Self>) -> PyResult<Vec<String>> {
        let this = lock(slf)?;
        Ok({
            let n = this.inner.arm().n();
            let joints = |name: &'static str| (0..n).map(move |i| format!("{name}[{i}]"));
            joints("r_momentum")
                .chain(joints("r_error"))
                .chain(joints("r_reaction"))
                .chain(["active".into(), "link".into()])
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
    /// The estimate's reason texts, indexed by `state_row`'s est_status code.
    #[staticmethod]
    #[pyo3(signature = (**kwargs))]
    fn estimate_reasons(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<&'static str>> {
        crate::entry::guard("Controller.estimate_reasons", || {
            crate::entry::reject_unknown(kwargs, "Controller", Some("estimate_reasons"))?;
            Ok(EstimateStatus::ALL.iter().map(|s| s.reason()).collect())
        })
    }

    /// Number of links.
    #[getter]
    fn n(slf: &Bound<'_, Self>) -> PyResult<usize> {
        let this = lock(slf)?;
        Ok(this.inner.arm().n())
    }
    /// The period (s).
    #[getter]
    fn dt(slf: &Bound<'_, Self>) -> PyResult<f64> {
        let this = lock(slf)?;
        Ok(this.inner.config().dt)
    }
    /// "error" or "momentum".
    #[getter]
    fn residual_kind(slf: &Bound<'_, Self>) -> PyResult<&'static str> {
        let this = lock(slf)?;
        Ok(residual_name(this.inner.config().residual))
    }
    /// The reaction's name.
    #[getter]
    fn reaction(slf: &Bound<'_, Self>) -> PyResult<&'static str> {
        let this = lock(slf)?;
        Ok(ReactionKind::of(&this.inner.config().reaction).name())
    }
    /// Every setting in use, defaults filled in, as a dict of the constructor's keyword names
    /// (per-joint values as lists; `torque_limit` None when unlimited). `Controller(arm,
    /// **settings)` builds an identical controller.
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
    /// The reaction gain K_C in use (None unless reaction="strategy").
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
    /// Per-joint thresholds and release levels (N·m).
    #[getter]
    fn threshold(slf: &Bound<'_, Self>) -> PyResult<Vec<f64>> {
        let this = lock(slf)?;
        Ok(this.inner.config().detector.threshold.clone())
    }
    #[getter]
    fn release(slf: &Bound<'_, Self>) -> PyResult<Vec<f64>> {
        let this = lock(slf)?;
        Ok(this.inner.config().detector.release.clone())
    }
    /// Momentum residual of the last step (N·m).
    #[getter]
    fn momentum_residual<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.momentum_residual()))
    }
    /// Error-based estimate of the last step (N·m): M K_P (q − q_d), or its exact solution
    /// (I + M K_C)⁻¹ M K_P (q − q_d) while the error-residual reaction is engaged.
    #[getter]
    fn error_residual<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.error_residual()))
    }
    /// The low-passed estimate τ̄ (N·m) the momentum-residual reaction strategy acts on
    /// (`reaction_filter`); None for every other configuration.
    #[getter]
    fn reaction_estimate<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        let this = lock(slf)?;
        Ok(this.inner.reaction_estimate().map(|v| vec_out(py, v)))
    }
    /// The residual in use (N·m).
    #[getter]
    fn residual<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.residual()))
    }
    /// The last commanded (saturated) torque (N·m).
    #[getter]
    fn torque<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.torque()))
    }
    /// Whether a collision is in progress.
    #[getter]
    fn active(slf: &Bound<'_, Self>) -> PyResult<bool> {
        let this = lock(slf)?;
        Ok(this.inner.is_active())
    }
    /// Whether the reaction is latched (a "stop", the hold after a "reflex", a "brake" or an
    /// "impedance" once engaged): it keeps acting until `resume()` or `reset()`.
    #[getter]
    fn latched(slf: &Bound<'_, Self>) -> PyResult<bool> {
        let this = lock(slf)?;
        Ok(this.inner.is_latched())
    }
    /// The isolated link of the current collision (None when none).
    #[getter]
    fn link(slf: &Bound<'_, Self>) -> PyResult<Option<usize>> {
        let this = lock(slf)?;
        Ok(this.inner.link())
    }
    /// The link isolated at the detection tick of the current/last collision (None before any).
    #[getter]
    fn onset_link(slf: &Bound<'_, Self>) -> PyResult<Option<usize>> {
        let this = lock(slf)?;
        Ok(this.inner.detector().onset_link())
    }
    /// The link confirmed a few ticks after the detection of the current/last collision
    /// (`docs/detection.md`); None until then.
    #[getter]
    fn confirmed_link(slf: &Bound<'_, Self>) -> PyResult<Option<usize>> {
        let this = lock(slf)?;
        Ok(this.inner.detector().confirmed_link())
    }
    /// Time (s, controller clock) at which the current/last collision was detected.
    #[getter]
    fn detection_time(slf: &Bound<'_, Self>) -> PyResult<Option<f64>> {
        let this = lock(slf)?;
        Ok(this.inner.detector().detection_time())
    }
    /// Collisions detected since reset.
    #[getter]
    fn detections(slf: &Bound<'_, Self>) -> PyResult<u64> {
        let this = lock(slf)?;
        Ok(this.inner.detector().detections())
    }
    /// The contact estimate of the last step.
    #[getter]
    fn estimate(slf: &Bound<'_, Self>) -> PyResult<PyContactEstimate> {
        let this = lock(slf)?;
        Ok({
            PyContactEstimate {
                inner: *this.inner.estimate(),
            }
        })
    }
    /// The position reference tracked in the last step (rad): q_d, or the reaction's q_r.
    #[getter]
    fn reference<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.reference()))
    }
    /// The nominal reference q_d of the last step (rad).
    #[getter]
    fn desired<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = lock(slf)?;
        Ok(vec_out(py, this.inner.desired()))
    }
    /// Time of the last step (s): step k is at k·dt.
    #[getter]
    fn time(slf: &Bound<'_, Self>) -> PyResult<f64> {
        let this = lock(slf)?;
        Ok(this.inner.time())
    }
    /// Steps since reset.
    #[getter]
    fn steps(slf: &Bound<'_, Self>) -> PyResult<u64> {
        let this = lock(slf)?;
        Ok(this.inner.steps())
    }
}

fn residual_name(kind: ResidualKind) -> &'static str {
    match kind {
        ResidualKind::Error => "error",
        ResidualKind::Momentum => "momentum",
    }
}

/// Runs `controller` in closed loop with the exact `plant` for `steps` ticks (both with the
/// same dt) and returns every signal as arrays: time (T,), q, qd, tau, r_momentum, r_error,
/// tau_ext (true J[:2]ᵀF), q_ref (T, n), active (T,) bool, link (T,) int (−1: none),
/// est_force (T, 2), est_normal_force, est_distance, est_moment (T,), est_valid (T,) bool.
///
/// The contact: a constant base-frame `force` (N) at `distance` (m) on `link`, on for
/// `t_on ≤ t < t_off` (s); or `forces` (T, 2), one row per tick, at `distance` on `link`.
/// With `reset`, the controller starts over at the plant's state. With `record=False` only the
/// final states are kept (an empty log), which is how the bare loop is benchmarked.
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
                    return Err(PhriError::new_err(
                        "force: link/distance given without force or forces",
                    ));
                }
                ContactInput::None
            }
            (Some(_), Some(_)) => {
                return Err(PhriError::new_err("force: give force or forces, not both"));
            }
            (Some(f), None) => {
                let (Some(l), Some(d)) = (link, distance) else {
                    return Err(PhriError::new_err("force: needs link and distance"));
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
                    return Err(PhriError::new_err("forces: needs link and distance"));
                };
                let k = plant.inner().arm().check_point(l, d).py()?;
                let rows = read_rows_into(f, "forces", 2, &mut state.forces)?;
                if rows != steps {
                    state.forces = Vec::new();
                    return Err(ShapeError::new_err(format!(
                        "forces: expected {steps} rows, got {rows}"
                    )));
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

/// The linearised stability of the loop `controller` closes, with its reaction engaged, on its
/// arm resting at `q` (rad) against a contact spring-damper: `stiffness` (N/m) and `damping`
/// (N·s/m) along the unit `normal` (base frame; default: perpendicular to the link at `q`) at
/// `distance` (m) from joint `link` (`docs/reaction.md`). Returns a dict: `spectral_radius`
/// (per period; < 1 stable), `gain_margin` (the factor on the reaction's gain at which the loop
/// turns unstable; `inf` when none up to 10⁴ does; < 1 for an unstable loop: the largest stable
/// factor), `gain_margin_db` (20 log10 of it) and `neutral_modes` (rest positions the law does
/// not hold, left out of the radius). The gain scaled is K_C (strategy), K_R (reflex), the
/// brake rate, the impedance's stiffness and damping, or K_P and K_D ("none", "stop").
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
