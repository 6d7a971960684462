//! What the controller can know about the simulated arm: the encoder, the velocity estimate and
//! the motors. Their random sequences (the encoder's jitter, the torque noise) are drawn for a
//! whole run before it starts and handed over as one block per run, so a run is repeatable bit
//! for bit from its seed.

use phri_core::{Error, Result};

fn too_short(what: &str, tick: usize) -> Error {
    Error::Invalid {
        arg: "tick",
        reason: format!("{what}: no values prepared for tick {tick} (prepare the run first)"),
    }
}

/// Quantized joint position: `round(q / quantum + jitter) · quantum`, rounding half up.
#[derive(Clone, Debug, PartialEq)]
pub struct Encoder {
    /// Position quantum (rad); 0 means no quantization.
    pub quantum: f64,
    /// Jitter in counts, `ticks × n` row-major, added before rounding; empty for none.
    pub jitter: Vec<f64>,
}

impl Encoder {
    /// The reading (rad) of true positions `q` (rad) at tick `tick` into `out`.
    #[inline]
    pub fn measure(&self, tick: usize, q: &[f64], out: &mut [f64]) -> Result<()> {
        let quantum = self.quantum;
        if quantum == 0.0 {
            out.copy_from_slice(q);
            return Ok(());
        }
        let inv = 1.0 / quantum;
        if self.jitter.is_empty() {
            for (o, &x) in out.iter_mut().zip(q) {
                *o = (x * inv + 0.5).floor() * quantum;
            }
            return Ok(());
        }
        let n = q.len();
        let jit = self
            .jitter
            .get(tick * n..(tick + 1) * n)
            .ok_or_else(|| too_short("encoder jitter", tick))?;
        for ((o, &x), &j) in out.iter_mut().zip(q).zip(jit) {
            *o = (x * inv + j + 0.5).floor() * quantum;
        }
        Ok(())
    }
}

/// A velocity estimate from the measured positions, updated once per tick.
#[derive(Clone, Debug, PartialEq)]
pub enum Velocity {
    /// The ideal sensor: the true velocity.
    True,
    /// A type-II tracking loop like a resolver-to-digital converter:
    /// `e = q_m − θ̂; ω̂ += a·e; θ̂ += dt·ω̂ + b·e`, the estimate ω̂.
    Tracking {
        /// Gain a (1/s²·s, per tick).
        a: f64,
        /// Gain b.
        b: f64,
        /// Control period (s).
        dt: f64,
        /// θ̂ (rad) per joint.
        theta: Vec<f64>,
        /// ω̂ (rad/s) per joint.
        omega: Vec<f64>,
    },
    /// A first-order low-pass (pole α) of the backward difference `(q_k − q_{k−1}) / dt`.
    LowPass {
        /// α = exp(−2π f_c dt).
        alpha: f64,
        /// Control period (s).
        dt: f64,
        /// Last measured positions (rad).
        previous: Vec<f64>,
        /// Filtered velocity (rad/s).
        velocity: Vec<f64>,
    },
}

impl Velocity {
    /// Starts the estimator at measured positions `q` (rad) and velocities `qd` (rad/s).
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) {
        match self {
            Velocity::True => {}
            Velocity::Tracking { theta, omega, .. } => {
                theta.copy_from_slice(q);
                omega.copy_from_slice(qd);
            }
            Velocity::LowPass {
                previous, velocity, ..
            } => {
                previous.copy_from_slice(q);
                velocity.copy_from_slice(qd);
            }
        }
    }

    /// One update from this tick's measured positions `q_meas` (rad); `qd_true` (rad/s) is only
    /// read by the ideal sensor. The estimate (rad/s) goes to `out`.
    #[inline]
    pub fn update(&mut self, q_meas: &[f64], qd_true: &[f64], out: &mut [f64]) {
        match self {
            Velocity::True => out.copy_from_slice(qd_true),
            Velocity::Tracking {
                a,
                b,
                dt,
                theta,
                omega,
            } => {
                for k in 0..out.len() {
                    let e = q_meas[k] - theta[k];
                    let w = omega[k] + *a * e;
                    omega[k] = w;
                    theta[k] += *dt * w + *b * e;
                    out[k] = w;
                }
            }
            Velocity::LowPass {
                alpha,
                dt,
                previous,
                velocity,
            } => {
                let gain = (1.0 - *alpha) / *dt;
                for k in 0..out.len() {
                    velocity[k] = *alpha * velocity[k] + gain * (q_meas[k] - previous[k]);
                    previous[k] = q_meas[k];
                    out[k] = velocity[k];
                }
            }
        }
    }
}

