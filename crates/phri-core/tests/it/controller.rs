//! The whole cycle and the reaction strategy on the exact plant (`docs/reaction.md`).

use crate::common::*;
use nalgebra::{DMatrix, DVector};
use phri_core::{Controller, ControllerConfig, Error, PlanarArm, Reaction, ResidualKind};

const Q_D: [f64; 2] = [0.0, 0.6];

/// The force pushing +y of link 1 at the paper's experiment pose (`docs/simulation.md`) (normal to the link), N.
fn normal_push(f: f64) -> [f64; 2] {
    [-(0.6f64).sin() * f, (0.6f64).cos() * f]
}

/// `(M K_P)⁻¹ (I + M K_C) tau_ext` at the final state.
fn predicted_deflection(
    arm: &PlanarArm,
    q: &[f64],
    tau_ext: &[f64],
    kp: &[f64],
    kc: &[f64],
) -> DVector<f64> {
    let n = arm.n();
    let m = DMatrix::from_row_slice(n, n, &arm.mass_matrix(q).unwrap());
    let mkp = &m * DMatrix::from_diagonal(&DVector::from_column_slice(kp));
    let ikc =
        DMatrix::identity(n, n) + &m * DMatrix::from_diagonal(&DVector::from_column_slice(kc));
    mkp.try_inverse().unwrap() * ikc * DVector::from_column_slice(tau_ext)
}

struct ReactionRun {
    deflection_err: f64,
    cos_yield: f64,
    return_time: Option<f64>,
}

/// Push 10 N for 4 s (from t = 0.2 s), then release, and measure the static deflection against
/// the assigned compliance, the yield direction, and the time back within 1 mrad of q_d.
fn reaction_run(residual: ResidualKind, kc: Option<f64>, hold_s: f64, tail_s: f64) -> ReactionRun {
    let arm = PlanarArm::default_robot();
    let reaction = match kc {
        Some(kc) => Reaction::Strategy { kc: vec![kc; 2] },
        None => Reaction::None,
    };
    // Thresholds of the order a calibration gives (`docs/calibration.md`: 1.37 / 0.31 N·m), release at
    // half: the error-residual reaction releases when its solved estimate decays below them.
    let mut ctl = holding_controller(&arm, residual, &[1.4, 0.32], reaction, &Q_D);
    let (t_on, t_off) = (0.2, 0.2 + hold_s);
    let steps = ((t_off + tail_s) / 1e-3) as usize;
    let force = normal_push(10.0);
    let log = run_with_force(&mut ctl, &Q_D, steps, Some((1, 0.3, force, t_on, t_off)));
    let k = (t_off / 1e-3) as usize - 2;
    let q = row(&log.q, 2, k);
    let tau_ext = row(&log.tau_ext, 2, k);
    let kcv = vec![kc.unwrap_or(0.0); 2];
    let pred = predicted_deflection(&arm, q, tau_ext, &[500.0, 100.0], &kcv);
    let defl = [q[0] - Q_D[0], q[1] - Q_D[1]];
    let deflection_err = (0..2)
        .map(|i| ((defl[i] - pred[i]) / pred[i]).abs())
        .fold(0.0, f64::max);
    // Yield direction: Cartesian displacement of the contact point vs the force.
    let p0 = arm.joint_positions(&Q_D).unwrap();
    let p1 = arm.joint_positions(q).unwrap();
    let pt = |p: &Vec<[f64; 2]>, qq: &[f64]| {
        let th = qq[0] + qq[1];
        [p[1][0] + 0.3 * th.cos(), p[1][1] + 0.3 * th.sin()]
    };
    let (a, b) = (pt(&p0, &Q_D), pt(&p1, q));
    let dp = [b[0] - a[0], b[1] - a[1]];
    let cos_yield = (dp[0] * force[0] + dp[1] * force[1]) / (dp[0].hypot(dp[1]) * 10.0);
    let k_off = (t_off / 1e-3) as usize;
    if std::env::var("PHRI_DEBUG").is_ok() {
        for j in (k_off..steps).step_by(250) {
            eprintln!(
                "t={:.3} q={:?} active={} r={:?}",
                log.time[j],
                row(&log.q, 2, j),
                log.active[j],
                row(&log.r_error, 2, j)
            );
        }
    }
    let return_time = (k_off..steps)
        .find(|&j| {
            (j..steps).all(|i| {
                row(&log.q, 2, i)
                    .iter()
                    .zip(&Q_D)
                    .all(|(x, y)| (x - y).abs() < 1e-3)
            })
        })
        .map(|j| log.time[j] - t_off);
    ReactionRun {
        deflection_err,
        cos_yield,
        return_time,
    }
}

