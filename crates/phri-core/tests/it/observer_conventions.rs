//! The observer's torque conventions (held, sampled), irregular sampling, and the friction
//! model in the observer, the error residual and the controller (`docs/residuals.md`).

use crate::common::*;
use phri_core::{
    Controller, ControllerConfig, JointFriction, MomentumObserver, ObserverOptions, PlanarArm,
    Plant, ResidualKind, Sampling, TorqueSignal, Trajectory, error_residual, error_residual_with,
    replay_observer, replay_observer_with,
};

/// ext_observer's double link: m = 1, 1 kg; l = 0.5, 0.5 m; c = 0.25 m; I = 0.3, 0.2 kg·m²;
/// gravity 9.81 m/s² along −y.
fn double_link() -> PlanarArm {
    PlanarArm::try_new(&[0.5, 0.5], &[1.0, 1.0], &[0.25, 0.25], &[0.3, 0.2], 9.81).unwrap()
}

/// q_i = sin(ω_i t), ω = (1.3, 0.8) rad/s, at the times `t`, and the torque of the exact
/// inverse dynamics sampled there, 0.5 N·m less on both joints for 1 < t < 2 s. From
/// `M q̈ + C q̇ + g = tau + tau_ext` the contact torque is then +0.5 N·m on both joints.
fn double_link_log(arm: &PlanarArm, t: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let w = [1.3, 0.8];
    let (mut q, mut qd, mut tau) = (vec![], vec![], vec![]);
    for &s in t {
        let qk: Vec<f64> = w.iter().map(|w| (w * s).sin()).collect();
        let qdk: Vec<f64> = w.iter().map(|w| w * (w * s).cos()).collect();
        let qddk: Vec<f64> = w.iter().map(|w| -w * w * (w * s).sin()).collect();
        let mut tk = arm.inverse_dynamics(&qk, &qdk, &qddk).unwrap();
        if s > 1.0 && s < 2.0 {
            tk.iter_mut().for_each(|x| *x -= 0.5);
        }
        q.extend(qk);
        qd.extend(qdk);
        tau.extend(tk);
    }
    (q, qd, tau)
}

/// The largest |r − tau_ext| (N·m) away from the two steps of tau_ext (the first 0.4 s from
/// each, 12 time constants of the 30 1/s observer, are its own response).
fn settled_error(t: &[f64], r: &[f64]) -> f64 {
    let mut worst: f64 = 0.0;
    for (k, &s) in t.iter().enumerate() {
        let contact = s > 1.0 && s < 2.0;
        let settling = (1.0..1.4).contains(&s) || (2.0..2.4).contains(&s);
        if settling {
            continue;
        }
        let truth = if contact { 0.5 } else { 0.0 };
        for i in 0..2 {
            worst = worst.max((r[2 * k + i] - truth).abs());
        }
    }
    worst
}

fn options(torque: TorqueSignal) -> ObserverOptions {
    ObserverOptions {
        torque,
        friction: None,
    }
}

/// A sampled torque by the trapezoid: within 1e-4 N·m at 100 Hz and 1 kHz and with time stamps
/// jittered by ±40 % around 2 ms; the held form is 0.04–0.05 N·m off at 100 Hz (ten times
/// less at 1 kHz: the error is half a period of the torque's slope).
#[test]
fn sampled_torque_on_the_double_link() {
    let arm = double_link();
    for (dt, held_min) in [(0.01, 0.03), (0.001, 0.003)] {
        let t: Vec<f64> = (0..(3.0 / dt) as usize).map(|k| k as f64 * dt).collect();
        let (q, qd, tau) = double_link_log(&arm, &t);
        let run = |s| {
            replay_observer_with(
                &arm,
                &q,
                &qd,
                &tau,
                &[30.0],
                Sampling::Period(dt),
                &options(s),
            )
            .unwrap()
        };
        let sampled = settled_error(&t, &run(TorqueSignal::Sampled));
        let held = settled_error(&t, &run(TorqueSignal::Held));
        assert!(sampled < 1e-4, "dt {dt}: sampled {sampled:e}");
        assert!(held > held_min, "dt {dt}: held {held:e}");
    }
    // ±40 % jitter around 2 ms (a deterministic sequence).
    let mut t = vec![0.0];
    let mut k = 0u32;
    while *t.last().unwrap() < 3.0 {
        k += 1;
        let u = (f64::from(k) * 0.618_033_988_75).fract() * 0.8 - 0.4;
        t.push(t.last().unwrap() + 2e-3 * (1.0 + u));
    }
    let (q, qd, tau) = double_link_log(&arm, &t);
    let r = replay_observer_with(
        &arm,
        &q,
        &qd,
        &tau,
        &[30.0],
        Sampling::Times(&t),
        &options(TorqueSignal::Sampled),
    )
    .unwrap();
    let e = settled_error(&t, &r);
    assert!(e < 1e-4, "jittered: {e:e}");
}

