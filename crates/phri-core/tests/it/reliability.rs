//! Bad input that is finite: gains that make the discrete observer unstable, states and
//! settings so large that the arithmetic overflows, sizes beyond the caps, runs that fail or
//! are interrupted half-way. Each is refused with the error that names the argument, or gives a
//! finite result; a refused call changes nothing (docs/errors.md).

use phri_core::defaults::ControllerOptions;
use phri_core::{
    ContactEstimator, ContactInput, Controller, ControllerConfig, Error, EstimateStatus,
    EstimatorConfig, EstimatorMethod, MAX_LINKS, MomentumObserver, PlanarArm, Plant, PointForce,
    ResidualKind, Trajectory, run_closed_loop, run_closed_loop_interruptible,
};

fn arm() -> PlanarArm {
    PlanarArm::default_robot()
}

fn controller(residual: ResidualKind, limit: Option<f64>) -> Controller {
    let cfg = ControllerOptions {
        residual: Some(residual),
        torque_limit: limit.map(|l| vec![l]),
        ..Default::default()
    }
    .resolve(&arm())
    .unwrap();
    Controller::try_new(&arm(), cfg).unwrap()
}

#[test]
fn an_observer_gain_at_or_above_two_over_dt_is_refused() {
    // K_I dt = 10: the discrete pole 1 − K_I dt = −9 diverges.
    let e = MomentumObserver::try_new(&arm(), &[1e4], 1e-3).unwrap_err();
    assert!(matches!(e, Error::Invalid { arg: "gain", .. }), "{e}");
    assert!(
        e.to_string().starts_with("gain: K_I·dt = 10.0 must be < 2"),
        "{e}"
    );
    // Exactly 2 is the stability boundary: refused; just below is accepted.
    assert!(MomentumObserver::try_new(&arm(), &[2000.0], 1e-3).is_err());
    assert!(MomentumObserver::try_new(&arm(), &[1999.0], 1e-3).is_ok());
    for gain in [1e308, 5000.0] {
        let e = ControllerOptions {
            residual: Some(ResidualKind::Momentum),
            observer_gain: Some(vec![gain]),
            ..Default::default()
        }
        .resolve(&arm())
        .unwrap_err();
        assert!(
            matches!(
                e,
                Error::Invalid {
                    arg: "observer_gain",
                    ..
                }
            ),
            "{e}"
        );
    }
    // A configuration built by hand is validated the same way.
    let mut cfg = ControllerConfig::paper(&arm(), ResidualKind::Momentum, &[1.0]).unwrap();
    cfg.observer_gain = vec![200.0, 2500.0];
    let e = Controller::try_new(&arm(), cfg).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("observer_gain: K_I·dt = 2.5 on joint 1 must be < 2"),
        "{e}"
    );
    // And the replay of a log.
    let z = [0.0; 4];
    let e = phri_core::replay_observer(&arm(), &z, &z, &z, &[3000.0], 1e-3).unwrap_err();
    assert!(matches!(e, Error::Invalid { arg: "gain", .. }), "{e}");
}

#[test]
fn an_overflowing_state_gives_the_fault_hold_and_a_non_finite_estimate() {
    for residual in [ResidualKind::Error, ResidualKind::Momentum] {
        let mut c = controller(residual, Some(10.0));
        c.set_reference(&[0.0, 0.6], None, None).unwrap();
        c.step(&[0.0, 0.6], &[0.0, 0.0]).unwrap();
        for (q, qd) in [
            ([1e308, 1e308], [0.0, 0.0]),
            ([0.0, 0.6], [1e200, 0.0]),
            ([0.0, 0.6], [-1e155, 1e155]),
        ] {
            let steps = c.steps();
            let tau = c.step(&q, &qd).unwrap().to_vec();
            assert!(
                tau.iter().all(|t| t.is_finite()),
                "{residual:?} {q:?} {qd:?}: {tau:?}"
            );
            assert_eq!(tau, [0.0, 0.0], "no gravity: the hold is zero torque");
            assert_eq!(c.estimate().status, EstimateStatus::NonFinite);
            assert!(!c.estimate().is_valid());
            assert_eq!(c.steps(), steps + 1, "the tick happened");
            // The next finite sample restarts the observer: every signal finite again.
            let tau = c.step(&[0.0, 0.6], &[0.0, 0.0]).unwrap().to_vec();
            assert!(tau.iter().all(|t| t.is_finite()));
            assert!(c.momentum_residual().iter().all(|r| r.is_finite()));
            assert!(c.residual().iter().all(|r| r.is_finite()));
            assert_ne!(c.estimate().status, EstimateStatus::NonFinite);
        }
    }
}

