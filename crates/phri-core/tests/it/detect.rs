//! Detection and isolation (`docs/detection.md`).

use crate::common::*;
use phri_core::{CollisionDetector, DetectorConfig, PlanarArm, Reaction, ResidualKind};

/// A contact on each link of a 5-link arm is isolated to that link, and detected only after it starts.
#[test]
fn isolates_the_right_link_on_a_5_link_arm() {
    let arm = PlanarArm::uniform_rods(
        &[0.4, 0.35, 0.3, 0.25, 0.2],
        &[6.0, 4.0, 3.0, 2.0, 1.0],
        9.81,
    )
    .unwrap();
    let q0 = [0.2, 0.5, -0.4, 0.6, -0.3];
    for link in 0..5 {
        for residual in [ResidualKind::Momentum, ResidualKind::Error] {
            let mut ctl = holding_controller(&arm, residual, &[0.05], Reaction::None, &q0);
            let d = 0.6 * arm.lengths()[link];
            let log = run_with_force(
                &mut ctl,
                &q0,
                2500,
                Some((link, d, [3.0, 8.0], 0.2, f64::INFINITY)),
            );
            let onset = log.active.iter().position(|&a| a).expect("detected");
            assert!(
                log.time[onset] >= 0.2,
                "link {link} {residual:?}: false alarm at {}",
                log.time[onset]
            );
            assert!(
                log.time[onset] < 0.3,
                "link {link} {residual:?}: late detection at {}",
                log.time[onset]
            );
            assert_eq!(
                *log.link.last().unwrap(),
                link as i64,
                "link {link} {residual:?}"
            );
        }
    }
}

/// By default the release is half the threshold and must hold for `RELEASE_DELAY`: a dip of
/// the residual below release shorter than that keeps the collision (one detection).
#[test]
fn a_dip_below_release_shorter_than_the_delay_keeps_the_collision() {
    let dt = 1e-3;
    let cfg = DetectorConfig::try_new(2, &[1.0], None, None).unwrap();
    assert_eq!(cfg.release, vec![0.5, 0.5]);
    let ticks = (phri_core::defaults::RELEASE_DELAY / dt).round() as usize;
    let mut det = CollisionDetector::try_new(cfg, dt).unwrap();
    assert!(det.update(&[1.2, 0.0]).unwrap());
    for _ in 0..ticks - 1 {
        assert!(
            det.update(&[0.3, 0.0]).unwrap(),
            "below release for less than the delay"
        );
    }
    assert!(
        det.update(&[0.8, 0.0]).unwrap(),
        "above release again: the count restarts"
    );
    for _ in 0..ticks - 1 {
        assert!(det.update(&[0.3, 0.0]).unwrap());
    }
    assert!(
        !det.update(&[0.3, 0.0]).unwrap(),
        "released after the delay below release"
    );
    assert_eq!(det.detections(), 1);
    assert!(
        DetectorConfig::try_new(2, &[1.0], None, None)
            .unwrap()
            .with_release_delay(f64::NAN)
            .is_err()
    );
}

#[test]
fn hysteresis_and_detection_time() {
    // Confirmed at once: the link is re-evaluated from the first tick after the onset.
    let cfg = DetectorConfig::try_new(2, &[1.0], Some(&[0.5]), None)
        .unwrap()
        .with_release_delay(0.0)
        .and_then(|c| c.with_confirm_delay(0.0))
        .unwrap();
    let mut det = CollisionDetector::try_new(cfg, 1e-3).unwrap();
    assert!(!det.update(&[0.9, 0.0]).unwrap());
    assert!(det.update(&[1.1, 0.0]).unwrap());
    assert_eq!(det.link(), Some(0));
    assert_eq!(det.confirmed_link(), Some(0));
    assert_eq!(det.detection_time(), Some(1e-3));
    assert!(det.update(&[0.7, 1.2]).unwrap(), "still above release");
    assert_eq!(
        det.link(),
        Some(1),
        "the highest joint carrying the contact"
    );
    assert!(det.update(&[1.2, 0.3]).unwrap());
    assert_eq!(
        det.link(),
        Some(0),
        "re-isolated: joint 1 within its noise level"
    );
    assert!(det.update(&[0.5, 0.5]).unwrap());
    assert_eq!(
        det.link(),
        Some(0),
        "kept while no joint is above its noise level"
    );
    assert!(
        !det.update(&[0.4, 0.4]).unwrap(),
        "below release on every joint"
    );
    assert!(det.update(&[0.0, 0.0]).is_ok());
    assert!(det.update(&[0.0]).is_err());
    assert!(det.update(&[f64::NAN, 0.0]).is_err());
    assert!(
        DetectorConfig::try_new(2, &[1.0], Some(&[1.5]), None).is_err(),
        "release above threshold"
    );
    assert!(DetectorConfig::try_new(2, &[0.0], None, None).is_err());
    assert!(DetectorConfig::try_new(2, &[1.0, 2.0, 3.0], None, None).is_err());
    let norm = DetectorConfig::try_new(2, &[10.0], None, Some((1.0, Some(0.5)))).unwrap();
    let mut det = CollisionDetector::try_new(norm, 1e-3).unwrap();
    assert!(det.update(&[0.8, 0.8]).unwrap(), "‖r‖ = 1.13 > 1");
    assert_eq!(det.link(), Some(1));
}

