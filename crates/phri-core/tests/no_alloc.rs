//! The per-step path allocates nothing after construction: a counting global allocator around
//! thousands of controller and plant steps (with detection, estimation and each reaction
//! engaged) must see zero allocations, for every size compiled on its own (1 to 8 links) and
//! for the heap-sized code of longer arms, with both plant integrators; and a closed-loop run
//! allocates the same whatever its length. Its own test binary, since the allocator is global.

// A counting allocator needs `unsafe impl GlobalAlloc`; this test binary is the only unsafe code.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use phri_core::{
    AdaptiveLaw, ContactInput, Controller, ControllerConfig, DetectorConfig, EstimatorConfig,
    EstimatorMethod, Integrator, JointFriction, MomentumObserver, ObserverOptions, PlanarArm,
    Plant, PointForce, Reaction, ResidualKind, TorqueSignal, Trajectory, Workspace,
    error_residual_into, run_closed_loop,
};

struct Counting;

thread_local! {
    /// Allocations made by this thread (the test harness runs tests on threads of their own,
    /// so a count per thread sees only the test's own allocations).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: allocations while a thread's locals are torn down are not a test's.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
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

/// A controller with every detector option on, `reaction`, `method` and `friction`, following
/// a sinusoid.
fn controller(
    arm: &PlanarArm,
    residual: ResidualKind,
    reaction: Reaction,
    method: EstimatorMethod,
    law: AdaptiveLaw,
    friction: Option<JointFriction>,
) -> Controller {
    let n = arm.n();
    let mut cfg = ControllerConfig::paper(arm, residual, &[0.3]).unwrap();
    // With every detector option on (contact level, velocity scaling, bias capture).
    cfg.detector = DetectorConfig::try_new(n, &[0.3], Some(&[0.15]), None)
        .and_then(|d| d.with_contact_level(&[0.1]))
        .and_then(|d| d.with_velocity_gain(&[0.05]))
        .unwrap();
    cfg.bias_window = 0.05;
    // The error residual's strategy without the K_D term: its reported estimate then adds the
    // damping force (the reaction filter's default is on).
    cfg.error_kd =
        !(residual == ResidualKind::Error && matches!(reaction, Reaction::Strategy { .. }));
    cfg.reaction = reaction;
    cfg.estimator = EstimatorConfig::try_new(method, 10.0, 1e-3, 0.5, None)
        .unwrap()
        .with_law(law);
    cfg.error_kd = true;
    cfg.friction = friction;
    let mut ctl = Controller::try_new(arm, cfg).unwrap();
    ctl.set_trajectory(Trajectory::Sinusoid {
        offset: vec![0.4; n],
        amplitude: vec![0.1; n],
        frequency: vec![0.5; n],
        phase: vec![0.0; n],
    })
    .unwrap();
    ctl
}

fn allocations_during(
    arm: &PlanarArm,
    residual: ResidualKind,
    reaction: Reaction,
    method: EstimatorMethod,
    law: AdaptiveLaw,
    integrator: Integrator,
    friction: Option<JointFriction>,
) -> usize {
    let n = arm.n();
    let mut ctl = controller(arm, residual, reaction, method, law, friction);
    let mut plant = Plant::with_integrator(arm, 1e-3, integrator).unwrap();
    let q0 = vec![0.4; n];
    plant.set_state(&q0, &vec![0.0; n]).unwrap();
    ctl.reset(&q0, &vec![0.0; n]).unwrap();
    let force =
        PointForce::try_new(arm, (n - 1) as i64, 0.5 * arm.lengths()[n - 1], [0.0, 6.0]).unwrap();
    let mut q = vec![0.0; n];
    let mut qd = vec![0.0; n];
    let mut tau = vec![0.0; n];
    let before = allocations();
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
    let after = allocations();
    assert!(
        engaged > 300,
        "the contact should be detected ({engaged} ticks)"
    );
    after - before
}

/// Allocations of one `run_closed_loop` call of `steps` ticks without a log.
fn allocations_of_run(arm: &PlanarArm, integrator: Integrator, steps: usize) -> usize {
    let n = arm.n();
    let mut ctl = controller(
        arm,
        ResidualKind::Momentum,
        Reaction::Stop,
        EstimatorMethod::Adaptive,
        AdaptiveLaw::Ratio,
        None,
    );
    let mut plant = Plant::with_integrator(arm, 1e-3, integrator).unwrap();
    plant.set_state(&vec![0.4; n], &vec![0.0; n]).unwrap();
    let force =
        PointForce::try_new(arm, (n - 1) as i64, 0.5 * arm.lengths()[n - 1], [0.0, 6.0]).unwrap();
    let contact = ContactInput::Window {
        force,
        t_on: 0.1,
        t_off: f64::INFINITY,
    };
    let before = allocations();
    run_closed_loop(&mut ctl, &mut plant, steps, contact, true, false).unwrap();
    allocations() - before
}

/// Arms of every specialised size (1 to 8 links) and two of the heap-sized code (9, 12).
fn arms() -> Vec<PlanarArm> {
    let mut arms = vec![PlanarArm::default_robot()];
    for n in [1, 3, 4, 5, 6, 7, 8, 9, 12] {
        let lengths: Vec<f64> = (0..n).map(|i| 0.5 - 0.3 * i as f64 / n as f64).collect();
        let masses: Vec<f64> = (0..n).map(|i| 8.0 - 6.0 * i as f64 / n as f64).collect();
        arms.push(PlanarArm::uniform_rods(&lengths, &masses, 9.81).unwrap());
    }
    // Drives take the same per-tick path with one more O(n) term.
    for base in [PlanarArm::default_robot(), arms[2].clone(), arms[9].clone()] {
        let n = base.n();
        let (rotor, ratio) = (vec![1e-4; n], vec![-6.0; n]);
        arms.push(base.with_drives(Some(&rotor), Some(&ratio)).unwrap());
    }
    arms
}

#[test]
fn the_cycle_allocates_nothing() {
    // The counter sees allocations at all (else the test below could not fail).
    let c0 = allocations();
    std::hint::black_box(vec![1.0f64; 16]);
    assert!(allocations() > c0);

    for arm in &arms() {
        let n = arm.n();
        // Half the largest stable K_C of the momentum reaction for this arm.
        // (Without a reaction filter: the filter's default admits a larger one.)
        let kc = 0.5 * phri_core::defaults::max_stable_kc(arm, &[200.0], 1e-3, 0.0);
        let reactions = [
            (ResidualKind::Momentum, Reaction::None),
            (ResidualKind::Error, Reaction::Strategy { kc: vec![5.0; n] }),
            (
                ResidualKind::Momentum,
                Reaction::Strategy { kc: vec![kc; n] },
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
            (ResidualKind::Momentum, Reaction::Brake { rate: 100.0 }),
            (ResidualKind::Error, Reaction::Brake { rate: 100.0 }),
            (
                ResidualKind::Dob,
                Reaction::Reflex {
                    gain: vec![0.5; n],
                    duration: 0.05,
                },
            ),
            (ResidualKind::SuperTwisting, Reaction::Brake { rate: 100.0 }),
        ];
        for (residual, reaction) in reactions {
            for (method, law) in [
                (EstimatorMethod::Adaptive, AdaptiveLaw::Ratio),
                (EstimatorMethod::Adaptive, AdaptiveLaw::Normalised),
                (EstimatorMethod::Direct, AdaptiveLaw::Ratio),
            ] {
                for integrator in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
                    let count = allocations_during(
                        arm,
                        residual,
                        reaction.clone(),
                        method,
                        law,
                        integrator,
                        None,
                    );
                    assert_eq!(
                        count, 0,
                        "n = {n}, {residual:?}, {reaction:?}, {method:?}, {law:?}, \
                         {integrator:?}: {count} allocations"
                    );
                }
            }
        }
    }
}

#[test]
fn a_closed_loop_run_allocates_the_same_whatever_its_length() {
    for arm in &arms() {
        for integrator in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
            let short = allocations_of_run(arm, integrator, 10);
            let long = allocations_of_run(arm, integrator, 2000);
            assert_eq!(short, long, "n = {}, {integrator:?}", arm.n());
        }
    }
}

