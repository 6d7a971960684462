//! The C entry points called from Rust: settings reach the core as given, every refusal has its
//! status and message and changes nothing, handles are type-checked and cleared on destroy.

use std::ffi::CStr;
use std::ptr::{null, null_mut};

use phri_core::defaults::{ControllerOptions, ReactionKind};
use phri_core::{
    Controller, EstimateStatus, EstimatorMethod, PlanarArm, Plant, PointForce, ResidualKind,
};

use crate::*;

fn message() -> String {
    // SAFETY: the library's message buffer is NUL-terminated.
    unsafe { CStr::from_ptr(phri_last_error_message()) }
        .to_str()
        .unwrap()
        .to_owned()
}

fn default_arm() -> *mut PhriArm {
    let mut arm = null_mut();
    assert_eq!(
        unsafe { arm::phri_arm_new_default(&mut arm) },
        PhriStatus::Ok
    );
    arm
}

fn controller(arm: *const PhriArm, o: &PhriControllerOptions) -> *mut PhriController {
    let mut c = null_mut();
    let s = unsafe { controller::phri_controller_new(arm, o, &mut c) };
    assert_eq!(s, PhriStatus::Ok, "{}", message());
    c
}

fn joints(v: &[f64]) -> PhriPerJoint {
    PhriPerJoint {
        values: v.as_ptr(),
        len: v.len(),
    }
}

/// A change to the default settings.
type Edit<'a> = Box<dyn Fn(&mut PhriControllerOptions) + 'a>;

fn scalar(v: f64) -> PhriScalar {
    PhriScalar { given: 1, value: v }
}

#[test]
fn every_setting_reaches_the_core() {
    let arm = default_arm();
    let a = unsafe { &(*arm).inner };
    let (kp, kd, ki) = ([400.0, 90.0], [40.0], [150.0, 120.0]);
    let (thr, rel, contact, vel) = ([0.4, 0.3], [0.2], [0.1], [0.05, 0.01]);
    let (stiff, damp, limit) = ([3.0], [1.5, 0.5], [100.0, 30.0]);
    // Each case sets a different reaction (their parameters are exclusive).
    let mut cases: Vec<(PhriControllerOptions, ControllerOptions)> = Vec::new();
    let mut o = phri_controller_options_default();
    o.dt = scalar(2e-3);
    o.kp = joints(&kp);
    o.kd = joints(&kd);
    o.residual = PhriResidual::Momentum as i32;
    o.observer_gain = joints(&ki);
    o.threshold = joints(&thr);
    o.release = joints(&rel);
    o.norm_threshold = scalar(0.5);
    o.norm_release = scalar(0.25);
    o.contact_threshold = joints(&contact);
    o.threshold_velocity_gain = joints(&vel);
    o.reaction = PhriReaction::Impedance as i32;
    o.stiffness = joints(&stiff);
    o.damping = joints(&damp);
    o.torque_limit = joints(&limit);
    o.estimator = PhriEstimatorMethod::Direct as i32;
    o.estimator_gain = scalar(7.0);
    o.min_force = scalar(0.3);
    o.initial_distance = scalar(0.2);
    o.error_kd = PhriSwitch::On as i32;
    o.bias_window = scalar(0.01);
    let core = ControllerOptions {
        dt: Some(2e-3),
        kp: Some(kp.to_vec()),
        kd: Some(kd.to_vec()),
        residual: Some(ResidualKind::Momentum),
        observer_gain: Some(ki.to_vec()),
        threshold: Some(thr.to_vec()),
        release: Some(rel.to_vec()),
        norm_threshold: Some(0.5),
        norm_release: Some(0.25),
        contact_threshold: Some(contact.to_vec()),
        threshold_velocity_gain: Some(vel.to_vec()),
        reaction: Some(ReactionKind::Impedance),
        stiffness: Some(stiff.to_vec()),
        damping: Some(damp.to_vec()),
        torque_limit: Some(limit.to_vec()),
        estimator: Some(EstimatorMethod::Direct),
        estimator_gain: Some(7.0),
        min_force: Some(0.3),
        initial_distance: Some(0.2),
        error_kd: Some(true),
        bias_window: Some(0.01),
        ..Default::default()
    };
    cases.push((o, core));
    let kc = [0.05];
    let mut o = phri_controller_options_default();
    o.residual = PhriResidual::Momentum as i32;
    o.reaction = PhriReaction::Strategy as i32;
    o.kc = joints(&kc);
    cases.push((
        o,
        ControllerOptions {
            residual: Some(ResidualKind::Momentum),
            reaction: Some(ReactionKind::Strategy),
            kc: Some(kc.to_vec()),
            ..Default::default()
        },
    ));
    let gain = [0.5, 0.7];
    let mut o = phri_controller_options_default();
    o.reaction = PhriReaction::Reflex as i32;
    o.reflex_gain = joints(&gain);
    o.reflex_duration = scalar(0.02);
    o.residual = PhriResidual::Error as i32;
    o.estimator = PhriEstimatorMethod::Adaptive as i32;
    o.error_kd = PhriSwitch::Off as i32;
    cases.push((
        o,
        ControllerOptions {
            reaction: Some(ReactionKind::Reflex),
            reflex_gain: Some(gain.to_vec()),
            reflex_duration: Some(0.02),
            residual: Some(ResidualKind::Error),
            estimator: Some(EstimatorMethod::Adaptive),
            error_kd: Some(false),
            ..Default::default()
        },
    ));
    for (reaction, kind) in [
        (PhriReaction::None, ReactionKind::None),
        (PhriReaction::Stop, ReactionKind::Stop),
        (PhriReaction::Default, ReactionKind::None),
    ] {
        let mut o = phri_controller_options_default();
        o.reaction = reaction as i32;
        cases.push((
            o,
            ControllerOptions {
                reaction: Some(kind),
                ..Default::default()
            },
        ));
    }
    for (o, core) in &cases {
        let c = controller(arm, o);
        let expected = core.resolve(a).unwrap();
        assert_eq!(unsafe { (*c).inner.config() }, &expected);
        let mut c = c;
        unsafe { controller::phri_controller_destroy(&mut c) };
        assert!(c.is_null());
    }
    // NULL options: every default.
    let mut c = null_mut();
    assert_eq!(
        unsafe { controller::phri_controller_new(arm, null(), &mut c) },
        PhriStatus::Ok
    );
    let defaults = ControllerOptions::default().resolve(a).unwrap();
    assert_eq!(unsafe { (*c).inner.config() }, &defaults);
    unsafe { controller::phri_controller_destroy(&mut c) };
    let mut arm = arm;
    unsafe { arm::phri_arm_destroy(&mut arm) };
}

