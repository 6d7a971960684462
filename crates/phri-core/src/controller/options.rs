//! The controller's options: a configuration with any setting left out, and the one routine
//! that fills it from the defaults (`defaults.rs`) and validates the result
//! ([`ControllerOptions::resolve`]); the defaults that are formulas of the arm (the reaction
//! gain under the stability bound, the impedance damping) are computed here.

use super::config::{ControllerConfig, Reaction, ResidualKind};
use crate::control::bound::max_stable_kc;
use crate::defaults::{
    BRAKE_RATE, DOB_BANDWIDTH, DT, ERROR_REACTION_KC, ESTIMATOR_GAIN, IMPEDANCE_DAMPING_RATIO,
    IMPEDANCE_MIN_DAMPING, IMPEDANCE_STIFFNESS, KD, KP, MIN_FORCE, MOMENTUM_REACTION_KC_FRACTION,
    OBSERVER_GAIN, REACTION_FILTER, REFLEX_DURATION, REFLEX_GAIN, ReactionKind, STA_K1, STA_K2,
    STA_T1, STA_T2, THRESHOLD,
};
use crate::detection::DetectorConfig;
use crate::error::{Error, Result, check_positive, check_positive_scalar};
use crate::estimation::{AdaptiveLaw, EstimatorConfig, EstimatorMethod};
use crate::model::arm::PlanarArm;
use crate::model::friction::JointFriction;
use crate::residuals::SuperTwistingGains;

/// Checks the brake's rate against its discrete limit: the sampled damping
/// `q̇_{k+1} ≈ (1 − rate · dt) q̇_k` of the free arm diverges at `rate · dt ≥ 2`.
pub fn check_brake_rate(rate: f64, dt: f64) -> Result<()> {
    if rate * dt >= 2.0 {
        return Err(Error::Invalid {
            arg: "brake_rate",
            reason: format!(
                "brake_rate·dt = {:?} must be < 2 for the sampled braking to be stable \
                 (brake_rate < {:?} 1/s at dt = {dt:?} s)",
                rate * dt,
                2.0 / dt
            ),
        });
    }
    Ok(())
}

/// `first` on joint 0 and `rest` on every further joint.
pub fn paper_pattern(n: usize, (first, rest): (f64, f64)) -> Vec<f64> {
    (0..n).map(|i| if i == 0 { first } else { rest }).collect()
}

/// The default reaction gain K_C for `residual` (see [`ERROR_REACTION_KC`] and
/// [`MOMENTUM_REACTION_KC_FRACTION`]).
pub fn reaction_kc(
    arm: &PlanarArm,
    residual: ResidualKind,
    observer_gain: &[f64],
    dt: f64,
    reaction_filter: f64,
) -> Vec<f64> {
    let n = arm.n();
    match residual {
        // The generators take no strategy (`check_strategy_residual`): the paper's value stands
        // for a configuration that is refused.
        ResidualKind::Error | ResidualKind::Dob | ResidualKind::SuperTwisting => {
            vec![ERROR_REACTION_KC; n]
        }
        ResidualKind::Momentum => {
            let bound = MOMENTUM_REACTION_KC_FRACTION
                * max_stable_kc(arm, observer_gain, dt, reaction_filter);
            vec![ERROR_REACTION_KC.min(bound); n]
        }
    }
}

/// The default impedance damping for `stiffness` (N·m/rad): [`IMPEDANCE_DAMPING_RATIO`] of
/// critical on each joint's own inertia `M_ii` at the straight arm.
pub fn impedance_damping(arm: &PlanarArm, stiffness: &[f64]) -> Vec<f64> {
    let n = arm.n();
    let m0 = arm
        .mass_matrix(&vec![0.0; n])
        .expect("zeros are a valid state");
    (0..n)
        .map(|i| {
            (2.0 * IMPEDANCE_DAMPING_RATIO * (stiffness[i] * m0[i * n + i]).sqrt())
                .max(IMPEDANCE_MIN_DAMPING)
        })
        .collect()
}

impl ReactionKind {
    /// Parses one of [`ReactionKind::NAMES`].
    pub fn parse(s: &str) -> Result<Self> {
        Ok(match s {
            "none" => Self::None,
            "stop" => Self::Stop,
            "strategy" => Self::Strategy,
            "impedance" => Self::Impedance,
            "reflex" => Self::Reflex,
            "brake" => Self::Brake,
            other => {
                return Err(Error::Invalid {
                    arg: "reaction",
                    reason: format!(
                        "expected \"none\", \"stop\", \"strategy\", \"impedance\", \"reflex\" or \"brake\", got {other:?}"
                    ),
                });
            }
        })
    }

