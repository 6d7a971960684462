//! Contact force and point from exact contact torques (`docs/contact-estimation.md`).

use crate::common::*;
use phri_core::{
    AdaptiveLaw, ContactEstimator, EstimateStatus, EstimatorConfig, EstimatorMethod, PlanarArm,
};
use proptest::prelude::*;

fn estimator(arm: &PlanarArm, method: EstimatorMethod, min_force: f64) -> ContactEstimator {
    ContactEstimator::try_new(
        arm,
        EstimatorConfig::try_new(method, 10.0, 1e-3, min_force, None).unwrap(),
    )
    .unwrap()
}

/// Unit vectors of link k (x_k, y_k) at q.
fn link_axes(q: &[f64], k: usize) -> ([f64; 2], [f64; 2]) {
    let th: f64 = q[..=k].iter().sum();
    ([th.cos(), th.sin()], [-th.sin(), th.cos()])
}

/// The smallest singular-value ratio proxy: joints 0..k far from collinear.
fn well_conditioned(arm: &PlanarArm, q: &[f64], k: usize) -> bool {
    let pts = arm.joint_positions(q).unwrap();
    // Largest distance of a joint 1..=k from the line through o_0 and o_1.. use area of triangles.
    let mut best: f64 = 0.0;
    for i in 1..=k {
        for j in i + 1..=k {
            let (a, b, c) = (pts[0], pts[i], pts[j]);
            let area = ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs();
            best = best.max(area);
        }
    }
    let scale: f64 = arm.lengths()[..=k].iter().sum();
    best > 0.05 * scale * scale
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// k ≥ 2: any force and the point are recovered (direct, and adaptive in one step's moment).
    #[test]
    fn recovers_any_force_for_k_at_least_2(
        (arm, q, _qd) in arm_and_state(7, false).prop_filter("n ≥ 3", |(a, _, _)| a.n() >= 3),
        link_pick in 0usize..100, frac in 0.05f64..0.95, fx in -20.0f64..20.0, fy in -20.0f64..20.0,
    ) {
        let k = 2 + link_pick % (arm.n() - 2);
        prop_assume!(well_conditioned(&arm, &q, k));
        let (_, y) = link_axes(&q, k);
        prop_assume!((fx * y[0] + fy * y[1]).abs() > 1.0);
        let d = frac * arm.lengths()[k];
        let tau = arm.contact_torque(&q, k as i64, d, [fx, fy]).unwrap();
        let e = estimator(&arm, EstimatorMethod::Direct, 0.1).update(&q, &tau, Some(k as i64)).unwrap();
        prop_assert!(e.is_valid(), "{:?}", e.status);
        prop_assert!((e.force[0] - fx).abs() < 1e-8 * 20.0 && (e.force[1] - fy).abs() < 1e-8 * 20.0, "{:?} vs {:?}", e.force, [fx, fy]);
        prop_assert!((e.distance - d).abs() < 1e-8, "{} vs {d}", e.distance);
        // Adaptive at the true point: zero moment there.
        let mut ad = estimator(&arm, EstimatorMethod::Adaptive, 0.1);
        let mut cfg = *ad.config();
        cfg.initial_distance = Some(d);
        ad = ContactEstimator::try_new(&arm, cfg).unwrap();
        let e = ad.update(&q, &tau, Some(k as i64)).unwrap();
        prop_assert!(e.moment.abs() < 1e-8 * 20.0, "moment at the true point {}", e.moment);
    }

    /// k = 1 with a normal force: F_n and the point to 1e-8.
    #[test]
    fn recovers_normal_force_for_k_1(
        (arm, q, _qd) in arm_and_state(6, false).prop_filter("n ≥ 2", |(a, _, _)| a.n() >= 2),
        frac in 0.05f64..0.95, f_n in prop_oneof![-30.0f64..-1.0, 1.0f64..30.0],
    ) {
        prop_assume!(q[1].cos().abs() > 0.05);
        let (_, y) = link_axes(&q, 1);
        let d = frac * arm.lengths()[1];
        let tau = arm.contact_torque(&q, 1, d, [f_n * y[0], f_n * y[1]]).unwrap();
        let e = estimator(&arm, EstimatorMethod::Direct, 0.1).update(&q, &tau, Some(1)).unwrap();
        prop_assert!(e.is_valid(), "{:?}", e.status);
        prop_assert!((e.normal_force - f_n).abs() < 1e-8 * 30.0, "{} vs {f_n}", e.normal_force);
        prop_assert!((e.distance - d).abs() < 1e-8, "{} vs {d}", e.distance);
    }

    /// Any residual, any state: outputs are finite, invalid cases are flagged.
    #[test]
    fn outputs_are_always_finite(
        (arm, q, _qd) in arm_and_state(6, false),
        r_seed in prop::collection::vec(-50.0f64..50.0, 6), link_pick in 0usize..100,
        method in prop_oneof![Just(EstimatorMethod::Direct), Just(EstimatorMethod::Adaptive)],
    ) {
        let n = arm.n();
        let k = link_pick % n;
        let mut est = estimator(&arm, method, 0.5);
        for _ in 0..3 {
            let e = est.update(&q, &r_seed[..n], Some(k as i64)).unwrap();
            for v in [e.force[0], e.force[1], e.normal_force, e.distance, e.point[0], e.point[1], e.moment] {
                prop_assert!(v.is_finite());
            }
            prop_assert!(e.distance >= 0.0 && e.distance <= arm.lengths()[k]);
            if k == 0 {
                prop_assert_eq!(e.status, EstimateStatus::TorqueOnly);
                prop_assert!(!e.is_valid());
            }
        }
    }
}

