//! The exact-model plant: energy conservation and the external force's joint torque.

use phri_core::{PlanarArm, Plant, PointForce};

fn energy(arm: &PlanarArm, q: &[f64], qd: &[f64]) -> f64 {
    arm.kinetic_energy(q, qd).unwrap() + arm.potential_energy(q).unwrap()
}

fn drift_over(arm: &PlanarArm, q0: &[f64], qd0: &[f64], seconds: f64) -> f64 {
    let mut plant = Plant::try_new(arm, 1e-3).unwrap();
    plant.set_state(q0, qd0).unwrap();
    let e0 = energy(arm, q0, qd0);
    let tau = vec![0.0; arm.n()];
    let mut worst: f64 = 0.0;
    for _ in 0..(seconds / 1e-3).round() as usize {
        plant.step(&tau, None).unwrap();
        worst = worst.max((energy(arm, plant.q(), plant.qd()) - e0).abs());
    }
    // Relative to the energy that moves around: kinetic at the start (horizontal) or the
    // swing of the potential (vertical), whichever is larger.
    worst / e0.abs().max(1e-300)
}

#[test]
fn energy_is_conserved_horizontal() {
    let arm = PlanarArm::default_robot();
    let drift = drift_over(&arm, &[0.1, 0.6], &[1.5, -2.0], 10.0);
    assert!(drift < 1e-8, "relative energy drift {drift:e}");
    let arm3 = PlanarArm::uniform_rods(&[0.4, 0.3, 0.2], &[4.0, 2.0, 1.0], 0.0).unwrap();
    let drift = drift_over(&arm3, &[0.0, 0.5, -0.4], &[1.0, -1.0, 2.0], 10.0);
    assert!(drift < 1e-8, "relative energy drift (3 links) {drift:e}");
}

#[test]
fn energy_is_conserved_vertical() {
    // Released from horizontal under gravity: energy measured from the lowest point so that the
    // reference scale is the swing, not an arbitrary offset.
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4], &[8.0, 3.0], 9.81).unwrap();
    let mut plant = Plant::try_new(&arm, 1e-3).unwrap();
    let (q0, qd0) = ([0.0, 0.3], [0.0, 0.0]);
    plant.set_state(&q0, &qd0).unwrap();
    let e0 = energy(&arm, &q0, &qd0);
    let swing = e0
        - arm
            .potential_energy(&[-std::f64::consts::FRAC_PI_2, 0.0])
            .unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..10_000 {
        plant.step(&[0.0, 0.0], None).unwrap();
        worst = worst.max((energy(&arm, plant.q(), plant.qd()) - e0).abs());
    }
    let drift = worst / swing;
    assert!(drift < 1e-8, "relative energy drift {drift:e}");
}

/// A force at a point held by the opposite joint torque `−J[:2]ᵀ F` leaves the arm at rest:
/// the plant applies exactly `J[:2]ᵀ F`, with that sign.
#[test]
fn point_force_is_balanced_by_jacobian_transpose_torque() {
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 1.0], 0.0).unwrap();
    let q = [0.2, 0.6, -0.4];
    let force = [3.0, -7.0];
    for link in 0..3 {
        let d = 0.7 * arm.lengths()[link];
        let jt_f = arm.contact_torque(&q, link as i64, d, force).unwrap();
        let counter: Vec<f64> = jt_f.iter().map(|t| -t).collect();
        let mut plant = Plant::try_new(&arm, 1e-3).unwrap();
        plant.set_state(&q, &[0.0; 3]).unwrap();
        let pf = PointForce::try_new(&arm, link as i64, d, force).unwrap();
        for _ in 0..200 {
            plant.step(&counter, Some(&pf)).unwrap();
        }
        let moved = plant
            .q()
            .iter()
            .zip(&q)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(moved < 1e-12, "link {link}: moved {moved:e} rad");
        let ext_err = plant
            .external_torque()
            .iter()
            .zip(&jt_f)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(ext_err < 1e-12);
        // Torques above the loaded link are zero.
        assert!(jt_f[link + 1..].iter().all(|t| *t == 0.0));
    }
}

/// A constant force moves the arm as the same plant driven by `J(q_k)[:2]ᵀ F` directly
/// (re-evaluated each period), up to the O(dt²) difference of holding that torque per period.
#[test]
fn point_force_matches_torque_driven_plant() {
    let arm = PlanarArm::default_robot();
    let (link, d, force) = (1usize, 0.3, [0.0, 5.0]);
    let pf = PointForce::try_new(&arm, link as i64, d, force).unwrap();
    let mut a = Plant::try_new(&arm, 1e-3).unwrap();
    let mut b = Plant::try_new(&arm, 1e-3).unwrap();
    a.set_state(&[0.0, 0.6], &[0.0, 0.0]).unwrap();
    b.set_state(&[0.0, 0.6], &[0.0, 0.0]).unwrap();
    for _ in 0..300 {
        a.step(&[0.0, 0.0], Some(&pf)).unwrap();
        let tau = arm.contact_torque(b.q(), link as i64, d, force).unwrap();
        b.step(&tau, None).unwrap();
    }
    let diff = a
        .q()
        .iter()
        .zip(b.q())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    let moved = a.q()[1] - 0.6;
    assert!(
        moved.abs() > 0.05,
        "the force should move the arm, moved {moved}"
    );
    assert!(
        diff < 1e-3 * moved.abs(),
        "diff {diff:e} vs motion {moved:e}"
    );
}

#[test]
fn run_equals_repeated_steps() {
    let arm = PlanarArm::default_robot();
    let steps = 50;
    let tau: Vec<f64> = (0..steps * 2).map(|i| (i as f64 * 0.37).sin()).collect();
    let forces: Vec<f64> = (0..steps * 2).map(|i| (i as f64 * 0.11).cos()).collect();
    let mut a = Plant::try_new(&arm, 1e-3).unwrap();
    let (q_log, _qd_log) = a.run(&tau, Some((&forces, 1, 0.2))).unwrap();
    let mut b = Plant::try_new(&arm, 1e-3).unwrap();
    for k in 0..steps {
        let pf = PointForce::try_new(&arm, 1, 0.2, [forces[2 * k], forces[2 * k + 1]]).unwrap();
        b.step(&tau[2 * k..2 * k + 2], Some(&pf)).unwrap();
    }
    assert_eq!(&q_log[steps * 2..], b.q());
}

#[test]
fn bad_input_leaves_state_alone() {
    let arm = PlanarArm::default_robot();
    let mut plant = Plant::try_new(&arm, 1e-3).unwrap();
    plant.set_state(&[0.1, 0.2], &[0.0, 0.0]).unwrap();
    assert!(plant.step(&[f64::NAN, 0.0], None).is_err());
    assert!(plant.step(&[0.0], None).is_err());
    assert!(plant.set_state(&[0.1], &[0.0, 0.0]).is_err());
    assert_eq!(plant.q(), &[0.1, 0.2]);
    assert!(Plant::try_new(&arm, 0.0).is_err());
    assert!(Plant::try_new(&arm, -1e-3).is_err());
    assert!(PointForce::try_new(&arm, 2, 0.1, [0.0, 1.0]).is_err());
    assert!(PointForce::try_new(&arm, 1, 0.5, [0.0, 1.0]).is_err());
}
