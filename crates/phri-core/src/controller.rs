//! The whole 1 kHz cycle in one call: residuals → detection → estimation → nominal or reaction
//! control → saturated torque (SPEC §3–§6).
//!
//! Per tick, [`Controller::step`] evaluates the kinematics once (sin/cos of the absolute angles),
//! the O(n) dynamics terms once (`M qd`, `C qd`, `Cᵀ qd`, `g`) and shares them between the
//! observer and the control law. Both residuals are computed every tick (so a log can show
//! both); the configured one drives detection, estimation and the reaction. Every buffer is
//! allocated in the constructor: the step allocates nothing.

use crate::arm::PlanarArm;
use crate::contact::{ContactEstimate, ContactEstimator, EstimatorConfig};
use crate::control::{
    check_momentum_reaction_stability, computed_torque_law, impedance_law, saturate,
    solve_reaction_estimate,
};
use crate::detect::{CollisionDetector, DetectorConfig};
use crate::dynamics::Workspace;
use crate::error::{Error, Result, check_non_negative, check_positive, check_positive_scalar};
use crate::observer::{ObserverCore, error_residual_into};
use crate::small::{copy_into, zero};

/// Which residual drives detection, estimation and the reaction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResidualKind {
    /// The momentum observer (SPEC §3): valid under any controller.
    Momentum,
    /// The error-based residual `M K_P (q − q_d)` (eq. 7, sign of §9): valid under computed torque.
    Error,
}

impl ResidualKind {
    /// Parses "momentum" or "error".
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "momentum" => Ok(Self::Momentum),
            "error" => Ok(Self::Error),
            other => Err(Error::Invalid {
                arg: "residual",
                reason: format!("expected \"momentum\" or \"error\", got {other:?}"),
            }),
        }
    }
}

/// What the controller does while a collision is detected.
#[derive(Debug, Clone, PartialEq)]
pub enum Reaction {
    /// Keep tracking q_d.
    None,
    /// Hold the position at detection (zero velocity) until release.
    Stop,
    /// The paper's strategy (eqs. 10–11, sign of §9): track `q_r = q_d + K_P⁻¹ K_C tau_ext_hat`.
    Strategy { kc: Vec<f64> },
    /// Switch to joint impedance around q_d with this stiffness (N·m/rad) and damping (N·m·s/rad).
    Impedance {
        stiffness: Vec<f64>,
        damping: Vec<f64>,
    },
    /// Torque reflex `tau = g + K_R r` for `duration` s, then hold where it ended.
    Reflex { gain: Vec<f64>, duration: f64 },
}

/// A reference the controller generates itself, sampled at its own clock (t = steps · dt).
#[derive(Debug, Clone, PartialEq)]
pub enum Trajectory {
    /// The reference last given to `set_reference`.
    Fixed,
    /// `q_d = offset + amplitude sin(2π f t + phase)` per joint (rad, rad, Hz, rad).
    Sinusoid {
        offset: Vec<f64>,
        amplitude: Vec<f64>,
        frequency: Vec<f64>,
        phase: Vec<f64>,
    },
}

/// Every setting of the cycle. Build with [`ControllerConfig::try_new`] (validated) or start from
/// [`ControllerConfig::paper`].
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// Control period (s).
    pub dt: f64,
    /// Computed-torque gains (1/s², 1/s), per joint.
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub residual: ResidualKind,
    /// Observer gains K_I (1/s), per joint.
    pub observer_gain: Vec<f64>,
    /// Include the K_D term in the error residual (default off, SPEC §3).
    pub error_kd: bool,
    pub detector: DetectorConfig,
    pub reaction: Reaction,
    /// Motor limits (N·m), per joint.
    pub torque_limit: Option<Vec<f64>>,
    pub estimator: EstimatorConfig,
    /// Bias capture (s, ≥ 0; 0 = off): after `reset` (or `capture_bias`) the residual in use is
    /// averaged over this window with detection off, and that bias is subtracted afterwards
    /// (a model or friction offset measured at rest, before any contact).
    pub bias_window: f64,
}

