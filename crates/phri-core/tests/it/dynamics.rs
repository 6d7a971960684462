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

/// An arm with motors on every joint: rotor inertias up to 1e-3 kg·m², gear ratios of either
/// sign, 1 to 100 in magnitude.
fn geared_arm_and_state(
    max_n: usize,
    gravity: bool,
) -> impl Strategy<Value = (PlanarArm, Vec<f64>, Vec<f64>)> {
    arm_and_state(max_n, gravity).prop_flat_map(|(arm, q, qd)| {
        let n = arm.n();
        (
            Just((arm, q, qd)),
            prop::collection::vec(0.0f64..1e-3, n),
            prop::collection::vec((1.0f64..100.0, prop::bool::ANY), n),
        )
            .prop_map(|((arm, q, qd), ri, gr)| {
                let gr: Vec<f64> = gr
                    .iter()
                    .map(|&(g, neg)| if neg { -g } else { g })
                    .collect();
                (arm.with_drives(Some(&ri), Some(&gr)).unwrap(), q, qd)
            })
    })
}

/// The rotors' kinetic energy written in joint coordinates, `Σ_j ½ I_r,j (θ̇_{j−1} + N_j q̇_j)²`
/// with `θ̇_{−1} = 0`: the independent formula the model's rotor terms are checked against.
fn rotor_kinetic_energy(arm: &PlanarArm, qd: &[f64]) -> f64 {
    let (ri, gr) = (arm.rotor_inertia().unwrap(), arm.gear_ratio().unwrap());
    let mut carrier = 0.0; // absolute angular velocity of link j − 1
    let mut t = 0.0;
    for j in 0..arm.n() {
        let w = carrier + gr[j] * qd[j];
        t += 0.5 * ri[j] * w * w;
        carrier += qd[j];
    }
    t
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// With drives, M = Σ m Jvᵀ Jv + I jwᵀ jw + the Hessian of the rotors' kinetic energy in q̇
    /// (a quadratic form, so its Hessian is exact by polarization:
    /// `M_ab = T(e_a + e_b) − T(e_a) − T(e_b)`), on the general path and on the closed form.
    #[test]
    fn geared_mass_matrix_equals_rigid_plus_rotor_energy((arm, q, _qd) in geared_arm_and_state(8, false)) {
        let n = arm.n();
        let mut reference = DMatrix::<f64>::zeros(n, n);
        for k in 0..n {
            let j = DMatrix::from_row_slice(3, n, &arm.point_jacobian(&q, k as i64, arm.com()[k]).unwrap());
            let jv = j.rows(0, 2);
            let jw = j.rows(2, 1);
            reference += arm.masses()[k] * jv.transpose() * jv + arm.inertias()[k] * jw.transpose() * jw;
        }
        let e = |a: usize, b: Option<usize>| {
            let mut v = vec![0.0; n];
            v[a] += 1.0;
            if let Some(b) = b { v[b] += 1.0; }
            v
        };
        for a in 0..n {
            for b in 0..n {
                let hab = if a == b {
                    2.0 * rotor_kinetic_energy(&arm, &e(a, None))
                } else {
                    rotor_kinetic_energy(&arm, &e(a, Some(b)))
                        - rotor_kinetic_energy(&arm, &e(a, None))
                        - rotor_kinetic_energy(&arm, &e(b, None))
                };
                reference[(a, b)] += hab;
            }
        }
        let got = mat(arm.mass_matrix(&q).unwrap(), n);
        let err = (&got - &reference).amax() / reference.amax();
        prop_assert!(err < 1e-10, "relative error {err:e}");
        let mut ws = Workspace::new(&arm);
        arm.update_kinematics(&q, &mut ws);
        let mut general = vec![0.0; n * n];
        arm.mass_matrix_general_into(&ws, &mut general);
        let err = (mat(general, n) - &reference).amax() / reference.amax();
        prop_assert!(err < 1e-10, "general path: relative error {err:e}");
        // The kinetic energy (through the O(n) product M q̇) agrees too.
        let qd: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.7).collect();
        let ke = arm.kinetic_energy(&q, &qd).unwrap();
        let x = nalgebra::DVector::from_column_slice(&qd);
        let ke_ref = 0.5 * (x.transpose() * &reference * &x)[0];
        prop_assert!((ke - ke_ref).abs() <= 1e-10 * ke_ref.abs().max(1e-12), "{ke} vs {ke_ref}");
    }

    /// The constant rotor terms keep M SPD and add no Coriolis term: Ṁ = C + Cᵀ still holds
    /// with the rigid chain's C, and the matrix-free products agree with the explicit matrices.
    #[test]
    fn geared_dynamics_are_consistent((arm, q, qd) in geared_arm_and_state(8, true), seed in prop::collection::vec(-5.0f64..5.0, 8)) {
        let n = arm.n();
        let m = mat(arm.mass_matrix(&q).unwrap(), n);
        prop_assert!((&m - m.transpose()).amax() == 0.0, "not exactly symmetric");
        prop_assert!(SymmetricEigen::new(m.clone()).eigenvalues.min() > 0.0);
        let c = mat(arm.coriolis_matrix(&q, &qd).unwrap(), n);
        let rigid = arm.without_drives();
        prop_assert_eq!(c.clone(), mat(rigid.coriolis_matrix(&q, &qd).unwrap(), n));
        let h = 1e-6;
        let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + h * b).collect();
        let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a - h * b).collect();
        let mdot = (mat(arm.mass_matrix(&qp).unwrap(), n) - mat(arm.mass_matrix(&qm).unwrap(), n)) / (2.0 * h);
        prop_assert!((&mdot - (&c + c.transpose())).amax() < 1e-6);
        let qdd = nalgebra::DVector::from_column_slice(&seed[..n]);
        let g = nalgebra::DVector::from_vec(arm.gravity_torque(&q).unwrap());
        let expected = &m * &qdd + &c * nalgebra::DVector::from_column_slice(&qd) + g;
        let tau = arm.inverse_dynamics(&q, &qd, qdd.as_slice()).unwrap();
        prop_assert!(rel_err(&tau, expected.as_slice(), 1.0) < 1e-12);
        let back = arm.forward_dynamics(&q, &qd, &tau).unwrap();
        prop_assert!(rel_err(&back, qdd.as_slice(), 1.0) < 1e-8, "{back:?} vs {qdd:?}");
    }

    /// For two links the closed form with the rotors equals the general path.
    #[test]
    fn geared_closed_form_2_equals_general((arm, q, _qd) in geared_arm_and_state(2, true).prop_filter("n = 2", |(a, _, _)| a.n() == 2)) {
        let mut ws = Workspace::new(&arm);
        arm.update_kinematics(&q, &mut ws);
        let mut m = vec![0.0; 4];
        arm.mass_matrix_general_into(&ws, &mut m);
        prop_assert!(rel_err(&m, &closed_form2::mass_matrix(&arm, &q), 1e-300) < 1e-12);
    }

    /// An arm given no drives is the arm without them, bit for bit.
    #[test]
    fn no_drives_changes_nothing((arm, q, qd) in arm_and_state(8, true)) {
        let same = arm.clone().with_drives(None, None).unwrap();
        prop_assert_eq!(&same, &arm);
        prop_assert_eq!(same.mass_matrix(&q).unwrap(), arm.mass_matrix(&q).unwrap());
        let tau: Vec<f64> = (0..arm.n()).map(|i| 0.5 - 0.2 * i as f64).collect();
        prop_assert_eq!(
            same.forward_dynamics(&q, &qd, &tau).unwrap(),
            arm.forward_dynamics(&q, &qd, &tau).unwrap()
        );
    }
}

