//! The momentum observer and the error residual on the exact plant (`docs/residuals.md`).

use crate::common::*;
use phri_core::{
    MomentumObserver, PlanarArm, Reaction, ResidualKind, Trajectory, error_residual,
    replay_observer,
};

/// A constant force switched on at 0.2 s on the last link: each residual component is tau_ext
/// through the observer's own discrete first-order filter (pole 1 − k dt), within 1 % of
/// max |tau_ext| at every step, and converges to tau_ext.
#[test]
fn observer_is_a_first_order_filter_of_tau_ext() {
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 1.5], 9.81).unwrap();
    let q0 = [0.3, 0.7, -0.5];
    let mut ctl = holding_controller(&arm, ResidualKind::Momentum, &[1e9], Reaction::None, &q0);
    let steps = 1500;
    let log = run_with_force(
        &mut ctl,
        &q0,
        steps,
        Some((2, 0.2, [4.0, -9.0], 0.2, f64::INFINITY)),
    );
    let n = 3;
    let k_dt = 200.0 * 1e-3;
    let max_ext = log.tau_ext.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(max_ext > 1.0);
    let mut y = [0.0; 3];
    let mut worst: f64 = 0.0;
    for k in 1..steps {
        for i in 0..n {
            y[i] = (1.0 - k_dt) * y[i] + k_dt * row(&log.tau_ext, n, k - 1)[i];
            worst = worst.max((row(&log.r_momentum, n, k)[i] - y[i]).abs());
        }
    }
    assert!(
        worst < 0.01 * max_ext,
        "worst {worst:e} vs 1 % of {max_ext}"
    );
    let last = steps - 1;
    let conv = rel_err(
        row(&log.r_momentum, n, last),
        row(&log.tau_ext, n, last),
        1e-9,
    );
    assert!(conv < 1e-4, "r vs tau_ext at the end: {conv:e}");
}

/// Gain 45 at 1 kHz, a 15 N step on the end link of a 3-link arm: force and point from the
/// residual through the contact estimator within 0.5 N 200 ms after onset; the point within
/// 1.5 cm (the arm is still moving under the push then, and the residual lags its tau_ext).
#[test]
fn low_gain_observer_estimates_force_step_within_200ms() {
    use phri_core::{ContactEstimator, EstimatorConfig, EstimatorMethod};
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 1.5], 0.0).unwrap();
    let q0 = [0.2, 0.9, -0.7];
    let mut ctl = holding_controller(&arm, ResidualKind::Momentum, &[1e9], Reaction::None, &q0);
    let mut cfg = ctl.config().clone();
    cfg.observer_gain = vec![45.0; 3];
    ctl = phri_core::Controller::try_new(&arm, cfg).unwrap();
    ctl.set_reference(&q0, None, None).unwrap();
    let (t_on, d, f) = (0.1, 0.22, [9.0, -12.0]); // |F| = 15 N
    let log = run_with_force(&mut ctl, &q0, 301, Some((2, d, f, t_on, f64::INFINITY)));
    let k = 300; // 200 ms after onset
    let q = row(&log.q, 3, k);
    let r = row(&log.r_momentum, 3, k);
    for method in [EstimatorMethod::Direct, EstimatorMethod::Adaptive] {
        let mut est = ContactEstimator::try_new(
            &arm,
            EstimatorConfig::try_new(method, 10.0, 1e-3, 0.5, None).unwrap(),
        )
        .unwrap();
        let mut e = est.update(q, r, Some(2)).unwrap();
        if method == EstimatorMethod::Adaptive {
            // Let the adaptive point converge on the (now still) contact.
            for _ in 0..2000 {
                e = est.update(q, r, Some(2)).unwrap();
            }
        }
        let ferr = (e.force[0] - f[0]).hypot(e.force[1] - f[1]);
        assert!(
            ferr < 0.5,
            "{method:?}: force error {ferr} N ({:?})",
            e.force
        );
        assert!(
            (e.distance - d).abs() < 1.5e-2,
            "{method:?}: distance {} vs {d}",
            e.distance
        );
    }
}

