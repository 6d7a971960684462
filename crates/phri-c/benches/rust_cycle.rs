//! The Rust cycle measured the way `bench/step_bench.c` measures the tick through the C ABI,
//! for a side-by-side comparison (`bench/compare.sh`): the recorded closed-loop run of
//! criterion's `controller_cycle` benchmark for n = 2 (the default robot at q_d = (0, 0.6)
//! rad, the paper's settings with the momentum residual and a 0.2 N·m threshold, a 10 N push
//! normal to link 1 at 0.3 m from t = 0), replayed state by state; median time per step over
//! batches of 1000 steps (one replay each, its reset included), the first tenth discarded.
//!
//! Short batches make the median robust on a shared machine: a batch takes ~0.1 ms, far less
//! than a scheduler time slice, where each of criterion's samples takes tens of ms.
//!
//! `cargo bench -p phri-c --bench rust_cycle [-- BATCHES]`

use std::hint::black_box;
use std::time::Instant;

use phri_core::{
    ContactInput, Controller, ControllerConfig, PlanarArm, Plant, PointForce, ResidualKind,
    run_closed_loop,
};

const RECORD: usize = 1000;

fn median_per_step(batches: usize, mut batch: impl FnMut()) -> (f64, f64, f64) {
    let mut per_step = Vec::with_capacity(batches);
    for b in 0..batches + batches / 10 {
        let t0 = Instant::now();
        batch();
        if b >= batches / 10 {
            per_step.push(t0.elapsed().as_secs_f64() * 1e9 / RECORD as f64);
        }
    }
    per_step.sort_by(f64::total_cmp);
    let at = |f: f64| per_step[((batches as f64) * f) as usize];
    (at(0.5), at(0.25), at(0.75))
}

fn main() {
    let batches: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(3000);
    let arm = PlanarArm::default_robot();
    let cfg = ControllerConfig::paper(&arm, ResidualKind::Momentum, &[0.2]).unwrap();
    let q_d = [0.0, 0.6];
    let th: f64 = 0.6;
    let force = PointForce::try_new(&arm, 1, 0.3, [10.0 * th.sin(), -10.0 * th.cos()]).unwrap();
    let mut ctl = Controller::try_new(&arm, cfg.clone()).unwrap();
    ctl.set_reference(&q_d, None, None).unwrap();
    let mut plant = Plant::try_new(&arm, cfg.dt).unwrap();
    plant.set_state(&q_d, &[0.0, 0.0]).unwrap();
    let contact = ContactInput::Window {
        force,
        t_on: 0.0,
        t_off: f64::INFINITY,
    };
    let log = run_closed_loop(&mut ctl, &mut plant, RECORD, contact, true, true).unwrap();
    let (q, qd) = (log.q, log.qd);
    let mut ctl = Controller::try_new(&arm, cfg).unwrap();
    ctl.set_reference(&q_d, None, None).unwrap();
    let (q0, qd0) = (q[..2].to_vec(), qd[..2].to_vec());
    let row = |v: &[f64], k: usize| -> [f64; 2] { [v[2 * k], v[2 * k + 1]] };
    ctl.reset(&q0, &qd0).unwrap();
    for k in 0..RECORD {
        let t = ctl.step(&row(&q, k), &row(&qd, k)).unwrap();
        assert_eq!(
            t,
            row(&log.tau, k),
            "the replay reproduces the run (tick {k})"
        );
    }

    let unchecked = median_per_step(batches, || {
        ctl.reset(&q0, &qd0).unwrap();
        for k in 0..RECORD {
            ctl.step_unchecked(black_box(&row(&q, k)), black_box(&row(&qd, k)));
        }
        black_box(ctl.torque()[0]);
    });
    let validated = median_per_step(batches, || {
        ctl.reset(&q0, &qd0).unwrap();
        for k in 0..RECORD {
            let tau = ctl.step(black_box(&row(&q, k)), black_box(&row(&qd, k)));
            black_box(tau.unwrap()[0]);
        }
    });
    for (name, (m, lo, hi)) in [("step_unchecked", unchecked), ("step", validated)] {
        println!(
            "Rust Controller::{name}, n = 2: median {m:.1} ns per step (quartiles {lo:.1}, \
             {hi:.1}; {batches} batches of {RECORD})"
        );
    }
}
