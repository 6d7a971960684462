//! Every default setting of the package, in one place, and the one routine that fills a
//! partially given controller configuration ([`ControllerOptions::resolve`]).
//!
//! The two-joint values are the paper's (its §5); an arm with more joints takes joint 0's
//! value on joint 0 and joint 1's on every further joint ([`paper_pattern`]). The Python
//! package reads these values through the binding (`phri.controller_defaults`) and never
//! restates them. Derivations are in `docs/control.md`.

use crate::arm::PlanarArm;
use crate::contact::{AdaptiveLaw, EstimatorConfig, EstimatorMethod};
use crate::control::max_eig_mass_kc;
use crate::controller::{ControllerConfig, Reaction, ResidualKind};
use crate::detect::DetectorConfig;
use crate::error::{Error, Result, check_positive, check_positive_scalar};
use crate::friction::JointFriction;

pub use crate::detect::{RELEASE_DELAY, RELEASE_FRACTION};

/// Control period (s): 1 kHz.
pub const DT: f64 = 1e-3;
/// Computed-torque position gain K_P (1/s²) on joint 0 and on every further joint.
pub const KP: (f64, f64) = (500.0, 100.0);
/// Computed-torque velocity gain K_D (1/s) on joint 0 and on every further joint.
pub const KD: (f64, f64) = (50.0, 10.0);
/// The paper's motor limits (N·m) on joint 0 and on every further joint.
pub const TORQUE_LIMIT: (f64, f64) = (250.0, 40.0);
/// Momentum-observer gain K_I (1/s) on every joint: the paper's 5 ms time constant.
pub const OBSERVER_GAIN: f64 = 200.0;
/// Detection threshold (N·m) when none is given. Calibrate it for a real setup: this value
/// only makes a controller usable out of the box on the exact model.
pub const THRESHOLD: f64 = 1.0;
/// Reaction gain K_C (1/(kg·m²)): the paper's, with either residual when the momentum
/// reaction's stability allows it.
pub const ERROR_REACTION_KC: f64 = 5.0;
/// With the momentum residual, K_C defaults to the paper's [`ERROR_REACTION_KC`] or to this
/// fraction of the largest stable uniform K_C ([`max_stable_kc`]), whichever is smaller.
pub const MOMENTUM_REACTION_KC_FRACTION: f64 = 0.8;
/// Bandwidth of the reaction strategy's estimate (1/s; `docs/reaction.md`): the momentum
/// residual is low-passed at this cut-off before the reaction acts on it, and the damping
/// force added to the error-based estimate under its reaction uses a velocity low-passed at
/// it. A velocity estimate that lags the commanded acceleration makes the observer read a step
/// of the reaction's own torque as an external torque of the opposite sign (0.19 of the step
/// after 1 ms, 0.42 after 4 ms with a 50 Hz tracking loop), which released and re-engaged the
/// unfiltered reaction at every tick of a press; at 20 1/s the reaction's torque rises over
/// 50 ms, slowly against that lag, and the stability bound admits the paper's K_C.
pub const REACTION_FILTER: f64 = 20.0;
/// Joint-impedance reaction: stiffness (N·m/rad) on every joint.
pub const IMPEDANCE_STIFFNESS: f64 = 2.0;
/// Joint-impedance reaction: damping as a fraction of critical on each joint's own inertia at
/// the straight arm.
pub const IMPEDANCE_DAMPING_RATIO: f64 = 0.7;
/// Smallest default impedance damping (N·m·s/rad), so that a zero stiffness still damps.
pub const IMPEDANCE_MIN_DAMPING: f64 = 1e-3;
/// Torque-reflex gain K_R on every joint (1 cancels the contact torque).
pub const REFLEX_GAIN: f64 = 1.0;
/// Torque-reflex duration (s) before the latched hold.
pub const REFLEX_DURATION: f64 = 0.05;
/// Brake reaction: the rate (1/s) at which the braking law `tau = g − rate · M q̇` takes the
/// arm's velocity out (its time constant 1/rate). Against a contact the law is a damper at the
/// contact point of `rate` times the arm's effective mass there. 100 1/s stops the default arm
/// within ~10 ms (a 0.5 m/s impact coasts ~5 mm): measured in the collision benchmark, 50 1/s
/// let the arm keep compressing a clamped chest or forearm after the first 20 ms, 100 1/s
/// did not. It keeps the sampled damping far from its discrete limit `rate · dt < 2` (26 dB
/// of gain margin at 1 kHz; `docs/reaction.md`).
pub const BRAKE_RATE: f64 = 100.0;
/// The reaction phri recommends (`docs/reaction.md`): it never holds a body part, is stable
/// with any passive contact at every pose, and measured best in the collision benchmark.
pub const RECOMMENDED_REACTION: ReactionKind = ReactionKind::Brake;
/// Adaptive contact-point gain k_a (1/s).
pub const ESTIMATOR_GAIN: f64 = 10.0;
/// Below this contact force (N) the estimated point is held.
pub const MIN_FORCE: f64 = 0.5;
/// Smoothing velocity v_s (rad/s) of a joint friction model (`friction.rs`): 4× the rest-noise
/// std of the paper-like velocity estimate (0.005 rad/s), so that noise at rest moves the
/// Coulomb term by ~±F_c/4 instead of ±F_c, while a joint moving at 0.06 rad/s already sees
/// 99.5 % of F_c.
pub const FRICTION_SMOOTHING_VELOCITY: f64 = 0.02;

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