/// Free motion tracking a sinusoid on the exact plant: max |r| < 1e-3 N·m.
#[test]
fn observer_is_quiet_in_free_motion() {
    for gravity in [0.0, 9.81] {
        let arm = PlanarArm::uniform_rods(&[0.5, 0.4], &[8.0, 3.0], gravity).unwrap();
        let mut ctl = holding_controller(
            &arm,
            ResidualKind::Momentum,
            &[1e9],
            Reaction::None,
            &[0.0, 1.2],
        );
        ctl.set_trajectory(Trajectory::Sinusoid {
            offset: vec![0.0, 1.2],
            amplitude: vec![0.8, 0.7],
            frequency: vec![0.5, 0.8],
            phase: vec![0.0, 0.0],
        })
        .unwrap();
        let log = run_with_force(&mut ctl, &[0.0, 1.2], 5000, None);
        let worst = max_abs(&log.r_momentum);
        assert!(worst < 1e-3, "g0 = {gravity}: max |r| = {worst:e}");
        // The arm starts at rest on a moving reference; after 2.5 s it tracks.
        let tracking = log.q[5000..]
            .iter()
            .zip(&log.q_ref[5000..])
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        // A few mrad remain from holding the torque over each 1 ms period (zero-order hold).
        assert!(tracking < 5e-3, "the arm should track: {tracking}");
    }
}

/// Replaying a log gives the observer's own residuals, r[0] = 0.
#[test]
fn replay_matches_online_observer() {
    let arm = PlanarArm::default_robot();
    let mut ctl = holding_controller(
        &arm,
        ResidualKind::Momentum,
        &[1e9],
        Reaction::None,
        &[0.0, 0.6],
    );
    let log = run_with_force(
        &mut ctl,
        &[0.0, 0.6],
        400,
        Some((1, 0.3, [0.0, 10.0], 0.1, 0.3)),
    );
    let r = replay_observer(&arm, &log.q, &log.qd, &log.tau, &[200.0], 1e-3).unwrap();
    assert_eq!(&r[..2], &[0.0, 0.0]);
    assert!(rel_err(&r, &log.r_momentum, 1e-9) < 1e-12);
    let mut obs = MomentumObserver::try_new(&arm, &[200.0, 200.0], 1e-3).unwrap();
    obs.reset(&log.q[..2], &log.qd[..2]).unwrap();
    for k in 1..400 {
        obs.update(
            row(&log.q, 2, k),
            row(&log.qd, 2, k),
            row(&log.tau, 2, k - 1),
        )
        .unwrap();
    }
    assert!(rel_err(obs.residual(), row(&log.r_momentum, 2, 399), 1e-9) < 1e-12);
}

/// Under computed torque at rest with a static push, M K_P (q − q_d) equals tau_ext.
#[test]
fn error_residual_equals_tau_ext_at_rest() {
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 1.5], 9.81).unwrap();
    let q_d = [0.3, 0.7, -0.5];
    let mut ctl = holding_controller(&arm, ResidualKind::Error, &[1e9], Reaction::None, &q_d);
    let steps = 8000;
    let log = run_with_force(
        &mut ctl,
        &q_d,
        steps,
        Some((1, 0.3, [2.0, 6.0], 0.0, f64::INFINITY)),
    );
    let k = steps - 1;
    let q = row(&log.q, 3, k);
    let tau_ext = row(&log.tau_ext, 3, k);
    let r = error_residual(
        &arm,
        q,
        &[0.0; 3],
        &q_d,
        &[0.0; 3],
        &[500.0, 100.0, 100.0],
        None,
    )
    .unwrap();
    let err = rel_err(&r, tau_ext, 1e-9);
    assert!(err < 1e-6, "relative error {err:e}: {r:?} vs {tau_ext:?}");
}

/// The sign convention (`docs/conventions.md`): a push that makes q exceed q_d gives a positive tau_ext and a positive residual.
#[test]
fn error_residual_sign() {
    let arm = PlanarArm::default_robot();
    let q_d = [0.0, 0.6];
    let mut ctl = holding_controller(&arm, ResidualKind::Error, &[1e9], Reaction::None, &q_d);
    // +y of link 1 at q1 = 0.6: pushes the link counter-clockwise.
    let f = [-(0.6f64).sin() * 5.0, (0.6f64).cos() * 5.0];
    let log = run_with_force(&mut ctl, &q_d, 3000, Some((1, 0.3, f, 0.0, f64::INFINITY)));
    let k = 2999;
    assert!(row(&log.q, 2, k)[1] > q_d[1] + 0.01);
    assert!(row(&log.tau_ext, 2, k)[1] > 1.0);
    assert!(row(&log.r_error, 2, k)[1] > 1.0);
    assert!(row(&log.r_momentum, 2, k)[1] > 1.0);
}
