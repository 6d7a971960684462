//! The per-step path allocates nothing after construction: a counting global allocator around
//! thousands of controller and plant steps (with detection, estimation and each reaction
//! engaged) must see zero allocations. Its own test binary, since the allocator is global.

// A counting allocator needs `unsafe impl GlobalAlloc`; this test binary is the only unsafe code.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use phri_core::{
    Controller, ControllerConfig, DetectorConfig, EstimatorConfig, EstimatorMethod, PlanarArm,
    Plant, PointForce, Reaction, ResidualKind, Trajectory,
};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_during(
    arm: &PlanarArm,
    residual: ResidualKind,
    reaction: Reaction,
    method: EstimatorMethod,
) -> usize {
    let n = arm.n();
    let mut cfg = ControllerConfig::paper(arm, residual, &[0.3]).unwrap();
    // With every detector option on (contact level, velocity scaling, bias capture).
    cfg.detector = DetectorConfig::try_new(n, &[0.3], Some(&[0.15]), None)
        .and_then(|d| d.with_contact_level(&[0.1]))
        .and_then(|d| d.with_velocity_gain(&[0.05]))
        .unwrap();
    cfg.bias_window = 0.05;
    cfg.reaction = reaction;
    cfg.estimator = EstimatorConfig::try_new(method, 10.0, 1e-3, 0.5, None).unwrap();
    let mut ctl = Controller::try_new(arm, cfg).unwrap();
    ctl.set_trajectory(Trajectory::Sinusoid {
        offset: vec![0.4; n],
        amplitude: vec![0.1; n],
        frequency: vec![0.5; n],
        phase: vec![0.0; n],
    })
    .unwrap();
    let mut plant = Plant::try_new(arm, 1e-3).unwrap();
    let q0 = vec![0.4; n];
    plant.set_state(&q0, &vec![0.0; n]).unwrap();
    ctl.reset(&q0, &vec![0.0; n]).unwrap();
    let force =
        PointForce::try_new(arm, (n - 1) as i64, 0.5 * arm.lengths()[n - 1], [0.0, 6.0]).unwrap();
    let mut q = vec![0.0; n];
    let mut qd = vec![0.0; n];
    let mut tau = vec![0.0; n];
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut engaged = 0;
    for k in 0..3000 {
        q.copy_from_slice(plant.q());
        qd.copy_from_slice(plant.qd());
        ctl.step(&q, &qd).unwrap();
        engaged += ctl.is_active() as usize;
        tau.copy_from_slice(ctl.torque());
        let f = (500..1500).contains(&k).then_some(&force);
        plant.step(&tau, f).unwrap();
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(
        engaged > 300,
        "the contact should be detected ({engaged} ticks)"
    );
    after - before
}

#[test]
fn the_cycle_allocates_nothing() {
    // The counter sees allocations at all (else the test below could not fail).
    let c0 = ALLOCATIONS.load(Ordering::SeqCst);
    std::hint::black_box(vec![1.0f64; 16]);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > c0);

    let arms = [
        PlanarArm::default_robot(),
        PlanarArm::uniform_rods(&[0.5, 0.4, 0.3], &[8.0, 3.0, 1.0], 9.81).unwrap(),
        PlanarArm::uniform_rods(&[0.3; 7], &[2.0; 7], 9.81).unwrap(),
    ];
    for arm in &arms {
        let n = arm.n();
        let reactions = [
            (ResidualKind::Momentum, Reaction::None),
            (ResidualKind::Error, Reaction::Strategy { kc: vec![5.0; n] }),
            (
                ResidualKind::Momentum,
                Reaction::Strategy { kc: vec![0.1; n] },
            ),
            (ResidualKind::Momentum, Reaction::Stop),
            (
                ResidualKind::Momentum,
                Reaction::Impedance {
                    stiffness: vec![5.0; n],
                    damping: vec![2.0; n],
                },
            ),
            (
                ResidualKind::Momentum,
                Reaction::Reflex {
                    gain: vec![0.5; n],
                    duration: 0.05,
                },
            ),
        ];
        for (residual, reaction) in reactions {
            for method in [EstimatorMethod::Adaptive, EstimatorMethod::Direct] {
                let count = allocations_during(arm, residual, reaction.clone(), method);
                assert_eq!(
                    count, 0,
                    "n = {n}, {residual:?}, {reaction:?}, {method:?}: {count} allocations"
                );
            }
        }
    }
}