#[test]
fn the_fault_hold_compensates_gravity_within_the_limits() {
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4], &[8.0, 3.0], 9.81).unwrap();
    let cfg = ControllerOptions {
        torque_limit: Some(vec![30.0, 5.0]),
        ..Default::default()
    }
    .resolve(&arm)
    .unwrap();
    let mut c = Controller::try_new(&arm, cfg).unwrap();
    let q = [0.3, -0.2];
    c.step(&q, &[0.0, 0.0]).unwrap();
    let tau = c.step(&q, &[1e200, 0.0]).unwrap().to_vec();
    let g = arm.gravity_torque(&q).unwrap();
    assert_eq!(tau[0], g[0].clamp(-30.0, 30.0));
    assert_eq!(tau[1], g[1].clamp(-5.0, 5.0));
    assert_eq!(c.estimate().status, EstimateStatus::NonFinite);
}

#[test]
fn a_huge_residual_never_gives_a_valid_non_finite_estimate() {
    for method in [EstimatorMethod::Adaptive, EstimatorMethod::Direct] {
        let cfg = EstimatorConfig::try_new(method, 10.0, 1e-3, 0.5, None).unwrap();
        let mut e = ContactEstimator::try_new(&arm(), cfg).unwrap();
        let est = e
            .update(&[0.0, 0.6], &[f64::MAX, -f64::MAX], Some(1))
            .unwrap();
        let numbers = [
            est.force[0],
            est.force[1],
            est.normal_force,
            est.distance,
            est.moment,
        ];
        assert!(numbers.iter().all(|v| v.is_finite()), "{est:?}");
        assert_eq!(est.status, EstimateStatus::NonFinite);
        // A usable residual afterwards gives a usable estimate.
        let est = e.update(&[0.0, 0.6], &[2.0, 0.8], Some(1)).unwrap();
        assert!(est.is_valid(), "{est:?}");
    }
}

#[test]
fn finite_inputs_that_overflow_are_refused_naming_the_argument() {
    let a = arm();
    let e = a.kinetic_energy(&[0.0, 0.0], &[1e155, 1e155]).unwrap_err();
    assert!(matches!(e, Error::Overflow { arg: "qd", .. }), "{e}");
    let e = a
        .inverse_dynamics(&[0.0, 0.0], &[0.0, 0.0], &[1e308, 1e308])
        .unwrap_err();
    assert!(matches!(e, Error::Overflow { arg: "qdd", .. }), "{e}");
    let e = a.joint_positions(&[1e308, 1e308]).unwrap_err();
    assert!(matches!(e, Error::Overflow { arg: "q", .. }), "{e}");
    let e = a
        .forward_dynamics(&[1e308, 1e308], &[0.0; 2], &[0.0; 2])
        .unwrap_err();
    assert!(matches!(e, Error::Overflow { arg: "q", .. }), "{e}");
    // A sinusoid above the Nyquist frequency, or whose derivatives overflow.
    let mut c = controller(ResidualKind::Error, None);
    let sin = |f: f64, a: f64| Trajectory::Sinusoid {
        offset: vec![0.0; 2],
        amplitude: vec![a; 2],
        frequency: vec![f; 2],
        phase: vec![0.0; 2],
    };
    let e = c.set_trajectory(sin(1e308, 1.0)).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("frequency[0]: must be in [-500.0, 500.0]"),
        "{e}"
    );
    let e = c.set_trajectory(sin(400.0, 1e303)).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Overflow {
                arg: "amplitude",
                ..
            }
        ),
        "{e}"
    );
    assert!(c.set_trajectory(sin(1.0, 0.2)).is_ok());
    // Arm parameters whose mass matrix overflows.
    let e = PlanarArm::try_new(&[1e200, 1.0], &[1e200, 1.0], &[0.0, 0.5], &[1.0, 1.0], 0.0)
        .unwrap_err();
    assert!(matches!(e, Error::Overflow { .. }), "{e}");
    let e = PlanarArm::uniform_rods(&[1e200], &[1.0], 0.0).unwrap_err();
    assert!(
        e.to_string().starts_with("lengths: the uniform rod 0"),
        "{e}"
    );
}

