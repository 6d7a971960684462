//! `PhriController`: the whole 1 kHz cycle (residuals, detection and isolation, contact
//! estimation, nominal or reaction control, saturation) in one call per tick.

use phri_core::defaults::{ControllerOptions, ReactionKind, TORQUE_LIMIT, paper_pattern};
use phri_core::{Controller, EstimatorMethod, PlanarArm, ResidualKind};

use crate::abi::{
    Failure, Header, Object, Output, PhriStatus, check_count, check_n, create, destroy, get, input,
    optional_input, place, read, with_mut, with_ref,
};
use crate::arm::PhriArm;
use crate::types::{PhriDetection, PhriEstimate, PhriPerJoint, PhriScalar, PhriSignal, decode};

/// The controller's settings. Every field left zero (`{0}` in C, `{}` in C++, or
/// `phri_controller_options_default()`) takes phri's default, filled in and validated by the
/// library for the arm the controller is made for; per-joint fields take one value (every
/// joint) or one per joint. Pointers in it are read only during `phri_controller_new`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PhriControllerOptions {
    /// Control period (s).
    pub dt: PhriScalar,
    /// Computed-torque gains K_P (1/s²) and K_D (1/s).
    pub kp: PhriPerJoint,
    pub kd: PhriPerJoint,
    /// A `PhriResidual`.
    pub residual: i32,
    /// Momentum-observer gain K_I (1/s).
    pub observer_gain: PhriPerJoint,
    /// Detection threshold and release level (N·m).
    pub threshold: PhriPerJoint,
    pub release: PhriPerJoint,
    /// Optional threshold on the residual's norm, and its release level (N·m).
    pub norm_threshold: PhriScalar,
    pub norm_release: PhriScalar,
    /// Optional contact level (N·m): a flag only, below the threshold.
    pub contact_threshold: PhriPerJoint,
    /// Optional velocity scaling of every level (N·m·s/rad).
    pub threshold_velocity_gain: PhriPerJoint,
    /// A `PhriReaction`.
    pub reaction: i32,
    /// Reaction-strategy gain K_C (1/(kg·m²)).
    pub kc: PhriPerJoint,
    /// Impedance reaction: stiffness (N·m/rad) and damping (N·m·s/rad).
    pub stiffness: PhriPerJoint,
    pub damping: PhriPerJoint,
    /// Torque reflex: gain and duration (s).
    pub reflex_gain: PhriPerJoint,
    pub reflex_duration: PhriScalar,
    /// Motor torque limits (N·m); the default (len 0) is no limit.
    pub torque_limit: PhriPerJoint,
    /// A `PhriEstimatorMethod`.
    pub estimator: i32,
    /// Adaptive contact-point gain k_a (1/s).
    pub estimator_gain: PhriScalar,
    /// Below this contact force (N) the estimated point is held.
    pub min_force: PhriScalar,
    /// Starting guess of the adaptive point (m along the link); default mid-link.
    pub initial_distance: PhriScalar,
    /// A `PhriSwitch`: include the K_D term in the error residual.
    pub error_kd: i32,
    /// Bias capture window after each reset (s; 0 = off).
    pub bias_window: PhriScalar,
}

impl PhriControllerOptions {
    /// Every setting at its default.
    const DEFAULT: Self = Self {
        dt: PhriScalar::NONE,
        kp: PhriPerJoint::NONE,
        kd: PhriPerJoint::NONE,
        residual: 0,
        observer_gain: PhriPerJoint::NONE,
        threshold: PhriPerJoint::NONE,
        release: PhriPerJoint::NONE,
        norm_threshold: PhriScalar::NONE,
        norm_release: PhriScalar::NONE,
        contact_threshold: PhriPerJoint::NONE,
        threshold_velocity_gain: PhriPerJoint::NONE,
        reaction: 0,
        kc: PhriPerJoint::NONE,
        stiffness: PhriPerJoint::NONE,
        damping: PhriPerJoint::NONE,
        reflex_gain: PhriPerJoint::NONE,
        reflex_duration: PhriScalar::NONE,
        torque_limit: PhriPerJoint::NONE,
        estimator: 0,
        estimator_gain: PhriScalar::NONE,
        min_force: PhriScalar::NONE,
        initial_distance: PhriScalar::NONE,
        error_kd: 0,
        bias_window: PhriScalar::NONE,
    };