    /// The reaction's name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The kind of a configured reaction.
    pub fn of(reaction: &Reaction) -> Self {
        match reaction {
            Reaction::None => Self::None,
            Reaction::Stop => Self::Stop,
            Reaction::Strategy { .. } => Self::Strategy,
            Reaction::Impedance { .. } => Self::Impedance,
            Reaction::Reflex { .. } => Self::Reflex,
            Reaction::Brake { .. } => Self::Brake,
        }
    }
}

/// A controller configuration with any setting left out (`None`); [`ControllerOptions::resolve`]
/// fills each from the defaults above and validates the result. Per-joint settings hold one
/// value (every joint) or one per joint.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ControllerOptions {
    pub dt: Option<f64>,
    pub kp: Option<Vec<f64>>,
    pub kd: Option<Vec<f64>>,
    pub residual: Option<ResidualKind>,
    pub observer_gain: Option<Vec<f64>>,
    /// The disturbance observer's bandwidth ω (rad/s); `None`: [`DOB_BANDWIDTH`].
    pub bandwidth: Option<Vec<f64>>,
    /// The super-twisting observer's gains; `None`: [`STA_K1`], [`STA_K2`], [`STA_T1`],
    /// [`STA_T2`].
    pub k1: Option<Vec<f64>>,
    pub k2: Option<Vec<f64>>,
    pub t1: Option<Vec<f64>>,
    pub t2: Option<Vec<f64>>,
    pub threshold: Option<Vec<f64>>,
    pub release: Option<Vec<f64>>,
    pub norm_threshold: Option<f64>,
    pub norm_release: Option<f64>,
    /// `None`: [`RELEASE_DELAY`](crate::defaults::RELEASE_DELAY).
    pub release_delay: Option<f64>,
    pub contact_threshold: Option<Vec<f64>>,
    pub threshold_velocity_gain: Option<Vec<f64>>,
    pub reaction: Option<ReactionKind>,
    pub kc: Option<Vec<f64>>,
    pub stiffness: Option<Vec<f64>>,
    pub damping: Option<Vec<f64>>,
    pub reflex_gain: Option<Vec<f64>>,
    pub reflex_duration: Option<f64>,
    /// `None`: [`BRAKE_RATE`].
    pub brake_rate: Option<f64>,
    /// `None`: no motor limit (the controller does not saturate).
    pub torque_limit: Option<Vec<f64>>,
    pub estimator: Option<EstimatorMethod>,
    /// `None`: the paper's ratio law ([`AdaptiveLaw::Ratio`]).
    pub estimator_law: Option<AdaptiveLaw>,
    pub estimator_gain: Option<f64>,
    pub min_force: Option<f64>,
    pub initial_distance: Option<f64>,
    pub error_kd: Option<bool>,
    pub bias_window: Option<f64>,
    /// `None`: [`REACTION_FILTER`]; 0: no filter.
    pub reaction_filter: Option<f64>,
    /// `None`: no friction model.
    pub friction: Option<JointFriction>,
}