#[test]
fn no_reaction_deflection_is_the_computed_torque_compliance() {
    let r = reaction_run(ResidualKind::Error, None, 4.0, 0.5);
    assert!(
        r.deflection_err < 0.01,
        "deflection error {:.4}",
        r.deflection_err
    );
    assert!(
        r.cos_yield > 0.9,
        "yields along the push: cos = {}",
        r.cos_yield
    );
}

#[test]
fn error_residual_reaction_has_the_assigned_compliance_and_returns() {
    // The solved loop creeps with a ~1.1 s mode: hold 7 s so the static value is reached.
    let r = reaction_run(ResidualKind::Error, Some(5.0), 7.0, 4.0);
    assert!(
        r.deflection_err < 0.01,
        "deflection error {:.4}",
        r.deflection_err
    );
    assert!(r.cos_yield > 0.99, "cos = {}", r.cos_yield);
    let t = r.return_time.expect("returns to q_d");
    assert!(t <= 3.5, "back within 1 mrad after {t} s");
}

#[test]
fn momentum_reaction_has_the_assigned_compliance_and_returns() {
    let r = reaction_run(ResidualKind::Momentum, Some(3.0), 4.0, 2.0);
    assert!(
        r.deflection_err < 0.01,
        "deflection error {:.4}",
        r.deflection_err
    );
    assert!(r.cos_yield > 0.99, "cos = {}", r.cos_yield);
    // Bound from the computed-torque loop of joint 1 (K_P = 100, K_D = 10: ζ = 0.5, decay 5/s):
    // from a ~0.3 rad deflection, 1.155 · 0.3 · e^{−5t} < 1 mrad needs t ≈ 1.17 s, so a 1 s
    // return is out of reach for this push; the return is asserted against the loop's own
    // bound.
    let t = r.return_time.expect("returns to q_d");
    assert!(t <= 1.25, "back within 1 mrad after {t} s");
}

#[test]
fn momentum_reaction_beyond_the_bound_is_refused() {
    let arm = PlanarArm::default_robot();
    let mut cfg = ControllerConfig::paper(&arm, ResidualKind::Momentum, &[1.0]).unwrap();
    // Without the reaction filter: the bound K_I dt (1 + λ_max(M K_C)) < 2.
    cfg.reaction_filter = 0.0;
    cfg.reaction = Reaction::Strategy { kc: vec![5.0; 2] };
    let err = Controller::try_new(&arm, cfg.clone()).unwrap_err();
    match &err {
        Error::UnstableReaction {
            value,
            max_stable_kc,
            recommended_kc,
        } => {
            assert!(*value >= 2.0);
            // (2/(K_I dt) − 1)/λ_max(M(0)) with λ_max = 2.2766 (`docs/reaction.md`: 80 % is 3.16).
            assert!(
                (max_stable_kc - 9.0 / 2.2766).abs() < 2e-3,
                "{max_stable_kc}"
            );
            assert!((recommended_kc - 3.163).abs() < 2e-3, "{recommended_kc}");
        }
        other => panic!("unexpected {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("kc") && msg.contains("< 2") && msg.contains("3.95"),
        "{msg}"
    );
    cfg.reaction = Reaction::Strategy { kc: vec![3.16; 2] };
    assert!(Controller::try_new(&arm, cfg.clone()).is_ok());

    // With the default filter (20 1/s) the paper's K_C = 5 is stable, the bound is
    // (2 − κ)(2 − a)/(a κ λ_max(M(0))), and the default K_C is the paper's.
    cfg.reaction_filter = phri_core::defaults::REACTION_FILTER;
    cfg.reaction = Reaction::Strategy { kc: vec![5.0; 2] };
    assert!(Controller::try_new(&arm, cfg.clone()).is_ok());
    let a = phri_core::defaults::reaction_filter_coefficient(20.0, 1e-3);
    let expected = (2.0 - 0.2) * (2.0 - a) / (a * 0.2 * 2.2766);
    let bound = phri_core::defaults::max_stable_kc(&arm, &[200.0], 1e-3, 20.0);
    assert!(
        (bound / expected - 1.0).abs() < 1e-4,
        "{bound} vs {expected}"
    );
    cfg.reaction = Reaction::Strategy {
        kc: vec![1.01 * bound; 2],
    };
    assert!(matches!(
        Controller::try_new(&arm, cfg.clone()),
        Err(Error::UnstableReaction { .. })
    ));
    cfg.reaction = Reaction::Strategy {
        kc: vec![0.99 * bound; 2],
    };
    assert!(Controller::try_new(&arm, cfg).is_ok());
    let defaults = phri_core::defaults::ControllerOptions {
        residual: Some(ResidualKind::Momentum),
        reaction: Some(phri_core::defaults::ReactionKind::Strategy),
        ..Default::default()
    }
    .resolve(&arm)
    .unwrap();
    assert_eq!(defaults.reaction, Reaction::Strategy { kc: vec![5.0; 2] });
}

/// The filtered loop's bound is exact: per eigenvalue λ of M K_C the rigid-contact loop
/// (`docs/reaction.md`) iterates [r, τ̄] with [[1 − κ, −κλ], [a(1 − κ), 1 − a − aκλ]], whose
/// spectral radius crosses 1 at λ = (2 − κ)(2 − a)/(aκ).
#[test]
fn filtered_reaction_bound_is_where_the_loop_turns_unstable() {
    for (kappa, a) in [
        (0.2, 0.0198),
        (0.2, 0.5),
        (0.05, 0.1),
        (1.5, 0.9),
        (0.2, 1.0),
    ] {
        let edge = (2.0 - kappa) * (2.0 - a) / (a * kappa);
        for (scale, stable) in [(0.98, true), (1.02, false)] {
            let lam = scale * edge;
            let m = nalgebra::Matrix2::new(
                1.0 - kappa,
                -kappa * lam,
                a * (1.0 - kappa),
                1.0 - a - a * kappa * lam,
            );
            let radius = m
                .complex_eigenvalues()
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max);
            assert_eq!(
                radius < 1.0,
                stable,
                "κ {kappa}, a {a}, λ {lam}: ρ = {radius}"
            );
        }
    }
}