    /// The core's options: the settings given, the others left for `resolve` to fill.
    ///
    /// # Safety
    /// Every `PhriPerJoint` with `len` > 0 points to `len` readable doubles.
    pub(crate) unsafe fn to_core(self, n: usize) -> Result<ControllerOptions, Failure> {
        let joints = |arg, v: PhriPerJoint| unsafe { v.read(arg, n) };
        Ok(ControllerOptions {
            dt: self.dt.get(),
            kp: joints("kp", self.kp)?,
            kd: joints("kd", self.kd)?,
            residual: decode(
                "residual",
                self.residual,
                &[
                    ResidualKind::Error,
                    ResidualKind::Momentum,
                    ResidualKind::Dob,
                    ResidualKind::SuperTwisting,
                ],
                "a PhriResidual from PHRI_RESIDUAL_DEFAULT (0) to \
                 PHRI_RESIDUAL_SUPER_TWISTING (4)",
            )?,
            observer_gain: joints("observer_gain", self.observer_gain)?,
            // The generators' gains are in `PhriGeneratorGains`
            // (`phri_controller_new_with_gains`): this struct keeps the layout of 0.1.0.
            bandwidth: None,
            k1: None,
            k2: None,
            t1: None,
            t2: None,
            threshold: joints("threshold", self.threshold)?,
            release: joints("release", self.release)?,
            norm_threshold: self.norm_threshold.get(),
            norm_release: self.norm_release.get(),
            release_delay: None,
            contact_threshold: joints("contact_threshold", self.contact_threshold)?,
            threshold_velocity_gain: joints(
                "threshold_velocity_gain",
                self.threshold_velocity_gain,
            )?,
            reaction: decode(
                "reaction",
                self.reaction,
                &[
                    ReactionKind::None,
                    ReactionKind::Stop,
                    ReactionKind::Strategy,
                    ReactionKind::Impedance,
                    ReactionKind::Reflex,
                ],
                "a PhriReaction from PHRI_REACTION_DEFAULT (0) to PHRI_REACTION_REFLEX (5)",
            )?,
            kc: joints("kc", self.kc)?,
            stiffness: joints("stiffness", self.stiffness)?,
            damping: joints("damping", self.damping)?,
            reflex_gain: joints("reflex_gain", self.reflex_gain)?,
            reflex_duration: self.reflex_duration.get(),
            brake_rate: None,
            torque_limit: joints("torque_limit", self.torque_limit)?,
            estimator: decode(
                "estimator",
                self.estimator,
                &[EstimatorMethod::Adaptive, EstimatorMethod::Direct],
                "PHRI_ESTIMATOR_METHOD_DEFAULT (0), PHRI_ESTIMATOR_METHOD_ADAPTIVE (1) or \
                 PHRI_ESTIMATOR_METHOD_DIRECT (2)",
            )?,
            estimator_gain: self.estimator_gain.get(),
            min_force: self.min_force.get(),
            initial_distance: self.initial_distance.get(),
            error_kd: decode(
                "error_kd",
                self.error_kd,
                &[false, true],
                "PHRI_SWITCH_DEFAULT (0), PHRI_SWITCH_OFF (1) or PHRI_SWITCH_ON (2)",
            )?,
            bias_window: self.bias_window.get(),
            // Not exposed in the C ABI: the core's defaults.
            reaction_filter: None,
            estimator_law: None,
            // The C ABI has no friction model (yet).
            friction: None,
        })
    }
}

