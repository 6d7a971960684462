//! `reaction_stability` against closed forms: the sampled PD servo and the sampled brake
//! without a contact, whose one-period maps are known exactly.

use phri_core::defaults::{ControllerOptions, ReactionKind};
use phri_core::{ContactSpring, PlanarArm, ResidualKind, reaction_stability};

fn config(arm: &PlanarArm, reaction: ReactionKind) -> phri_core::ControllerConfig {
    ControllerOptions {
        reaction: Some(reaction),
        residual: Some(ResidualKind::Momentum),
        ..Default::default()
    }
    .resolve(arm)
    .unwrap()
}

fn no_contact() -> ContactSpring {
    ContactSpring {
        link: 1,
        distance: 0.2,
        normal: [0.0, 1.0],
        stiffness: 0.0,
        damping: 0.0,
    }
}

/// The spectral radius of the zero-order-hold double integrator under u = −kp x − kd v over
/// period h: x' = x + h v + h²/2 u, v' = v + h u, a 2 × 2 map.
fn sampled_pd_radius(kp: f64, kd: f64, h: f64) -> f64 {
    let a = [
        [1.0 - 0.5 * h * h * kp, h - 0.5 * h * h * kd],
        [-h * kp, 1.0 - h * kd],
    ];
    let tr = a[0][0] + a[1][1];
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let disc = tr * tr - 4.0 * det;
    if disc >= 0.0 {
        let s = disc.sqrt();
        ((tr + s) / 2.0).abs().max(((tr - s) / 2.0).abs())
    } else {
        det.sqrt()
    }
}

#[test]
fn the_free_servo_matches_the_sampled_double_integrator() {
    // Computed torque cancels M: each joint is a double integrator under its own PD.
    let arm = PlanarArm::default_robot();
    let cfg = config(&arm, ReactionKind::Stop);
    let v = reaction_stability(&arm, &cfg, &[0.3, 0.9], &no_contact()).unwrap();
    let expected = (0..2)
        .map(|i| sampled_pd_radius(cfg.kp[i], cfg.kd[i], cfg.dt))
        .fold(0.0, f64::max);
    assert!(
        (v.spectral_radius - expected).abs() < 1e-9,
        "{v:?} vs {expected}"
    );
    assert_eq!(v.neutral_modes, 0);
    // The margin is the factor at which the scaled servo's closed-form radius reaches 1.
    let g = v.gain_margin;
    let at = |s: f64| {
        (0..2)
            .map(|i| sampled_pd_radius(s * cfg.kp[i], s * cfg.kd[i], cfg.dt))
            .fold(0.0, f64::max)
    };
    assert!(at(g * 0.999) < 1.0 && at(g * 1.001) >= 1.0, "margin {g}");
}

#[test]
fn the_free_brake_decays_at_its_rate_and_its_margin_is_the_sampling_limit() {
    let arm = PlanarArm::default_robot();
    let cfg = config(&arm, ReactionKind::Brake);
    let rate = phri_core::defaults::BRAKE_RATE;
    let v = reaction_stability(&arm, &cfg, &[0.0, 0.6], &no_contact()).unwrap();
    // v' = (1 − rate·dt) v on every joint; every position is a rest position.
    assert!(
        (v.spectral_radius - (1.0 - rate * cfg.dt)).abs() < 1e-9,
        "{v:?}"
    );
    assert_eq!(v.neutral_modes, 2);
    let limit = 2.0 / (rate * cfg.dt);
    assert!(
        (v.gain_margin - limit).abs() < 1e-4 * limit,
        "{v:?} vs {limit}"
    );
}

#[test]
fn a_contact_leaves_one_neutral_mode_to_the_brake_and_keeps_it_stable() {
    let arm = PlanarArm::default_robot();
    let cfg = config(&arm, ReactionKind::Brake);
    for k in [1e3, 1e5, 1.5e5] {
        let c = ContactSpring {
            stiffness: k,
            damping: 0.0,
            ..no_contact()
        };
        let v = reaction_stability(&arm, &cfg, &[0.0, 0.6], &c).unwrap();
        assert_eq!(v.neutral_modes, 1, "{k}: {v:?}");
        assert!(v.spectral_radius < 1.0 && v.gain_margin > 2.0, "{k}: {v:?}");
    }
}