#[test]
fn refused_settings_name_the_setting() {
    let arm = default_arm();
    let cases: Vec<(Edit<'_>, PhriStatus, &str)> = vec![
        (
            Box::new(|o| o.residual = 5),
            PhriStatus::Invalid,
            "residual: expected a PhriResidual from PHRI_RESIDUAL_DEFAULT (0) to \
             PHRI_RESIDUAL_SUPER_TWISTING (4), got 5",
        ),
        (
            Box::new(|o| o.reaction = -1),
            PhriStatus::Invalid,
            "reaction: expected a PhriReaction",
        ),
        (
            Box::new(|o| o.error_kd = 7),
            PhriStatus::Invalid,
            "error_kd: expected PHRI_SWITCH_DEFAULT",
        ),
        (
            Box::new(|o| o.estimator = 9),
            PhriStatus::Invalid,
            "estimator: expected",
        ),
        (
            Box::new(|o| o.dt = scalar(f64::NAN)),
            PhriStatus::Domain,
            "dt: must be finite, got NaN",
        ),
        (
            Box::new(|o| o.dt = scalar(-1e-3)),
            PhriStatus::Domain,
            "dt: must be > 0",
        ),
        (
            Box::new(|o| {
                o.kp = PhriPerJoint {
                    values: [1.0f64; 3].as_ptr(),
                    len: 3,
                }
            }),
            PhriStatus::Shape,
            "kp: expected 1 value (every joint) or 2 values (one per joint), got 3",
        ),
        (
            // A huge length is refused before the pointer is read.
            Box::new(|o| {
                o.threshold = PhriPerJoint {
                    values: std::ptr::dangling::<f64>(),
                    len: usize::MAX,
                }
            }),
            PhriStatus::Shape,
            "threshold: expected 1 value",
        ),
        (
            Box::new(|o| {
                o.kd = PhriPerJoint {
                    values: null(),
                    len: 1,
                }
            }),
            PhriStatus::NullPointer,
            "kd: must not be NULL",
        ),
        (
            Box::new(|o| {
                o.residual = PhriResidual::Momentum as i32;
                o.reaction = PhriReaction::Strategy as i32;
                // Unstable even with the default reaction filter (largest stable K_C ~395).
                o.kc = PhriPerJoint {
                    values: [5000.0f64].as_ptr(),
                    len: 1,
                };
            }),
            PhriStatus::Unstable,
            "kc: the reaction strategy with the momentum residual is unstable",
        ),
        (
            Box::new(|o| o.norm_release = scalar(0.1)),
            PhriStatus::Invalid,
            "norm_release: given without norm_threshold",
        ),
    ];
    for (edit, status, start) in cases {
        let mut o = phri_controller_options_default();
        edit(&mut o);
        let mut c = null_mut();
        let s = unsafe { controller::phri_controller_new(arm, &o, &mut c) };
        assert_eq!(s, status, "{}", message());
        assert!(message().starts_with(start), "{:?} vs {start:?}", message());
        assert!(c.is_null(), "a refused create leaves *out unchanged");
    }
    let mut arm = arm;
    unsafe { arm::phri_arm_destroy(&mut arm) };
}

#[test]
fn a_refused_step_changes_nothing() {
    let arm = default_arm();
    let mut o = phri_controller_options_default();
    o.residual = PhriResidual::Momentum as i32;
    let c = controller(arm, &o);
    let (q, qd) = ([0.1, 0.6], [0.0, 0.0]);
    let mut tau = [7.0, 7.0];
    let step = |q: *const f64, qd: *const f64, n: usize, tau: *mut f64| unsafe {
        controller::phri_controller_step(c, q, qd, n, tau)
    };
    assert_eq!(
        step(q.as_ptr(), qd.as_ptr(), 3, tau.as_mut_ptr()),
        PhriStatus::Shape
    );
    assert_eq!(message(), "n: expected 2 values, got 3");
    assert_eq!(
        step(null(), qd.as_ptr(), 2, tau.as_mut_ptr()),
        PhriStatus::NullPointer
    );
    assert_eq!(message(), "q: must not be NULL");
    assert_eq!(
        step(q.as_ptr(), qd.as_ptr(), 2, null_mut()),
        PhriStatus::NullPointer
    );
    assert_eq!(message(), "tau: must not be NULL");
    let bytes = [0u8; 24];
    let misaligned = unsafe { bytes.as_ptr().add(1) }.cast::<f64>();
    assert_eq!(
        step(q.as_ptr(), misaligned, 2, tau.as_mut_ptr()),
        PhriStatus::NullPointer
    );
    assert_eq!(message(), "qd: pointer is not suitably aligned");
    let bad = [0.1, f64::NAN];
    assert_eq!(
        step(bad.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr()),
        PhriStatus::Domain
    );
    assert_eq!(message(), "q[1]: must be finite, got NaN");
    let inf = [f64::INFINITY, 0.0];
    assert_eq!(
        step(q.as_ptr(), inf.as_ptr(), 2, tau.as_mut_ptr()),
        PhriStatus::Domain
    );
    assert_eq!(tau, [7.0, 7.0], "the output is untouched");
    let mut det = unsafe { std::mem::zeroed::<PhriDetection>() };
    assert_eq!(
        unsafe { controller::phri_controller_detection(c, &mut det) },
        PhriStatus::Ok
    );
    assert_eq!(det.steps, 0, "no refused step ran");
    // A good step writes the torque; the input and output may be the same buffer.
    let mut buf = [0.1, 0.6];
    assert_eq!(
        step(buf.as_ptr(), qd.as_ptr(), 2, buf.as_mut_ptr()),
        PhriStatus::Ok
    );
    let mut reference = Controller::try_new(
        unsafe { &(*arm).inner },
        ControllerOptions {
            residual: Some(ResidualKind::Momentum),
            ..Default::default()
        }
        .resolve(unsafe { &(*arm).inner })
        .unwrap(),
    )
    .unwrap();
    assert_eq!(buf, reference.step(&q, &qd).unwrap());
    let mut c = c;
    let mut arm = arm;
    unsafe {
        controller::phri_controller_destroy(&mut c);
        arm::phri_arm_destroy(&mut arm);
    }
}

#[test]
fn handles_are_type_checked_and_cleared() {
    let arm = default_arm();
    let mut plant = null_mut();
    assert_eq!(
        unsafe { plant::phri_plant_new(arm, 1e-3, 0, &mut plant) },
        PhriStatus::Ok
    );
    // A plant passed as a controller, an arm as a plant: refused, not misread.
    let mut n = 0usize;
    let s = unsafe { controller::phri_controller_n(plant.cast(), &mut n) };
    assert_eq!(s, PhriStatus::BadHandle);
    assert!(message().starts_with("PhriController: not a live PhriController handle"));
    let s = unsafe { plant::phri_plant_time(arm.cast(), &mut 0.0) };
    assert_eq!(s, PhriStatus::BadHandle);
    assert_eq!(
        unsafe { controller::phri_controller_n(null(), &mut n) },
        PhriStatus::NullPointer
    );
    assert_eq!(message(), "PhriController: must not be NULL");
    // Destroying with the wrong type does nothing; with the right one, clears the pointer.
    let mut wrong: *mut PhriController = plant.cast();
    unsafe { controller::phri_controller_destroy(&mut wrong) };
    assert!(!wrong.is_null());
    let mut t = -1.0;
    assert_eq!(
        unsafe { plant::phri_plant_time(plant, &mut t) },
        PhriStatus::Ok
    );
    assert_eq!(t, 0.0);
    unsafe { plant::phri_plant_destroy(&mut plant) };
    assert!(plant.is_null());
    unsafe { plant::phri_plant_destroy(&mut plant) }; // NULL: nothing
    unsafe { plant::phri_plant_destroy(null_mut()) };
    assert_eq!(
        unsafe { plant::phri_plant_time(plant, &mut t) },
        PhriStatus::NullPointer
    );
    let mut arm = arm;
    unsafe { arm::phri_arm_destroy(&mut arm) };
}