/// Time stamps at a fixed period give the fixed-period result (to rounding of the periods),
/// the default options are the plain replay bit for bit, and the online observer fed the
/// same periods one by one reproduces the replay bit for bit.
#[test]
fn time_stamps_and_online_updates_agree_with_the_replay() {
    let arm = double_link();
    let dt = 0.004;
    let t: Vec<f64> = (0..500).map(|k| k as f64 * dt).collect();
    let (q, qd, tau) = double_link_log(&arm, &t);
    let plain = replay_observer(&arm, &q, &qd, &tau, &[30.0], dt).unwrap();
    let held = options(TorqueSignal::Held);
    let same = replay_observer_with(&arm, &q, &qd, &tau, &[30.0], Sampling::Period(dt), &held);
    assert_eq!(plain, same.unwrap());
    let stamped =
        replay_observer_with(&arm, &q, &qd, &tau, &[30.0], Sampling::Times(&t), &held).unwrap();
    assert!(rel_err(&stamped, &plain, 1e-6) < 1e-9);

    let mut t_irregular = t.clone();
    for (k, s) in t_irregular.iter_mut().enumerate() {
        *s += 1e-3 * ((k * 7) % 3) as f64;
    }
    for signal in [TorqueSignal::Held, TorqueSignal::Sampled] {
        let r = replay_observer_with(
            &arm,
            &q,
            &qd,
            &tau,
            &[30.0],
            Sampling::Times(&t_irregular),
            &options(signal),
        )
        .unwrap();
        let mut obs =
            MomentumObserver::try_with_options(&arm, &[30.0], dt, options(signal)).unwrap();
        obs.reset_with_torque(&q[..2], &qd[..2], &tau[..2]).unwrap();
        for k in 1..t.len() {
            let tau_k = match signal {
                TorqueSignal::Held => row(&tau, 2, k - 1),
                TorqueSignal::Sampled => row(&tau, 2, k),
            };
            let step = t_irregular[k] - t_irregular[k - 1];
            let out = obs
                .update_dt(row(&q, 2, k), row(&qd, 2, k), tau_k, step)
                .unwrap();
            assert_eq!(out, row(&r, 2, k), "{signal:?}, sample {k}");
        }
    }
}

/// A sampled observer refuses a reset without the torque sample and bad time stamps, and
/// nothing changes on a refused call.
#[test]
fn bad_input_is_refused() {
    let arm = double_link();
    let mut obs =
        MomentumObserver::try_with_options(&arm, &[30.0], 0.01, options(TorqueSignal::Sampled))
            .unwrap();
    let err = obs.reset(&[0.0, 0.0], &[0.0, 0.0]).unwrap_err().to_string();
    assert!(err.starts_with("tau: required"), "{err}");
    assert!(!obs.is_initialized());
    assert!(obs.update_dt(&[0.0; 2], &[0.0; 2], &[0.0; 2], 0.0).is_err());
    assert!(!obs.is_initialized());
    let (q, qd, tau) = (vec![0.0; 6], vec![0.0; 6], vec![0.0; 6]);
    let held = options(TorqueSignal::Held);
    let run = |t: &[f64]| {
        replay_observer_with(&arm, &q, &qd, &tau, &[30.0], Sampling::Times(t), &held)
            .unwrap_err()
            .to_string()
    };
    assert_eq!(
        run(&[0.0, 0.1, 0.1]),
        "time: must be strictly increasing: time[2] = 0.1 after time[1] = 0.1"
    );
    assert!(run(&[0.0, 0.1]).starts_with("time: expected 3"));
    assert!(run(&[0.0, f64::NAN, 0.2]).starts_with("time[1]: must be finite"));
    let wrong = ObserverOptions {
        torque: TorqueSignal::Held,
        friction: Some(JointFriction::none(3).unwrap()),
    };
    let err = MomentumObserver::try_with_options(&arm, &[30.0], 0.01, wrong).unwrap_err();
    assert_eq!(err.to_string(), "friction: has 3 joints, the arm 2");
}

fn friction() -> JointFriction {
    JointFriction::try_new(2, &[0.5, 0.1], &[0.5, 0.2], &[0.02]).unwrap()
}

