//! The whole 1 kHz cycle in one call: residuals → detection → estimation → nominal or reaction
//! control → saturated torque (`docs/residuals.md` to `docs/contact-estimation.md`).
//!
//! Per tick, [`Controller::step`] evaluates the kinematics once (sin/cos of the absolute angles),
//! the O(n) dynamics terms once (`M qd`, `C qd`, `Cᵀ qd`, `g`) and shares them between the
//! observer and the control law. Both residuals are computed every tick (so a log can show
//! both), and the disturbance or super-twisting observer too when it is the configured one;
//! the configured one drives detection, estimation and the reaction. Every buffer is
//! allocated in the constructor: the step allocates nothing.
//!
//! The tick is a sequence of stages, each in its own module and owning its state:
//! [`reference`](mod@reference) (the nominal q_d) → [`terms`] (kinematics and dynamics
//! terms) → [`residuals`] (momentum observer, error residual and its solved loop, the
//! selected generator) → [`gate`]
//! (bias capture, re-arming, the detector) → the contact estimate → [`reaction`] (latch, hold,
//! the torque law) → [`saturation`]. [`cycle`] runs them for one model; [`Controller`] holds the cycle compiled
//! for the arm's number of links.

mod config;
mod cycle;
mod gate;
mod options;
mod reaction;
mod reference;
mod residuals;
mod saturation;
mod terms;

pub use config::{ControllerConfig, Reaction, ResidualKind, Trajectory};
pub(crate) use cycle::ControllerCore;
pub use options::{
    ControllerOptions, check_brake_rate, impedance_damping, paper_pattern, reaction_kc,
};
pub use reaction::replay_reaction_estimate;

use crate::detection::{CollisionDetector, DetectorConfig};
use crate::error::{Arg, Error, Result};
use crate::estimation::ContactEstimate;
use crate::model::arm::{PlanarArm, SizedModel};
use crate::model::planar::PlanarModel;
use crate::model::specialise::{each_size, map_size, specialised_enum};

type ControllerOf<D> = ControllerCore<PlanarModel<D>>;
specialised_enum! {
    #[derive(Debug, Clone)]
    #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
    pub(crate) enum SizedController of ControllerOf
}

/// The controller: configuration, model, state and scratch.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Controller {
    arm: PlanarArm,
    cfg: ControllerConfig,
    /// The stages, compiled for the arm's number of links.
    pub(crate) core: SizedController,
}

/// Runs `$body` with `$c` bound to the controller's core (`&` or `&mut`).
macro_rules! core {
    (&$self:ident, $c:ident => $body:expr) => {
        each_size!(&$self.core, SizedController, $c => $body)
    };
    (&mut $self:ident, $c:ident => $body:expr) => {
        each_size!(&mut $self.core, SizedController, $c => $body)
    };
}

