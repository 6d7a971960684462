//! The controller's settings: which residual, which reaction, the reference it generates, and
//! [`ControllerConfig`], every setting of the cycle with its validation.

use crate::control::bound::check_momentum_reaction_stability;
use crate::detection::DetectorConfig;
use crate::error::{Error, Result, check_non_negative, check_positive, check_positive_scalar};
use crate::estimation::EstimatorConfig;
use crate::model::arm::PlanarArm;
use crate::model::friction::JointFriction;
use crate::residuals::SuperTwistingGains;

/// Which residual drives detection, estimation and the reaction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ResidualKind {
    /// The momentum observer (`docs/residuals.md`): valid under any controller.
    Momentum,
    /// The error-based residual `M K_P (q − q_d)` (eq. 7, with the sign of `docs/conventions.md`):
    /// valid under computed torque.
    Error,
    /// The disturbance observer on the filtered momentum dynamics (`residuals/dob.rs`): valid
    /// under any controller, a second-order response to the contact torque.
    Dob,
    /// The super-twisting momentum observer (`residuals/super_twisting.rs`): valid under any
    /// controller; nonlinear.
    SuperTwisting,
}

impl ResidualKind {
    /// The names, in the order of the variants.
    pub const NAMES: [&'static str; 4] = ["momentum", "error", "dob", "super_twisting"];

    /// Parses one of [`ResidualKind::NAMES`].
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "momentum" => Ok(Self::Momentum),
            "error" => Ok(Self::Error),
            "dob" => Ok(Self::Dob),
            "super_twisting" => Ok(Self::SuperTwisting),
            other => Err(Error::Invalid {
                arg: "residual",
                reason: format!(
                    "expected \"momentum\", \"error\", \"dob\" or \"super_twisting\", got {other:?}"
                ),
            }),
        }
    }

    /// The residual's name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// Whether it is one of the generators of `residuals/` other than the momentum observer
    /// (run by the residual stage only when selected).
    pub fn is_generator(self) -> bool {
        matches!(self, Self::Dob | Self::SuperTwisting)
    }
}

/// The reaction strategy acts on the momentum or the error residual only: its stability bound
/// (`control/bound.rs`) and linearised loop (`stability.rs`) are derived for those.
pub(crate) fn check_strategy_residual(residual: ResidualKind) -> Result<()> {
    if residual.is_generator() {
        return Err(Error::Invalid {
            arg: "residual",
            reason: format!(
                "the reaction \"strategy\" acts on the \"momentum\" or \"error\" residual only: \
                 its stability bound is not derived for {:?}",
                residual.name()
            ),
        });
    }
    Ok(())
}

/// What the controller does while a collision is detected.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Reaction {
    /// Keep tracking q_d.
    None,
    /// Hold the position at detection (zero velocity) until release.
    Stop,
    /// The paper's strategy (eqs. 10–11, sign of `docs/conventions.md`): track `q_r = q_d + K_P⁻¹ K_C tau_ext_hat`.
    Strategy { kc: Vec<f64> },
    /// Switch to joint impedance around q_d with this stiffness (N·m/rad) and damping (N·m·s/rad).
    Impedance {
        stiffness: Vec<f64>,
        damping: Vec<f64>,
    },
    /// Torque reflex `tau = g + K_R r` for `duration` s, then hold where it ended.
    Reflex { gain: Vec<f64>, duration: f64 },
    /// Brake and yield: `tau = g(q) − rate · M(q) q̇` (rate in 1/s), latched like a stop. The
    /// law injects damping only: no position is held, so a clamped body part pushes the arm
    /// away, and the loop with any passive contact dissipates (`docs/reaction.md`).
    Brake { rate: f64 },
}

/// A reference the controller generates itself, sampled at its own clock (t = steps · dt).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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

