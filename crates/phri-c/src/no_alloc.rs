//! The C ABI's step path allocates nothing: a counting global allocator around thousands of
//! ticks through the C entry points (controller step with detection, estimation and each
//! reaction engaged, plant step with a force, observer and estimator updates, and refused
//! calls with their error messages) must see zero allocations on the thread that makes them.
//! The counting allocator is the unit-test binary's global allocator; it counts only on the
//! thread of this test, so the other tests and the harness's threads do not disturb it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr::{null, null_mut};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::*;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Set on the test's thread only.
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTED.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A change to the settings of `allocations_during`.
type Edit<'a> = Box<dyn Fn(&mut PhriControllerOptions) + 'a>;

fn ok(s: PhriStatus) {
    assert_eq!(s, PhriStatus::Ok);
}

fn per_joint(v: &[f64]) -> PhriPerJoint {
    PhriPerJoint {
        values: v.as_ptr(),
        len: v.len(),
    }
}

/// Allocations during 3000 closed-loop ticks through the C ABI with a push from tick 500 to
/// 1500, and the number of ticks with a collision detected.
fn allocations_during(
    arm: *const PhriArm,
    n: usize,
    edit: impl Fn(&mut PhriControllerOptions),
) -> (usize, usize) {
    let (threshold, release, contact, vel) = ([0.3], [0.15], [0.1], [0.05]);
    let mut o = phri_controller_options_default();
    o.residual = PhriResidual::Momentum as i32;
    o.threshold = per_joint(&threshold);
    o.release = per_joint(&release);
    o.contact_threshold = per_joint(&contact);
    o.threshold_velocity_gain = per_joint(&vel);
    o.bias_window = PhriScalar {
        given: 1,
        value: 0.05,
    };
    edit(&mut o);
    let (mut ctl, mut plant, mut obs, mut est) = (null_mut(), null_mut(), null_mut(), null_mut());
    unsafe {
        ok(phri_controller_new(arm, &o, &mut ctl));
        ok(phri_plant_new(arm, 1e-3, 0, &mut plant));
        ok(phri_observer_new(
            arm,
            PhriPerJoint {
                values: null(),
                len: 0,
            },
            1e-3,
            &mut obs,
        ));
        ok(phri_estimator_new(arm, null(), &mut est));
    }
    let q0 = vec![0.4; n];
    let zeros = vec![0.0; n];
    unsafe {
        ok(phri_controller_set_reference(
            ctl,
            q0.as_ptr(),
            null(),
            null(),
            n,
        ));
        ok(phri_plant_set_state(plant, q0.as_ptr(), zeros.as_ptr(), n));
        ok(phri_controller_reset(ctl, q0.as_ptr(), zeros.as_ptr(), n));
    }
    let force = PhriPointForce {
        link: n as i64 - 1,
        distance: 0.1,
        force: [0.0, 6.0],
    };
    let (mut q, mut qd, mut tau, mut r) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut bad = vec![0.0; n];
    bad[0] = f64::NAN;
    let huge = vec![1e308; n];
    let mut det = PhriDetection {
        active: 0,
        link: 0,
        contact: 0,
        latched: 0,
        capturing_bias: 0,
        detections: 0,
        has_detection_time: 0,
        detection_time: 0.0,
        time: 0.0,
        steps: 0,
    };
    let mut e = PhriEstimate {
        link: 0,
        force: [0.0; 2],
        normal_force: 0.0,
        distance: 0.0,
        point: [0.0; 2],
        moment: 0.0,
        valid: 0,
        status: 0,
    };
    let mut engaged = 0;
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for k in 0..3000 {
        unsafe {
            ok(phri_plant_state(plant, q.as_mut_ptr(), qd.as_mut_ptr(), n));
            ok(phri_controller_step(
                ctl,
                q.as_ptr(),
                qd.as_ptr(),
                n,
                tau.as_mut_ptr(),
            ));
            ok(phri_controller_detection(ctl, &mut det));
            ok(phri_controller_estimate(ctl, &mut e));
            ok(phri_controller_signal(
                ctl,
                PhriSignal::MomentumResidual as i32,
                r.as_mut_ptr(),
                n,
            ));
            engaged += det.active as usize;
            ok(phri_observer_update(
                obs,
                q.as_ptr(),
                qd.as_ptr(),
                tau.as_ptr(),
                n,
                r.as_mut_ptr(),
            ));
            ok(phri_estimator_update(
                est,
                q.as_ptr(),
                r.as_ptr(),
                n,
                det.link,
                &mut e,
            ));
            let f = if (500..1500).contains(&k) {
                &force as *const _
            } else {
                null()
            };
            ok(phri_plant_step(plant, tau.as_ptr(), n, f));
            // Refused calls record their message without allocating either.
            assert_eq!(
                phri_controller_step(ctl, bad.as_ptr(), qd.as_ptr(), n, tau.as_mut_ptr()),
                PhriStatus::Domain
            );
            assert_eq!(
                phri_controller_step(ctl, q.as_ptr(), qd.as_ptr(), n + 1, tau.as_mut_ptr()),
                PhriStatus::Shape
            );
            let off_link = PhriPointForce {
                link: n as i64,
                ..force
            };
            assert_eq!(
                phri_plant_step(plant, tau.as_ptr(), n, &off_link),
                PhriStatus::Domain
            );
            // A finite torque whose step overflows: refused as a domain error, no allocation.
            assert_eq!(
                phri_plant_step(plant, huge.as_ptr(), n, null()),
                PhriStatus::Domain
            );
        }
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    unsafe {
        phri_controller_destroy(&mut ctl);
        phri_plant_destroy(&mut plant);
        phri_observer_destroy(&mut obs);
        phri_estimator_destroy(&mut est);
    }
    (after - before, engaged)
}

#[test]
fn the_c_step_path_allocates_nothing() {
    COUNTED.with(|c| c.set(true));
    // The counter sees allocations at all (else the test below could not fail).
    let c0 = ALLOCATIONS.load(Ordering::SeqCst);
    std::hint::black_box(vec![1.0f64; 16]);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > c0);

    let l3 = [0.5, 0.4, 0.3];
    let m3 = [8.0, 3.0, 1.0];
    let mut arms = [null_mut(); 2];
    unsafe {
        ok(phri_arm_new_default(&mut arms[0]));
        ok(phri_arm_new_uniform_rods(
            l3.as_ptr(),
            m3.as_ptr(),
            3,
            9.81,
            &mut arms[1],
        ));
    }
    let kc = [0.1];
    let (stiffness, damping, gain) = ([5.0], [2.0], [0.5]);
    for (arm, n) in [(arms[0], 2), (arms[1], 3)] {
        let edits: [(&str, Edit<'_>); 8] = [
            ("none", Box::new(|_| {})),
            ("stop", Box::new(|o| o.reaction = PhriReaction::Stop as i32)),
            (
                "strategy",
                Box::new(|o| {
                    o.reaction = PhriReaction::Strategy as i32;
                    o.kc = per_joint(&kc);
                }),
            ),
            (
                "error strategy",
                Box::new(|o| {
                    o.residual = PhriResidual::Error as i32;
                    o.reaction = PhriReaction::Strategy as i32;
                }),
            ),
            (
                "impedance",
                Box::new(|o| {
                    o.reaction = PhriReaction::Impedance as i32;
                    o.stiffness = per_joint(&stiffness);
                    o.damping = per_joint(&damping);
                }),
            ),
            (
                "reflex, direct estimator",
                Box::new(|o| {
                    o.reaction = PhriReaction::Reflex as i32;
                    o.reflex_gain = per_joint(&gain);
                    o.estimator = PhriEstimatorMethod::Direct as i32;
                }),
            ),
            (
                "disturbance observer, stop",
                Box::new(|o| {
                    o.residual = PhriResidual::Dob as i32;
                    o.reaction = PhriReaction::Stop as i32;
                }),
            ),
            (
                "super-twisting observer",
                Box::new(|o| o.residual = PhriResidual::SuperTwisting as i32),
            ),
        ];
        for (name, edit) in edits {
            let (count, engaged) = allocations_during(arm, n, edit);
            // The solved error-residual strategy yields to the push and releases (tens of
            // ticks engaged); the others stay engaged for most of the 1 s push.
            let least = if name == "error strategy" { 20 } else { 300 };
            assert!(
                engaged > least,
                "n = {n}, {name}: the push must be detected ({engaged} ticks)"
            );
            assert_eq!(count, 0, "n = {n}, {name}: {count} allocations");
        }
    }
    // The arm queries through a workspace made beforehand, refused calls included.
    for (arm, n) in [(arms[0], 2), (arms[1], 3)] {
        let mut ws = null_mut();
        unsafe { ok(phri_arm_workspace_new(arm, &mut ws)) };
        let (mut mm, mut g, mut xy, mut jac) = ([0.0; 9], [0.0; 3], [0.0; 8], [0.0; 9]);
        let bad = [f64::NAN; 3];
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for k in 0..1000 {
            let q = [0.001 * k as f64, 0.6, -0.4];
            unsafe {
                let qp = q.as_ptr();
                ok(phri_arm_mass_matrix_with(
                    arm,
                    ws,
                    qp,
                    n,
                    mm.as_mut_ptr(),
                    n * n,
                ));
                ok(phri_arm_gravity_torque_with(arm, ws, qp, n, g.as_mut_ptr()));
                let xy_len = 2 * (n + 1);
                ok(phri_arm_joint_positions_with(
                    arm,
                    ws,
                    qp,
                    n,
                    xy.as_mut_ptr(),
                    xy_len,
                ));
                ok(phri_arm_point_jacobian_with(
                    arm,
                    ws,
                    qp,
                    n,
                    1,
                    0.2,
                    jac.as_mut_ptr(),
                    3 * n,
                ));
                let s = phri_arm_gravity_torque_with(arm, ws, bad.as_ptr(), n, g.as_mut_ptr());
                assert_eq!(s, PhriStatus::Domain);
            }
        }
        let count = ALLOCATIONS.load(Ordering::SeqCst) - before;
        assert_eq!(
            count, 0,
            "n = {n}, arm queries with a workspace: {count} allocations"
        );
        // The plain queries allocate (else the count above could not tell the two apart).
        let q = [0.1, 0.6, -0.4];
        unsafe {
            ok(phri_arm_mass_matrix(
                arm,
                q.as_ptr(),
                n,
                mm.as_mut_ptr(),
                n * n,
            ))
        };
        assert!(ALLOCATIONS.load(Ordering::SeqCst) > before);
        unsafe { phri_arm_workspace_destroy(&mut ws) };
    }
    unsafe {
        phri_arm_destroy(&mut arms[0]);
        phri_arm_destroy(&mut arms[1]);
    }
}