/// The torque the motors deliver: (commanded + noise) saturated at ±limit (N·m).
#[derive(Clone, Debug, PartialEq)]
pub struct Motor {
    /// Per-joint limit (N·m); infinite for none.
    pub limits: Vec<f64>,
    /// Torque noise (N·m), `ticks × n` row-major; empty for none.
    pub noise: Vec<f64>,
}

impl Motor {
    /// The delivered torque (N·m) at tick `tick` for the commanded `tau` (N·m) into `out`.
    /// NaN passes through (the world then reports the divergence).
    #[inline]
    pub fn apply(&self, tick: usize, tau: &[f64], out: &mut [f64]) -> Result<()> {
        let n = tau.len();
        let noise = if self.noise.is_empty() {
            None
        } else {
            Some(
                self.noise
                    .get(tick * n..(tick + 1) * n)
                    .ok_or_else(|| too_short("motor noise", tick))?,
            )
        };
        for k in 0..n {
            let t = match noise {
                Some(e) => tau[k] + e[k],
                None => tau[k],
            };
            let hi = self.limits[k];
            let lo = -hi;
            out[k] = if t < lo {
                lo
            } else if t > hi {
                hi
            } else {
                t
            };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoder_rounds_to_the_nearest_count_and_reads_its_jitter() {
        let q = 2.0 * std::f64::consts::PI / 76_800.0;
        let enc = Encoder {
            quantum: q,
            jitter: vec![],
        };
        let mut out = [0.0; 2];
        enc.measure(0, &[0.49 * q, -1.51 * q], &mut out).unwrap();
        assert_eq!(out, [0.0, -2.0 * q]);
        let jit = Encoder {
            quantum: q,
            jitter: vec![0.0, 0.0, 0.2, -0.2],
        };
        jit.measure(1, &[0.35 * q, -0.35 * q], &mut out).unwrap();
        assert_eq!(out, [q, -q]);
        assert!(jit.measure(2, &[0.0, 0.0], &mut out).is_err());
        let ideal = Encoder {
            quantum: 0.0,
            jitter: vec![],
        };
        ideal.measure(5, &[0.1234, -2.0], &mut out).unwrap();
        assert_eq!(out, [0.1234, -2.0]);
    }

    #[test]
    fn low_pass_converges_to_a_ramps_slope() {
        let dt = 1e-3;
        let mut v = Velocity::LowPass {
            alpha: (-2.0 * std::f64::consts::PI * 50.0 * dt).exp(),
            dt,
            previous: vec![0.0],
            velocity: vec![0.0],
        };
        let mut out = [0.0];
        for i in 1..500 {
            v.update(&[0.3 * i as f64 * dt], &[0.0], &mut out);
        }
        assert!((out[0] - 0.3).abs() < 1e-9);
    }

    #[test]
    fn motor_saturates_and_adds_noise() {
        let m = Motor {
            limits: vec![10.0, f64::INFINITY],
            noise: vec![1.0, -1.0],
        };
        let mut out = [0.0; 2];
        m.apply(0, &[12.0, -1e9], &mut out).unwrap();
        assert_eq!(out, [10.0, -1e9 - 1.0]);
        assert!(m.apply(1, &[0.0, 0.0], &mut out).is_err());
    }
}
