//! The native limit: a safe wrapper around `native/cycle2.c`, phri's two-link cycle and
//! closed loop written by hand in plain C (built at -O3 by `build.rs`).
//!
//! The criterion benchmarks (`benches/core.rs`, group `native_limit`) time it beside phri's
//! own cycle and closed loop; the tests below check that it computes what phri computes, to
//! 1e-15 relative, on a recorded contact.

use phri_core::{ControllerConfig, PlanarArm};

/// Values per tick of [`NativeCycle2::replay`]: tau (2), r_momentum (2), r_error (2),
/// est_force (2), est_distance, est_moment.
pub const OUT: usize = 10;

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
struct Params {
    l0: f64,
    l1: f64,
    gravity: f64,
    d01: f64,
    g_coef: [f64; 2],
    diag: [f64; 2],
    dt: f64,
    kp: [f64; 2],
    kd: [f64; 2],
    observer_gain: [f64; 2],
    threshold: [f64; 2],
    release: [f64; 2],
    torque_limit: [f64; 2],
    q_d: [f64; 2],
    qd_d: [f64; 2],
    qdd_d: [f64; 2],
    estimator_gain: f64,
    min_force: f64,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
struct State {
    p0: [f64; 2],
    integral: [f64; 2],
    r: [f64; 2],
    beta_prev: [f64; 2],
    r_err: [f64; 2],
    residual: [f64; 2],
    bias: [f64; 2],
    tau: [f64; 2],
    steps: u64,
    active: i32,
    link: i32,
    last_link: i32,
    detections: u64,
    onset_step: i64,
    d_hat: f64,
    est_valid: i32,
    est_force: [f64; 2],
    est_normal: f64,
    est_distance: f64,
    est_moment: f64,
    est_point: [f64; 2],
}

unsafe extern "C" {
    fn phri_c_params_init(
        p: *mut Params,
        lengths: *const f64,
        masses: *const f64,
        com: *const f64,
        inertias: *const f64,
        gravity: f64,
    );
    fn phri_c_reset(p: *const Params, s: *mut State, q: *const f64, qd: *const f64);
    fn phri_c_step(p: *const Params, s: *mut State, q: *const f64, qd: *const f64);
    fn phri_c_replay(
        p: *const Params,
        s: *mut State,
        q: *const f64,
        qd: *const f64,
        steps: usize,
        out: *mut f64,
    );
    fn phri_c_closed_loop(
        p: *const Params,
        s: *mut State,
        x: *mut f64,
        forces: *const f64,
        steps: usize,
        link: i32,
        dist: f64,
        euler: i32,
        q_log: *mut f64,
    ) -> std::ffi::c_long;
}

/// The C cycle for a two-link arm with the settings of a phri controller (momentum residual,
/// no reaction, adaptive estimator, a fixed reference, torque limits).
#[derive(Debug, Clone)]
pub struct NativeCycle2 {
    params: Params,
    state: State,
}

impl NativeCycle2 {
    /// The C cycle for `arm` (2 links) with `cfg`'s gains, thresholds, limits and estimator
    /// and the fixed reference `q_d`. None if `arm` is not a two-link arm.
    pub fn new(arm: &PlanarArm, cfg: &ControllerConfig, q_d: [f64; 2]) -> Option<Self> {
        if arm.n() != 2 {
            return None;
        }
        let mut params = Params::default();
        // SAFETY: every pointer is to two readable f64 (the arm has 2 links) or to `params`.
        unsafe {
            phri_c_params_init(
                &mut params,
                arm.lengths().as_ptr(),
                arm.masses().as_ptr(),
                arm.com().as_ptr(),
                arm.inertias().as_ptr(),
                arm.gravity(),
            );
        }
        let two = |v: &[f64]| [v[0], v[1]];
        params.dt = cfg.dt;
        params.kp = two(&cfg.kp);
        params.kd = two(&cfg.kd);
        params.observer_gain = two(&cfg.observer_gain);
        params.threshold = two(&cfg.detector.threshold);
        params.release = two(&cfg.detector.release);
        params.torque_limit = cfg.torque_limit.as_deref().map_or([f64::INFINITY; 2], two);
        params.q_d = q_d;
        params.estimator_gain = cfg.estimator.gain;
        params.min_force = cfg.estimator.min_force;
        Some(Self {
            params,
            state: State::default(),
        })
    }

    /// Starts over at (q, qd).
    pub fn reset(&mut self, q: [f64; 2], qd: [f64; 2]) {
        // SAFETY: valid params and state; q and qd hold two f64.
        unsafe { phri_c_reset(&self.params, &mut self.state, q.as_ptr(), qd.as_ptr()) }
    }

    /// One tick; returns the saturated torque (N·m).
    #[inline]
    pub fn step(&mut self, q: &[f64; 2], qd: &[f64; 2]) -> [f64; 2] {
        // SAFETY: valid params and state; q and qd hold two f64.
        unsafe { phri_c_step(&self.params, &mut self.state, q.as_ptr(), qd.as_ptr()) }
        self.state.tau
    }

    /// The cycle on recorded states (row-major T×2); [`OUT`] values per tick into `out`
    /// (T×OUT) when given.
    pub fn replay(&mut self, q: &[f64], qd: &[f64], out: Option<&mut [f64]>) {
        let steps = q.len() / 2;
        assert!(qd.len() == q.len() && q.len() == 2 * steps);
        let out = match out {
            Some(o) => {
                assert!(o.len() >= OUT * steps);
                o.as_mut_ptr()
            }
            None => std::ptr::null_mut(),
        };
        // SAFETY: q and qd hold 2·steps values, out OUT·steps or is null.
        unsafe {
            phri_c_replay(
                &self.params,
                &mut self.state,
                q.as_ptr(),
                qd.as_ptr(),
                steps,
                out,
            )
        }
    }