#[test]
fn the_arm_queries_match_the_core() {
    let (l, m, com, inertia) = ([0.5, 0.4, 0.3], [8.0, 3.0, 1.0], [0.2, 0.2, 0.1], [0.1; 3]);
    let mut arm = null_mut();
    let s = unsafe {
        arm::phri_arm_new(
            l.as_ptr(),
            m.as_ptr(),
            com.as_ptr(),
            inertia.as_ptr(),
            3,
            9.81,
            &mut arm,
        )
    };
    assert_eq!(s, PhriStatus::Ok);
    let core = PlanarArm::try_new(&l, &m, &com, &inertia, 9.81).unwrap();
    let q = [0.3, -0.7, 1.1];
    let mut mm = [0.0; 9];
    assert_eq!(
        unsafe { arm::phri_arm_mass_matrix(arm, q.as_ptr(), 3, mm.as_mut_ptr(), 9) },
        PhriStatus::Ok
    );
    assert_eq!(mm.to_vec(), core.mass_matrix(&q).unwrap());
    assert_eq!(
        unsafe { arm::phri_arm_mass_matrix(arm, q.as_ptr(), 3, mm.as_mut_ptr(), 4) },
        PhriStatus::Shape
    );
    assert_eq!(message(), "m_len: expected 9 values, got 4");
    let mut g = [0.0; 3];
    assert_eq!(
        unsafe { arm::phri_arm_gravity_torque(arm, q.as_ptr(), 3, g.as_mut_ptr()) },
        PhriStatus::Ok
    );
    assert_eq!(g.to_vec(), core.gravity_torque(&q).unwrap());
    let mut xy = [0.0; 8];
    assert_eq!(
        unsafe { arm::phri_arm_joint_positions(arm, q.as_ptr(), 3, xy.as_mut_ptr(), 8) },
        PhriStatus::Ok
    );
    assert_eq!(
        xy.to_vec(),
        core.joint_positions(&q).unwrap().as_flattened()
    );
    let mut jac = [0.0; 9];
    assert_eq!(
        unsafe { arm::phri_arm_point_jacobian(arm, q.as_ptr(), 3, 1, 0.25, jac.as_mut_ptr(), 9) },
        PhriStatus::Ok
    );
    assert_eq!(jac.to_vec(), core.point_jacobian(&q, 1, 0.25).unwrap());
    assert_eq!(
        unsafe { arm::phri_arm_point_jacobian(arm, q.as_ptr(), 3, 3, 0.1, jac.as_mut_ptr(), 9) },
        PhriStatus::Domain
    );
    assert_eq!(message(), "link: expected a link index in 0..=2, got 3");
    // Creation: bad parameters, NULL arrays, a huge n.
    let mut other = null_mut();
    let bad_m = [8.0, -3.0, 1.0];
    let s = unsafe {
        arm::phri_arm_new(
            l.as_ptr(),
            bad_m.as_ptr(),
            com.as_ptr(),
            inertia.as_ptr(),
            3,
            0.0,
            &mut other,
        )
    };
    assert_eq!(s, PhriStatus::Domain);
    assert_eq!(message(), "masses[1]: must be > 0, got -3.0");
    let s = unsafe { arm::phri_arm_new_uniform_rods(l.as_ptr(), m.as_ptr(), 0, 0.0, &mut other) };
    assert_eq!(s, PhriStatus::Shape);
    let s = unsafe {
        arm::phri_arm_new_uniform_rods(l.as_ptr(), m.as_ptr(), usize::MAX, 0.0, &mut other)
    };
    assert_eq!(s, PhriStatus::Shape);
    assert_eq!(
        message(),
        "n: expected at most 1000 values, got 18446744073709551615"
    );
    let s = unsafe { arm::phri_arm_new_uniform_rods(l.as_ptr(), null(), 3, 0.0, &mut other) };
    assert_eq!(s, PhriStatus::NullPointer);
    assert!(other.is_null());
    unsafe { arm::phri_arm_destroy(&mut arm) };
}

#[test]
fn plant_observer_and_estimator_match_the_core() {
    let arm = default_arm();
    let a = unsafe { &(*arm).inner };
    let mut plant = null_mut();
    assert_eq!(
        unsafe { plant::phri_plant_new(arm, 1e-3, PhriIntegrator::Rk4 as i32, &mut plant) },
        PhriStatus::Ok
    );
    let mut core_plant = Plant::try_new(a, 1e-3).unwrap();
    let (q0, qd0) = ([0.0, 0.6], [0.1, -0.2]);
    unsafe { plant::phri_plant_set_state(plant, q0.as_ptr(), qd0.as_ptr(), 2) };
    core_plant.set_state(&q0, &qd0).unwrap();
    let f = PhriPointForce {
        link: 1,
        distance: 0.3,
        force: [3.0, -4.0],
    };
    let pf = PointForce::try_new(a, 1, 0.3, [3.0, -4.0]).unwrap();
    let mut obs = null_mut();
    assert_eq!(
        unsafe { observer::phri_observer_new(arm, PhriPerJoint::NONE, 1e-3, &mut obs) },
        PhriStatus::Ok
    );
    let mut core_obs = phri_core::MomentumObserver::try_new(a, &[200.0], 1e-3).unwrap();
    let mut est = null_mut();
    assert_eq!(
        unsafe { estimator::phri_estimator_new(arm, null(), &mut est) },
        PhriStatus::Ok
    );
    let base = ControllerOptions::default().resolve(a).unwrap().estimator;
    let mut core_est = phri_core::ContactEstimator::try_new(a, base).unwrap();
    let tau = [1.0, -0.5];
    let (mut q, mut qd, mut r) = ([0.0; 2], [0.0; 2], [0.0; 2]);
    let mut e = unsafe { std::mem::zeroed::<PhriEstimate>() };
    for k in 0..200 {
        unsafe { plant::phri_plant_state(plant, q.as_mut_ptr(), qd.as_mut_ptr(), 2) };
        assert_eq!(
            (q.as_slice(), qd.as_slice()),
            (core_plant.q(), core_plant.qd())
        );
        let s = unsafe {
            observer::phri_observer_update(
                obs,
                q.as_ptr(),
                qd.as_ptr(),
                tau.as_ptr(),
                2,
                r.as_mut_ptr(),
            )
        };
        assert_eq!(s, PhriStatus::Ok);
        assert_eq!(r, core_obs.update(&q, &qd, &tau).unwrap());
        let s =
            unsafe { estimator::phri_estimator_update(est, q.as_ptr(), r.as_ptr(), 2, 1, &mut e) };
        assert_eq!(s, PhriStatus::Ok);
        assert_eq!(
            e,
            PhriEstimate::from(&core_est.update(&q, &r, Some(1)).unwrap())
        );
        let force = (k >= 50).then_some(&f);
        let s = unsafe {
            plant::phri_plant_step(
                plant,
                tau.as_ptr(),
                2,
                force.map_or(null(), |f| f as *const _),
            )
        };
        assert_eq!(s, PhriStatus::Ok);
        core_plant.step(&tau, (k >= 50).then_some(&pf)).unwrap();
    }
    assert_eq!(e.valid, 1, "the push is estimated");
    let mut ext = [0.0; 2];
    unsafe { plant::phri_plant_external_torque(plant, ext.as_mut_ptr(), 2) };
    assert_eq!(ext.as_slice(), core_plant.external_torque());
    // A bad force is refused and the state unchanged.
    let bad = PhriPointForce {
        link: 1,
        distance: 0.5,
        force: [1.0, 0.0],
    };
    let s = unsafe { plant::phri_plant_step(plant, tau.as_ptr(), 2, &bad) };
    assert_eq!(s, PhriStatus::Domain);
    assert_eq!(message(), "distance: must be in [0.0, 0.4], got 0.5");
    let mut t = 0.0;
    unsafe { plant::phri_plant_time(plant, &mut t) };
    assert_eq!(t, core_plant.time());
    let s = unsafe { estimator::phri_estimator_update(est, q.as_ptr(), r.as_ptr(), 2, 2, &mut e) };
    assert_eq!(s, PhriStatus::Domain);
    let mut opts = phri_estimator_options_default();
    opts.method = PhriEstimatorMethod::Adaptive as i32;
    opts.gain = scalar(5000.0);
    let mut other = null_mut();
    let s = unsafe { estimator::phri_estimator_new(arm, &opts, &mut other) };
    assert_eq!(s, PhriStatus::Invalid);
    assert!(
        message().starts_with("gain: gain·dt = 5.0 must be < 2"),
        "{}",
        message()
    );
    let s = unsafe { plant::phri_plant_new(arm, 1e-3, 3, &mut null_mut()) };
    assert_eq!(s, PhriStatus::Invalid);
    let mut arm = arm;
    unsafe {
        plant::phri_plant_destroy(&mut plant);
        observer::phri_observer_destroy(&mut obs);
        estimator::phri_estimator_destroy(&mut est);
        arm::phri_arm_destroy(&mut arm);
    }
}