/// The contact level flags without a collision; velocity scaling raises every level by
/// gain·|qd|, so the same residual is a collision at rest and nothing at speed.
#[test]
fn contact_level_and_velocity_scaling() {
    let cfg = DetectorConfig::try_new(2, &[1.0, 0.5], None, None)
        .and_then(|c| c.with_contact_level(&[0.4, 0.2]))
        .and_then(|c| c.with_velocity_gain(&[0.5, 0.25]))
        .unwrap();
    let mut det = CollisionDetector::try_new(cfg, 1e-3).unwrap();
    assert!(!det.update_with_velocity(&[0.6, 0.0], &[0.0, 0.0]).unwrap());
    assert!(det.is_contact());
    assert!(det.update_with_velocity(&[1.2, 0.0], &[0.0, 0.0]).unwrap());
    assert_eq!(det.link(), Some(0));
    det.reset();
    // At 2 rad/s on joint 0 the levels are 2.0 (collision) and 1.4 (contact).
    assert!(!det.update_with_velocity(&[1.2, 0.0], &[2.0, 0.0]).unwrap());
    assert!(!det.is_contact());
    assert!(det.update_with_velocity(&[2.1, 0.0], &[2.0, 0.0]).unwrap());
    assert!(
        DetectorConfig::try_new(2, &[1.0], None, None)
            .unwrap()
            .with_contact_level(&[1.5])
            .is_err()
    );
    assert!(
        DetectorConfig::try_new(2, &[1.0], None, None)
            .unwrap()
            .with_velocity_gain(&[-1.0])
            .is_err()
    );
}

/// Isolation by consistency: at the detection tick the link is the highest joint above its
/// noise level (half its threshold by default), not the highest above threshold: a contact on
/// link 1 near the elbow crosses joint 0's threshold first. The link is held and confirmed 5
/// ticks later, then re-evaluated.
#[test]
fn isolation_by_consistency_and_confirmation() {
    let cfg = DetectorConfig::try_new(2, &[1.0, 0.4], None, None).unwrap();
    assert_eq!(
        cfg.isolation_fraction,
        phri_core::defaults::ISOLATION_FRACTION
    );
    let mut det = CollisionDetector::try_new(cfg.clone(), 1e-3).unwrap();
    // Joint 0 over its threshold, joint 1 at 0.25 > 0.2 (its noise level) but below 0.4.
    assert!(det.update(&[1.1, 0.25]).unwrap());
    assert_eq!(det.onset_link(), Some(1));
    assert_eq!(det.link(), Some(1));
    assert_eq!(det.confirmed_link(), None);
    for _ in 0..4 {
        det.update(&[1.3, 0.1]).unwrap();
        assert_eq!(det.confirmed_link(), None);
        assert_eq!(det.link(), Some(1), "the onset link until the confirmation");
    }
    det.update(&[1.3, 0.1]).unwrap();
    assert_eq!(det.confirmed_link(), Some(1));
    det.update(&[1.3, 0.1]).unwrap();
    assert_eq!(det.link(), Some(0), "re-evaluated after the confirmation");
    assert_eq!(det.confirmed_link(), Some(1), "the confirmed link is kept");
    // Joint 1 within its noise level at the onset: link 0, whatever joint 1 does next.
    let mut det = CollisionDetector::try_new(cfg.clone(), 1e-3).unwrap();
    assert!(det.update(&[1.1, 0.15]).unwrap());
    assert_eq!(det.onset_link(), Some(0));
    for _ in 0..5 {
        det.update(&[1.2, 0.3]).unwrap();
    }
    assert_eq!(det.confirmed_link(), Some(0));
    // Out-of-range settings are refused, naming the option.
    for f in [0.0, 1.5, f64::NAN] {
        let e = cfg.clone().with_isolation_fraction(f).unwrap_err();
        assert!(e.to_string().contains("isolation_fraction"), "{e}");
    }
    let e = cfg.clone().with_confirm_delay(-1.0).unwrap_err();
    assert!(e.to_string().contains("confirm_delay"), "{e}");
}