/// The residual generators' gains (`phri_controller_new_with_gains`), per joint. Every field
/// left zero takes phri's default; each given gain is validated whichever residual is in use
/// and read only by its own generator. A struct of its own, not fields of
/// `PhriControllerOptions`, so that the layout of that struct, which programs built against
/// an older 0.1 header allocate, stays as it was.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PhriGeneratorGains {
    /// The disturbance observer's bandwidth ω (1/s; ω·dt ≤ 1) (`PHRI_RESIDUAL_DOB`).
    pub bandwidth: PhriPerJoint,
    /// The super-twisting observer's K₁ (1/s; > 0, K₁·dt < 2) and K₂ (1/s², ≥ 0)
    /// (`PHRI_RESIDUAL_SUPER_TWISTING`).
    pub k1: PhriPerJoint,
    pub k2: PhriPerJoint,
    /// Its sliding terms T₁ (√(N·m/s), ≥ 0) and T₂ (N·m/s, ≥ 0).
    pub t1: PhriPerJoint,
    pub t2: PhriPerJoint,
}

impl PhriGeneratorGains {
    /// Every gain at its default.
    const DEFAULT: Self = Self {
        bandwidth: PhriPerJoint::NONE,
        k1: PhriPerJoint::NONE,
        k2: PhriPerJoint::NONE,
        t1: PhriPerJoint::NONE,
        t2: PhriPerJoint::NONE,
    };

    /// `options` with the gains given here.
    ///
    /// # Safety
    /// Every `PhriPerJoint` with `len` > 0 points to `len` readable doubles.
    pub(crate) unsafe fn apply(
        self,
        n: usize,
        options: ControllerOptions,
    ) -> Result<ControllerOptions, Failure> {
        let joints = |arg, v: PhriPerJoint| unsafe { v.read(arg, n) };
        Ok(ControllerOptions {
            bandwidth: joints("bandwidth", self.bandwidth)?,
            k1: joints("k1", self.k1)?,
            k2: joints("k2", self.k2)?,
            t1: joints("t1", self.t1)?,
            t2: joints("t2", self.t2)?,
            ..options
        })
    }
}

/// An opaque controller handle (see `phri_controller_new`).
#[repr(C)]
pub struct PhriController {
    header: Header,
    n: usize,
    pub(crate) inner: Controller,
}

impl Object for PhriController {
    const TAG: u64 = u64::from_le_bytes(*b"phriCTL1");
    const NAME: &'static str = "PhriController";
}

impl PhriController {
    /// A controller for `arm` with `options`, the settings it leaves out filled in and the
    /// whole validated by the core.
    pub(crate) fn build(arm: &PlanarArm, options: ControllerOptions) -> Result<Self, Failure> {
        let cfg = options.resolve(arm)?;
        Ok(Self {
            header: Header::new::<Self>(),
            n: arm.n(),
            inner: Controller::try_new(arm, cfg)?,
        })
    }
}

/// The paper's motor limits (N·m) for an arm of `n` links, into `out` (`n` values): the value
/// of joint 0 on joint 0 and that of joint 1 on every further joint. For `torque_limit`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_paper_torque_limit(n: usize, out: *mut f64) -> PhriStatus {
    crate::abi::guard(|| {
        check_count("n", n)?;
        let out = unsafe { Output::new(out, n, "out")? };
        out.write(&paper_pattern(n, TORQUE_LIMIT));
        Ok(())
    })
}

/// Every setting at its default (all fields zero).
#[unsafe(no_mangle)]
pub extern "C" fn phri_controller_options_default() -> PhriControllerOptions {
    PhriControllerOptions::DEFAULT
}

/// Creates a controller for `arm` (copied: the arm may be destroyed afterwards) with `options`
/// (NULL: every default), and stores it in `*out`. The settings left at their defaults are
/// filled in and the whole validated by phri (including the momentum reaction's stability
/// bound); a refused setting returns its error and leaves `*out` unchanged. The reference
/// starts at q_d = 0; the first step (or `phri_controller_reset`) starts the observer at the
/// measured state. Allocates; call it before the control loop.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_new(
    arm: *const PhriArm,
    options: *const PhriControllerOptions,
    out: *mut *mut PhriController,
) -> PhriStatus {
    // Every generator gain at its default: the same options, the same checks.
    unsafe { phri_controller_new_with_gains(arm, options, std::ptr::null(), out) }
}

