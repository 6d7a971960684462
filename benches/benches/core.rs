//! Criterion benchmarks of the phri-core dynamics and the plant, for n = 2 (the SPEC §7 robot)
//! and n = 7 (a seeded 7-link arm under gravity).
//!
//! Two forms of each term:
//! - `validated`: the allocating, input-checking API the Python binding calls
//!   (`mass_matrix`, `coriolis_matrix`, `gravity_torque`);
//! - `hot_path`: the allocation-free forms a 1 kHz loop uses, reading the kinematics left in a
//!   reusable `Workspace` (`update_kinematics` followed by `mass_matrix_into`,
//!   `coriolis_products`, `gravity_into`, `mass_times`), so each measurement includes the
//!   kinematics it needs.
//!
//! Inputs are drawn from a fixed-seed generator, so every run measures the same numbers.
//! `cargo bench -p phri-benches` (add `-- --quick` for a fast look).

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use phri_core::{PlanarArm, Plant, PointForce, Workspace};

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

fn config() -> Criterion {
    // Each routine takes nanoseconds to a microsecond: short windows give tight intervals.
    Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = mass_matrix, coriolis, gravity, mass_times, plant_step
}
criterion_main!(benches);
