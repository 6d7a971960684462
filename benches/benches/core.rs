//! Criterion benchmarks of phri-core: the dynamics terms and the plant (n = 2, the paper's
//! robot, and n = 7, a seeded 7-link arm under gravity), and the 1 kHz path: one momentum-observer
//! update, one contact-estimator update, one full controller cycle, and one closed-loop cycle
//! with the plant step.
//!
//! Two forms of the dynamics terms:
//! - `validated`: the allocating, input-checking API the Python binding calls
//!   (`mass_matrix`, `coriolis_matrix`, `gravity_torque`);
//! - `hot_path`: the allocation-free forms a 1 kHz loop uses, reading the kinematics left in a
//!   reusable `Workspace` (`update_kinematics` followed by `mass_matrix_into`,
//!   `coriolis_products`, `gravity_into`, `mass_times`), so each measurement includes the
//!   kinematics it needs.
//!
//! The 1 kHz path is measured on a recorded closed-loop run (the controller of
//! [`ControllerConfig::paper`] with the momentum residual and no reaction, the exact plant, a
//! constant push on the last link from t = 0), replayed state by state: every branch is the one
//! a real contact takes (collision detected on the last link, estimate valid). At the end of
//! the recording the replay starts over with a `reset` (once per 1000 steps). n = 2 is the
//! paper's robot at the experiment pose (0, 0.6); n = 3, 7, 20, 50 are seeded arms of uniform rods
//! under gravity, without torque limits.
//!
//! Inputs are drawn from a fixed-seed generator, so every run measures the same numbers.
//! `cargo bench -p phri-benches` (add `-- --quick` for a fast look, `-- controller` to run one
//! group).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use phri_benches::NativeCycle2;
use phri_core::{
    ContactEstimator, ContactInput, Controller, ControllerConfig, Integrator, MomentumObserver,
    ObserverCore, PlanarArm, Plant, PointForce, ResidualKind, Workspace, run_closed_loop,
};

/// SplitMix64: a tiny deterministic generator (no dependency, same numbers on every machine).
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }
    fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// One benchmark case: an arm, a state and a vector to multiply by M.
struct Case {
    arm: PlanarArm,
    q: Vec<f64>,
    qd: Vec<f64>,
    x: Vec<f64>,
}

fn case(n: usize) -> Case {
    let mut rng = SplitMix64(0x5EED_0000 + n as u64);
    let arm = if n == 2 {
        PlanarArm::default_robot()
    } else {
        let lengths = rng.vec(n, 0.1, 0.5);
        let masses = rng.vec(n, 0.5, 8.0);
        PlanarArm::uniform_rods(&lengths, &masses, 9.81).expect("valid bench arm")
    };
    Case {
        q: rng.vec(n, -std::f64::consts::PI, std::f64::consts::PI),
        qd: rng.vec(n, -2.0, 2.0),
        x: rng.vec(n, -5.0, 5.0),
        arm,
    }
}

const SIZES: [usize; 2] = [2, 7];