#[test]
fn sizes_beyond_the_caps_are_refused_before_allocating() {
    let e =
        PlanarArm::uniform_rods(&vec![0.001; 1_000_000], &vec![1.0; 1_000_000], 0.0).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("lengths: 1000000 links asked, the limit is {MAX_LINKS}")
    );
    assert!(PlanarArm::uniform_rods(&vec![0.01; MAX_LINKS], &vec![1.0; MAX_LINKS], 0.0).is_ok());
    let mut c = controller(ResidualKind::Error, None);
    let mut p = Plant::try_new(&arm(), 1e-3).unwrap();
    for steps in [1_000_000_000_000usize, 1 << 60, usize::MAX] {
        let e = run_closed_loop(&mut c, &mut p, steps, ContactInput::None, true, true).unwrap_err();
        assert!(matches!(e, Error::TooLarge { arg: "steps", .. }), "{e}");
        assert!(
            e.to_string().contains("the limit is 4294967296 bytes"),
            "{e}"
        );
    }
    assert_eq!(c.steps(), 0, "nothing ran");
}

#[test]
fn a_run_that_diverges_changes_nothing_and_names_the_row() {
    let mut c = controller(ResidualKind::Momentum, None);
    let mut p = Plant::try_new(&arm(), 1e-3).unwrap();
    p.set_state(&[0.1, 0.6], &[0.0, 0.0]).unwrap();
    c.reset(&[0.1, 0.6], &[0.0, 0.0]).unwrap();
    run_closed_loop(&mut c, &mut p, 5, ContactInput::None, false, false).unwrap();
    let (q0, steps0) = (p.q().to_vec(), c.steps());
    let mut forces = vec![1.0; 2 * 20];
    forces[2 * 13] = 1e300;
    let contact = ContactInput::Table {
        link: 1,
        distance: 0.2,
        forces: &forces,
    };
    let e = run_closed_loop(&mut c, &mut p, 20, contact, false, true).unwrap_err();
    assert!(
        matches!(
            e,
            Error::Row {
                arg: "forces",
                row: 13,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().starts_with("forces[13]: "), "{e}");
    assert_eq!(p.q(), q0.as_slice(), "the plant is where it was");
    assert_eq!(c.steps(), steps0, "so is the controller");
    // Plant::run: the same for a torque row.
    let mut tau = vec![0.0; 2 * 10];
    tau[2 * 6 + 1] = 1e300;
    let e = p.run(&tau, None).unwrap_err();
    assert!(e.to_string().starts_with("tau[6]: "), "{e}");
    assert_eq!(p.q(), q0.as_slice());
    tau[2 * 6 + 1] = f64::NAN;
    let e = p.run(&tau, None).unwrap_err();
    assert_eq!(e.to_string(), "tau[6, 1]: must be finite, got NaN");
}

#[test]
fn an_interrupted_run_stops_at_a_completed_tick() {
    let mut c = controller(ResidualKind::Error, None);
    let mut p = Plant::try_new(&arm(), 1e-3).unwrap();
    let mut calls = 0;
    let mut stop = || {
        calls += 1;
        calls == 2
    };
    let steps = 10 * phri_core::INTERRUPT_CHECK_TICKS;
    let e = run_closed_loop_interruptible(
        &mut c,
        &mut p,
        steps,
        ContactInput::None,
        true,
        false,
        &mut stop,
    )
    .unwrap_err();
    let done = 2 * phri_core::INTERRUPT_CHECK_TICKS;
    assert_eq!(e, Error::Interrupted { completed: done });
    assert_eq!(c.steps(), done as u64);
    assert!((p.time() - done as f64 * 1e-3).abs() < 1e-9);
    // The state is consistent: the controller's last tick read the plant's state before the
    // plant's last step, and a further run continues from there.
    let force = PointForce::try_new(&arm(), 1, 0.2, [0.0, 1.0]).unwrap();
    let window = ContactInput::Window {
        force,
        t_on: 0.0,
        t_off: f64::INFINITY,
    };
    run_closed_loop(&mut c, &mut p, 10, window, false, false).unwrap();
    assert_eq!(c.steps(), done as u64 + 10);
}
