//! The extension module `phri._core`: thin wrappers around `phri-core`, one file per core
//! module. All validation happens in the core; this crate converts arguments and maps errors,
//! and every entry runs through `entry.rs` (panics caught, unknown keywords refused, an object
//! in use by another thread reported), so only `phri.PhriError` leaves it.

#[macro_use]
mod docs;

mod arm;
mod constructors;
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
mod state;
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
    use super::errors::{
        DomainError, PhriError, PhriFileNotFoundError, PhriTypeError, ShapeError, SingularityError,
        StabilityError,
    };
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
        PySimEncoder, PySimFriction, PySimMotor, PySimVelocity, PySimWorld, sim_hypot,
        sim_joint_positions,
    };

    #[pymodule_init]
    fn init(m: &pyo3::Bound<'_, pyo3::types::PyModule>) -> pyo3::PyResult<()> {
        use pyo3::types::{PyDictMethods, PyModuleMethods};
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
        // The adaptive law phri recommends for the contact point (docs/contact-estimation.md).
        m.add(
            "RECOMMENDED_ESTIMATOR_LAW",
            phri_core::defaults::RECOMMENDED_ESTIMATOR_LAW.name(),
        )?;
        // The core's numeric defaults, by the keyword that takes them: the literal defaults of
        // the text signatures are checked against these (tests/test_stub_agreement.py).
        let defaults = pyo3::types::PyDict::new(m.py());
        defaults.set_item("dt", phri_core::defaults::DT)?;
        defaults.set_item("estimator_gain", phri_core::defaults::ESTIMATOR_GAIN)?;
        defaults.set_item("min_force", phri_core::defaults::MIN_FORCE)?;
        defaults.set_item("reflex_duration", phri_core::defaults::REFLEX_DURATION)?;
        defaults.set_item("reaction_filter", phri_core::defaults::REACTION_FILTER)?;
        defaults.set_item("brake_rate", phri_core::defaults::BRAKE_RATE)?;
        defaults.set_item("release_delay", phri_core::defaults::RELEASE_DELAY)?;
        defaults.set_item("cutoff_hz", phri_core::DEFAULT_CUTOFF_HZ)?;
        defaults.set_item("filter_order", phri_core::DEFAULT_FILTER_ORDER)?;
        defaults.set_item("min_speed", phri_core::DEFAULT_MIN_SPEED)?;
        defaults.set_item("base_frequency", phri_core::DEFAULT_BASE_FREQUENCY)?;
        defaults.set_item("harmonics", phri_core::DEFAULT_HARMONICS)?;
        defaults.set_item("candidates", phri_core::DEFAULT_CANDIDATES)?;
        m.add("DEFAULTS", defaults)?;
        // The size caps (docs/errors.md).
        m.add("MAX_LINKS", phri_core::MAX_LINKS)?;
        m.add("MAX_BUFFER_BYTES", phri_core::MAX_BUFFER_BYTES)?;
        // The residual names a controller, a scenario and a replay accept.
        m.add(
            "RESIDUALS",
            pyo3::types::PyTuple::new(m.py(), phri_core::ResidualKind::NAMES)?,
        )?;
        super::fastcall::install(m.py())?;
        super::constructors::install(m)?;
        Ok(())
    }
}