impl ControllerConfig {
    /// The paper's settings for `arm` with the given residual and threshold, no reaction:
    /// every default of [`crate::defaults`], plus the paper's motor limits
    /// ([`crate::defaults::TORQUE_LIMIT`]).
    pub fn paper(arm: &PlanarArm, residual: ResidualKind, threshold: &[f64]) -> Result<Self> {
        crate::defaults::ControllerOptions {
            residual: Some(residual),
            threshold: Some(threshold.to_vec()),
            torque_limit: Some(crate::defaults::paper_pattern(
                arm.n(),
                crate::defaults::TORQUE_LIMIT,
            )),
            ..Default::default()
        }
        .resolve(arm)
    }

    /// Checks every field against `arm` (lengths, signs, the reaction's stability).
    pub fn validate(&self, arm: &PlanarArm) -> Result<()> {
        let n = arm.n();
        check_positive_scalar("dt", self.dt)?;
        if !(self.bias_window.is_finite() && self.bias_window >= 0.0) {
            return Err(Error::OutOfRange {
                arg: crate::error::Arg::new("bias_window"),
                value: self.bias_window,
                min: 0.0,
                max: f64::INFINITY,
            });
        }
        let len = |arg: &'static str, v: &[f64]| crate::error::check_len(arg, v, n);
        len("kp", &self.kp)?;
        check_positive("kp", &self.kp)?;
        len("kd", &self.kd)?;
        check_positive("kd", &self.kd)?;
        len("observer_gain", &self.observer_gain)?;
        check_positive("observer_gain", &self.observer_gain)?;
        len("threshold", &self.detector.threshold)?;
        if let Some(l) = &self.torque_limit {
            len("torque_limit", l)?;
            crate::error::check_positive_limit("torque_limit", l)?;
        }
        if (self.estimator.dt - self.dt).abs() > 1e-15 * self.dt {
            return Err(Error::Invalid {
                arg: "estimator.dt",
                reason: format!("must equal dt = {:?}, got {:?}", self.dt, self.estimator.dt),
            });
        }
        match &self.reaction {
            Reaction::None | Reaction::Stop => {}
            Reaction::Strategy { kc } => {
                len("kc", kc)?;
                check_positive("kc", kc)?;
                if self.residual == ResidualKind::Momentum {
                    check_momentum_reaction_stability(arm, &self.observer_gain, self.dt, kc)?;
                }
            }
            Reaction::Impedance { stiffness, damping } => {
                len("stiffness", stiffness)?;
                check_non_negative("stiffness", stiffness)?;
                len("damping", damping)?;
                check_positive("damping", damping)?;
            }
            Reaction::Reflex { gain, duration } => {
                len("reflex_gain", gain)?;
                check_non_negative("reflex_gain", gain)?;
                check_positive_scalar("reflex_duration", *duration)?;
            }
        }
        Ok(())
    }
}

/// The controller: configuration, model, state and scratch.
#[derive(Debug, Clone)]
pub struct Controller {
    arm: PlanarArm,
    cfg: ControllerConfig,
    ws: Workspace,
    observer: ObserverCore,
    detector: CollisionDetector,
    estimator: ContactEstimator,
    trajectory: Trajectory,
    // reference
    q_d: Vec<f64>,
    qd_d: Vec<f64>,
    qdd_d: Vec<f64>,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    hold: Vec<f64>,
    // outputs
    r_mom: Vec<f64>,
    r_err: Vec<f64>,
    residual: Vec<f64>,
    tau: Vec<f64>,
    estimate: ContactEstimate,
    // per-tick scratch
    p: Vec<f64>,
    c_qd: Vec<f64>,
    ct_qd: Vec<f64>,
    g: Vec<f64>,
    beta: Vec<f64>,
    v: Vec<f64>,
    steps: u64,
    needs_start: bool,
    hold_set: bool,
    /// A stop (or a reflex's hold) is a protective stop: it stays engaged after the residual
    /// falls below release, until `reset` or `resume`. Resuming on release would drive the arm
    /// straight back into whatever it hit.
    latched: bool,
    /// Detection held off after a solved-loop release until the raw residual is below release.
    rearm_pending: bool,
    /// Whether the solved estimate has been above release since the reaction engaged.
    release_armed: bool,
    r_raw: Vec<f64>,
    // bias capture
    bias: Vec<f64>,
    bias_sum: Vec<f64>,
    bias_count: u64,
    bias_remaining: u64,
}

