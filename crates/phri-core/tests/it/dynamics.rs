//! Properties of the rigid-body model (`docs/dynamics.md`), each against an independent formula.

use crate::common::*;
use nalgebra::{DMatrix, SymmetricEigen};
use phri_core::{PlanarArm, Workspace, closed_form2};
use proptest::prelude::*;

fn mat(v: Vec<f64>, n: usize) -> DMatrix<f64> {
    DMatrix::from_row_slice(n, n, &v)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// M is symmetric positive definite.
    #[test]
    fn mass_matrix_is_spd((arm, q, _qd) in arm_and_state(8, false)) {
        let n = arm.n();
        let m = mat(arm.mass_matrix(&q).unwrap(), n);
        prop_assert!((&m - m.transpose()).amax() == 0.0, "not exactly symmetric");
        let eig = SymmetricEigen::new(m.clone());
        prop_assert!(eig.eigenvalues.min() > 0.0, "eigenvalues {:?}", eig.eigenvalues);
    }

    /// Ṁ − 2C is skew-symmetric, with Ṁ = dM/dt along qd by central differences.
    #[test]
    fn mdot_minus_2c_is_skew((arm, q, qd) in arm_and_state(8, false)) {
        let n = arm.n();
        let h = 1e-6;
        let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
        let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
        let mdot = (mat(arm.mass_matrix(&qp).unwrap(), n) - mat(arm.mass_matrix(&qm).unwrap(), n)) / (2.0 * h);
        let c = mat(arm.coriolis_matrix(&q, &qd).unwrap(), n);
        let s = &mdot - 2.0 * &c;
        let skew_err = (&s + s.transpose()).amax();
        prop_assert!(skew_err < 1e-6, "|S + Sᵀ| = {skew_err:e}");
        // And Ṁ = C + Cᵀ (the Christoffel form, not just any factorization).
        let sym_err = (&mdot - (&c + c.transpose())).amax();
        prop_assert!(sym_err < 1e-6, "|Ṁ − C − Cᵀ| = {sym_err:e}");
    }

    /// The general M equals Σ m Jvᵀ Jv + I jwᵀ jw built from point_jacobian at each centre of mass.
    #[test]
    fn mass_matrix_equals_jacobian_sum((arm, q, _qd) in arm_and_state(8, false)) {
        let n = arm.n();
        let mut ws = Workspace::new(&arm);
        arm.update_kinematics(&q, &mut ws);
        let mut general = vec![0.0; n * n];
        arm.mass_matrix_general_into(&ws, &mut general);
        let mut reference = DMatrix::<f64>::zeros(n, n);
        for k in 0..n {
            let j = DMatrix::from_row_slice(3, n, &arm.point_jacobian(&q, k as i64, arm.com()[k]).unwrap());
            let jv = j.rows(0, 2);
            let jw = j.rows(2, 1);
            reference += arm.masses()[k] * jv.transpose() * jv + arm.inertias()[k] * jw.transpose() * jw;
        }
        let err = (mat(general, n) - &reference).amax() / reference.amax();
        prop_assert!(err < 1e-10, "relative error {err:e}");
    }

    /// g = ∂U/∂q by central differences of the potential energy.
    #[test]
    fn gravity_is_gradient_of_potential((arm, q, _qd) in arm_and_state(8, true)) {
        let n = arm.n();
        let g = arm.gravity_torque(&q).unwrap();
        let h = 1e-6;
        let mut fd = vec![0.0; n];
        for i in 0..n {
            let mut qp = q.clone();
            let mut qm = q.clone();
            qp[i] += h;
            qm[i] -= h;
            fd[i] = (arm.potential_energy(&qp).unwrap() - arm.potential_energy(&qm).unwrap()) / (2.0 * h);
        }
        let err = g.iter().zip(&fd).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        prop_assert!(err < 1e-6, "max |g − ∇U| = {err:e}");
    }

    /// forward_dynamics(q, qd, inverse_dynamics(q, qd, qdd)) == qdd.
    #[test]
    fn forward_inverts_inverse((arm, q, qd) in arm_and_state(8, true), seed in prop::collection::vec(-5.0f64..5.0, 8)) {
        let qdd: Vec<f64> = seed[..arm.n()].to_vec();
        let tau = arm.inverse_dynamics(&q, &qd, &qdd).unwrap();
        let back = arm.forward_dynamics(&q, &qd, &tau).unwrap();
        let err = rel_err(&back, &qdd, 1.0);
        prop_assert!(err < 1e-9, "relative error {err:e}");
    }

    /// inverse_dynamics = M qdd + C qd + g with the explicit matrices (matrix-free path check).
    #[test]
    fn inverse_dynamics_matches_explicit_matrices((arm, q, qd) in arm_and_state(8, true), seed in prop::collection::vec(-5.0f64..5.0, 8)) {
        let n = arm.n();
        let qdd = nalgebra::DVector::from_column_slice(&seed[..n]);
        let m = mat(arm.mass_matrix(&q).unwrap(), n);
        let c = mat(arm.coriolis_matrix(&q, &qd).unwrap(), n);
        let g = nalgebra::DVector::from_vec(arm.gravity_torque(&q).unwrap());
        let expected = &m * &qdd + &c * nalgebra::DVector::from_column_slice(&qd) + g;
        let got = arm.inverse_dynamics(&q, &qd, qdd.as_slice()).unwrap();
        let err = rel_err(&got, expected.as_slice(), 1.0);
        prop_assert!(err < 1e-12, "relative error {err:e}");
    }

    /// The n = 2 closed form equals the general path.
    #[test]
    fn closed_form_2_equals_general((arm, q, qd) in arm_and_state(2, true).prop_filter("n = 2", |(a, _, _)| a.n() == 2)) {
        let mut ws = Workspace::new(&arm);
        arm.update_kinematics(&q, &mut ws);
        let mut m = vec![0.0; 4];
        arm.mass_matrix_general_into(&ws, &mut m);
        prop_assert!(rel_err(&m, &closed_form2::mass_matrix(&arm, &q), 1e-300) < 1e-12);
        let mut c = vec![0.0; 4];
        arm.coriolis_matrix_general_into(&mut ws, &qd, &mut c);
        let cf = closed_form2::coriolis_matrix(&arm, &q, &qd);
        // Relative to the size of the terms (m1 l0 c1 |qd|), not of the entries: near
        // sin q1 = 0 the entries vanish while the absolute-angle path sums terms of that size.
        let c_scale = arm.masses()[1] * arm.lengths()[0] * arm.com()[1]
            * (qd[0].abs() + qd[1].abs()).max(1e-300);
        prop_assert!(rel_err(&c, &cf, c_scale) < 1e-12, "{c:?} vs {cf:?}");
        let mut g = vec![0.0; 2];
        arm.gravity_into(&ws, &mut g);
        let gf = closed_form2::gravity_torque(&arm, &q);
        prop_assert!(rel_err(&g, &gf, 1e-12) < 1e-12, "{g:?} vs {gf:?}");
    }
}