/// Like `phri_controller_new`, with the residual generators' gains `gains` (NULL: every
/// default), for `PHRI_RESIDUAL_DOB` and `PHRI_RESIDUAL_SUPER_TWISTING`. A refused gain
/// returns its error, naming it, and leaves `*out` unchanged. Allocates; call it before the
/// control loop.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_new_with_gains(
    arm: *const PhriArm,
    options: *const PhriControllerOptions,
    gains: *const PhriGeneratorGains,
    out: *mut *mut PhriController,
) -> PhriStatus {
    unsafe {
        create(out, || {
            let arm = &get(arm)?.inner;
            let opts = if options.is_null() {
                PhriControllerOptions::DEFAULT
            } else {
                read(options, "options")?
            };
            let gains = if gains.is_null() {
                PhriGeneratorGains::DEFAULT
            } else {
                read(gains, "gains")?
            };
            let n = arm.n();
            PhriController::build(arm, gains.apply(n, opts.to_core(n)?)?)
        })
    }
}

/// Every generator gain at its default (all fields zero).
#[unsafe(no_mangle)]
pub extern "C" fn phri_generator_gains_default() -> PhriGeneratorGains {
    PhriGeneratorGains::DEFAULT
}

/// Destroys the controller in `*controller` and sets `*controller` to NULL (NULL: nothing).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_destroy(controller: *mut *mut PhriController) {
    unsafe { destroy(controller) }
}

/// The number of links (the length of every state array).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_n(
    controller: *const PhriController,
    n: *mut usize,
) -> PhriStatus {
    unsafe {
        with_ref(controller, |c| {
            *place(n, "n")? = c.n;
            Ok(())
        })
    }
}

/// Starts over at the measured state q (rad), qd (rad/s), each of `n` values: observer,
/// detector, estimator, clock (and a bias capture, when configured).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_reset(
    controller: *mut PhriController,
    q: *const f64,
    qd: *const f64,
    n: usize,
) -> PhriStatus {
    unsafe {
        with_mut(controller, |c| {
            check_n("n", n, c.n)?;
            let (q, qd) = (input(q, n, "q")?, input(qd, n, "qd")?);
            c.inner.reset(q, qd)?;
            Ok(())
        })
    }
}

/// Sets a fixed reference q_d (rad) with velocity qd_d (rad/s) and acceleration qdd_d
/// (rad/s²), each of `n` values; `qd_d` and `qdd_d` may be NULL (zero).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_set_reference(
    controller: *mut PhriController,
    q_d: *const f64,
    qd_d: *const f64,
    qdd_d: *const f64,
    n: usize,
) -> PhriStatus {
    unsafe {
        with_mut(controller, |c| {
            check_n("n", n, c.n)?;
            let q_d = input(q_d, n, "q_d")?;
            let qd_d = optional_input(qd_d, n, "qd_d")?;
            let qdd_d = optional_input(qdd_d, n, "qdd_d")?;
            Ok(c.inner.set_reference(q_d, qd_d, qdd_d)?)
        })
    }
}

/// One control tick with the measured q (rad) and qd (rad/s), each of `n` values; writes the
/// saturated torque (N·m, `n` values) to `tau`. The observer integrates the torque this
/// controller commanded at the previous tick. Refused (nothing changes) on a NULL pointer, a
/// wrong `n` or a non-finite value. The torque written is always finite: a state that is
/// finite but so far outside the model's range that an intermediate overflows (say |qd| =
/// 1e200) gives the fault hold (gravity compensation clamped to the limits, no feedback), the
/// estimate's status `PHRI_ESTIMATE_STATUS_NON_FINITE`, residual signals that are refused when
/// read (`PHRI_STATUS_DOMAIN`), and an observer that starts afresh at the next finite sample.
/// Allocation-free, lock-free, bounded time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_step(
    controller: *mut PhriController,
    q: *const f64,
    qd: *const f64,
    n: usize,
    tau: *mut f64,
) -> PhriStatus {
    unsafe {
        with_mut(controller, |c| {
            check_n("n", n, c.n)?;
            let (q, qd) = (input(q, n, "q")?, input(qd, n, "qd")?);
            let out = Output::new(tau, n, "tau")?;
            out.write(c.inner.step(q, qd)?);
            Ok(())
        })
    }
}

