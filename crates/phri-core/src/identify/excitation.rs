//! Exciting trajectories for identification: a finite Fourier series per joint (Swevers,
//! Ganseman, Tükel, De Schutter and Van Brussel, 1997), within joint limits, at rest at both
//! ends, the best-conditioned of several seeded draws.
//!
//! ```text
//! qd_i(t)  = Σ_k a_ik cos(k ω t) + b_ik sin(k ω t)                 (ω = 2π f, k = 1..H)
//! q_i(t)   = q_i0 + Σ_k [a_ik sin(k ω t) − b_ik cos(k ω t)] / (k ω)
//! qdd_i(t) = Σ_k k ω [−a_ik sin(k ω t) + b_ik cos(k ω t)]
//! ```
//!
//! Periodic with period 1/f, so an integer number of periods averages noise and ends where it
//! started. `Σ_k a_ik = 0` makes `qd(0) = 0` and `Σ_k k b_ik = 0` makes `qdd(0) = 0`: the
//! trajectory starts and ends at rest with zero acceleration (so a tracking controller starts
//! without a jump). Each draw takes a, b uniform in [−1, 1], projects them on those two
//! constraints, then scales each joint by the largest factor that keeps its position range,
//! speed and acceleration within the limits, and centres it in its position range. Among the
//! draws the one whose identification regressor (the rows `identify` would use, on the
//! trajectory itself) has the lowest column-scaled condition number is kept.

use nalgebra::DMatrix;

use super::regressor;
use crate::error::{Arg, Error, Result, check_finite, check_positive, expand_per_joint};
use crate::model::arm::PlanarArm;

/// Default base frequency f (Hz): a 10 s period.
pub const DEFAULT_BASE_FREQUENCY: f64 = 0.1;
/// Default number of harmonics H.
pub const DEFAULT_HARMONICS: usize = 5;
/// Default number of seeded draws to choose from.
pub const DEFAULT_CANDIDATES: usize = 20;
/// The most harmonics and draws a trajectory may ask for (`docs/errors.md`): each draw ranks a
/// regressor of ~40 samples per period of the highest harmonic.
pub const MAX_HARMONICS: usize = 1000;
pub const MAX_CANDIDATES: usize = 10_000;

/// Settings of [`fourier_trajectory`]. Limits are one value (every joint) or one per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct FourierConfig {
    /// Base frequency f (Hz, > 0).
    pub base_frequency: f64,
    /// Number of harmonics H (≥ 2: the two rest conditions take two degrees of freedom).
    pub harmonics: usize,
    /// Number of periods (≥ 1).
    pub periods: usize,
    /// Sample period (s); 1/f must be a whole number of samples.
    pub dt: f64,
    /// Joint position limits (rad): lower and upper.
    pub position_min: Vec<f64>,
    pub position_max: Vec<f64>,
    /// Speed limits (rad/s, > 0).
    pub velocity_max: Vec<f64>,
    /// Acceleration limits (rad/s², > 0).
    pub acceleration_max: Vec<f64>,
    /// Number of seeded draws (≥ 1).
    pub candidates: usize,
    pub seed: u64,
    /// Smoothing velocity (rad/s) and minimum speed (rad/s) of the regressor whose condition
    /// number ranks the draws (those `identify` uses by default).
    pub smoothing_velocity: f64,
    pub min_speed: f64,
}

impl FourierConfig {
    /// The defaults with the given limits.
    pub fn new(
        position_min: &[f64],
        position_max: &[f64],
        velocity_max: &[f64],
        acceleration_max: &[f64],
    ) -> Self {
        Self {
            base_frequency: DEFAULT_BASE_FREQUENCY,
            harmonics: DEFAULT_HARMONICS,
            periods: 1,
            dt: crate::defaults::DT,
            position_min: position_min.to_vec(),
            position_max: position_max.to_vec(),
            velocity_max: velocity_max.to_vec(),
            acceleration_max: acceleration_max.to_vec(),
            candidates: DEFAULT_CANDIDATES,
            seed: 0,
            smoothing_velocity: crate::model::friction::DEFAULT_SMOOTHING_VELOCITY,
            min_speed: super::DEFAULT_MIN_SPEED,
        }
    }
}

/// A Fourier-series trajectory and its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct FourierTrajectory {
    pub n: usize,
    pub base_frequency: f64,
    pub harmonics: usize,
    pub periods: usize,
    pub dt: f64,
    /// q_i0 (rad), n values.
    pub offset: Vec<f64>,
    /// a_ik (rad/s), n×H row-major: the cosine coefficients of the velocity.
    pub cos_coef: Vec<f64>,
    /// b_ik (rad/s), n×H row-major: the sine coefficients of the velocity.
    pub sin_coef: Vec<f64>,
    /// Sample times (s), `periods / (f dt) + 1` values from 0 to `periods / f`.
    pub t: Vec<f64>,
    /// q (rad), qd (rad/s), qdd (rad/s²) at the sample times, T×n row-major.
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub qdd: Vec<f64>,
    /// Condition number of the column-scaled identification regressor on the trajectory.
    pub condition_number: f64,
    /// Which draw (0-based) was kept.
    pub candidate: usize,
}

