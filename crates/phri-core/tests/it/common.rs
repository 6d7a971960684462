//! Shared strategies and helpers for the property tests.

use phri_core::PlanarArm;
use proptest::prelude::*;

/// Arms of 1..=max_n links with positive parameters and the centre of mass on the link.
pub fn arm_strategy(max_n: usize, gravity: bool) -> impl Strategy<Value = PlanarArm> {
    (1..=max_n)
        .prop_flat_map(move |n| {
            (
                prop::collection::vec(0.1f64..1.0, n),
                prop::collection::vec(0.1f64..10.0, n),
                prop::collection::vec(0.0f64..=1.0, n),
                prop::collection::vec(0.001f64..1.0, n),
                if gravity {
                    (0.0f64..10.0).boxed()
                } else {
                    Just(0.0).boxed()
                },
            )
        })
        .prop_map(|(l, m, cf, i, g)| {
            let com: Vec<f64> = l.iter().zip(&cf).map(|(l, f)| l * f).collect();
            PlanarArm::try_new(&l, &m, &com, &i, g).unwrap()
        })
}

/// An arm together with a state (q, qd) of matching length.
pub fn arm_and_state(
    max_n: usize,
    gravity: bool,
) -> impl Strategy<Value = (PlanarArm, Vec<f64>, Vec<f64>)> {
    arm_strategy(max_n, gravity).prop_flat_map(|arm| {
        let n = arm.n();
        (
            Just(arm),
            prop::collection::vec(-3.2f64..3.2, n),
            prop::collection::vec(-3.0f64..3.0, n),
        )
    })
}

pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, b| a.max(b.abs()))
}

/// Max |a - b| relative to max(|a|, |b|, floor).
pub fn rel_err(a: &[f64], b: &[f64], floor: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = max_abs(a).max(max_abs(b)).max(floor);
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

use phri_core::{
    ContactInput, Controller, ControllerConfig, DetectorConfig, Plant, PointForce, Reaction,
    ResidualKind, run_closed_loop,
};

/// A paper-gains controller for `arm` holding `q_d`, with the given residual and thresholds
/// (one or per joint; release at half of each).
pub fn holding_controller(
    arm: &PlanarArm,
    residual: ResidualKind,
    threshold: &[f64],
    reaction: Reaction,
    q_d: &[f64],
) -> Controller {
    let mut cfg = ControllerConfig::paper(arm, residual, threshold).unwrap();
    let release: Vec<f64> = threshold.iter().map(|t| t / 2.0).collect();
    cfg.detector = DetectorConfig::try_new(arm.n(), threshold, Some(&release), None).unwrap();
    cfg.torque_limit = None;
    cfg.reaction = reaction;
    let mut ctl = Controller::try_new(arm, cfg).unwrap();
    ctl.set_reference(q_d, None, None).unwrap();
    ctl
}

/// Runs the controller against the exact plant from rest at `q0` with a force window.
pub fn run_with_force(
    ctl: &mut Controller,
    q0: &[f64],
    steps: usize,
    force: Option<(usize, f64, [f64; 2], f64, f64)>,
) -> phri_core::ClosedLoopLog {
    let arm = ctl.arm().clone();
    let mut plant = Plant::try_new(&arm, ctl.config().dt).unwrap();
    plant.set_state(q0, &vec![0.0; arm.n()]).unwrap();
    let contact = match force {
        None => ContactInput::None,
        Some((link, d, f, t_on, t_off)) => ContactInput::Window {
            force: PointForce::try_new(&arm, link as i64, d, f).unwrap(),
            t_on,
            t_off,
        },
    };
    run_closed_loop(ctl, &mut plant, steps, contact, true, true).unwrap()
}

/// Row k of a row-major log of width n.
pub fn row(v: &[f64], n: usize, k: usize) -> &[f64] {
    &v[k * n..(k + 1) * n]
}
