//! phri-core: the math of phri, in pure Rust.
//!
//! Planar-arm dynamics (`docs/dynamics.md`), an exact-model plant, and the 1 kHz path:
//! residuals (`docs/residuals.md`), detection and isolation (`docs/detection.md`), control and
//! reaction (`docs/reaction.md`), contact force and point estimation
//! (`docs/contact-estimation.md`), and the whole cycle in one call ([`Controller`]). Knows
//! nothing of Python; the binding crate `phri-py` wraps this surface.
//!
//! Conventions (`docs/conventions.md`): SI units, 0-based link and joint indices, base frame
//! with gravity along −y, row-major matrices in flat slices. The `*_into`/`*_unchecked`
//! routines are the allocation-free hot path; the others validate their inputs and return
//! [`Result`].
//!
//! Layout (`docs/core-architecture.md`): the model (`model/`: the `Model` trait the
//! estimators use, and the planar chain's kernels) is written once over the number of joints
//! (`model/dim.rs`) and compiled for 1 to 8 links and for any length (`model/specialise.rs`); each public
//! type holds the specialisation its arm chose and dispatches once per call. The controller's
//! tick is a sequence of stages in `controller/`.

// Layers, from the bottom: `error` and `defaults` (constants only) use nothing else; `model`
// (the arm, its dynamics and kinematics, the compiled sizes) uses only those; `control`,
// `detection` and `estimation` use the model; `residuals` (the generators and the replays of a
// log) uses those; `controller` (the tick's stages and its options) uses everything below;
// `plant` (with the closed loop of controller and plant), `stability` (the loop through a
// contact) and `identify` sit on top. `tools/check_layers.py` refuses an import circle.
#[path = "defaults.rs"]
mod constants;
mod control;
mod controller;
mod detection;
mod error;
mod estimation;
mod identify;
mod model;
mod plant;
mod residuals;
mod stability;

/// Every default setting of the package: the constants (`defaults.rs`, a leaf) and the
/// routines that fill a configuration from them ([`ControllerOptions::resolve`] and its
/// per-joint patterns, the momentum reaction's stability bound), which live beside the code
/// they configure.
pub mod defaults {
    pub use crate::constants::*;
    pub use crate::control::bound::{max_stable_kc, reaction_filter_coefficient};
    pub use crate::controller::{
        ControllerOptions, check_brake_rate, impedance_damping, paper_pattern, reaction_kc,
    };
    pub use crate::estimation::RECOMMENDED_ESTIMATOR_LAW;
}

pub use control::{
    ComputedTorque, JointImpedance, assigned_deflection, check_momentum_reaction_stability,
    computed_torque_law, impedance_law, max_eig_mass_kc, saturate,
};
pub use controller::{
    Controller, ControllerConfig, Reaction, ResidualKind, Trajectory, replay_reaction_estimate,
};
pub use detection::{CollisionDetector, DetectorConfig};
pub use error::{
    Arg, Error, MAX_BUFFER_BYTES, MAX_LINKS, Result, all_finite, check_finite, check_finite_rows,
    check_len, check_link, check_links, check_non_negative, check_overflow,
    check_overflow_of_state, check_positive, check_positive_scalar, check_vec, expand_per_joint,
    try_buffer, try_capacity,
};
pub use estimation::{
    AdaptiveLaw, ContactEstimate, ContactEstimator, EstimateStatus, EstimatorConfig,
    EstimatorMethod,
};
pub use identify::{
    BaseParameters, DEFAULT_BASE_FREQUENCY, DEFAULT_CANDIDATES, DEFAULT_CUTOFF_HZ,
    DEFAULT_FILTER_ORDER, DEFAULT_HARMONICS, DEFAULT_MIN_SPEED, FourierConfig, FourierTrajectory,
    Identification, IdentifyOptions, LogRef, VelocitySource, arm_from_base, base_parameters,
    fourier_trajectory, identify, identify_logs, zero_phase_velocity,
};
pub use model::arm::{Drives, PlanarArm};
pub use model::dynamics::{Workspace, closed_form2};
pub use model::friction::{DEFAULT_SMOOTHING_VELOCITY, JointFriction, exp_or_underflow};
pub use model::signal::TorqueSignal;
pub use plant::closed_loop::{
    ClosedLoopLog, ContactInput, INTERRUPT_CHECK_TICKS, run_closed_loop,
    run_closed_loop_interruptible,
};
pub use plant::{Integrator, Plant, PointForce};
pub use residuals::{
    ContactReplay, DOB_DAMPING, EstimateReplay, GeneratorSpec, MomentumObserver, ObserverCore,
    ObserverOptions, Sampling, SuperTwistingGains, check_observer_gain, error_residual,
    error_residual_into, error_residual_with, replay_contact, replay_estimate, replay_generator,
    replay_observer, replay_observer_with, solve_reaction_estimate,
};
pub use stability::{ContactSpring, LoopStability, MARGIN_SEARCH_LIMIT, reaction_stability};