/// Every setting of the cycle. Build with [`super::options::ControllerOptions::resolve`]
/// (validated, defaults filled in) or start from
/// [`ControllerConfig::paper`].
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ControllerConfig {
    /// Control period (s).
    pub dt: f64,
    /// Computed-torque gains (1/s², 1/s), per joint.
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub residual: ResidualKind,
    /// Observer gains K_I (1/s), per joint.
    pub observer_gain: Vec<f64>,
    /// The disturbance observer's bandwidth ω (rad/s), per joint (read with `residual` "dob").
    pub dob_bandwidth: Vec<f64>,
    /// The super-twisting observer's gains, per joint (read with `residual` "super_twisting").
    pub super_twisting: SuperTwistingGains,
    /// Include the K_D term in the error residual (default off, `docs/residuals.md`).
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
    /// Bandwidth of the reaction strategy's estimate (1/s, ≥ 0; 0 = none; `docs/reaction.md`).
    /// With the momentum residual the reaction tracks `q_d + K_P⁻¹ K_C τ̄` with τ̄ the residual
    /// low-passed at this cut-off (engaged: towards r, released: back to 0); with the error
    /// residual the damping force `M K_D (q̇ − q̇_d)` is added to the estimate it reports, its
    /// velocity low-passed at this cut-off.
    pub reaction_filter: f64,
    /// The joint friction the model knows (`None`: none). The observer subtracts it from the
    /// applied torque, and the computed-torque law adds it to its feed-forward, so that the
    /// error residual sees the contact torque alone (`docs/residuals.md`).
    pub friction: Option<JointFriction>,
}

impl ControllerConfig {
    /// The paper's settings for `arm` with the given residual and threshold, no reaction:
    /// every default of [`crate::defaults`], plus the paper's motor limits
    /// ([`crate::defaults::TORQUE_LIMIT`]).
    pub fn paper(arm: &PlanarArm, residual: ResidualKind, threshold: &[f64]) -> Result<Self> {
        super::options::ControllerOptions {
            residual: Some(residual),
            threshold: Some(threshold.to_vec()),
            torque_limit: Some(super::options::paper_pattern(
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
        if !(self.reaction_filter.is_finite() && self.reaction_filter >= 0.0) {
            return Err(Error::OutOfRange {
                arg: crate::error::Arg::new("reaction_filter"),
                value: self.reaction_filter,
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
        crate::residuals::check_observer_gain("observer_gain", &self.observer_gain, self.dt)?;
        len("bandwidth", &self.dob_bandwidth)?;
        crate::residuals::check_dob_bandwidth(&self.dob_bandwidth, self.dt)?;
        let st = &self.super_twisting;
        for (arg, v) in [
            ("k1", &st.k1),
            ("k2", &st.k2),
            ("t1", &st.t1),
            ("t2", &st.t2),
        ] {
            len(arg, v)?;
        }
        SuperTwistingGains::try_new(n, &st.k1, &st.k2, &st.t1, &st.t2, self.dt)?;
        len("threshold", &self.detector.threshold)?;
        if let Some(l) = &self.torque_limit {
            len("torque_limit", l)?;
            crate::error::check_positive_limit("torque_limit", l)?;
        }
        crate::residuals::check_friction(self.friction.as_ref(), n)?;
        if (self.estimator.dt - self.dt).abs() > 1e-15 * self.dt {
            return Err(Error::Invalid {
                arg: "estimator.dt",
                reason: format!("must equal dt = {:?}, got {:?}", self.dt, self.estimator.dt),
            });
        }
        match &self.reaction {
            Reaction::None | Reaction::Stop => {}
            Reaction::Strategy { kc } => {
                check_strategy_residual(self.residual)?;
                len("kc", kc)?;
                check_positive("kc", kc)?;
                if self.residual == ResidualKind::Momentum {
                    check_momentum_reaction_stability(
                        arm,
                        &self.observer_gain,
                        self.dt,
                        self.reaction_filter,
                        kc,
                    )?;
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
            Reaction::Brake { rate } => {
                check_positive_scalar("brake_rate", *rate)?;
                super::options::check_brake_rate(*rate, self.dt)?;
            }
        }
        Ok(())
    }
}
