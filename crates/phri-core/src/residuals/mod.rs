//! Residuals: estimates of the contact torque `tau_ext` (`docs/residuals.md`), one file per
//! generator: the momentum observer (`momentum.rs`, and its public forms in `observer.rs`) and
//! the error-based residual with its solved form under the reaction strategy
//! (`error_residual.rs`); `replay.rs` runs them, and the detection and estimate that follow,
//! over a recorded log.

mod error_residual;
mod momentum;
mod observer;
mod replay;

pub use error_residual::{
    error_residual, error_residual_into, error_residual_with, solve_reaction_estimate,
};
pub(crate) use error_residual::{error_residual_terms, reaction_estimate_terms};
pub(crate) use momentum::{Momentum, check_friction};
pub use momentum::{ObserverOptions, check_observer_gain};
pub use observer::{MomentumObserver, ObserverCore};
pub use replay::{ContactReplay, Sampling, replay_contact, replay_observer, replay_observer_with};