impl FourierTrajectory {
    /// q, qd, qdd (n values each) at time `t` (s), into the three buffers.
    pub fn sample_into(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let h = self.harmonics;
        let w = 2.0 * std::f64::consts::PI * self.base_frequency;
        for i in 0..self.n {
            let (mut p, mut v, mut a) = (self.offset[i], 0.0, 0.0);
            for k in 0..h {
                let kw = (k + 1) as f64 * w;
                let (s, c) = (kw * t).sin_cos();
                let (ak, bk) = (self.cos_coef[i * h + k], self.sin_coef[i * h + k]);
                p += (ak * s - bk * c) / kw;
                v += ak * c + bk * s;
                a += kw * (bk * c - ak * s);
            }
            q[i] = p;
            qd[i] = v;
            qdd[i] = a;
        }
    }
}

/// SplitMix64 (Steele, Lea and Flood 2014): a tiny generator whose stream is fixed forever, so
/// a seed names the same trajectory in every version.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [−1, 1).
    fn symmetric(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64) * (2.0 / (1u64 << 53) as f64) - 1.0
    }
}

/// Projects `a` on `Σ a_k = 0` and `b` on `Σ k b_k = 0` (k = 1..H).
fn project_rest(a: &mut [f64], b: &mut [f64]) {
    let h = a.len();
    let mean = a.iter().sum::<f64>() / h as f64;
    a.iter_mut().for_each(|x| *x -= mean);
    let kb: f64 = b.iter().enumerate().map(|(k, x)| (k + 1) as f64 * x).sum();
    let kk: f64 = (1..=h).map(|k| (k * k) as f64).sum();
    b.iter_mut()
        .enumerate()
        .for_each(|(k, x)| *x -= kb / kk * (k + 1) as f64);
}

/// Condition number of the column-scaled matrix (∞ with a zero column).
fn scaled_condition(data: &[f64], cols: usize) -> f64 {
    let rows = data.len() / cols;
    if rows < cols {
        return f64::INFINITY;
    }
    let mut a = DMatrix::from_row_slice(rows, cols, data);
    for c in 0..cols {
        let norm = a.column(c).norm();
        if !(norm > 0.0) {
            return f64::INFINITY;
        }
        a.column_mut(c).scale_mut(1.0 / norm);
    }
    let s = a.singular_values();
    s.max() / s.min()
}