/// Joint friction with the Stribeck term on `n` joints.
fn friction(n: usize) -> JointFriction {
    JointFriction::try_new(n, &[0.3], &[0.4], &[0.02])
        .and_then(|f| f.with_stribeck(&[0.5], &[0.05]))
        .unwrap()
}

#[test]
fn friction_and_the_torque_conventions_allocate_nothing() {
    for arm in &arms() {
        let n = arm.n();
        // The controller with a friction model (observer and computed-torque feed-forward).
        for (residual, reaction) in [
            (ResidualKind::Momentum, Reaction::None),
            (ResidualKind::Error, Reaction::Strategy { kc: vec![5.0; n] }),
            (ResidualKind::Momentum, Reaction::Stop),
            (ResidualKind::Dob, Reaction::Stop),
            (ResidualKind::SuperTwisting, Reaction::None),
        ] {
            let count = allocations_during(
                arm,
                residual,
                reaction.clone(),
                EstimatorMethod::Adaptive,
                AdaptiveLaw::Ratio,
                Integrator::Rk4,
                Some(friction(n)),
            );
            assert_eq!(
                count, 0,
                "n = {n}, {residual:?}, {reaction:?}: {count} allocations"
            );
        }
        // The observer alone, both torque conventions, friction, irregular periods.
        for torque in [TorqueSignal::Held, TorqueSignal::Sampled] {
            let options = ObserverOptions {
                torque,
                friction: Some(friction(n)),
            };
            let mut obs = MomentumObserver::try_with_options(arm, &[50.0], 1e-3, options).unwrap();
            let (mut q, mut qd, mut tau) = (vec![0.3; n], vec![0.0; n], vec![0.1; n]);
            obs.reset_with_torque(&q, &qd, &tau).unwrap();
            let before = allocations();
            for k in 0..3000 {
                let s = k as f64 * 1e-3;
                q.iter_mut().for_each(|x| *x = 0.3 + 0.2 * s.sin());
                qd.iter_mut().for_each(|x| *x = 0.2 * s.cos());
                tau.iter_mut().for_each(|x| *x = 0.1 * (2.0 * s).cos());
                let dt = 1e-3 * (1.0 + 0.3 * (k % 3) as f64);
                std::hint::black_box(obs.update_dt(&q, &qd, &tau, dt).unwrap());
            }
            let count = allocations() - before;
            assert_eq!(
                count, 0,
                "n = {n}, observer {torque:?}: {count} allocations"
            );
        }
        // The error residual with friction.
        let f = friction(n);
        let mut ws = Workspace::new(arm);
        let (q, qd, q_ref, kp) = (vec![0.3; n], vec![0.2; n], vec![0.25; n], vec![100.0; n]);
        let (mut scratch, mut out) = (vec![0.0; n], vec![0.0; n]);
        arm.update_kinematics(&q, &mut ws);
        let before = allocations();
        for _ in 0..1000 {
            error_residual_into(
                arm,
                &mut ws,
                &q,
                &qd,
                &q_ref,
                &qd,
                &kp,
                None,
                Some(&f),
                &mut scratch,
                &mut out,
            );
            std::hint::black_box(&out);
        }
        let count = allocations() - before;
        assert_eq!(count, 0, "n = {n}, error residual: {count} allocations");
    }
}