fn mass_matrix(c: &mut Criterion) {
    let mut group = c.benchmark_group("mass_matrix");
    for n in SIZES {
        let Case { arm, q, .. } = case(n);
        group.bench_with_input(BenchmarkId::new("validated", n), &n, |b, _| {
            b.iter(|| arm.mass_matrix(black_box(&q)).unwrap())
        });
        let mut ws = Workspace::new(&arm);
        let mut out = vec![0.0; n * n];
        group.bench_with_input(BenchmarkId::new("hot_path", n), &n, |b, _| {
            b.iter(|| {
                arm.update_kinematics(black_box(&q), &mut ws);
                arm.mass_matrix_into(black_box(&q), &mut ws, &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn coriolis(c: &mut Criterion) {
    let mut group = c.benchmark_group("coriolis");
    for n in SIZES {
        let Case { arm, q, qd, .. } = case(n);
        group.bench_with_input(BenchmarkId::new("validated_matrix", n), &n, |b, _| {
            b.iter(|| arm.coriolis_matrix(black_box(&q), black_box(&qd)).unwrap())
        });
        let mut ws = Workspace::new(&arm);
        let (mut c_qd, mut ct_qd) = (vec![0.0; n], vec![0.0; n]);
        group.bench_with_input(BenchmarkId::new("hot_path_products", n), &n, |b, _| {
            b.iter(|| {
                arm.update_kinematics(black_box(&q), &mut ws);
                arm.coriolis_products(&mut ws, black_box(&qd), &mut c_qd, &mut ct_qd);
                black_box((&c_qd, &ct_qd));
            })
        });
    }
    group.finish();
}

fn gravity(c: &mut Criterion) {
    let mut group = c.benchmark_group("gravity");
    for n in SIZES {
        let Case { arm, q, .. } = case(n);
        group.bench_with_input(BenchmarkId::new("validated", n), &n, |b, _| {
            b.iter(|| arm.gravity_torque(black_box(&q)).unwrap())
        });
        let mut ws = Workspace::new(&arm);
        let mut out = vec![0.0; n];
        group.bench_with_input(BenchmarkId::new("hot_path", n), &n, |b, _| {
            b.iter(|| {
                arm.update_kinematics(black_box(&q), &mut ws);
                arm.gravity_into(&ws, &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn mass_times(c: &mut Criterion) {
    let mut group = c.benchmark_group("mass_times");
    for n in SIZES {
        let Case { arm, q, x, .. } = case(n);
        let mut ws = Workspace::new(&arm);
        let mut out = vec![0.0; n];
        group.bench_with_input(BenchmarkId::new("hot_path", n), &n, |b, _| {
            b.iter(|| {
                arm.update_kinematics(black_box(&q), &mut ws);
                arm.mass_times(&mut ws, black_box(&x), &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn plant_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("plant_step");
    for n in SIZES {
        let Case { arm, q, qd, .. } = case(n);
        // No torque and a constant (conservative) force: the energy is conserved, so the motion
        // stays bounded over the millions of iterations a measurement takes.
        let tau = vec![0.0; n];
        let mut plant = Plant::try_new(&arm, 1e-3).unwrap();
        plant.set_state(&q, &qd).unwrap();
        group.bench_with_input(BenchmarkId::new("step", n), &n, |b, _| {
            b.iter(|| plant.step(black_box(&tau), None).unwrap())
        });
        let link = n as i64 - 1;
        let force = PointForce::try_new(&arm, link, 0.5 * arm.lengths()[n - 1], [2.0, -3.0]);
        let force = force.unwrap();
        plant.set_state(&q, &qd).unwrap();
        group.bench_with_input(BenchmarkId::new("step_with_force", n), &n, |b, _| {
            b.iter(|| {
                plant
                    .step(black_box(&tau), Some(black_box(&force)))
                    .unwrap()
            })
        });
    }
    group.finish();
}

/// Ticks in a recording (1 s at 1 kHz).
const RECORD_STEPS: usize = 1000;
/// Sizes of the full-cycle scaling benchmark.
const CYCLE_SIZES: [usize; 5] = [2, 3, 7, 20, 50];

/// A recorded closed-loop run: the arm, the controller settings, the push and every state the
/// controller saw (row-major `RECORD_STEPS × n`).
struct Recording {
    n: usize,
    arm: PlanarArm,
    cfg: ControllerConfig,
    q_d: Vec<f64>,
    force: PointForce,
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
    r: Vec<f64>,
}

impl Recording {
    fn row<'a>(&self, v: &'a [f64], k: usize) -> &'a [f64] {
        &v[k * self.n..(k + 1) * self.n]
    }

    /// A controller at the recording's settings and reference, reset at its first state.
    fn controller(&self) -> Controller {
        let mut ctl = Controller::try_new(&self.arm, self.cfg.clone()).unwrap();
        ctl.set_reference(&self.q_d, None, None).unwrap();
        ctl.reset(self.row(&self.q, 0), self.row(&self.qd, 0))
            .unwrap();
        ctl
    }
}

/// The paper's controller (K_P, K_D, K_I = 200, adaptive estimator) with the momentum residual,
/// no reaction, a 0.2 N·m threshold released at the threshold at once (what the C reference
/// implements); torque limits only on the 2-link robot.
fn controller_config(arm: &PlanarArm) -> ControllerConfig {
    let mut cfg = ControllerConfig::paper(arm, ResidualKind::Momentum, &[0.2]).unwrap();
    cfg.detector = phri_core::DetectorConfig::try_new(arm.n(), &[0.2], Some(&[0.2]), None)
        .and_then(|d| d.with_release_delay(0.0))
        .unwrap();
    if arm.n() != 2 {
        cfg.torque_limit = None;
    }
    cfg
}

fn record(n: usize) -> Recording {
    let (arm, q_d, force) = if n == 2 {
        // The paper's robot and pose, a 10 N push normal to link 1 at 0.3 m.
        let arm = PlanarArm::default_robot();
        let q_d = vec![0.0, 0.6];
        let th: f64 = 0.6;
        let force = PointForce::try_new(&arm, 1, 0.3, [10.0 * th.sin(), -10.0 * th.cos()]);
        (arm, q_d, force.unwrap())
    } else {
        // A 10 N push normal to the last link at 60 % of its length.
        let Case { arm, q, .. } = case(n);
        let d = 0.6 * arm.lengths()[n - 1];
        let th: f64 = q.iter().sum();
        let f = [10.0 * th.sin(), -10.0 * th.cos()];
        let force = PointForce::try_new(&arm, n as i64 - 1, d, f).unwrap();
        (arm, q, force)
    };
    let cfg = controller_config(&arm);
    let mut ctl = Controller::try_new(&arm, cfg.clone()).unwrap();
    ctl.set_reference(&q_d, None, None).unwrap();
    let mut plant = Plant::try_new(&arm, cfg.dt).unwrap();
    plant.set_state(&q_d, &vec![0.0; n]).unwrap();
    let contact = ContactInput::Window {
        force,
        t_on: 0.0,
        t_off: f64::INFINITY,
    };
    let log = run_closed_loop(&mut ctl, &mut plant, RECORD_STEPS, contact, true, true).unwrap();
    assert!(
        log.active[RECORD_STEPS / 10..].iter().all(|&a| a),
        "n = {n}: the push must be detected"
    );
    assert!(
        log.link[RECORD_STEPS / 10..]
            .iter()
            .all(|&l| l == n as i64 - 1),
        "n = {n}: the push must be isolated on the last link"
    );
    let rec = Recording {
        n,
        arm,
        cfg,
        q_d,
        force,
        q: log.q,
        qd: log.qd,
        tau: log.tau,
        r: log.r_momentum,
    };
    // The replay reproduces the run: the benchmark measures the path the real loop takes.
    let mut ctl = rec.controller();
    for k in 0..RECORD_STEPS {
        ctl.step_unchecked(rec.row(&rec.q, k), rec.row(&rec.qd, k));
        assert_eq!(ctl.torque(), rec.row(&rec.tau, k), "n = {n}, tick {k}");
    }
    rec
}

fn observer(c: &mut Criterion) {
    let mut group = c.benchmark_group("observer_update");
    let rec = record(2);
    let n = rec.n;
    let gain = &rec.cfg.observer_gain;
    // What `phri.MomentumObserver.update` runs: validation, kinematics, terms, integration.
    let mut obs = MomentumObserver::try_new(&rec.arm, gain, rec.cfg.dt).unwrap();
    let mut k = 0;
    group.bench_with_input(BenchmarkId::new("validated", n), &n, |b, _| {
        b.iter(|| {
            if k == RECORD_STEPS {
                k = 1;
            }
            let tau = rec.row(&rec.tau, k - usize::from(k > 0));
            let r = obs.update(
                black_box(rec.row(&rec.q, k)),
                black_box(rec.row(&rec.qd, k)),
                black_box(tau),
            );
            k += 1;
            r.unwrap()[0]
        })
    });
    // The hot path: kinematics, M qd, C qd, Cᵀ qd, g, and the trapezoid update.
    let mut core = ObserverCore::try_new(&rec.arm, gain, rec.cfg.dt).unwrap();
    let mut ws = Workspace::new(&rec.arm);
    rec.arm.update_kinematics(rec.row(&rec.q, 0), &mut ws);
    core.reset(&rec.arm, &mut ws, rec.row(&rec.qd, 0));
    let mut k = 1;
    group.bench_with_input(BenchmarkId::new("hot_path", n), &n, |b, _| {
        b.iter(|| {
            if k == RECORD_STEPS {
                k = 1;
            }
            rec.arm
                .update_kinematics(black_box(rec.row(&rec.q, k)), &mut ws);
            core.update(
                &rec.arm,
                &mut ws,
                black_box(rec.row(&rec.qd, k)),
                black_box(rec.row(&rec.tau, k - 1)),
            );
            k += 1;
            core.residual()[0]
        })
    });
    group.finish();
}

fn estimator(c: &mut Criterion) {
    let mut group = c.benchmark_group("estimator_update");
    let rec = record(2);
    let n = rec.n;
    let link = n - 1;
    // The recorded contact: from tick 100 on the residual is a settled push on link 1.
    let first = RECORD_STEPS / 10;
    let mut est = ContactEstimator::try_new(&rec.arm, rec.cfg.estimator).unwrap();
    let mut k = first;
    group.bench_with_input(BenchmarkId::new("validated", n), &n, |b, _| {
        b.iter(|| {
            if k == RECORD_STEPS {
                k = first;
            }
            let e = est.update(
                black_box(rec.row(&rec.q, k)),
                black_box(rec.row(&rec.r, k)),
                Some(link as i64),
            );
            k += 1;
            e.unwrap().distance
        })
    });
    let mut est = ContactEstimator::try_new(&rec.arm, rec.cfg.estimator).unwrap();
    let mut ws = Workspace::new(&rec.arm);
    let mut k = first;
    group.bench_with_input(BenchmarkId::new("hot_path", n), &n, |b, _| {
        b.iter(|| {
            if k == RECORD_STEPS {
                k = first;
            }
            rec.arm
                .update_kinematics(black_box(rec.row(&rec.q, k)), &mut ws);
            let e = est.update_with_kinematics(&ws, black_box(rec.row(&rec.r, k)), Some(link));
            k += 1;
            e.distance
        })
    });
    group.finish();
}

fn controller_cycle(c: &mut Criterion) {
    let mut group = c.benchmark_group("controller_cycle");
    for n in CYCLE_SIZES {
        let rec = record(n);
        // The whole tick: kinematics, M qd, C qd, Cᵀ qd, g, observer, error residual,
        // detection, contact estimate, computed torque, saturation.
        let mut ctl = rec.controller();
        let mut k = 0;
        group.bench_with_input(BenchmarkId::new("step_unchecked", n), &n, |b, _| {
            b.iter(|| {
                if k == RECORD_STEPS {
                    k = 0;
                    ctl.reset(rec.row(&rec.q, 0), rec.row(&rec.qd, 0)).unwrap();
                }
                ctl.step_unchecked(
                    black_box(rec.row(&rec.q, k)),
                    black_box(rec.row(&rec.qd, k)),
                );
                k += 1;
                ctl.torque()[0]
            })
        });
        if n == 2 {
            // With the input checks of `step` (what the Python binding calls).
            let mut ctl = rec.controller();
            let mut k = 0;
            group.bench_with_input(BenchmarkId::new("step_validated", n), &n, |b, _| {
                b.iter(|| {
                    if k == RECORD_STEPS {
                        k = 0;
                        ctl.reset(rec.row(&rec.q, 0), rec.row(&rec.qd, 0)).unwrap();
                    }
                    let tau = ctl.step(
                        black_box(rec.row(&rec.q, k)),
                        black_box(rec.row(&rec.qd, k)),
                    );
                    k += 1;
                    tau.unwrap()[0]
                })
            });
        }
    }
    group.finish();
}

/// `steps` rows of the recording's constant push, for a force table (`ContactInput::Table`, what
/// `phri.simulate(forces=...)` passes, and what the C reference reads).
fn push_table(rec: &Recording, steps: usize) -> Vec<f64> {
    rec.force.force.repeat(steps)
}

fn closed_loop(c: &mut Criterion) {
    let mut group = c.benchmark_group("closed_loop");
    for n in SIZES {
        let rec = record(n);
        for integrator in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
            if n != 2 && integrator != Integrator::Rk4 {
                continue;
            }
            // One controller tick and one plant step with the push, per iteration: `iters`
            // consecutive ticks of `run_closed_loop` (no log) in one call, so its per-call
            // set-up (checks, three n-vectors) is amortized. The push holds the arm still in
            // contact.
            let mut ctl = rec.controller();
            let mut plant = Plant::with_integrator(&rec.arm, rec.cfg.dt, integrator).unwrap();
            plant
                .set_state(rec.row(&rec.q, 0), rec.row(&rec.qd, 0))
                .unwrap();
            let id = match integrator {
                Integrator::Rk4 => "cycle_plus_plant",
                Integrator::SemiImplicitEuler => "cycle_plus_euler_plant",
            };
            group.bench_with_input(BenchmarkId::new(id, n), &n, |b, _| {
                b.iter_custom(|iters| {
                    let forces = push_table(&rec, iters as usize);
                    let contact = ContactInput::Table {
                        link: rec.force.link,
                        distance: rec.force.distance,
                        forces: &forces,
                    };
                    let start = std::time::Instant::now();
                    let log = run_closed_loop(
                        &mut ctl,
                        &mut plant,
                        black_box(iters as usize),
                        contact,
                        false,
                        false,
                    );
                    let elapsed = start.elapsed();
                    black_box(log.unwrap());
                    elapsed
                })
            });
        }
    }
    group.finish();
}

/// The native limit: the same two-link cycle and closed loops in plain C at -O3
/// (`benches/native/cycle2.c`), on the same recording and push as `controller_cycle/*/2` and
/// `closed_loop/*/2`, so that each phri figure has its C counterpart in the same run.
fn native_limit(c: &mut Criterion) {
    let mut group = c.benchmark_group("native_limit");
    let rec = record(2);
    let q_d = [rec.q_d[0], rec.q_d[1]];
    let mut cycle = NativeCycle2::new(&rec.arm, &rec.cfg, q_d).unwrap();
    let row2 = |v: &[f64], k: usize| [v[2 * k], v[2 * k + 1]];
    cycle.reset(row2(&rec.q, 0), row2(&rec.qd, 0));
    let mut k = 0;
    group.bench_function(BenchmarkId::new("c_cycle", 2), |b| {
        b.iter(|| {
            if k == RECORD_STEPS {
                k = 0;
                cycle.reset(row2(&rec.q, 0), row2(&rec.qd, 0));
            }
            let tau = cycle.step(black_box(&row2(&rec.q, k)), black_box(&row2(&rec.qd, k)));
            k += 1;
            tau[0]
        })
    });
    for (id, euler) in [
        ("c_cycle_plus_plant", false),
        ("c_cycle_plus_euler_plant", true),
    ] {
        let mut c_loop = NativeCycle2::new(&rec.arm, &rec.cfg, q_d).unwrap();
        let mut x = [rec.q[0], rec.q[1], rec.qd[0], rec.qd[1]];
        group.bench_function(BenchmarkId::new(id, 2), |b| {
            b.iter_custom(|iters| {
                let forces = push_table(&rec, iters as usize);
                let start = std::time::Instant::now();
                let done = c_loop.closed_loop(
                    &mut x,
                    black_box(&forces),
                    1,
                    rec.force.distance,
                    euler,
                    None,
                );
                let elapsed = start.elapsed();
                assert_eq!(done, iters as usize);
                elapsed
            })
        });
    }
    group.finish();
}

fn config() -> Criterion {
    // Each routine takes nanoseconds to a microsecond: short windows give tight intervals.
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = mass_matrix, coriolis, gravity, mass_times, plant_step, observer, estimator,
        controller_cycle, closed_loop, native_limit
}
criterion_main!(benches);