#[test]
fn c_enums_match_the_core() {
    // PhriEstimateStatus follows the core's stable codes.
    let c = [
        (EstimateStatus::Ok, PhriEstimateStatus::Ok),
        (EstimateStatus::Clamped, PhriEstimateStatus::Clamped),
        (EstimateStatus::NoContact, PhriEstimateStatus::NoContact),
        (EstimateStatus::TorqueOnly, PhriEstimateStatus::TorqueOnly),
        (EstimateStatus::Singular, PhriEstimateStatus::Singular),
        (EstimateStatus::Tangential, PhriEstimateStatus::Tangential),
        (
            EstimateStatus::BelowMinForce,
            PhriEstimateStatus::BelowMinForce,
        ),
        (EstimateStatus::NonFinite, PhriEstimateStatus::NonFinite),
    ];
    assert_eq!(c.len(), EstimateStatus::ALL.len());
    for (core, cval) in c {
        assert_eq!(PhriEstimateStatus::code(core), cval as i32);
        let reason = unsafe { CStr::from_ptr(phri_estimate_status_reason(cval as i32)) };
        assert_eq!(reason.to_str().unwrap(), core.reason());
    }
    assert_eq!(
        unsafe { CStr::from_ptr(phri_estimate_status_reason(8)) }.to_bytes(),
        b""
    );
    for (i, name) in PhriStatus::NAMES.iter().enumerate() {
        let got = unsafe { CStr::from_ptr(phri_status_name(i as i32)) };
        assert_eq!(got.to_bytes_with_nul(), name.as_bytes());
    }
    assert_eq!(PhriStatus::Internal as usize + 1, PhriStatus::NAMES.len());
    assert_eq!(
        unsafe { CStr::from_ptr(phri_status_name(-1)) }.to_bytes(),
        b""
    );
    let v = unsafe { CStr::from_ptr(phri_version()) };
    assert_eq!(v.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
}

#[test]
fn a_long_message_is_truncated_at_a_character() {
    // The stability message is long; a message never overruns its buffer.
    let arm = default_arm();
    let mut o = phri_controller_options_default();
    let kc = [1e6];
    o.residual = PhriResidual::Momentum as i32;
    o.reaction = PhriReaction::Strategy as i32;
    o.kc = joints(&kc);
    let s = unsafe { controller::phri_controller_new(arm, &o, &mut null_mut()) };
    assert_eq!(s, PhriStatus::Unstable);
    let m = message();
    assert!(
        m.len() < 512 && m.contains("largest stable uniform K_C"),
        "{m}"
    );
    let mut arm = arm;
    unsafe { arm::phri_arm_destroy(&mut arm) };
}

#[test]
fn a_panic_is_caught_and_disables_the_handle() {
    let arm = default_arm();
    let c = controller(arm, &phri_controller_options_default());
    let s = unsafe {
        crate::abi::with_mut(c, |_| -> Result<(), crate::abi::Failure> {
            panic!("injected")
        })
    };
    assert_eq!(s, PhriStatus::Internal);
    assert!(message().starts_with("internal error in phri"));
    let (q, mut tau) = ([0.0; 2], [0.0; 2]);
    let s =
        unsafe { controller::phri_controller_step(c, q.as_ptr(), q.as_ptr(), 2, tau.as_mut_ptr()) };
    assert_eq!(s, PhriStatus::BadHandle);
    assert!(message().starts_with("PhriController: disabled by an earlier internal error"));
    // A disabled handle is still destroyed normally.
    let mut c = c;
    let mut arm = arm;
    unsafe {
        controller::phri_controller_destroy(&mut c);
        arm::phri_arm_destroy(&mut arm);
    }
    assert!(c.is_null());
}

#[test]
fn an_overflowing_state_never_commands_a_torque() {
    // Finite but absurd: the dynamics overflow. The core's fault hold: the step succeeds with a
    // finite torque (g(q) clamped, zero here: no gravity), the estimate says non-finite, the
    // residuals are refused when read, and the next finite sample restarts the observer.
    let arm = default_arm();
    let mut o = phri_controller_options_default();
    o.residual = PhriResidual::Momentum as i32;
    let c = controller(arm, &o);
    let (q, huge, calm) = ([0.0, 0.6], [1e200, 0.0], [0.0, 0.0]);
    let mut tau = [7.0; 2];
    let step = |qd: &[f64; 2], tau: &mut [f64; 2]| unsafe {
        controller::phri_controller_step(c, q.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr())
    };
    assert_eq!(step(&calm, &mut tau), PhriStatus::Ok);
    assert_eq!(step(&huge, &mut tau), PhriStatus::Ok, "{}", message());
    assert_eq!(
        tau, [0.0; 2],
        "the fault hold: g(q) = 0 on a horizontal arm"
    );
    let mut e = unsafe { std::mem::zeroed::<PhriEstimate>() };
    assert_eq!(
        unsafe { controller::phri_controller_estimate(c, &mut e) },
        PhriStatus::Ok
    );
    assert_eq!(e.status, PhriEstimateStatus::NonFinite as i32);
    assert_eq!(e.valid, 0);
    let mut r = [0.0; 2];
    let s = unsafe { controller::phri_controller_signal(c, 0, r.as_mut_ptr(), 2) };
    assert_eq!(
        s,
        PhriStatus::Domain,
        "a non-finite residual is never handed out"
    );
    assert_eq!(step(&calm, &mut tau), PhriStatus::Ok);
    assert!(tau.iter().all(|t| t.is_finite()));
    let s = unsafe { controller::phri_controller_signal(c, 0, r.as_mut_ptr(), 2) };
    assert_eq!(s, PhriStatus::Ok);
    assert_eq!(r, [0.0; 2], "the observer restarted at the finite sample");
    // The observer refuses an overflowing update and keeps its state.
    let mut obs = null_mut();
    unsafe { observer::phri_observer_new(arm, PhriPerJoint::NONE, 1e-3, &mut obs) };
    let tau0 = [0.0; 2];
    let update = |qd: &[f64; 2], r: &mut [f64; 2]| unsafe {
        observer::phri_observer_update(
            obs,
            q.as_ptr(),
            qd.as_ptr(),
            tau0.as_ptr(),
            2,
            r.as_mut_ptr(),
        )
    };
    assert_eq!(update(&calm, &mut r), PhriStatus::Ok);
    let before = r;
    assert_eq!(update(&huge, &mut r), PhriStatus::Domain);
    assert!(message().starts_with("qd: too large"), "{}", message());
    assert_eq!(r, before, "nothing is written");
    assert_eq!(update(&calm, &mut r), PhriStatus::Ok);
    // The estimator reports a non-finite status, with finite numbers, and carries on.
    let mut est = null_mut();
    unsafe { estimator::phri_estimator_new(arm, null(), &mut est) };
    let big = [f64::MAX, -f64::MAX];
    let s =
        unsafe { estimator::phri_estimator_update(est, q.as_ptr(), big.as_ptr(), 2, 1, &mut e) };
    assert_eq!(s, PhriStatus::Ok, "{}", message());
    assert_eq!(e.status, PhriEstimateStatus::NonFinite as i32);
    assert_eq!(e.valid, 0);
    let ok = [1.0, 0.5];
    let s = unsafe { estimator::phri_estimator_update(est, q.as_ptr(), ok.as_ptr(), 2, 1, &mut e) };
    assert_eq!(s, PhriStatus::Ok);
    assert!(e.status != PhriEstimateStatus::NonFinite as i32);
    let (mut c, mut arm) = (c, arm);
    unsafe {
        controller::phri_controller_destroy(&mut c);
        observer::phri_observer_destroy(&mut obs);
        estimator::phri_estimator_destroy(&mut est);
        arm::phri_arm_destroy(&mut arm);
    }
}

#[test]
fn version_macros_are_the_crate_version() {
    let part = |s: &str| s.parse::<u32>().unwrap();
    assert_eq!(PHRI_VERSION_MAJOR, part(env!("CARGO_PKG_VERSION_MAJOR")));
    assert_eq!(PHRI_VERSION_MINOR, part(env!("CARGO_PKG_VERSION_MINOR")));
    assert_eq!(PHRI_VERSION_PATCH, part(env!("CARGO_PKG_VERSION_PATCH")));
    let runtime = unsafe { CStr::from_ptr(phri_version()) }.to_str().unwrap();
    let macros = format!("{PHRI_VERSION_MAJOR}.{PHRI_VERSION_MINOR}.{PHRI_VERSION_PATCH}");
    assert_eq!(runtime, macros);
}

/// The four arm queries through `ws` into fresh buffers: (M, g, joint positions, Jacobian of
/// the point 0.25 m along link 1).
fn queries_with(
    arm: *const PhriArm,
    ws: *mut PhriArmWorkspace,
    q: &[f64],
) -> [(PhriStatus, Vec<f64>); 4] {
    let n = q.len();
    let (mut mm, mut g, mut xy, mut jac) = (
        vec![0.0; n * n],
        vec![0.0; n],
        vec![0.0; 2 * (n + 1)],
        vec![0.0; 3 * n],
    );
    unsafe {
        let qp = q.as_ptr();
        let s = [
            arm::phri_arm_mass_matrix_with(arm, ws, qp, n, mm.as_mut_ptr(), n * n),
            arm::phri_arm_gravity_torque_with(arm, ws, qp, n, g.as_mut_ptr()),
            arm::phri_arm_joint_positions_with(arm, ws, qp, n, xy.as_mut_ptr(), xy.len()),
            arm::phri_arm_point_jacobian_with(arm, ws, qp, n, 1, 0.25, jac.as_mut_ptr(), 3 * n),
        ];
        [(s[0], mm), (s[1], g), (s[2], xy), (s[3], jac)]
    }
}

#[test]
fn the_workspace_queries_are_the_allocating_ones() {
    let l3 = [0.5, 0.4, 0.3];
    let m3 = [8.0, 3.0, 1.0];
    let mut arms = [null_mut(); 2];
    unsafe {
        assert_eq!(arm::phri_arm_new_default(&mut arms[0]), PhriStatus::Ok);
        let s = arm::phri_arm_new_uniform_rods(l3.as_ptr(), m3.as_ptr(), 3, 9.81, &mut arms[1]);
        assert_eq!(s, PhriStatus::Ok);
    }
    let mut workspaces = [null_mut(); 2];
    for (arm, ws) in arms.iter().zip(workspaces.iter_mut()) {
        assert_eq!(
            unsafe { arm::phri_arm_workspace_new(*arm, ws) },
            PhriStatus::Ok
        );
    }
    // Bit for bit the core's allocating queries, over several states through the same
    // workspace (nothing of one call leaks into the next).
    for (k, (arm, ws)) in arms.iter().zip(workspaces).enumerate() {
        let core = unsafe { &(**arm).inner };
        let n = core.n();
        for step in 0..5 {
            let q: Vec<f64> = (0..n)
                .map(|i| 0.3 * step as f64 - 0.7 * i as f64 + 0.1)
                .collect();
            let [(s0, mm), (s1, g), (s2, xy), (s3, jac)] = queries_with(*arm, ws, &q);
            assert_eq!(
                [s0, s1, s2, s3],
                [PhriStatus::Ok; 4],
                "arm {k}: {}",
                message()
            );
            assert_eq!(mm, core.mass_matrix(&q).unwrap());
            assert_eq!(g, core.gravity_torque(&q).unwrap());
            assert_eq!(xy, core.joint_positions(&q).unwrap().as_flattened());
            assert_eq!(jac, core.point_jacobian(&q, 1, 0.25).unwrap());
            assert!(g.iter().any(|&x| x != 0.0) || core.gravity() == 0.0);
        }
    }
    // A workspace of another size is refused by name, and a refused call writes nothing.
    let q = [0.1, 0.2];
    let mut mm = [7.0; 4];
    let s = unsafe {
        arm::phri_arm_mass_matrix_with(arms[0], workspaces[1], q.as_ptr(), 2, mm.as_mut_ptr(), 4)
    };
    assert_eq!(s, PhriStatus::Shape);
    assert_eq!(message(), "workspace: expected 2 values, got 3");
    assert_eq!(mm, [7.0; 4]);
    let nan = [f64::NAN, 0.2];
    let s = unsafe {
        arm::phri_arm_mass_matrix_with(arms[0], workspaces[0], nan.as_ptr(), 2, mm.as_mut_ptr(), 4)
    };
    assert_eq!(s, PhriStatus::Domain);
    assert_eq!(mm, [7.0; 4]);
    // Handles are type-checked both ways.
    let s = unsafe {
        arm::phri_arm_gravity_torque_with(arms[0], arms[0].cast(), q.as_ptr(), 2, mm.as_mut_ptr())
    };
    assert_eq!(s, PhriStatus::BadHandle);
    let s = unsafe {
        arm::phri_arm_gravity_torque_with(
            workspaces[0].cast(),
            workspaces[0],
            q.as_ptr(),
            2,
            mm.as_mut_ptr(),
        )
    };
    assert_eq!(s, PhriStatus::BadHandle);
    for ws in workspaces.iter_mut() {
        unsafe { arm::phri_arm_workspace_destroy(ws) };
        assert!(ws.is_null());
    }
    for arm in arms.iter_mut() {
        unsafe { arm::phri_arm_destroy(arm) };
    }
}

#[test]
fn an_arm_with_drives_has_the_rotors_term_in_its_mass_matrix() {
    let (l, m, com, inertia) = ([0.3, 0.25], [0.9, 0.6], [0.14, 0.11], [6e-3, 3e-3]);
    let (rotor, ratio) = ([7.5e-5, 1e-4], [6.0, -9.0]);
    let mut rigid = null_mut();
    let mut geared = null_mut();
    let mut same = null_mut();
    unsafe {
        let s = arm::phri_arm_new(
            l.as_ptr(),
            m.as_ptr(),
            com.as_ptr(),
            inertia.as_ptr(),
            2,
            9.81,
            &mut rigid,
        );
        assert_eq!(s, PhriStatus::Ok);
        let s = arm::phri_arm_with_drives(rigid, rotor.as_ptr(), ratio.as_ptr(), 2, &mut geared);
        assert_eq!(s, PhriStatus::Ok);
        let s = arm::phri_arm_with_drives(rigid, null(), null(), 2, &mut same);
        assert_eq!(s, PhriStatus::Ok);
    }
    let q = [0.4, -1.1];
    let (mut m0, mut m1, mut m2) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    unsafe {
        assert_eq!(
            arm::phri_arm_mass_matrix(rigid, q.as_ptr(), 2, m0.as_mut_ptr(), 4),
            PhriStatus::Ok
        );
        assert_eq!(
            arm::phri_arm_mass_matrix(geared, q.as_ptr(), 2, m1.as_mut_ptr(), 4),
            PhriStatus::Ok
        );
        assert_eq!(
            arm::phri_arm_mass_matrix(same, q.as_ptr(), 2, m2.as_mut_ptr(), 4),
            PhriStatus::Ok
        );
    }
    assert_eq!(m2, m0);
    // The rotors' kinetic energy: joint 0's spins N0 q̇0 on the base; joint 1's rides on link 0
    // and spins at q̇0 + N1 q̇1: I0 N0² + I1 on (0, 0), I1 N1 off the diagonal, I1 N1² on (1, 1).
    let expected = [
        rotor[0] * ratio[0] * ratio[0] + rotor[1],
        rotor[1] * ratio[1],
        rotor[1] * ratio[1],
        rotor[1] * ratio[1] * ratio[1],
    ];
    for k in 0..4 {
        assert!(
            (m1[k] - m0[k] - expected[k]).abs() < 1e-15,
            "{k}: {m1:?} {m0:?}"
        );
    }
    let zero = [6.0, 0.0];
    let mut bad = null_mut();
    let s = unsafe { arm::phri_arm_with_drives(rigid, rotor.as_ptr(), zero.as_ptr(), 2, &mut bad) };
    assert_ne!(s, PhriStatus::Ok);
    assert!(bad.is_null());
    assert!(message().contains("gear_ratio"), "{}", message());
    let s = unsafe { arm::phri_arm_with_drives(rigid, rotor.as_ptr(), null(), 3, &mut bad) };
    assert_eq!(s, PhriStatus::Shape);
    unsafe {
        arm::phri_arm_destroy(&mut rigid);
        arm::phri_arm_destroy(&mut geared);
        arm::phri_arm_destroy(&mut same);
    }
}

// ------------------------------------------------------------------------- robot profiles
/// The profile `tests/data/profile.toml` (written by the Python `save_profile`, see
/// tests/test_c_profile.py) and the numbers it was written from.
const PROFILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/profile.toml");

fn load_profile(path: &str) -> (PhriStatus, *mut PhriProfile) {
    let c = std::ffi::CString::new(path).unwrap();
    let mut p = null_mut();
    let s = unsafe { profile::phri_profile_load(c.as_ptr(), &mut p) };
    (s, p)
}

fn profile_values(p: *const PhriProfile, which: PhriProfileValue) -> Option<Vec<f64>> {
    let mut out = [f64::NAN; 2];
    let mut given = -1;
    let s =
        unsafe { profile::phri_profile_values(p, which as i32, out.as_mut_ptr(), 2, &mut given) };
    assert_eq!(s, PhriStatus::Ok, "{}", message());
    (given == 1).then(|| out.to_vec())
}

#[test]
fn a_profile_written_by_python_is_read_to_the_last_bit() {
    let (s, mut p) = load_profile(PROFILE);
    assert_eq!(s, PhriStatus::Ok, "{}", message());
    let mut n = 0;
    assert_eq!(
        unsafe { profile::phri_profile_n(p, &mut n) },
        PhriStatus::Ok
    );
    assert_eq!(n, 2);
    use PhriProfileValue as V;
    let expected: [(V, [f64; 2]); 11] = [
        (V::Signs, [1.0, -1.0]),
        (V::Offsets, [-std::f64::consts::FRAC_PI_2, 0.0]),
        (V::TorqueLimits, [5.0, f64::INFINITY]),
        (V::Bias, [0.001, -0.002 / 3.0]),
        (V::Thresholds, [0.21, 0.17]),
        (V::Release, [0.105, 0.17 / 2.0]),
        (V::FrictionViscous, [0.03, 0.02]),
        (V::FrictionCoulomb, [0.06, 0.04]),
        (V::FrictionStatic, [0.08, 0.05]),
        (V::FrictionStribeckVelocity, [0.1, 1.0 / 7.0]),
        (
            V::FrictionSmoothingVelocity,
            [phri_core::DEFAULT_SMOOTHING_VELOCITY; 2],
        ),
    ];
    for (which, want) in expected {
        let got = profile_values(p, which).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&got), bits(&want), "{which:?}: {got:?} vs {want:?}");
    }
    let (mut gain, mut given) = (0.0, 0);
    assert_eq!(
        unsafe { profile::phri_profile_observer_gain(p, &mut gain, &mut given) },
        PhriStatus::Ok
    );
    assert_eq!((gain, given), (25.0, 1));
    let text = |which: PhriProfileText| {
        let mut t = null();
        assert_eq!(
            unsafe { profile::phri_profile_text(p, which as i32, &mut t) },
            PhriStatus::Ok
        );
        unsafe { CStr::from_ptr(t) }.to_str().unwrap().to_owned()
    };
    assert_eq!(text(PhriProfileText::Velocity), "causal");
    assert_eq!(text(PhriProfileText::Torque), "held");
    let mut name = null();
    assert_eq!(
        unsafe { profile::phri_profile_joint_name(p, 1, &mut name) },
        PhriStatus::Ok
    );
    assert_eq!(unsafe { CStr::from_ptr(name) }.to_str().unwrap(), "elbow");
    assert_eq!(
        unsafe { profile::phri_profile_joint_name(p, 2, &mut name) },
        PhriStatus::Invalid
    );
    assert!(message().contains("joint"), "{}", message());

    // The arm: the numbers of the file, the rotors included.
    let mut arm = null_mut();
    assert_eq!(
        unsafe { profile::phri_profile_arm(p, &mut arm) },
        PhriStatus::Ok
    );
    let expected_arm = PlanarArm::try_new(
        &[0.3, 0.25],
        &[0.9, 0.6],
        &[0.1234567890123, 0.11],
        &[0.0123, 1.0 / 300.0],
        9.81,
    )
    .unwrap()
    .with_drives(Some(&[3.3e-5, 2.0 / 3.0 * 1e-5]), Some(&[6.0, -6.0]))
    .unwrap();
    let a = unsafe { &(*arm).inner };
    for q in [[0.3, -1.2], [2.0, 0.7]] {
        assert_eq!(
            a.mass_matrix(&q).unwrap(),
            expected_arm.mass_matrix(&q).unwrap()
        );
        assert_eq!(
            a.gravity_torque(&q).unwrap(),
            expected_arm.gravity_torque(&q).unwrap()
        );
    }

    // The controller of the profile: its gain, thresholds, limits and friction, the momentum
    // residual; a setting the caller gives wins over the profile's.
    let friction = phri_core::JointFriction::try_new(
        2,
        &[0.03, 0.02],
        &[0.06, 0.04],
        &[phri_core::DEFAULT_SMOOTHING_VELOCITY],
    )
    .unwrap()
    .with_stribeck(&[0.08, 0.05], &[0.1, 1.0 / 7.0])
    .unwrap();
    let core = ControllerOptions {
        residual: Some(ResidualKind::Momentum),
        observer_gain: Some(vec![25.0]),
        threshold: Some(vec![0.21, 0.17]),
        release: Some(vec![0.105, 0.085]),
        torque_limit: Some(vec![5.0, f64::INFINITY]),
        friction: Some(friction),
        ..Default::default()
    };
    let mut c = null_mut();
    let s = unsafe { profile::phri_profile_controller_new(p, null(), &mut c) };
    assert_eq!(s, PhriStatus::Ok, "{}", message());
    assert_eq!(
        unsafe { (*c).inner.config() },
        &core.clone().resolve(&expected_arm).unwrap()
    );
    unsafe { controller::phri_controller_destroy(&mut c) };
    let (thr, rel) = ([0.5], [0.25]);
    let mut o = phri_controller_options_default();
    o.threshold = joints(&thr);
    o.release = joints(&rel);
    o.residual = PhriResidual::Error as i32;
    let s = unsafe { profile::phri_profile_controller_new(p, &o, &mut c) };
    assert_eq!(s, PhriStatus::Ok, "{}", message());
    let mine = ControllerOptions {
        residual: Some(ResidualKind::Error),
        threshold: Some(thr.to_vec()),
        release: Some(rel.to_vec()),
        ..core
    };
    assert_eq!(
        unsafe { (*c).inner.config() },
        &mine.resolve(&expected_arm).unwrap()
    );
    unsafe { controller::phri_controller_destroy(&mut c) };
    // A generator with its gains on the profile's arm, friction and limits.
    let bandwidth = [350.0, 300.0];
    o.residual = PhriResidual::Dob as i32;
    let gains = PhriGeneratorGains {
        bandwidth: joints(&bandwidth),
        ..phri_generator_gains_default()
    };
    let s = unsafe { profile::phri_profile_controller_new_with_gains(p, &o, &gains, &mut c) };
    assert_eq!(s, PhriStatus::Ok, "{}", message());
    let dob = ControllerOptions {
        residual: Some(ResidualKind::Dob),
        bandwidth: Some(bandwidth.to_vec()),
        ..mine
    };
    assert_eq!(
        unsafe { (*c).inner.config() },
        &dob.resolve(&expected_arm).unwrap()
    );
    unsafe {
        controller::phri_controller_destroy(&mut c);
        arm::phri_arm_destroy(&mut arm);
        profile::phri_profile_destroy(&mut p);
    }
    assert!(p.is_null());
}