    /// The cycle in closed loop with the exact plant from `x = (q0, q1, qd0, qd1)` for one
    /// tick per row of `forces` (T×2, base frame, N) applied at `distance` on `link`; the
    /// controller first starts over at the initial state. Returns the ticks done (fewer if the
    /// plant state became non-finite); q per tick into `q_log` (T×2) when given.
    pub fn closed_loop(
        &mut self,
        x: &mut [f64; 4],
        forces: &[f64],
        link: usize,
        distance: f64,
        euler: bool,
        q_log: Option<&mut [f64]>,
    ) -> usize {
        let steps = forces.len() / 2;
        assert!(link < 2);
        let q_log = match q_log {
            Some(o) => {
                assert!(o.len() >= 2 * steps);
                o.as_mut_ptr()
            }
            None => std::ptr::null_mut(),
        };
        self.reset([x[0], x[1]], [x[2], x[3]]);
        // SAFETY: x holds 4 values, forces 2·steps, q_log 2·steps or is null.
        let done = unsafe {
            phri_c_closed_loop(
                &self.params,
                &mut self.state,
                x.as_mut_ptr(),
                forces.as_ptr(),
                steps,
                link as i32,
                distance,
                i32::from(euler),
                q_log,
            )
        };
        done as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use phri_core::{
        ContactInput, Controller, ControllerConfig, Integrator, Plant, ResidualKind,
        run_closed_loop,
    };

    /// The paper's robot at (0, 0.6) pushed on link 1 with a seeded noisy force for 0.1–0.6 s.
    fn scenario() -> (PlanarArm, ControllerConfig, [f64; 2], Vec<f64>) {
        let arm = PlanarArm::default_robot();
        let mut cfg = ControllerConfig::paper(&arm, ResidualKind::Momentum, &[0.2]).unwrap();
        // The references release at the threshold at once (no hysteresis, no release delay).
        cfg.detector = phri_core::DetectorConfig::try_new(2, &[0.2], Some(&[0.2]), None)
            .and_then(|d| d.with_release_delay(0.0))
            .unwrap();
        let q_d = [0.0, 0.6];
        let mut seed = 0x5eed_u64;
        let mut noise = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.6
        };
        let th: f64 = 0.6;
        let forces: Vec<f64> = (0..1000)
            .flat_map(|k| {
                let on = (100..600).contains(&k);
                let f = [10.0 * th.sin() + noise(), -10.0 * th.cos() + noise()];
                if on { f } else { [0.0, 0.0] }
            })
            .collect();
        (arm, cfg, q_d, forces)
    }

    fn phri_run(integrator: Integrator) -> (phri_core::ClosedLoopLog, Vec<f64>) {
        let (arm, cfg, q_d, forces) = scenario();
        let mut ctl = Controller::try_new(&arm, cfg).unwrap();
        ctl.set_reference(&q_d, None, None).unwrap();
        let mut plant = Plant::with_integrator(&arm, 1e-3, integrator).unwrap();
        plant.set_state(&q_d, &[0.0, 0.0]).unwrap();
        let contact = ContactInput::Table {
            link: 1,
            distance: 0.3,
            forces: &forces,
        };
        let log = run_closed_loop(&mut ctl, &mut plant, 1000, contact, true, true).unwrap();
        assert!(
            log.active.iter().filter(|&&a| a).count() > 300,
            "a contact is detected"
        );
        (log, forces)
    }

    /// max |a − b| / (1 + |b|).
    fn worst(a: &[f64], b: &[f64]) -> f64 {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).fold(0.0, |m, (x, y)| {
            f64::max(m, (x - y).abs() / (1.0 + y.abs()))
        })
    }

    #[test]
    fn the_c_cycle_computes_what_phri_computes() {
        let (log, _) = phri_run(Integrator::Rk4);
        let (arm, cfg, q_d, _) = scenario();
        let mut c = NativeCycle2::new(&arm, &cfg, q_d).unwrap();
        c.reset([log.q[0], log.q[1]], [log.qd[0], log.qd[1]]);
        let mut out = vec![0.0; OUT * log.steps];
        c.replay(&log.q, &log.qd, Some(&mut out));
        let columns: [(&[f64], usize, usize); 6] = [
            (&log.tau, 0, 2),
            (&log.r_momentum, 2, 2),
            (&log.r_error, 4, 2),
            (&log.est_force, 6, 2),
            (&log.est_distance, 8, 1),
            (&log.est_moment, 9, 1),
        ];
        for (reference, first, width) in columns {
            let ours: Vec<f64> = (0..log.steps)
                .flat_map(|k| out[OUT * k + first..OUT * k + first + width].to_vec())
                .collect();
            let err = worst(&ours, reference);
            assert!(err <= 1e-15, "column {first}: {err:e}");
        }
    }

    #[test]
    fn the_c_closed_loops_compute_what_phri_computes() {
        for (integrator, euler) in [
            (Integrator::Rk4, false),
            (Integrator::SemiImplicitEuler, true),
        ] {
            let (log, forces) = phri_run(integrator);
            let (arm, cfg, q_d, _) = scenario();
            let mut c = NativeCycle2::new(&arm, &cfg, q_d).unwrap();
            let mut x = [q_d[0], q_d[1], 0.0, 0.0];
            let mut q_log = vec![0.0; forces.len()];
            let done = c.closed_loop(&mut x, &forces, 1, 0.3, euler, Some(&mut q_log));
            assert_eq!(done, 1000);
            let err = worst(&q_log, &log.q);
            assert!(err <= 1e-15, "{integrator:?}: {err:e}");
        }
    }
}
