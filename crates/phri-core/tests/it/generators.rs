//! The disturbance observer and the super-twisting observer (`docs/residuals.md`) against
//! independent formulas and the momentum observer in their common limit.

use crate::common::*;
use phri_core::{
    GeneratorSpec, JointFriction, ObserverOptions, PlanarArm, Reaction, ResidualKind, Sampling,
    SuperTwistingGains, TorqueSignal, replay_generator, replay_observer_with,
};

const DT: f64 = 1e-3;

/// A held arm of three links with a constant force switched on at 0.2 s on the last link.
fn pushed_log(steps: usize) -> (PlanarArm, phri_core::ClosedLoopLog) {
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 1.5], 9.81).unwrap();
    let q0 = [0.3, 0.7, -0.5];
    let mut ctl = holding_controller(&arm, ResidualKind::Momentum, &[1e9], Reaction::None, &q0);
    let log = run_with_force(
        &mut ctl,
        &q0,
        steps,
        Some((2, 0.2, [4.0, -9.0], 0.2, f64::INFINITY)),
    );
    (arm, log)
}

/// The disturbance observer is tau_ext through Q(s) = ω²/(s + ω)², computed independently as
/// two cascaded first-order lags discretised exactly (zero-order hold on tau_ext of the
/// previous period): within 0.4·ω·dt of max |tau_ext| at every step (the semi-implicit step
/// lags a step response by 0.32·ω·dt of its size: 0.6 % at ω dt = 0.02, 3.2 % at 0.1, linear
/// in ω dt), and equal to tau_ext at the end.
#[test]
fn dob_is_a_second_order_filter_of_tau_ext() {
    let steps = 1500;
    let (arm, log) = pushed_log(steps);
    let n = 3;
    let omega = 100.0;
    let spec = GeneratorSpec::Dob {
        bandwidth: vec![omega],
    };
    let r = replay_generator(
        &arm,
        &spec,
        &log.q,
        &log.qd,
        &log.tau,
        DT,
        &ObserverOptions::default(),
    )
    .unwrap();
    let a = (-omega * DT).exp();
    let max_ext = log.tau_ext.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(max_ext > 1.0);
    let (mut y1, mut y2) = ([0.0; 3], [0.0; 3]);
    let mut worst: f64 = 0.0;
    for k in 1..steps {
        for i in 0..n {
            let x = row(&log.tau_ext, n, k - 1)[i];
            // Exact ZOH of the cascade: y1 first order; y2 driven by the exact y1 over the period.
            let y1_prev = y1[i];
            y1[i] = a * y1_prev + (1.0 - a) * x;
            let w = omega * DT;
            y2[i] = a * y2[i] + (1.0 - a) * x + (y1_prev - x) * w * a;
            worst = worst.max((row(&r, n, k)[i] - y2[i]).abs());
        }
    }
    let tol = 0.4 * omega * DT * max_ext;
    assert!(worst < tol, "worst {worst:e} vs {tol:e}");
    let last = steps - 1;
    let conv = rel_err(row(&r, n, last), row(&log.tau_ext, n, last), 1e-9);
    assert!(conv < 1e-4, "r vs tau_ext at the end: {conv:e}");
}

/// With T₁ = T₂ = K₂ = 0 the super-twisting observer is the momentum observer with K_I = K₁,
/// sample for sample, for either torque convention and with friction.
#[test]
fn super_twisting_without_sliding_terms_is_the_momentum_observer() {
    let (arm, log) = pushed_log(600);
    let friction = JointFriction::try_new(3, &[0.3], &[0.5], &[0.02]).unwrap();
    for torque in [TorqueSignal::Held, TorqueSignal::Sampled] {
        let options = ObserverOptions {
            torque,
            friction: Some(friction.clone()),
        };
        let gains =
            SuperTwistingGains::try_new(3, &[150.0, 200.0, 250.0], &[0.0], &[0.0], &[0.0], DT)
                .unwrap();
        let st = replay_generator(
            &arm,
            &GeneratorSpec::SuperTwisting(gains),
            &log.q,
            &log.qd,
            &log.tau,
            DT,
            &options,
        )
        .unwrap();
        let mo = replay_observer_with(
            &arm,
            &log.q,
            &log.qd,
            &log.tau,
            &[150.0, 200.0, 250.0],
            Sampling::Period(DT),
            &options,
        )
        .unwrap();
        let scale = max_abs(&mo);
        assert!(scale > 1.0);
        let diff = st
            .iter()
            .zip(&mo)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(diff < 1e-9 * scale, "{torque:?}: {diff:e}");
    }
}

/// With its sliding terms the observer recovers a constant contact torque (σ = tau_ext on
/// e = 0): 1.3 s after the onset within 1 % of it (σ chatters by T₂·dt = 0.02 N·m per tick
/// around a torque of ~10 N·m).
#[test]
fn super_twisting_recovers_a_constant_torque() {
    let steps = 1500;
    let (arm, log) = pushed_log(steps);
    let gains = SuperTwistingGains::try_new(3, &[200.0], &[1e4], &[5.0], &[20.0], DT).unwrap();
    let r = replay_generator(
        &arm,
        &GeneratorSpec::SuperTwisting(gains),
        &log.q,
        &log.qd,
        &log.tau,
        DT,
        &ObserverOptions::default(),
    )
    .unwrap();
    let last = steps - 1;
    let err = rel_err(row(&r, 3, last), row(&log.tau_ext, 3, last), 1e-9);
    assert!(err < 1e-2, "r vs tau_ext at the end: {err:e}");
}

/// Bad settings are refused, naming the argument.
#[test]
fn generators_refuse_bad_gains() {
    let (arm, log) = pushed_log(10);
    let dob = GeneratorSpec::Dob {
        bandwidth: vec![1500.0],
    };
    let e = replay_generator(
        &arm,
        &dob,
        &log.q,
        &log.qd,
        &log.tau,
        DT,
        &ObserverOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("bandwidth"), "{e}");
    let e = SuperTwistingGains::try_new(3, &[2500.0], &[0.0], &[0.0], &[0.0], DT).unwrap_err();
    assert!(e.to_string().contains("k1"), "{e}");
    let e = SuperTwistingGains::try_new(3, &[200.0], &[-1.0], &[0.0], &[0.0], DT).unwrap_err();
    assert!(e.to_string().contains("k2"), "{e}");
}