#[test]
fn a_refused_profile_names_the_file_and_the_key() {
    let good = std::fs::read_to_string(PROFILE).unwrap();
    let dir = std::env::temp_dir().join(format!("phri-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases: [(&str, &str, &str, PhriStatus); 14] = [
        (
            "version = 1",
            "version = 2",
            "profile.version",
            PhriStatus::Invalid,
        ),
        (
            "format = \"phri-profile\"",
            "format = \"x\"",
            "profile.format",
            PhriStatus::Invalid,
        ),
        (
            "[profile]\nformat = \"phri-profile\"\nversion = 1\n",
            "",
            "[profile]",
            PhriStatus::Invalid,
        ),
        (
            "release = [0.105,",
            "release = [0.5,",
            "detection.release",
            PhriStatus::Invalid,
        ),
        (
            "thresholds = [0.21,",
            "thresholds = [0.0,",
            "detection.thresholds",
            PhriStatus::Domain,
        ),
        (
            "bias = [0.001,",
            "bias = [nan,",
            "detection.bias",
            PhriStatus::Domain,
        ),
        (
            "torque_limits = [5.0, inf]",
            "torque_limits = [5.0]",
            "joints.torque_limits",
            PhriStatus::Shape,
        ),
        (
            "signs = [1.0, -1.0]",
            "signs = [1.0, 2.0]",
            "joints.signs",
            PhriStatus::Domain,
        ),
        (
            "masses = [0.9, 0.6]",
            "masses = [0.9, -0.6]",
            "robot.masses",
            PhriStatus::Domain,
        ),
        (
            "com = [0.1234567890123, 0.11]",
            "com = [0.1234567890123]",
            "robot.com",
            PhriStatus::Shape,
        ),
        (
            "static = [0.08, 0.05]\n",
            "",
            "friction.static",
            PhriStatus::Invalid,
        ),
        (
            "velocity = \"causal\"",
            "velocity = \"fast\"",
            "detection.velocity",
            PhriStatus::Invalid,
        ),
        (
            "gravity = 9.81",
            "gravity = \"down\"",
            "robot.gravity",
            PhriStatus::Invalid,
        ),
        (
            "observer_gain = 25.0",
            "observer_gain = 25.0\nthreshold = 1.0",
            "threshold",
            PhriStatus::Invalid,
        ),
    ];
    for (k, (from, to, key, status)) in cases.into_iter().enumerate() {
        assert!(good.contains(from), "{from}");
        let path = dir.join(format!("bad{k}.toml"));
        std::fs::write(&path, good.replacen(from, to, 1)).unwrap();
        let path = path.to_str().unwrap();
        let (s, p) = load_profile(path);
        let m = message();
        assert_eq!(s, status, "{key}: {m}");
        assert!(p.is_null());
        assert!(m.starts_with(path) && m.contains(key), "{key}: {m}");
    }
    // An empty [friction] table is no friction (as in the Python reader).
    let start = good.find("[friction]").unwrap();
    let end = good.find("[detection]").unwrap();
    let path = dir.join("no_friction.toml");
    std::fs::write(
        &path,
        format!("{}[friction]\n\n{}", &good[..start], &good[end..]),
    )
    .unwrap();
    let (s, mut p) = load_profile(path.to_str().unwrap());
    assert_eq!(s, PhriStatus::Ok, "{}", message());
    assert_eq!(profile_values(p, PhriProfileValue::FrictionViscous), None);
    unsafe { profile::phri_profile_destroy(&mut p) };
    let missing = dir.join("missing.toml");
    let (s, p) = load_profile(missing.to_str().unwrap());
    assert_eq!(s, PhriStatus::Invalid);
    assert!(
        p.is_null() && message().contains("no such profile file"),
        "{}",
        message()
    );
    let mut p = null_mut();
    let s = unsafe { profile::phri_profile_load(null(), &mut p) };
    assert_eq!(s, PhriStatus::NullPointer);
    assert!(message().contains("path"), "{}", message());
    // A handle of another type is refused.
    let mut arm = default_arm();
    let mut n = 0;
    let s = unsafe { profile::phri_profile_n(arm.cast(), &mut n) };
    assert_eq!(s, PhriStatus::BadHandle);
    unsafe { arm::phri_arm_destroy(&mut arm) };
    std::fs::remove_dir_all(&dir).unwrap();
}

fn controller_with_gains(
    arm: *const PhriArm,
    o: &PhriControllerOptions,
    g: &PhriGeneratorGains,
) -> *mut PhriController {
    let mut c = null_mut();
    let s = unsafe { controller::phri_controller_new_with_gains(arm, o, g, &mut c) };
    assert_eq!(s, PhriStatus::Ok, "{}", message());
    c
}

#[test]
fn the_generators_and_their_gains_run_as_the_core_controller() {
    // A disturbance observer and a super-twisting observer with their gains given through the
    // ABI: the same configuration as the core's, then the same torques and residuals, bit for
    // bit, over a moving state with a contact-like torque in its dynamics.
    let arm = default_arm();
    let a = unsafe { &(*arm).inner };
    let (bandwidth, k1, k2, t1, t2) =
        ([300.0, 250.0], [350.0], [30_000.0, 20_000.0], [4.0], [15.0]);
    let thr = [0.5];
    let cases = [
        (
            PhriResidual::Dob,
            ResidualKind::Dob,
            PhriGeneratorGains {
                bandwidth: joints(&bandwidth),
                ..phri_generator_gains_default()
            },
        ),
        (
            PhriResidual::SuperTwisting,
            ResidualKind::SuperTwisting,
            PhriGeneratorGains {
                k1: joints(&k1),
                k2: joints(&k2),
                t1: joints(&t1),
                t2: joints(&t2),
                ..phri_generator_gains_default()
            },
        ),
    ];
    for (code, kind, gains) in &cases {
        let mut o = phri_controller_options_default();
        o.residual = *code as i32;
        o.threshold = joints(&thr);
        o.reaction = PhriReaction::Stop as i32;
        let c = controller_with_gains(arm, &o, gains);
        let opts = ControllerOptions {
            residual: Some(*kind),
            threshold: Some(thr.to_vec()),
            reaction: Some(ReactionKind::Stop),
            bandwidth: (*kind == ResidualKind::Dob).then(|| bandwidth.to_vec()),
            k1: (*kind == ResidualKind::SuperTwisting).then(|| k1.to_vec()),
            k2: (*kind == ResidualKind::SuperTwisting).then(|| k2.to_vec()),
            t1: (*kind == ResidualKind::SuperTwisting).then(|| t1.to_vec()),
            t2: (*kind == ResidualKind::SuperTwisting).then(|| t2.to_vec()),
            ..Default::default()
        };
        let cfg = opts.resolve(a).unwrap();
        assert_eq!(unsafe { (*c).inner.config() }, &cfg);
        assert_eq!(cfg.residual, *kind);
        let mut core = Controller::try_new(a, cfg).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let (mut tau, mut r) = ([0.0; 2], [0.0; 2]);
        let mut detected = false;
        for k in 0..600 {
            // A motion the controller does not command: its residual grows until it detects.
            let t = k as f64 * 1e-3;
            let q = [0.3 * (3.0 * t).sin(), 0.6 + 0.4 * t * t];
            let qd = [0.9 * (3.0 * t).cos(), 0.8 * t];
            let status = unsafe {
                controller::phri_controller_step(c, q.as_ptr(), qd.as_ptr(), 2, tau.as_mut_ptr())
            };
            assert_eq!(status, PhriStatus::Ok, "{}", message());
            let want = core.step(&q, &qd).unwrap().to_vec();
            assert_eq!(bits(&tau), bits(&want), "{kind:?} tick {k}: torque");
            let status = unsafe {
                controller::phri_controller_signal(
                    c,
                    PhriSignal::Residual as i32,
                    r.as_mut_ptr(),
                    2,
                )
            };
            assert_eq!(status, PhriStatus::Ok, "{}", message());
            assert_eq!(
                bits(&r),
                bits(core.residual()),
                "{kind:?} tick {k}: residual"
            );
            // The momentum observer still runs beside the generator, and is read as before.
            let mut m = [0.0; 2];
            let status = unsafe {
                controller::phri_controller_signal(
                    c,
                    PhriSignal::MomentumResidual as i32,
                    m.as_mut_ptr(),
                    2,
                )
            };
            assert_eq!(status, PhriStatus::Ok, "{}", message());
            assert_eq!(
                bits(&m),
                bits(core.momentum_residual()),
                "{kind:?} tick {k}"
            );
            detected |= core.is_active();
        }
        assert!(
            detected,
            "{kind:?}: the run never detects, so the reaction is never compared"
        );
        assert!(
            r.iter().any(|x| x.abs() > thr[0]),
            "{kind:?}: residual {r:?}"
        );
        let mut c = c;
        unsafe { controller::phri_controller_destroy(&mut c) };
    }
    // NULL gains: the defaults, exactly what phri_controller_new gives.
    let mut o = phri_controller_options_default();
    o.residual = PhriResidual::SuperTwisting as i32;
    let mut c = null_mut();
    assert_eq!(
        unsafe { controller::phri_controller_new_with_gains(arm, &o, null(), &mut c) },
        PhriStatus::Ok
    );
    let plain = controller(arm, &o);
    assert_eq!(unsafe { (*c).inner.config() }, unsafe {
        (*plain).inner.config()
    });
    let mut plain = plain;
    unsafe { controller::phri_controller_destroy(&mut c) };
    unsafe { controller::phri_controller_destroy(&mut plain) };
    let mut arm = arm;
    unsafe { arm::phri_arm_destroy(&mut arm) };
}

#[test]
fn refused_generator_gains_name_the_gain() {
    // As in the core, a gain is checked whichever residual is in use: a bad bandwidth is
    // refused under the error residual too.
    let arm = default_arm();
    let (neg, big, three) = ([-1.0], [1500.0], [1.0; 3]);
    let cases: [(PhriGeneratorGains, i32, PhriStatus, &str); 5] = [
        (
            PhriGeneratorGains {
                bandwidth: joints(&neg),
                ..phri_generator_gains_default()
            },
            PhriResidual::Error as i32,
            PhriStatus::Domain,
            "bandwidth[0]: must be > 0, got -1.0",
        ),
        (
            PhriGeneratorGains {
                bandwidth: joints(&big),
                ..phri_generator_gains_default()
            },
            PhriResidual::Dob as i32,
            PhriStatus::Invalid,
            "bandwidth: ω·dt = 1.5 on joint 0 must be ≤ 1",
        ),
        (
            PhriGeneratorGains {
                k1: joints(&[2500.0]),
                ..phri_generator_gains_default()
            },
            PhriResidual::SuperTwisting as i32,
            PhriStatus::Invalid,
            "k1: K_I·dt = 2.5 must be < 2",
        ),
        (
            PhriGeneratorGains {
                t2: joints(&neg),
                ..phri_generator_gains_default()
            },
            PhriResidual::SuperTwisting as i32,
            PhriStatus::Domain,
            "t2[0]: must be in [0.0, inf], got -1.0",
        ),
        (
            PhriGeneratorGains {
                k2: joints(&three),
                ..phri_generator_gains_default()
            },
            PhriResidual::SuperTwisting as i32,
            PhriStatus::Shape,
            "k2: expected 1 value (every joint) or 2 values (one per joint), got 3",
        ),
    ];
    for (gains, residual, status, text) in &cases {
        let mut o = phri_controller_options_default();
        o.residual = *residual;
        let mut c = null_mut();
        let got = unsafe { controller::phri_controller_new_with_gains(arm, &o, gains, &mut c) };
        assert_eq!(got, *status, "{text}: {}", message());
        assert!(message().starts_with(text), "{text} vs {}", message());
        assert!(c.is_null());
    }
    let mut arm = arm;
    unsafe { arm::phri_arm_destroy(&mut arm) };
}

#[test]
#[cfg(target_pointer_width = "64")]
fn the_options_struct_keeps_the_layout_of_0_1_0() {
    // A caller built against the 0.1.0 header allocates `PhriControllerOptions` at that
    // header's size (352 bytes, 8-aligned on a 64-bit target, as its C compiler lays it out)
    // and receives it by value from `phri_controller_options_default`; the generators' gains
    // are in `PhriGeneratorGains` so that this stays true.
    assert_eq!(std::mem::size_of::<PhriControllerOptions>(), 352);
    assert_eq!(std::mem::align_of::<PhriControllerOptions>(), 8);
    assert_eq!(
        std::mem::offset_of!(PhriControllerOptions, bias_window),
        352 - std::mem::size_of::<PhriScalar>()
    );
}