impl ControllerOptions {
    /// The full configuration for `arm`: every setting left out takes its default, then the
    /// whole is validated (including the momentum reaction's stability bound).
    pub fn resolve(&self, arm: &PlanarArm) -> Result<ControllerConfig> {
        let n = arm.n();
        let per_joint = |arg: &'static str, v: &Option<Vec<f64>>, default: Vec<f64>| {
            v.as_deref()
                .map_or(Ok(default), |v| crate::error::expand_per_joint(arg, v, n))
        };
        let dt = self.dt.unwrap_or(DT);
        check_positive_scalar("dt", dt)?;
        let residual = self.residual.unwrap_or(ResidualKind::Error);
        let observer_gain =
            per_joint("observer_gain", &self.observer_gain, vec![OBSERVER_GAIN; n])?;
        check_positive("observer_gain", &observer_gain)?;
        crate::residuals::check_observer_gain("observer_gain", &observer_gain, dt)?;
        let dob_bandwidth = per_joint("bandwidth", &self.bandwidth, vec![DOB_BANDWIDTH; n])?;
        crate::residuals::check_dob_bandwidth(&dob_bandwidth, dt)?;
        let super_twisting = SuperTwistingGains::try_new(
            n,
            &per_joint("k1", &self.k1, vec![STA_K1; n])?,
            &per_joint("k2", &self.k2, vec![STA_K2; n])?,
            &per_joint("t1", &self.t1, vec![STA_T1; n])?,
            &per_joint("t2", &self.t2, vec![STA_T2; n])?,
            dt,
        )?;
        if self.norm_release.is_some() && self.norm_threshold.is_none() {
            return Err(Error::Invalid {
                arg: "norm_release",
                reason: "given without norm_threshold".into(),
            });
        }
        let threshold = per_joint("threshold", &self.threshold, vec![THRESHOLD; n])?;
        let mut detector = DetectorConfig::try_new(
            n,
            &threshold,
            self.release.as_deref(),
            self.norm_threshold.map(|t| (t, self.norm_release)),
        )?;
        if let Some(c) = &self.contact_threshold {
            detector = detector.with_contact_level(c)?;
        }
        if let Some(g) = &self.threshold_velocity_gain {
            detector = detector.with_velocity_gain(g)?;
        }
        if let Some(d) = self.release_delay {
            detector = detector.with_release_delay(d)?;
        }
        let reaction_filter = self.reaction_filter.unwrap_or(REACTION_FILTER);
        crate::error::check_non_negative("reaction_filter", &[reaction_filter])?;
        // The settings of the other reactions are checked too when given: a NaN is never
        // accepted, whether or not this reaction reads it.
        if let Some(d) = self.reflex_duration {
            check_positive_scalar("reflex_duration", d)?;
        }
        for (arg, v) in [
            ("kc", &self.kc),
            ("stiffness", &self.stiffness),
            ("damping", &self.damping),
            ("reflex_gain", &self.reflex_gain),
        ] {
            if let Some(v) = v {
                crate::error::check_finite(arg, v)?;
            }
        }
        if self.reaction == Some(ReactionKind::Strategy) {
            super::config::check_strategy_residual(residual)?;
        }
        let reaction = match self.reaction.unwrap_or(ReactionKind::None) {
            ReactionKind::None => Reaction::None,
            ReactionKind::Stop => Reaction::Stop,
            ReactionKind::Strategy => Reaction::Strategy {
                kc: per_joint(
                    "kc",
                    &self.kc,
                    reaction_kc(arm, residual, &observer_gain, dt, reaction_filter),
                )?,
            },
            ReactionKind::Impedance => {
                let stiffness =
                    per_joint("stiffness", &self.stiffness, vec![IMPEDANCE_STIFFNESS; n])?;
                crate::error::check_non_negative("stiffness", &stiffness)?;
                let damping = match &self.damping {
                    Some(d) => crate::error::expand_per_joint("damping", d, n)?,
                    None => impedance_damping(arm, &stiffness),
                };
                Reaction::Impedance { stiffness, damping }
            }
            ReactionKind::Reflex => Reaction::Reflex {
                gain: per_joint("reflex_gain", &self.reflex_gain, vec![REFLEX_GAIN; n])?,
                duration: self.reflex_duration.unwrap_or(REFLEX_DURATION),
            },
            ReactionKind::Brake => Reaction::Brake {
                rate: self.brake_rate.unwrap_or(BRAKE_RATE),
            },
        };
        let torque_limit = self
            .torque_limit
            .as_deref()
            .map(|l| crate::error::expand_per_joint("torque_limit", l, n))
            .transpose()?;
        // The estimator's own checks name its arguments; as controller options they are
        // `estimator_gain`, `min_force` and `initial_distance`.
        let estimator_gain = self.estimator_gain.unwrap_or(ESTIMATOR_GAIN);
        check_positive_scalar("estimator_gain", estimator_gain)?;
        let min_force = self.min_force.unwrap_or(MIN_FORCE);
        crate::error::check_non_negative("min_force", &[min_force])?;
        if let Some(d) = self.initial_distance {
            crate::error::check_non_negative("initial_distance", &[d])?;
        }
        let method = self.estimator.unwrap_or(EstimatorMethod::Adaptive);
        if method == EstimatorMethod::Adaptive && estimator_gain * dt >= 2.0 {
            return Err(Error::Invalid {
                arg: "estimator_gain",
                reason: format!(
                    "estimator_gain·dt = {:?} must be < 2 for the adaptive update to be stable",
                    estimator_gain * dt
                ),
            });
        }
        let cfg = ControllerConfig {
            dt,
            kp: per_joint("kp", &self.kp, paper_pattern(n, KP))?,
            kd: per_joint("kd", &self.kd, paper_pattern(n, KD))?,
            residual,
            observer_gain,
            dob_bandwidth,
            super_twisting,
            error_kd: self.error_kd.unwrap_or(false),
            detector,
            reaction,
            torque_limit,
            estimator: EstimatorConfig::try_new(
                method,
                estimator_gain,
                dt,
                min_force,
                self.initial_distance,
            )?
            .with_law(self.estimator_law.unwrap_or_default()),
            bias_window: self.bias_window.unwrap_or(0.0),
            reaction_filter,
            friction: self.friction.clone(),
        };
        cfg.validate(arm)?;
        Ok(cfg)
    }
}
