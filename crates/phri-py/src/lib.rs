//! The extension module `phri._core`: thin wrappers around `phri-core`, one file per core
//! module. All validation happens in the core; this crate converts arguments and maps errors,
//! and every entry runs through `entry.rs` (panics caught, unknown keywords refused, an object
//! in use by another thread reported), so only `phri.PhriError` leaves it.

mod arm;
mod contact;
mod control;
mod controller;
mod conv;
mod detect;
mod entry;
mod errors;
mod exclusive;
mod fastcall;
mod friction;
mod generators;
mod identify;
mod observer;
mod plant;
mod replay;
mod world;

use pyo3::prelude::*;

#[pymodule]
mod _core {
    #[pymodule_export]
    use super::arm::PyPlanarArm;
    #[pymodule_export]
    use super::contact::{PyContactEstimate, PyContactEstimator};
    #[pymodule_export]
    use super::control::{
        PyComputedTorque, PyJointImpedance, assigned_deflection, max_stable_kc,
        replay_reaction_estimate,
    };
    #[pymodule_export]
    use super::controller::{PyController, reaction_stability, simulate};
    #[pymodule_export]
    use super::detect::PyCollisionDetector;
    #[pymodule_export]
    use super::errors::{DomainError, PhriError, ShapeError, SingularityError, StabilityError};
    #[pymodule_export]
    use super::friction::PyJointFriction;
    #[pymodule_export]
    use super::generators::replay_residual;
    #[pymodule_export]
    use super::identify::{
        PyFourierTrajectory, PyIdentification, base_parameters, fourier_trajectory, identify,
        zero_phase_velocity,
    };
    #[pymodule_export]
    use super::observer::{PyMomentumObserver, error_residual, replay_observer};
    #[pymodule_export]
    use super::plant::PyPlant;
    #[pymodule_export]
    use super::replay::replay_contact;
    #[pymodule_export]
    use super::world::{
        PySimEncoder, PySimFriction, PySimMotor, PySimVelocity, PySimWorld, sim_joint_positions,
    };

    #[pymodule_init]
    fn init(m: &pyo3::Bound<'_, pyo3::types::PyModule>) -> pyo3::PyResult<()> {
        use pyo3::types::PyModuleMethods;
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        // The paper's motor limits (N·m) of the two-joint default robot.
        let (first, rest) = phri_core::defaults::TORQUE_LIMIT;
        m.add("PAPER_TORQUE_LIMIT", (first, rest))?;
        // The reaction phri recommends (docs/reaction.md) and the brake's default rate (1/s).
        m.add(
            "RECOMMENDED_REACTION",
            phri_core::defaults::RECOMMENDED_REACTION.name(),
        )?;
        m.add("BRAKE_RATE", phri_core::defaults::BRAKE_RATE)?;
        // The size caps (docs/errors.md).
        m.add("MAX_LINKS", phri_core::MAX_LINKS)?;
        m.add("MAX_BUFFER_BYTES", phri_core::MAX_BUFFER_BYTES)?;
        super::fastcall::install(m.py())?;
        Ok(())
    }
}