impl Controller {
    /// Builds a controller after validating `cfg` against `arm` (including the stability bound
    /// of the momentum-residual reaction, `docs/reaction.md`). Starts with q_d = 0.
    pub fn try_new(arm: &PlanarArm, cfg: ControllerConfig) -> Result<Self> {
        cfg.validate(arm)?;
        let core = map_size!(&arm.model, SizedModel => SizedController, m => {
            ControllerCore::try_new(m.clone(), &cfg)?
        });
        Ok(Self {
            arm: arm.clone(),
            cfg,
            core,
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
        core!(&self, c => c.momentum_residual())
    }
    /// The error-based estimate (N·m) after the last step: `M K_P (q − q_d)`, or while the
    /// error-residual reaction is engaged its exact solution `(I + M K_C)⁻¹ M K_P (q − q_d)`
    /// plus, with a reaction filter, the damping force `M K_D (q̇_f − q̇_d)` (`docs/reaction.md`).
    pub fn error_residual(&self) -> &[f64] {
        core!(&self, c => c.error_residual())
    }
    /// The low-passed estimate τ̄ (N·m) the momentum-residual reaction strategy acts on, with a
    /// reaction filter (`docs/reaction.md`); None for every other configuration.
    pub fn reaction_estimate(&self) -> Option<&[f64]> {
        core!(&self, c => c.reaction_estimate())
    }
    /// The residual in use (N·m).
    pub fn residual(&self) -> &[f64] {
        core!(&self, c => c.residual())
    }
    /// The last commanded (saturated) torque (N·m).
    pub fn torque(&self) -> &[f64] {
        core!(&self, c => c.torque())
    }
    /// Whether a collision is in progress.
    pub fn is_active(&self) -> bool {
        self.detector().is_active()
    }
    /// Starts a bias capture of `bias_window` seconds (nothing if the window is 0): detection
    /// is off meanwhile, and the mean residual over the window is subtracted afterwards. Call
    /// it when the arm is at rest and free, e.g. after a pause.
    pub fn capture_bias(&mut self) {
        core!(&mut self, c => c.gate.bias.start())
    }
    /// The bias subtracted from the residual in use (N·m).
    pub fn bias(&self) -> &[f64] {
        core!(&self, c => c.bias())
    }
    /// Whether a bias capture is in progress.
    pub fn is_capturing_bias(&self) -> bool {
        core!(&self, c => c.gate.bias.capturing())
    }
    /// Whether some residual is above its contact level (a flag only; see DetectorConfig).
    pub fn is_contact(&self) -> bool {
        self.detector().is_contact()
    }
    /// Whether a stop (or a reflex's hold) is latched: the arm holds the position it had when
    /// the reaction engaged until [`Controller::resume`] or [`Controller::reset`].
    pub fn is_latched(&self) -> bool {
        core!(&self, c => c.reaction.is_latched())
    }
    /// Clears a latched stop: the nominal reference is tracked again from the next tick (a
    /// collision still in progress re-engages the reaction).
    pub fn resume(&mut self) {
        core!(&mut self, c => c.reaction.resume())
    }
    /// The isolated link of the current collision (None when none is in progress).
    pub fn link(&self) -> Option<usize> {
        let d = self.detector();
        if d.is_active() { d.link() } else { None }
    }
    pub fn detector(&self) -> &CollisionDetector {
        core!(&self, c => &c.gate.detector)
    }
    /// The contact estimate of the last step.
    pub fn estimate(&self) -> &ContactEstimate {
        core!(&self, c => c.estimate())
    }
    /// The position reference tracked in the last step (rad).
    pub fn reference(&self) -> &[f64] {
        core!(&self, c => c.tracked())
    }
    /// The nominal reference q_d of the last step (rad).
    pub fn desired(&self) -> &[f64] {
        core!(&self, c => c.desired())
    }
    /// Time of the last step on the controller's clock (s): step k is at k·dt.
    pub fn time(&self) -> f64 {
        self.steps().saturating_sub(1) as f64 * self.cfg.dt
    }
    /// Number of steps since reset.
    pub fn steps(&self) -> u64 {
        core!(&self, c => c.steps)
    }

    /// Starts over at the measured state (q, qd): observer, detector, estimator and clock.
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        core!(&mut self, c => c.reset(q, qd));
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
        core!(&mut self, c => c.reference.set_fixed(q_d, qd_d, qdd_d));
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
            // Sampled at the controller's period: above the Nyquist frequency the reference
            // aliases (and a huge frequency overflows its derivatives).
            let nyquist = 0.5 / self.cfg.dt;
            for (i, &f) in frequency.iter().enumerate() {
                if f.abs() > nyquist {
                    return Err(Error::OutOfRange {
                        arg: Arg::at("frequency", i),
                        value: f,
                        min: -nyquist,
                        max: nyquist,
                    });
                }
                let w = 2.0 * std::f64::consts::PI * f;
                let (a, o) = (amplitude[i], offset[i]);
                let peak = [o.abs() + a.abs(), a * w, a * w * w];
                if !crate::error::all_finite(&peak) {
                    // The position overflows with the larger of the two; its derivatives
                    // (finite frequency) only with the amplitude.
                    let position_ok = (o.abs() + a.abs()).is_finite();
                    return Err(Error::Overflow {
                        arg: if position_ok || a.abs() >= o.abs() {
                            "amplitude"
                        } else {
                            "offset"
                        },
                        what: "the reference or its derivatives",
                        magnitude: a.abs().max(o.abs()),
                    });
                }
            }
        }
        core!(&mut self, c => c.reference.set_trajectory(trajectory));
        Ok(())
    }

    /// Replaces the detection thresholds (after a calibration run, say).
    pub fn set_detector(&mut self, cfg: DetectorConfig) -> Result<()> {
        core!(&mut self, c => c.gate.detector.set_config(cfg.clone()))?;
        self.cfg.detector = cfg;
        Ok(())
    }

    /// One control tick with the measured (q, qd). The observer integrates the torque this
    /// controller commanded at the previous tick (what the motors applied, after saturation).
    /// Returns the new saturated torque (N·m). Validated; on error nothing changes.
    pub fn step(&mut self, q: &[f64], qd: &[f64]) -> Result<&[f64]> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        Ok(core!(&mut self, c => {
            c.step(q, qd);
            c.torque()
        }))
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
        Ok(core!(&mut self, c => {
            c.set_applied(tau_applied);
            c.step(q, qd);
            c.torque()
        }))
    }

    /// The tick without input validation (q, qd of length n and finite).
    pub fn step_unchecked(&mut self, q: &[f64], qd: &[f64]) {
        core!(&mut self, c => c.step(q, qd))
    }
}
