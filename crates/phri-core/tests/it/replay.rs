//! `replay_contact`: the controller's detection and estimate, replayed over its own log.

use crate::common::*;
use phri_core::{CollisionDetector, ContactEstimator, Reaction, ResidualKind, replay_contact};

/// The momentum residual of a closed-loop run with a press on the last link, replayed through
/// a detector and an estimator of the controller's settings: the same detections, links and
/// estimates, bit for bit.
#[test]
fn replay_reproduces_the_controllers_detection_and_estimate() {
    let arm = phri_core::PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 1.5], 0.0).unwrap();
    let q0 = [0.2, 0.9, -0.7];
    let mut ctl = holding_controller(&arm, ResidualKind::Momentum, &[0.8], Reaction::None, &q0);
    let cfg = ctl.config().clone();
    let log = run_with_force(&mut ctl, &q0, 1500, Some((2, 0.2, [6.0, -8.0], 0.3, 0.9)));
    assert!(log.active.iter().filter(|&&a| a).count() > 300);
    let mut det = CollisionDetector::try_new(cfg.detector.clone(), cfg.dt).unwrap();
    let mut est = ContactEstimator::try_new(&arm, cfg.estimator).unwrap();
    let rep = replay_contact(
        &arm,
        &mut det,
        &mut est,
        &log.q,
        &log.r_momentum,
        Some(&log.qd),
    )
    .unwrap();
    assert_eq!(rep.active, log.active);
    assert_eq!(rep.contact, log.contact);
    assert_eq!(rep.link, log.link);
    assert_eq!(rep.force, log.est_force);
    assert_eq!(rep.distance, log.est_distance);
    assert_eq!(rep.moment, log.est_moment);
    assert_eq!(rep.valid, log.est_valid);
    assert_eq!(det.detections(), 1);
}

#[test]
fn replay_refuses_mismatched_input() {
    let arm = phri_core::PlanarArm::default_robot();
    let cfg = phri_core::ControllerConfig::paper(&arm, ResidualKind::Momentum, &[1.0]).unwrap();
    let mut det = CollisionDetector::try_new(cfg.detector.clone(), cfg.dt).unwrap();
    let est = ContactEstimator::try_new(&arm, cfg.estimator).unwrap();
    let q = vec![0.0; 10];
    let err = |r: &[f64]| {
        replay_contact(&arm, &mut det.clone(), &mut est.clone(), &q, r, None)
            .unwrap_err()
            .to_string()
    };
    assert!(err(&[0.0; 8]).starts_with("r: expected 10"));
    let mut bad = vec![0.0; 10];
    bad[3] = f64::NAN;
    assert!(err(&bad).starts_with("r[3]: must be finite"));
    let three =
        phri_core::PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 1.5], 0.0).unwrap();
    let mut est3 = ContactEstimator::try_new(&three, cfg.estimator).unwrap();
    let e = replay_contact(&arm, &mut det, &mut est3, &q, &q, None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "estimator: is for an arm of 3 links, the log has 2 joints"
    );
}