/// The straight arm maximizes λ_max(M K_C) over the workspace (the bound the check relies on).
#[test]
fn straight_arm_maximizes_mass_eigenvalue() {
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 2.0], 0.0).unwrap();
    let kc = [3.0, 1.0, 2.0];
    let at_zero = phri_core::max_eig_mass_kc(&arm, &kc);
    let k = DMatrix::from_diagonal(&DVector::from_column_slice(&kc).map(f64::sqrt));
    for i in 0..20 {
        for j in 0..20 {
            let q = [0.0, -3.1 + 0.31 * i as f64, -3.1 + 0.31 * j as f64];
            let m = DMatrix::from_row_slice(3, 3, &arm.mass_matrix(&q).unwrap());
            let lam = nalgebra::SymmetricEigen::new(&k * m * &k).eigenvalues.max();
            assert!(lam <= at_zero * (1.0 + 1e-12), "{lam} > {at_zero} at {q:?}");
        }
    }
}

#[test]
fn stop_reaction_holds_position() {
    let arm = PlanarArm::default_robot();
    let mut ctl = holding_controller(&arm, ResidualKind::Momentum, &[0.5], Reaction::Stop, &Q_D);
    ctl.set_trajectory(phri_core::Trajectory::Sinusoid {
        offset: Q_D.to_vec(),
        amplitude: vec![0.3, 0.3],
        frequency: vec![0.5, 0.5],
        phase: vec![0.0, 0.0],
    })
    .unwrap();
    // A small bump while moving, then free: the reference freezes at detection.
    let log = run_with_force(
        &mut ctl,
        &Q_D,
        1500,
        Some((1, 0.3, normal_push(20.0), 0.5, 0.6)),
    );
    let onset = log.active.iter().position(|&a| a).expect("detected");
    let held = row(&log.q_ref, 2, onset + 5);
    assert_eq!(
        held,
        row(&log.q_ref, 2, onset + 50),
        "reference frozen while active"
    );
    assert!((held[0] - row(&log.q, 2, onset)[0]).abs() < 1e-12);
}

#[test]
fn controller_rejects_bad_input_without_changing_state() {
    let arm = PlanarArm::default_robot();
    let mut ctl = holding_controller(&arm, ResidualKind::Momentum, &[0.5], Reaction::None, &Q_D);
    ctl.reset(&Q_D, &[0.0, 0.0]).unwrap();
    ctl.step(&Q_D, &[0.0, 0.0]).unwrap();
    let before = (
        ctl.torque().to_vec(),
        ctl.momentum_residual().to_vec(),
        ctl.steps(),
    );
    assert!(ctl.step(&[0.0, f64::NAN], &[0.0, 0.0]).is_err());
    assert!(ctl.step(&[0.0], &[0.0, 0.0]).is_err());
    assert!(
        ctl.set_reference(&[0.0, f64::INFINITY], None, None)
            .is_err()
    );
    assert_eq!(
        before,
        (
            ctl.torque().to_vec(),
            ctl.momentum_residual().to_vec(),
            ctl.steps()
        )
    );
    let mut cfg = ControllerConfig::paper(&arm, ResidualKind::Error, &[1.0]).unwrap();
    cfg.kp = vec![500.0, -1.0];
    assert!(
        Controller::try_new(&arm, cfg.clone())
            .unwrap_err()
            .to_string()
            .starts_with("kp[1]")
    );
    cfg.kp = vec![500.0, 100.0];
    cfg.dt = 0.0;
    assert!(
        Controller::try_new(&arm, cfg)
            .unwrap_err()
            .to_string()
            .starts_with("dt")
    );
}