impl Controller {
    /// Builds a controller after validating `cfg` against `arm` (including the SPEC §5
    /// stability bound for the momentum-residual reaction). Starts with q_d = 0.
    pub fn try_new(arm: &PlanarArm, cfg: ControllerConfig) -> Result<Self> {
        cfg.validate(arm)?;
        let n = arm.n();
        let z = || vec![0.0; n];
        let observer = ObserverCore::try_new(arm, &cfg.observer_gain, cfg.dt)?;
        let detector = CollisionDetector::try_new(cfg.detector.clone(), cfg.dt)?;
        let estimator = ContactEstimator::try_new(arm, cfg.estimator)?;
        let bias_steps = (cfg.bias_window / cfg.dt).round() as u64;
        Ok(Self {
            arm: arm.clone(),
            ws: Workspace::new(arm),
            observer,
            detector,
            estimator,
            trajectory: Trajectory::Fixed,
            q_d: z(),
            qd_d: z(),
            qdd_d: z(),
            q_ref: z(),
            qd_ref: z(),
            qdd_ref: z(),
            hold: z(),
            r_mom: z(),
            r_err: z(),
            residual: z(),
            tau: z(),
            estimate: ContactEstimate::NONE,
            p: z(),
            c_qd: z(),
            ct_qd: z(),
            g: z(),
            beta: z(),
            v: z(),
            steps: 0,
            needs_start: true,
            hold_set: false,
            latched: false,
            rearm_pending: false,
            release_armed: false,
            r_raw: z(),
            bias: z(),
            bias_sum: z(),
            bias_count: 0,
            bias_remaining: bias_steps,
            cfg,
        })
    }