/// The k = 1 singularity (force line through joint 0, cos q1 = 0) is flagged with finite output.
#[test]
fn flags_the_k1_singularity() {
    let arm = PlanarArm::default_robot();
    let q = [0.3, std::f64::consts::FRAC_PI_2];
    let tau = [1.0, 2.0];
    let e = estimator(&arm, EstimatorMethod::Direct, 0.1)
        .update(&q, &tau, Some(1))
        .unwrap();
    assert_eq!(e.status, EstimateStatus::Singular);
    assert!(e.force.iter().all(|v| v.is_finite()) && e.distance.is_finite());
    // k ≥ 2 with a straight chain: collinear joints.
    let arm3 = PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[1.0, 1.0, 1.0], 0.0).unwrap();
    let e = estimator(&arm3, EstimatorMethod::Direct, 0.1)
        .update(&[0.2, 0.0, 0.0], &[1.0, 0.5, 0.2], Some(2))
        .unwrap();
    assert_eq!(e.status, EstimateStatus::Singular);
    assert!(!e.is_valid());
}

/// Adaptive from the wrong end of the link: |d̂ − d| < 1 mm within 1 s at gain 10.
#[test]
fn adaptive_converges_from_the_wrong_end() {
    let arm = PlanarArm::default_robot();
    let q = [0.0, 0.6];
    let (_, y) = link_axes(&q, 1);
    let d = 0.35;
    let tau = arm
        .contact_torque(&q, 1, d, [12.0 * y[0], 12.0 * y[1]])
        .unwrap();
    let cfg =
        EstimatorConfig::try_new(EstimatorMethod::Adaptive, 10.0, 1e-3, 0.5, Some(0.0)).unwrap();
    let mut est = ContactEstimator::try_new(&arm, cfg).unwrap();
    let mut e = est.update(&q, &tau, Some(1)).unwrap();
    assert!((e.distance - d).abs() > 0.3, "starts at the wrong end");
    for _ in 0..999 {
        e = est.update(&q, &tau, Some(1)).unwrap();
    }
    assert!(
        (e.distance - d).abs() < 1e-3,
        "after 1 s: {} vs {d}",
        e.distance
    );
    // The moment at the estimated point goes to zero; the direct method's reference moment does not.
    assert!(e.moment.abs() < 1e-3 * 12.0 * d);
    let direct = estimator(&arm, EstimatorMethod::Direct, 0.5)
        .update(&q, &tau, Some(1))
        .unwrap();
    assert!(
        (direct.moment - 12.0 * d).abs() < 1e-9,
        "moment at joint 1 is F_n·d"
    );
    // Below min_force the point is held.
    let small = arm
        .contact_torque(&q, 1, 0.1, [0.1 * y[0], 0.1 * y[1]])
        .unwrap();
    let held = est.update(&q, &small, Some(1)).unwrap();
    assert_eq!(held.status, EstimateStatus::BelowMinForce);
    assert_eq!(held.distance, e.distance);
}

