//! Residuals: estimates of the contact torque `tau_ext` (`docs/residuals.md`), one file per
//! generator: the momentum observer (`momentum.rs`, and its public forms in `observer.rs`), the
//! disturbance observer on the filtered momentum dynamics (`dob.rs`), the super-twisting
//! momentum observer (`super_twisting.rs`; both driven as `drive.rs` says) and
//! the error-based residual with its solved form under the reaction strategy
//! (`error_residual.rs`); `replay.rs` runs them, and the detection and estimate that follow,
//! over a recorded log.

mod dob;
mod drive;
mod error_residual;
mod momentum;
mod observer;
mod replay;
mod super_twisting;

pub use dob::DOB_DAMPING;
pub(crate) use dob::{Dob, check_dob_bandwidth};
pub(crate) use drive::{Drive, Generator};
pub use error_residual::{
    error_residual, error_residual_into, error_residual_with, solve_reaction_estimate,
};
pub(crate) use error_residual::{error_residual_terms, reaction_estimate_terms};
pub(crate) use momentum::{Momentum, check_friction};
pub use momentum::{ObserverOptions, check_observer_gain};
pub use observer::{MomentumObserver, ObserverCore};
pub use replay::{
    ContactReplay, EstimateReplay, GeneratorSpec, Sampling, replay_contact, replay_estimate,
    replay_generator, replay_observer, replay_observer_with,
};
pub(crate) use super_twisting::SuperTwisting;
pub use super_twisting::SuperTwistingGains;