/// With a sampled torque, friction in the observer is the friction subtracted from the torque
/// samples (the trapezoid is linear); the error residual adds tau_f(qd).
#[test]
fn friction_is_subtracted_from_the_torque() {
    let arm = double_link();
    let dt = 0.002;
    let t: Vec<f64> = (0..800).map(|k| k as f64 * dt).collect();
    let (q, qd, tau) = double_link_log(&arm, &t);
    let f = friction();
    let tau_minus_f: Vec<f64> = tau
        .iter()
        .zip(f.torque_rows(&qd).unwrap())
        .map(|(a, b)| a - b)
        .collect();
    let with = ObserverOptions {
        torque: TorqueSignal::Sampled,
        friction: Some(f.clone()),
    };
    let sampling = Sampling::Period(dt);
    let a = replay_observer_with(&arm, &q, &qd, &tau, &[30.0], sampling, &with).unwrap();
    let b = replay_observer_with(
        &arm,
        &q,
        &qd,
        &tau_minus_f,
        &[30.0],
        sampling,
        &options(TorqueSignal::Sampled),
    )
    .unwrap();
    assert!(rel_err(&a, &b, 1.0) < 1e-12);
    // The friction changes the residual by about tau_f (the arm moves at up to 1.3 rad/s).
    let plain = replay_observer_with(
        &arm,
        &q,
        &qd,
        &tau,
        &[30.0],
        sampling,
        &options(TorqueSignal::Sampled),
    )
    .unwrap();
    assert!(rel_err(&a, &plain, 1.0) > 0.3);

    let (q0, qd0, q_ref) = ([0.3, 0.8], [0.7, -0.4], [0.28, 0.83]);
    let bare = error_residual(&arm, &q0, &qd0, &q_ref, &[0.0; 2], &[500.0, 100.0], None).unwrap();
    let with_f = error_residual_with(
        &arm,
        &q0,
        &qd0,
        &q_ref,
        &[0.0; 2],
        &[500.0, 100.0],
        None,
        Some(&f),
    )
    .unwrap();
    let tf = f.torque(&qd0).unwrap();
    for i in 0..2 {
        assert!((with_f[i] - bare[i] - tf[i]).abs() < 1e-12);
    }
}

/// The controller with the plant's friction: the observer subtracts it and the computed-torque
/// feed-forward compensates it, so in free motion both residuals stay near zero and the arm
/// tracks; without the model both residuals read the friction (as a contact torque).
#[test]
fn controller_with_friction_in_free_motion() {
    let arm = PlanarArm::default_robot();
    let f = friction();
    let run = |model: Option<JointFriction>| {
        let mut cfg = ControllerConfig::paper(&arm, ResidualKind::Momentum, &[1e9]).unwrap();
        cfg.torque_limit = None;
        cfg.friction = model;
        let mut ctl = Controller::try_new(&arm, cfg).unwrap();
        let q0 = [0.0, 1.2];
        ctl.set_trajectory(Trajectory::Sinusoid {
            offset: q0.to_vec(),
            amplitude: vec![0.6, 0.5],
            frequency: vec![0.5, 0.7],
            phase: vec![0.0, 0.0],
        })
        .unwrap();
        let mut plant = Plant::try_new(&arm, 1e-3).unwrap();
        plant.set_state(&q0, &[0.0, 0.0]).unwrap();
        ctl.reset(&q0, &[0.0, 0.0]).unwrap();
        let (mut worst_m, mut worst_e, mut worst_track) = (0.0f64, 0.0f64, 0.0f64);
        let mut applied = [0.0; 2];
        for k in 0..4000 {
            let (q, qd) = (plant.q().to_vec(), plant.qd().to_vec());
            let tau = ctl.step(&q, &qd).unwrap().to_vec();
            // The plant's friction, held over the period like the command.
            let tf = f.torque(&qd).unwrap();
            for i in 0..2 {
                applied[i] = tau[i] - tf[i];
            }
            plant.step(&applied, None).unwrap();
            if k >= 2000 {
                worst_m = worst_m.max(max_abs(ctl.momentum_residual()));
                worst_e = worst_e.max(max_abs(ctl.error_residual()));
                let err = ctl
                    .desired()
                    .iter()
                    .zip(&q)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                worst_track = worst_track.max(err);
            }
        }
        (worst_m, worst_e, worst_track)
    };
    let (m, e, track) = run(Some(f.clone()));
    let (m0, e0, track0) = run(None);
    // What remains is the test's plant: its friction is held over each period, while the
    // observer integrates tau_f(qd) by the trapezoid (0.05 N·m near a velocity reversal).
    assert!(m < 0.1 && e < 0.05, "with the model: {m} {e}");
    assert!(
        m0 > 5.0 * m && e0 > 10.0 * e,
        "without: {m0} {e0}; with {m} {e}"
    );
    assert!(track < 0.5 * track0, "tracking {track} vs {track0}");
}