/// The coefficient a of the reaction filter at `reaction_filter` (1/s) and period `dt` (s):
/// `τ̄_k = τ̄_{k−1} + a (u_k − τ̄_{k−1})` with `a = 1 − exp(−reaction_filter · dt)`, the exact
/// discretization of a first-order low-pass for an input held over the period; 1 (no filter)
/// when `reaction_filter` is 0.
pub fn reaction_filter_coefficient(reaction_filter: f64, dt: f64) -> f64 {
    if reaction_filter > 0.0 {
        -(-reaction_filter * dt).exp_m1()
    } else {
        1.0
    }
}

/// The largest uniform K_C for which the momentum-residual reaction is stable at period `dt`
/// with observer gains `observer_gain` (1/s) and the reaction filter `reaction_filter` (1/s,
/// 0 = none): with κ = max K_I · dt and a the filter coefficient,
/// `(2 − κ)(2 − a) / (a κ max_q λ_max(M(q)))` (`docs/reaction.md`); without a filter
/// `(2/κ − 1) / max_q λ_max(M(q))`. Zero when the observer alone is at its limit. The maximum
/// over q is at the straight arm (`control.rs`).
pub fn max_stable_kc(arm: &PlanarArm, observer_gain: &[f64], dt: f64, reaction_filter: f64) -> f64 {
    let k_max = observer_gain.iter().fold(0.0f64, |a, &b| a.max(b));
    let lam = max_eig_mass_kc(arm, &vec![1.0; arm.n()]);
    let kappa = k_max * dt;
    let a = reaction_filter_coefficient(reaction_filter, dt);
    if a == 1.0 {
        return ((2.0 / kappa - 1.0) / lam).max(0.0);
    }
    ((2.0 - kappa) * (2.0 - a) / (a * kappa * lam)).max(0.0)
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
        ResidualKind::Error => vec![ERROR_REACTION_KC; n],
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

/// Which reaction, before its parameters are filled in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReactionKind {
    None,
    Stop,
    Strategy,
    Impedance,
    Reflex,
    Brake,
}

impl ReactionKind {
    /// The names, in the order the error message lists them.
    pub const NAMES: [&'static str; 6] =
        ["none", "stop", "strategy", "impedance", "reflex", "brake"];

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
    pub threshold: Option<Vec<f64>>,
    pub release: Option<Vec<f64>>,
    pub norm_threshold: Option<f64>,
    pub norm_release: Option<f64>,
    /// `None`: [`RELEASE_DELAY`].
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
        crate::observer::check_observer_gain("observer_gain", &observer_gain, dt)?;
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
