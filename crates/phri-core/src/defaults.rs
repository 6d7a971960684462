//! Every default setting of the package, as constants: a leaf that uses nothing else of the
//! crate. The routines that apply them live beside the code they configure:
//! `ControllerOptions::resolve` and the per-joint patterns in `controller/options.rs`, the
//! stability bound that limits the default K_C in `control/bound.rs`. The crate root's public
//! `defaults` module re-exports those routines with these constants.
//!
//! The two-joint values are the paper's (its §5); an arm with more joints takes joint 0's
//! value on joint 0 and joint 1's on every further joint (`paper_pattern`). The Python
//! package reads these values through the binding (`phri.controller_defaults`) and never
//! restates them. Derivations are in `docs/control.md`.

/// Disturbance observer on the filtered momentum dynamics (`residuals/dob.rs`): the filter's
/// bandwidth ω (rad/s) on every joint. Critically damped, its step response reaches 63 % after
/// 2.15/ω = 5.4 ms, as the momentum observer's does after 5 ms at [`OBSERVER_GAIN`].
pub const DOB_BANDWIDTH: f64 = 400.0;
/// Super-twisting momentum observer (`residuals/super_twisting.rs`): K₁ (1/s) on every joint.
pub const STA_K1: f64 = 400.0;
/// K₂ (1/s²): `K₁²/4`, the linear part critically damped at ω = K₁/2.
pub const STA_K2: f64 = STA_K1 * STA_K1 / 4.0;
/// T₁ (√(N·m/s)) and T₂ (N·m/s): the sliding terms; T₂ bounds the rate of a contact torque
/// followed in finite time, and moves σ by at most T₂·dt = 0.02 N·m per tick at 1 kHz.
pub const STA_T1: f64 = 5.0;
pub const STA_T2: f64 = 20.0;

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
/// fraction of the largest stable uniform K_C (`max_stable_kc`, `control/bound.rs`), whichever is
/// smaller.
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
/// Smoothing velocity v_s (rad/s) of a joint friction model (`model/friction.rs`): 4× the
/// rest-noise std of the paper-like velocity estimate (0.005 rad/s), so that noise at rest moves
/// the Coulomb term by ~±F_c/4 instead of ±F_c, while a joint moving at 0.06 rad/s already sees
/// 99.5 % of F_c.
pub const FRICTION_SMOOTHING_VELOCITY: f64 = 0.02;

/// The release level, as a fraction of the threshold, when none is given: hysteresis by
/// default. Without it a press whose residual rides on the threshold toggled the detection a
/// median of 23 times (and up to 185) in a sweep; at half the threshold, noise of up to half the
/// threshold's size cannot end a collision, and one press is one detection.
pub const RELEASE_FRACTION: f64 = 0.5;

/// Isolation by consistency (`docs/detection.md`): a joint "carries" the contact when its
/// residual exceeds this fraction of its threshold (its noise level: the calibrated threshold is
/// a margin over the largest contact-free residual), and the colliding link is the highest joint
/// that carries it, all joints beyond it consistent with zero.
pub const ISOLATION_FRACTION: f64 = 0.5;

/// The isolated link is held this long (s) after the detection and then reported as confirmed:
/// the transient of the reaction's own torque in the residual (`detection.rs`) is over.
pub const ISOLATION_CONFIRM_DELAY: f64 = 0.005;

/// How long (s) every residual must stay below its release level before a collision ends, by
/// default: a press whose residual is as noisy as its threshold (a quantized encoder, the
/// momentum observer's velocity) dips below half of it for a few ticks at a time, which ended
/// and restarted the detection a median of 9 times per press with paper-like sensors. The
/// residual's noise decorrelates within a few milliseconds (1/K_I = 5 ms), so 50 ms below
/// release is a contact that has ended, not a dip.
pub const RELEASE_DELAY: f64 = 0.05;

/// Which reaction, before its parameters are filled in (parsed and named in
/// `controller/options.rs`).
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
}