/// The two-link rotor terms written out: `I_r,0 N_0² + I_r,1` on M00, `I_r,1 N_1` off the
/// diagonal, `I_r,1 N_1²` on M11, added to the rigid chain's M.
#[test]
fn geared_two_link_numbers() {
    let rigid = PlanarArm::default_robot();
    let (ir, n) = (7.5e-5, 6.0);
    for sign in [1.0, -1.0] {
        let arm = rigid
            .clone()
            .with_drives(Some(&[ir, ir]), Some(&[sign * n, sign * n]))
            .unwrap();
        let q = [0.3, 0.6];
        let (m, m0) = (arm.mass_matrix(&q).unwrap(), rigid.mass_matrix(&q).unwrap());
        let expected = [ir * (n * n + 1.0), sign * ir * n, sign * ir * n, ir * n * n];
        for k in 0..4 {
            assert!(
                (m[k] - m0[k] - expected[k]).abs() < 1e-15,
                "{k}: {m:?} − {m0:?}"
            );
        }
    }
    let e = rigid
        .clone()
        .with_drives(Some(&[1e-4, -1.0]), None)
        .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("rotor_inertia[1]: must be in [0.0, inf]"),
        "{e}"
    );
    let e = rigid
        .clone()
        .with_drives(None, Some(&[6.0, 0.0]))
        .unwrap_err();
    assert!(
        e.to_string().starts_with("gear_ratio: gear_ratio[1] is 0"),
        "{e}"
    );
    let e = rigid.with_drives(None, Some(&[6.0])).unwrap_err();
    assert_eq!(e.to_string(), "gear_ratio: expected 2 values, got 1");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// `max_eig_mass_kc` bounds λ_max(M(q) K_C) at every q with drives of either sign, and is
    /// exact (attained at q = 0) when every gear ratio is positive.
    #[test]
    fn geared_mass_kc_bound_holds((arm, q, _qd) in geared_arm_and_state(6, false), kc in prop::collection::vec(1.0f64..100.0, 6)) {
        let n = arm.n();
        let kc = &kc[..n];
        let scaled = |m: Vec<f64>| {
            let mut a = mat(m, n);
            for i in 0..n {
                for j in 0..n {
                    a[(i, j)] *= (kc[i] * kc[j]).sqrt();
                }
            }
            SymmetricEigen::new(a).eigenvalues.max()
        };
        let bound = phri_core::max_eig_mass_kc(&arm, kc);
        let at_q = scaled(arm.mass_matrix(&q).unwrap());
        prop_assert!(at_q <= bound * (1.0 + 1e-12), "{at_q} > {bound}");
        if arm.gear_ratio().unwrap().iter().all(|&g| g > 0.0) {
            let at_zero = scaled(arm.mass_matrix(&vec![0.0; n]).unwrap());
            prop_assert!((at_zero - bound).abs() <= 1e-12 * bound);
        }
    }
}