fn check_config(n: usize, cfg: &FourierConfig) -> Result<[Vec<f64>; 4]> {
    crate::error::check_positive_scalar("base_frequency", cfg.base_frequency)?;
    crate::error::check_positive_scalar("dt", cfg.dt)?;
    if cfg.harmonics < 2 {
        return Err(Error::Invalid {
            arg: "harmonics",
            reason: format!(
                "at least 2 are needed to start and end at rest, got {}",
                cfg.harmonics
            ),
        });
    }
    if cfg.periods < 1 {
        return Err(Error::NotPositive {
            arg: Arg::new("periods"),
            value: 0.0,
        });
    }
    if cfg.candidates < 1 {
        return Err(Error::NotPositive {
            arg: Arg::new("candidates"),
            value: 0.0,
        });
    }
    for (arg, value, limit) in [
        ("harmonics", cfg.harmonics, MAX_HARMONICS),
        ("candidates", cfg.candidates, MAX_CANDIDATES),
    ] {
        if value > limit {
            return Err(Error::TooLarge {
                arg,
                reason: format!("{value} asked, the limit is {limit}"),
            });
        }
    }
    let per_period = 1.0 / (cfg.base_frequency * cfg.dt);
    if !(per_period.is_finite() && per_period >= 1.0) {
        return Err(Error::Invalid {
            arg: "base_frequency",
            reason: format!(
                "the period 1/f = {:?} s holds {per_period:?} samples of dt = {:?} s; it must \
                 hold a finite whole number of them",
                1.0 / cfg.base_frequency,
                cfg.dt
            ),
        });
    }
    // The samples (t, q, qd, qdd) of every period, before anything is allocated.
    let samples = cfg.periods as f64 * per_period.round() + 1.0;
    let bytes = samples * (1 + 3 * n) as f64 * 8.0;
    if !(bytes <= crate::error::MAX_BUFFER_BYTES as f64) {
        return Err(Error::TooLarge {
            arg: "periods",
            reason: format!(
                "{} periods of {} samples need {bytes:e} bytes, the limit is {} bytes",
                cfg.periods,
                per_period.round(),
                crate::error::MAX_BUFFER_BYTES
            ),
        });
    }
    if (per_period - per_period.round()).abs() > 1e-6 * per_period {
        return Err(Error::Invalid {
            arg: "base_frequency",
            reason: format!(
                "the period 1/f = {} s must be a whole number of dt = {} s",
                1.0 / cfg.base_frequency,
                cfg.dt
            ),
        });
    }
    let top = cfg.harmonics as f64 * cfg.base_frequency;
    if !(top * cfg.dt < 0.05) {
        return Err(Error::Invalid {
            arg: "harmonics",
            reason: format!(
                "the highest harmonic, {top} Hz, needs at least 20 samples per period at dt = {} s",
                cfg.dt
            ),
        });
    }
    let lo = expand_per_joint("position_limits", &cfg.position_min, n)?;
    let hi = expand_per_joint("position_limits", &cfg.position_max, n)?;
    check_finite("position_limits", &lo)?;
    check_finite("position_limits", &hi)?;
    if let Some(i) = (0..n).find(|&i| !(hi[i] > lo[i])) {
        return Err(Error::Invalid {
            arg: "position_limits",
            reason: format!(
                "joint {i}: the upper limit {} must be above the lower {}",
                hi[i], lo[i]
            ),
        });
    }
    let v = expand_per_joint("velocity_limits", &cfg.velocity_max, n)?;
    check_positive("velocity_limits", &v)?;
    let a = expand_per_joint("acceleration_limits", &cfg.acceleration_max, n)?;
    check_positive("acceleration_limits", &a)?;
    crate::error::check_positive_scalar("smoothing_velocity", cfg.smoothing_velocity)?;
    if !(cfg.min_speed.is_finite() && cfg.min_speed >= 0.0) {
        return Err(Error::OutOfRange {
            arg: Arg::new("min_speed"),
            value: cfg.min_speed,
            min: 0.0,
            max: f64::INFINITY,
        });
    }
    Ok([lo, hi, v, a])
}

