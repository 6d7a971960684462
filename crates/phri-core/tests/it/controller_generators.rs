//! The disturbance observer and the super-twisting observer as the controller's residual: the
//! residual in use is the replay of what the controller saw and commanded, sample for sample,
//! and a press is detected and released.

use crate::common::*;
use phri_core::{
    GeneratorSpec, JointFriction, ObserverOptions, PlanarArm, Plant, PointForce, Reaction,
    ResidualKind, SuperTwistingGains, TorqueSignal, replay_generator,
};

const DT: f64 = 1e-3;

/// Steps `ctl` on the exact plant from rest at `q0` (a force on link 2 from 0.2 to 0.5 s):
/// q, q̇, the torque commanded, the residual in use and whether a collision is in progress,
/// per tick.
fn run(ctl: &mut phri_core::Controller, q0: &[f64], steps: usize) -> [Vec<f64>; 5] {
    let arm = ctl.arm().clone();
    let n = arm.n();
    let mut plant = Plant::try_new(&arm, DT).unwrap();
    plant.set_state(q0, &vec![0.0; n]).unwrap();
    let force = PointForce::try_new(&arm, 2, 0.2, [0.0, -10.0]).unwrap();
    let mut out: [Vec<f64>; 5] = Default::default();
    for k in 0..steps {
        let (q, qd) = (plant.q().to_vec(), plant.qd().to_vec());
        let tau = ctl.step(&q, &qd).unwrap().to_vec();
        out[0].extend_from_slice(&q);
        out[1].extend_from_slice(&qd);
        out[2].extend_from_slice(&tau);
        out[3].extend_from_slice(ctl.residual());
        out[4].push(f64::from(u8::from(ctl.is_active())));
        let on = (0.2..0.5).contains(&(k as f64 * DT));
        plant.step(&tau, on.then_some(&force)).unwrap();
    }
    out
}

#[test]
fn the_controllers_generator_is_its_replay_and_detects_a_press() {
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 1.5], 9.81).unwrap();
    let q0 = [0.3, 0.7, -0.5];
    let friction = JointFriction::try_new(3, &[0.5, 0.3, 0.1], &[0.4, 0.2, 0.1], &[0.02]).unwrap();
    let sta = SuperTwistingGains::try_new(3, &[300.0], &[22_500.0], &[4.0], &[30.0], DT).unwrap();
    for (kind, spec) in [
        (
            ResidualKind::Dob,
            GeneratorSpec::Dob {
                bandwidth: vec![400.0, 250.0, 600.0],
            },
        ),
        (
            ResidualKind::SuperTwisting,
            GeneratorSpec::SuperTwisting(sta.clone()),
        ),
    ] {
        // With the friction model (which the plant does not have: the equality does not
        // depend on it) and without (the detection).
        for model_friction in [Some(friction.clone()), None] {
            let mut ctl = holding_controller(&arm, kind, &[1.0], Reaction::None, &q0);
            let mut cfg = ctl.config().clone();
            cfg.friction = model_friction.clone();
            match &spec {
                GeneratorSpec::Dob { bandwidth } => cfg.dob_bandwidth = bandwidth.clone(),
                GeneratorSpec::SuperTwisting(g) => cfg.super_twisting = g.clone(),
            }
            ctl = phri_core::Controller::try_new(&arm, cfg).unwrap();
            ctl.set_reference(&q0, None, None).unwrap();
            let [q, qd, tau, r, active] = run(&mut ctl, &q0, 800);
            let options = ObserverOptions {
                torque: TorqueSignal::Held,
                friction: model_friction.clone(),
            };
            let replay = replay_generator(&arm, &spec, &q, &qd, &tau, DT, &options).unwrap();
            let worst = replay
                .iter()
                .zip(&r)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(worst <= 1e-12, "{kind:?}: {worst}");
            if model_friction.is_some() {
                continue;
            }
            // Detected within 5 ms of the press and released within the release delay + 50 ms
            // after it.
            let first = active.iter().position(|&a| a > 0.0).unwrap();
            assert!((200..=205).contains(&first), "{kind:?}: {first}");
            let last = active.iter().rposition(|&a| a > 0.0).unwrap();
            assert!((500..=600).contains(&last), "{kind:?}: {last}");
        }
    }
}