/// Same inputs, same outputs, to the bit.
#[test]
fn closed_loop_is_deterministic() {
    let arm = PlanarArm::default_robot();
    let run = || {
        let mut ctl = holding_controller(
            &arm,
            ResidualKind::Momentum,
            &[0.5],
            Reaction::Strategy { kc: vec![3.0; 2] },
            &Q_D,
        );
        run_with_force(
            &mut ctl,
            &Q_D,
            800,
            Some((1, 0.3, normal_push(10.0), 0.1, 0.5)),
        )
    };
    assert_eq!(run(), run());
}

/// Detections of a momentum-reaction press whose controller sees the velocity through a
/// type-II tracking loop at 50 Hz (a lag, as from an encoder's velocity estimator), on the
/// exact plant: a 10 N push normal to link 1 ramping in over 0.3 s, held 2 s, ramping out.
fn lagged_velocity_press(reaction_filter: f64, kc: f64) -> usize {
    let arm = PlanarArm::default_robot();
    let mut cfg = ControllerConfig::paper(&arm, ResidualKind::Momentum, &[1.4, 0.32]).unwrap();
    cfg.detector =
        phri_core::DetectorConfig::try_new(2, &[1.4, 0.32], Some(&[0.7, 0.16]), None).unwrap();
    cfg.torque_limit = None;
    cfg.reaction_filter = reaction_filter;
    cfg.reaction = Reaction::Strategy { kc: vec![kc; 2] };
    let mut ctl = Controller::try_new(&arm, cfg).unwrap();
    ctl.set_reference(&Q_D, None, None).unwrap();
    let dt = 1e-3;
    let mut plant = phri_core::Plant::try_new(&arm, dt).unwrap();
    plant.set_state(&Q_D, &[0.0, 0.0]).unwrap();
    ctl.reset(&Q_D, &[0.0, 0.0]).unwrap();
    // The tracking loop: e = q − θ̂; ω̂ += dt ω² e; θ̂ += dt (ω̂ + 2ζω e); the velocity is ω̂.
    let (w, z) = (2.0 * std::f64::consts::PI * 50.0, 0.707);
    let (mut theta, mut omega) = (Q_D, [0.0; 2]);
    let (mut detections, mut was_active) = (0, false);
    for k in 0..3500 {
        let t = k as f64 * dt;
        let level = (((t - 0.2) / 0.3).clamp(0.0, 1.0)).min(((2.8 - t) / 0.3).clamp(0.0, 1.0));
        let q = plant.q().to_vec();
        for i in 0..2 {
            let e = q[i] - theta[i];
            omega[i] += dt * w * w * e;
            theta[i] += dt * (omega[i] + 2.0 * z * w * e);
        }
        let tau = ctl.step(&q, &omega).unwrap().to_vec();
        if ctl.is_active() && !was_active {
            detections += 1;
        }
        was_active = ctl.is_active();
        let f = normal_push(10.0 * level);
        let push = phri_core::PointForce::try_new(&arm, 1, 0.3, f).unwrap();
        plant.step(&tau, Some(&push)).unwrap();
    }
    detections
}

/// The reaction changes the residual that triggers it: through a lagging velocity estimate the
/// observer reads a step of the reaction's own torque as an external torque of the opposite
/// sign, and the unfiltered reaction releases and re-engages through the press. With the
/// reaction filter (and the engagement decided on the low-passed residual) one press is one
/// engagement, at the paper's K_C.
#[test]
fn filtered_momentum_reaction_engages_once_per_press() {
    let unfiltered = lagged_velocity_press(0.0, 3.16);
    assert!(
        unfiltered >= 2,
        "the unfiltered reaction releases and re-engages: {unfiltered}"
    );
    let filtered = lagged_velocity_press(phri_core::defaults::REACTION_FILTER, 5.0);
    assert_eq!(filtered, 1, "one engagement per press");
}