    pub fn arm(&self) -> &PlanarArm {
        &self.arm
    }
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }
    /// The momentum residual (N·m) after the last step.
    pub fn momentum_residual(&self) -> &[f64] {
        &self.r_mom
    }
    /// The error-based estimate (N·m) after the last step: `M K_P (q − q_d)`, or while the
    /// error-residual reaction is engaged its exact solution `(I + M K_C)⁻¹ M K_P (q − q_d)`.
    pub fn error_residual(&self) -> &[f64] {
        &self.r_err
    }
    /// The residual in use (N·m).
    pub fn residual(&self) -> &[f64] {
        &self.residual
    }
    /// The last commanded (saturated) torque (N·m).
    pub fn torque(&self) -> &[f64] {
        &self.tau
    }
    /// Whether a collision is in progress.
    pub fn is_active(&self) -> bool {
        self.detector.is_active()
    }
    /// Starts a bias capture of `bias_window` seconds (nothing if the window is 0): detection
    /// is off meanwhile, and the mean residual over the window is subtracted afterwards. Call
    /// it when the arm is at rest and free, e.g. after a pause.
    pub fn capture_bias(&mut self) {
        zero(&mut self.bias_sum);
        self.bias_count = 0;
        self.bias_remaining = (self.cfg.bias_window / self.cfg.dt).round() as u64;
    }
    /// The bias subtracted from the residual in use (N·m).
    pub fn bias(&self) -> &[f64] {
        &self.bias
    }
    /// Whether a bias capture is in progress.
    pub fn is_capturing_bias(&self) -> bool {
        self.bias_remaining > 0
    }
    /// Whether some residual is above its contact level (a flag only; see DetectorConfig).
    pub fn is_contact(&self) -> bool {
        self.detector.is_contact()
    }
    /// Whether a stop (or a reflex's hold) is latched: the arm holds the position it had when
    /// the reaction engaged until [`Controller::resume`] or [`Controller::reset`].
    pub fn is_latched(&self) -> bool {
        self.latched
    }
    /// Clears a latched stop: the nominal reference is tracked again from the next tick (a
    /// collision still in progress re-engages the reaction).
    pub fn resume(&mut self) {
        self.latched = false;
        self.hold_set = false;
    }
    /// The isolated link of the current collision (None when none is in progress).
    pub fn link(&self) -> Option<usize> {
        if self.detector.is_active() {
            self.detector.link()
        } else {
            None
        }
    }
    pub fn detector(&self) -> &CollisionDetector {
        &self.detector
    }
    /// The contact estimate of the last step.
    pub fn estimate(&self) -> &ContactEstimate {
        &self.estimate
    }
    /// The position reference tracked in the last step (rad).
    pub fn reference(&self) -> &[f64] {
        &self.q_ref
    }
    /// The nominal reference q_d of the last step (rad).
    pub fn desired(&self) -> &[f64] {
        &self.q_d
    }
    /// Time of the last step on the controller's clock (s): step k is at k·dt.
    pub fn time(&self) -> f64 {
        self.steps.saturating_sub(1) as f64 * self.cfg.dt
    }
    /// Number of steps since reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Starts over at the measured state (q, qd): observer, detector, estimator and clock.
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        self.arm.update_kinematics(q, &mut self.ws);
        self.observer.reset(&self.arm, &mut self.ws, qd);
        self.detector.reset();
        self.estimator.reset();
        self.estimate = ContactEstimate::NONE;
        zero(&mut self.r_mom);
        zero(&mut self.r_err);
        zero(&mut self.residual);
        zero(&mut self.tau);
        self.steps = 0;
        self.needs_start = false;
        self.hold_set = false;
        self.latched = false;
        zero(&mut self.bias);
        self.capture_bias();
        Ok(())
    }

    /// Sets a fixed reference (rad, rad/s, rad/s²); `qd_d`, `qdd_d` None are zero.
    pub fn set_reference(
        &mut self,
        q_d: &[f64],
        qd_d: Option<&[f64]>,
        qdd_d: Option<&[f64]>,
    ) -> Result<()> {
        self.arm.check_state("q_d", q_d)?;
        if let Some(v) = qd_d {
            self.arm.check_state("qd_d", v)?;
        }
        if let Some(v) = qdd_d {
            self.arm.check_state("qdd_d", v)?;
        }
        copy_into(&mut self.q_d, q_d);
        match qd_d {
            Some(v) => self.qd_d.copy_from_slice(v),
            None => self.qd_d.fill(0.0),
        }
        match qdd_d {
            Some(v) => self.qdd_d.copy_from_slice(v),
            None => self.qdd_d.fill(0.0),
        }
        self.trajectory = Trajectory::Fixed;
        Ok(())
    }

    /// Lets the controller generate its reference (sampled at its own clock).
    pub fn set_trajectory(&mut self, trajectory: Trajectory) -> Result<()> {
        if let Trajectory::Sinusoid {
            offset,
            amplitude,
            frequency,
            phase,
        } = &trajectory
        {
            for (arg, v) in [
                ("offset", offset),
                ("amplitude", amplitude),
                ("frequency", frequency),
                ("phase", phase),
            ] {
                self.arm.check_state(arg, v)?;
            }
        }
        self.trajectory = trajectory;
        Ok(())
    }

    /// Replaces the detection thresholds (after a calibration run, say).
    pub fn set_detector(&mut self, cfg: DetectorConfig) -> Result<()> {
        self.detector.set_config(cfg.clone())?;
        self.cfg.detector = cfg;
        Ok(())
    }

    fn sample_trajectory(&mut self) {
        if let Trajectory::Sinusoid {
            offset,
            amplitude,
            frequency,
            phase,
        } = &self.trajectory
        {
            let t = self.steps as f64 * self.cfg.dt;
            for i in 0..self.q_d.len() {
                let w = 2.0 * std::f64::consts::PI * frequency[i];
                let (s, c) = (w * t + phase[i]).sin_cos();
                self.q_d[i] = offset[i] + amplitude[i] * s;
                self.qd_d[i] = amplitude[i] * w * c;
                self.qdd_d[i] = -amplitude[i] * w * w * s;
            }
        }
    }

    /// One control tick with the measured (q, qd). The observer integrates the torque this
    /// controller commanded at the previous tick (what the motors applied, after saturation).
    /// Returns the new saturated torque (N·m). Validated; on error nothing changes.
    pub fn step(&mut self, q: &[f64], qd: &[f64]) -> Result<&[f64]> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        self.step_unchecked(q, qd);
        Ok(&self.tau)
    }

    /// Like [`Controller::step`] but with the torque actually applied over the last period
    /// (e.g. after a motor model outside the controller) for the observer.
    pub fn step_with_applied(
        &mut self,
        q: &[f64],
        qd: &[f64],
        tau_applied: &[f64],
    ) -> Result<&[f64]> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        self.arm.check_state("tau_applied", tau_applied)?;
        copy_into(&mut self.tau, tau_applied);
        self.step_unchecked(q, qd);
        Ok(&self.tau)
    }

    /// The tick without input validation (q, qd of length n and finite).
    pub fn step_unchecked(&mut self, q: &[f64], qd: &[f64]) {
        let n = self.arm.n();
        self.sample_trajectory();
        let arm = &self.arm;
        let ws = &mut self.ws;
        arm.update_kinematics(q, ws);
        arm.mass_times(ws, qd, &mut self.p);
        arm.coriolis_products(ws, qd, &mut self.c_qd, &mut self.ct_qd);
        arm.gravity_into(ws, &mut self.g);

        // 1. Momentum residual (started at this state on the first tick after construction).
        if self.needs_start {
            self.observer.reset(arm, ws, qd);
            self.needs_start = false;
        } else if self.steps == 0 {
            // First tick after reset(): the observer started at this sample, r = 0.
        } else {
            for i in 0..n {
                self.beta[i] = self.ct_qd[i] - self.g[i];
            }
            self.observer
                .update_from_terms(&self.p, &self.beta, &self.tau);
        }
        copy_into(&mut self.r_mom, self.observer.residual());

        // 2. Error residual with respect to the nominal reference.
        let kd_term = if self.cfg.error_kd {
            Some(self.cfg.kd.as_slice())
        } else {
            None
        };
        error_residual_into(
            arm,
            ws,
            q,
            qd,
            &self.q_d,
            &self.qd_d,
            &self.cfg.kp,
            kd_term,
            &mut self.v,
            &mut self.r_err,
        );
        let solved_loop = matches!(self.cfg.reaction, Reaction::Strategy { .. })
            && self.cfg.residual == ResidualKind::Error;
        let was_active = self.detector.is_active();
        if solved_loop && was_active {
            copy_into(&mut self.r_raw, &self.r_err);
            Self::solve_loop(arm, ws, q, &self.cfg.reaction, &mut self.r_err);
        }

        // 3. Detection on the residual in use.
        match self.cfg.residual {
            ResidualKind::Momentum => self.residual.copy_from_slice(&self.r_mom),
            ResidualKind::Error => self.residual.copy_from_slice(&self.r_err),
        }
        let capturing = self.bias_remaining > 0;
        if capturing {
            // Bias capture: accumulate the raw residual, detection held off below (the
            // detector still counts the tick, so its clock stays the controller's).
            for i in 0..n {
                self.bias_sum[i] += self.residual[i];
            }
            self.bias_count += 1;
            self.bias_remaining -= 1;
            if self.bias_remaining == 0 {
                for i in 0..n {
                    self.bias[i] = self.bias_sum[i] / self.bias_count as f64;
                }
            }
        }
        for i in 0..n {
            self.residual[i] -= self.bias[i];
        }
        let engaged_solved = solved_loop && was_active;
        if !capturing {
            let release = &self.detector.config().release;
            if engaged_solved
                && !self.release_armed
                && (0..n).any(|i| self.residual[i].abs() >= release[i])
            {
                self.release_armed = true;
            }
            // After the solved error-residual reaction releases, the raw residual
            // M K_P (q − q_d) still holds the deflection the reaction itself caused, (I + M K_C)
            // times its solved estimate, and would re-trigger at once (measured: ~190 toggles
            // per press). Detection re-arms once the raw residual is below release.
            if self.rearm_pending && (0..n).all(|i| self.residual[i].abs() < release[i]) {
                self.rearm_pending = false;
            }
        }
        let active = if capturing || self.rearm_pending {
            zero(&mut self.v);
            self.detector.update_unchecked(&self.v)
        } else if engaged_solved && !self.release_armed {
            // At engagement the arm has not yet yielded, so the solved estimate starts near
            // raw/(1 + M K_C), below release: until it has risen above release, the release
            // is tested on the raw residual, which is above it while pushed.
            for i in 0..n {
                self.v[i] = self.r_raw[i] - self.bias[i];
            }
            self.detector.update_scaled_unchecked(&self.v, Some(qd))
        } else {
            self.detector
                .update_scaled_unchecked(&self.residual, Some(qd))
        };
        if engaged_solved && !active {
            // The solved error-residual reaction has just released.
            self.rearm_pending = true;
        }
        if active && !was_active {
            self.release_armed = false;
            // A latched stop keeps the position it first held; a new contact during the hold
            // must not move it to wherever the arm has been pushed.
            if !self.latched {
                self.hold_set = false;
            }
            if solved_loop {
                // Engage with the consistent estimate from the first reacting tick.
                Self::solve_loop(arm, ws, q, &self.cfg.reaction, &mut self.r_err);
                for i in 0..n {
                    self.residual[i] = self.r_err[i] - self.bias[i];
                }
            }
        }

        // 4. Contact estimation while a collision is in progress.
        self.estimate = if active {
            self.estimator
                .update_with_kinematics(ws, &self.residual, self.detector.link())
        } else {
            self.estimator.reset();
            ContactEstimate::NONE
        };

        // 5. Control: the reference in use and the law.
        copy_into(&mut self.q_ref, &self.q_d);
        copy_into(&mut self.qd_ref, &self.qd_d);
        copy_into(&mut self.qdd_ref, &self.qdd_d);
        let mut law_done = false;
        if active && matches!(self.cfg.reaction, Reaction::Stop | Reaction::Reflex { .. }) {
            self.latched = true;
        }
        if active || self.latched {
            match &self.cfg.reaction {
                Reaction::None => {}
                Reaction::Strategy { kc } => {
                    for i in 0..n {
                        self.q_ref[i] = self.q_d[i] + kc[i] / self.cfg.kp[i] * self.residual[i];
                    }
                }
                Reaction::Stop => {
                    if !self.hold_set {
                        copy_into(&mut self.hold, q);
                        self.hold_set = true;
                    }
                    copy_into(&mut self.q_ref, &self.hold);
                    zero(&mut self.qd_ref);
                    zero(&mut self.qdd_ref);
                }
                Reaction::Impedance { stiffness, damping } => {
                    impedance_law(
                        arm,
                        ws,
                        q,
                        qd,
                        &self.q_d,
                        &self.qd_d,
                        &self.qdd_d,
                        stiffness,
                        damping,
                        None,
                        &self.residual,
                        &self.c_qd,
                        &self.g,
                        &mut self.v,
                        &mut self.tau,
                    );
                    law_done = true;
                }
                Reaction::Reflex { gain, duration } => {
                    let since = (self.steps - self.detector.onset_step().unwrap_or(self.steps))
                        as f64
                        * self.cfg.dt;
                    if active && since < *duration {
                        for i in 0..n {
                            self.tau[i] = self.g[i] + gain[i] * self.residual[i];
                        }
                        law_done = true;
                    } else {
                        if !self.hold_set {
                            copy_into(&mut self.hold, q);
                            self.hold_set = true;
                        }
                        copy_into(&mut self.q_ref, &self.hold);
                        zero(&mut self.qd_ref);
                        zero(&mut self.qdd_ref);
                    }
                }
            }
        }
        if !law_done {
            computed_torque_law(
                arm,
                ws,
                q,
                qd,
                &self.q_ref,
                &self.qd_ref,
                &self.qdd_ref,
                &self.cfg.kp,
                &self.cfg.kd,
                &self.c_qd,
                &self.g,
                &mut self.v,
                &mut self.tau,
            );
        }
        saturate(&mut self.tau, self.cfg.torque_limit.as_deref());
        self.steps += 1;
    }

    /// The solved error-residual loop in place. `K_C⁻¹ + M` is SPD for kc > 0 (validated), so
    /// the solve cannot fail; if it ever did, `r` is left as the raw residual (never NaN).
    fn solve_loop(
        arm: &PlanarArm,
        ws: &mut Workspace,
        q: &[f64],
        reaction: &Reaction,
        r: &mut [f64],
    ) {
        if let Reaction::Strategy { kc } = reaction {
            let solved = solve_reaction_estimate(arm, ws, q, kc, r);
            debug_assert!(solved.is_ok());
        }
    }
}