/// The closed form of `docs/dynamics.md` written out for the default robot at one state, as a sanity anchor for the signs.
#[test]
fn default_robot_numbers() {
    let arm = PlanarArm::default_robot();
    let q = [0.3, 0.6];
    let m = arm.mass_matrix(&q).unwrap();
    let (l0, m0, m1, c0, c1, i0, i1) = (
        0.5,
        8.0,
        3.0,
        0.25,
        0.2,
        8.0 * 0.25 / 12.0,
        3.0 * 0.16 / 12.0,
    );
    let cq1 = 0.6f64.cos();
    let m00 = i0 + i1 + m0 * c0 * c0 + m1 * (l0 * l0 + c1 * c1 + 2.0 * l0 * c1 * cq1);
    assert!((m[0] - m00).abs() < 1e-14);
    assert!((m[3] - (i1 + m1 * c1 * c1)).abs() < 1e-14);
}

/// The rotated kinematics RK4 stages use agree with direct `sin_cos` to rounding, for small
/// increments (series) and large ones (fallback).
#[test]
fn rotated_kinematics_match_direct() {
    let arm = PlanarArm::uniform_rods(&[0.5, 0.4, 0.3, 0.2], &[4.0, 3.0, 2.0, 1.0], 0.0).unwrap();
    let q = [0.3, -1.2, 2.5, 0.7];
    let abs_angle = |q: &[f64], a: usize| q[..=a].iter().sum::<f64>();
    let (c0, s0): (Vec<f64>, Vec<f64>) = (0..4)
        .map(|a| (abs_angle(&q, a).cos(), abs_angle(&q, a).sin()))
        .unzip();
    for dq in [
        [1e-3, -2e-3, 5e-4, 3e-3],
        [4e-3, 4e-3, -2e-3, 1e-4],
        [0.2, -0.5, 0.05, 1.0],
    ] {
        let qs: Vec<f64> = q.iter().zip(&dq).map(|(a, b)| a + b).collect();
        let mut rotated = Workspace::new(&arm);
        arm.update_kinematics_from(&q, &c0, &s0, &dq, &mut rotated);
        for a in 0..4 {
            let th = abs_angle(&qs, a);
            // (cos, sin) of link a's absolute angle: a unit step along the link.
            let o = arm.point_from_kinematics(&rotated, a, 0.0);
            let p = arm.point_from_kinematics(&rotated, a, 1.0);
            let (c, s) = (p[0] - o[0], p[1] - o[1]);
            assert!(
                (c - th.cos()).abs() < 4e-16 && (s - th.sin()).abs() < 4e-16,
                "{dq:?} link {a}: ({c}, {s}) vs ({}, {})",
                th.cos(),
                th.sin()
            );
        }
    }
}