#[test]
fn rejects_bad_input() {
    let arm = PlanarArm::default_robot();
    let mut est = estimator(&arm, EstimatorMethod::Adaptive, 0.5);
    assert!(est.update(&[0.0, 0.6], &[1.0, 1.0], Some(2)).is_err());
    assert!(est.update(&[0.0, 0.6], &[1.0, 1.0], Some(-1)).is_err());
    assert!(est.update(&[0.0, f64::NAN], &[1.0, 1.0], Some(1)).is_err());
    assert!(est.update(&[0.0, 0.6], &[1.0], Some(1)).is_err());
    assert!(EstimatorConfig::try_new(EstimatorMethod::Adaptive, 0.0, 1e-3, 0.5, None).is_err());
    assert!(EstimatorConfig::try_new(EstimatorMethod::Adaptive, 10.0, -1e-3, 0.5, None).is_err());
    assert!(EstimatorConfig::try_new(EstimatorMethod::Adaptive, 10.0, 1e-3, -0.5, None).is_err());
    assert!(EstimatorConfig::try_new(EstimatorMethod::Adaptive, 3000.0, 1e-3, 0.5, None).is_err());
}

/// Zero-mean Gaussian noise, deterministic (an LCG and Box–Muller).
struct Noise(u64);
impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gaussian(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The mean adaptive point (m) over the last 10 s of 20 s of a 15 N normal push at 0.30 m on
/// link 2, the residual carrying white noise along `sigma` (N·m per joint, one draw per tick
/// for both joints: the K_I = 200 observer's noise in the simulated world is correlated 0.997
/// between the joints, it is M δq̇ of one velocity error).
fn mean_point_under_noise(law: AdaptiveLaw, sigma: [f64; 2]) -> f64 {
    let arm = PlanarArm::default_robot();
    let q = [0.0, 0.6];
    let (_, y) = link_axes(&q, 1);
    let tau = arm
        .contact_torque(&q, 1, 0.30, [15.0 * y[0], 15.0 * y[1]])
        .unwrap();
    let cfg = EstimatorConfig::try_new(EstimatorMethod::Adaptive, 10.0, 1e-3, 0.5, None)
        .unwrap()
        .with_law(law);
    let mut est = ContactEstimator::try_new(&arm, cfg).unwrap();
    let mut noise = Noise(7);
    let (mut sum, mut count) = (0.0, 0);
    for k in 0..20_000 {
        let n = noise.gaussian();
        let r = [tau[0] + sigma[0] * n, tau[1] + sigma[1] * n];
        let e = est.update(&q, &r, Some(1)).unwrap();
        if k >= 10_000 {
            sum += e.distance;
            count += 1;
        }
    }
    sum / count as f64
}

/// With noise on the residual the paper's ratio law μ/F_n is biased (E[1/F] ≠ 1/E[F]); the
/// normalised law μ/F̄_n, with μ linear in the residual, is not. Noise of 3.0 and 0.6 N·m (the
/// K_I = 200 observer's hold std in the clean setup) on a 15 N push.
#[test]
fn normalised_law_is_unbiased_under_residual_noise() {
    let ratio = mean_point_under_noise(AdaptiveLaw::Ratio, [3.0, 0.6]);
    let normalised = mean_point_under_noise(AdaptiveLaw::Normalised, [3.0, 0.6]);
    assert!(ratio - 0.30 > 0.03, "the ratio law is biased: {ratio}");
    assert!(
        (normalised - 0.30).abs() < 0.002,
        "the normalised law is not: {normalised}"
    );
    // Without noise both laws converge to the true point.
    for law in [AdaptiveLaw::Ratio, AdaptiveLaw::Normalised] {
        let d = mean_point_under_noise(law, [0.0, 0.0]);
        assert!((d - 0.30).abs() < 1e-9, "{law:?}: {d}");
    }
}

/// Both laws share the stability condition gain·dt < 2, checked at construction.
#[test]
fn normalised_law_shares_the_stability_check() {
    for law in [AdaptiveLaw::Ratio, AdaptiveLaw::Normalised] {
        assert!(
            EstimatorConfig::try_new(EstimatorMethod::Adaptive, 2500.0, 1e-3, 0.5, None)
                .map(|c| c.with_law(law))
                .is_err()
        );
        assert_eq!(AdaptiveLaw::parse(law.name()).unwrap(), law);
    }
    assert!(AdaptiveLaw::parse("gradient").is_err());
}