/// Like `phri_controller_step`, with the torque the motors actually applied over the last
/// period (`tau_applied`, N·m, `n` values) for the observer, e.g. a measured motor torque.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_step_with_applied(
    controller: *mut PhriController,
    q: *const f64,
    qd: *const f64,
    tau_applied: *const f64,
    n: usize,
    tau: *mut f64,
) -> PhriStatus {
    unsafe {
        with_mut(controller, |c| {
            check_n("n", n, c.n)?;
            let (q, qd) = (input(q, n, "q")?, input(qd, n, "qd")?);
            let applied = input(tau_applied, n, "tau_applied")?;
            let out = Output::new(tau, n, "tau")?;
            out.write(c.inner.step_with_applied(q, qd, applied)?);
            Ok(())
        })
    }
}

/// Clears a latched stop: the nominal reference is tracked again from the next tick.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_resume(controller: *mut PhriController) -> PhriStatus {
    unsafe {
        with_mut(controller, |c| {
            c.inner.resume();
            Ok(())
        })
    }
}

/// Copies one per-joint signal of the last step (`signal`: a `PhriSignal`) into `out`
/// (`n` values).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_signal(
    controller: *const PhriController,
    signal: i32,
    out: *mut f64,
    n: usize,
) -> PhriStatus {
    unsafe {
        with_ref(controller, |c| {
            check_n("n", n, c.n)?;
            let ctl = &c.inner;
            let values = match signal {
                s if s == PhriSignal::MomentumResidual as i32 => ctl.momentum_residual(),
                s if s == PhriSignal::ErrorResidual as i32 => ctl.error_residual(),
                s if s == PhriSignal::Residual as i32 => ctl.residual(),
                s if s == PhriSignal::Torque as i32 => ctl.torque(),
                s if s == PhriSignal::Reference as i32 => ctl.reference(),
                s if s == PhriSignal::Desired as i32 => ctl.desired(),
                s if s == PhriSignal::Bias as i32 => ctl.bias(),
                got => {
                    return Err(Failure::BadEnum {
                        arg: "signal",
                        expected: "a PhriSignal from PHRI_SIGNAL_MOMENTUM_RESIDUAL (0) to \
                                   PHRI_SIGNAL_BIAS (6)",
                        got: i64::from(got),
                    });
                }
            };
            Output::new(out, n, "out")?.write_finite(values, "out")
        })
    }
}

/// The detection state and clock after the last step.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_detection(
    controller: *const PhriController,
    out: *mut PhriDetection,
) -> PhriStatus {
    unsafe {
        with_ref(controller, |c| {
            let out = place(out, "out")?;
            let ctl = &c.inner;
            let det = ctl.detector();
            let t = det.detection_time();
            *out = PhriDetection {
                active: i32::from(ctl.is_active()),
                link: ctl.link().map_or(-1, |l| l as i64),
                contact: i32::from(ctl.is_contact()),
                latched: i32::from(ctl.is_latched()),
                capturing_bias: i32::from(ctl.is_capturing_bias()),
                detections: det.detections(),
                has_detection_time: i32::from(t.is_some()),
                detection_time: t.unwrap_or(0.0),
                time: ctl.time(),
                steps: ctl.steps(),
            };
            Ok(())
        })
    }
}

/// The contact estimate of the last step.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_controller_estimate(
    controller: *const PhriController,
    out: *mut PhriEstimate,
) -> PhriStatus {
    unsafe {
        with_ref(controller, |c| {
            *place(out, "out")? = PhriEstimate::from(c.inner.estimate());
            Ok(())
        })
    }
}
