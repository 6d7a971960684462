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