/// The best-conditioned of `cfg.candidates` seeded Fourier trajectories for `arm` (its lengths
/// and gravity set the regressor; see the module docs).
pub fn fourier_trajectory(arm: &PlanarArm, cfg: &FourierConfig) -> Result<FourierTrajectory> {
    let n = arm.n();
    let [lo, hi, vmax, amax] = check_config(n, cfg)?;
    let h = cfg.harmonics;
    let per_period = (1.0 / (cfg.base_frequency * cfg.dt)).round() as usize;
    let steps = cfg.periods * per_period + 1;
    let t: Vec<f64> = (0..steps).map(|j| j as f64 * cfg.dt).collect();
    let layout = super::layout_of(arm, false);
    // Rank the draws on ~40 samples per period of the highest harmonic (one period suffices:
    // the trajectory repeats).
    let stride = (per_period / (40 * h)).max(1);
    let inv_s = vec![1.0 / cfg.smoothing_velocity; n];
    let mut rng = SplitMix64(cfg.seed);
    let mut best: Option<FourierTrajectory> = None;
    for candidate in 0..cfg.candidates {
        let mut traj = FourierTrajectory {
            n,
            base_frequency: cfg.base_frequency,
            harmonics: h,
            periods: cfg.periods,
            dt: cfg.dt,
            offset: vec![0.0; n],
            cos_coef: vec![0.0; n * h],
            sin_coef: vec![0.0; n * h],
            t: Vec::new(),
            q: Vec::new(),
            qd: Vec::new(),
            qdd: Vec::new(),
            condition_number: f64::INFINITY,
            candidate,
        };
        for i in 0..n {
            let (a, b) = (
                &mut traj.cos_coef[i * h..(i + 1) * h],
                &mut traj.sin_coef[i * h..(i + 1) * h],
            );
            a.iter_mut().for_each(|x| *x = rng.symmetric());
            b.iter_mut().for_each(|x| *x = rng.symmetric());
            project_rest(a, b);
        }
        // Unscaled shape over one period, then per-joint scale and centre.
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut range = vec![(f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64); n];
        for &tj in &t[..per_period] {
            traj.sample_into(tj, &mut q, &mut qd, &mut qdd);
            for i in 0..n {
                let r = &mut range[i];
                r.0 = r.0.min(q[i]);
                r.1 = r.1.max(q[i]);
                r.2 = r.2.max(qd[i].abs());
                r.3 = r.3.max(qdd[i].abs());
            }
        }
        for i in 0..n {
            let (qmin, qmax, vpk, apk) = range[i];
            let scale = ((hi[i] - lo[i]) / (qmax - qmin))
                .min(vmax[i] / vpk)
                .min(amax[i] / apk);
            if !scale.is_finite() {
                continue; // a degenerate draw (all-zero coefficients): ranked out below
            }
            for k in 0..h {
                traj.cos_coef[i * h + k] *= scale;
                traj.sin_coef[i * h + k] *= scale;
            }
            traj.offset[i] = 0.5 * (lo[i] + hi[i]) - 0.5 * scale * (qmin + qmax);
        }
        // Rank by the regressor on one period.
        let samples: Vec<usize> = (0..per_period).step_by(stride).collect();
        let (mut qs, mut vs, mut accs) = (
            vec![0.0; samples.len() * n],
            vec![0.0; samples.len() * n],
            vec![0.0; samples.len() * n],
        );
        for (r, &j) in samples.iter().enumerate() {
            let span = r * n..(r + 1) * n;
            traj.sample_into(
                t[j],
                &mut qs[span.clone()],
                &mut vs[span.clone()],
                &mut accs[span],
            );
        }
        let phi = regressor::friction_basis_rows(&vs, n, &inv_s, None);
        let rows = regressor::assemble(
            &layout,
            arm.lengths(),
            arm.gravity(),
            [&qs, &vs, &accs],
            &phi,
            None,
            0..samples.len(),
            cfg.min_speed,
        );
        traj.condition_number = scaled_condition(&rows.data, layout.total());
        if best
            .as_ref()
            .is_none_or(|b| traj.condition_number < b.condition_number)
        {
            best = Some(traj);
        }
    }
    let mut traj = best.expect("at least one candidate");
    if !traj.condition_number.is_finite() {
        return Err(Error::Invalid {
            arg: "seed",
            reason: format!(
                "none of the {} draws excites every parameter; try more candidates",
                cfg.candidates
            ),
        });
    }
    let (mut q, mut qd, mut qdd) = (
        vec![0.0; steps * n],
        vec![0.0; steps * n],
        vec![0.0; steps * n],
    );
    for (j, &tj) in t.iter().enumerate() {
        let span = j * n..(j + 1) * n;
        traj.sample_into(
            tj,
            &mut q[span.clone()],
            &mut qd[span.clone()],
            &mut qdd[span],
        );
    }
    traj.t = t;
    traj.q = q;
    traj.qd = qd;
    traj.qdd = qdd;
    Ok(traj)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stays_within_limits_and_rests_at_both_ends() {
        let arm = PlanarArm::default_robot();
        let mut cfg = FourierConfig::new(&[-1.5, 0.3], &[1.5, 2.6], &[2.5, 3.5], &[15.0, 25.0]);
        cfg.candidates = 5;
        let tr = fourier_trajectory(&arm, &cfg).unwrap();
        let n = 2;
        let steps = tr.t.len();
        assert_eq!(steps, 10_001);
        for j in 0..steps {
            for i in 0..n {
                let q = tr.q[j * n + i];
                assert!(q >= cfg.position_min[i] - 1e-12 && q <= cfg.position_max[i] + 1e-12);
                assert!(tr.qd[j * n + i].abs() <= cfg.velocity_max[i] + 1e-12);
                assert!(tr.qdd[j * n + i].abs() <= cfg.acceleration_max[i] + 1e-12);
            }
        }
        for i in 0..n {
            assert!(tr.qd[i].abs() < 1e-12 && tr.qdd[i].abs() < 1e-12);
            let last = (steps - 1) * n + i;
            assert!(tr.qd[last].abs() < 1e-9 && tr.qdd[last].abs() < 1e-9);
            assert!((tr.q[last] - tr.q[i]).abs() < 1e-9);
        }
        // The velocity is the derivative of the position.
        for j in 1..steps - 1 {
            let d = (tr.q[(j + 1) * n] - tr.q[(j - 1) * n]) / (2.0 * cfg.dt);
            assert!((d - tr.qd[j * n]).abs() < 1e-4);
        }
        assert!(tr.condition_number.is_finite() && tr.condition_number >= 1.0);
    }

    #[test]
    fn the_seed_names_the_trajectory() {
        let arm = PlanarArm::default_robot();
        let mut cfg = FourierConfig::new(&[-1.0], &[1.0], &[2.0], &[10.0]);
        cfg.candidates = 3;
        let a = fourier_trajectory(&arm, &cfg).unwrap();
        let b = fourier_trajectory(&arm, &cfg).unwrap();
        assert_eq!(a, b);
        cfg.seed = 1;
        let c = fourier_trajectory(&arm, &cfg).unwrap();
        assert_ne!(a.cos_coef, c.cos_coef);
    }
}
