//! Joint friction of the simulated arm, evaluated before every physics substep from the true
//! joint velocities. The controller never sees it: friction shows up in every residual.

use phri_core::exp_or_underflow;

/// One joint friction model for all joints of the arm (N·m, opposing the motion: the joint
/// receives `tau − friction`).
#[derive(Clone, Debug, PartialEq)]
pub enum Friction {
    /// No joint friction.
    None,
    /// `b·v + F_c·tanh(v / v_ε)` per joint: smooth, no torque at rest.
    ViscousCoulomb {
        /// b (N·m·s/rad) per joint.
        viscous: Vec<f64>,
        /// F_c (N·m) per joint.
        coulomb: Vec<f64>,
        /// v_ε (rad/s), > 0.
        smoothing_velocity: f64,
    },
    /// LuGre (Canudas de Wit et al. 1995) with a Stribeck curve, per joint:
    /// `g(v) = F_c + (F_s − F_c) exp(−(v/v_s)²)`, `ż = v − σ0 |v| z / g(v)`,
    /// `τ_f = σ0 z + σ1 ż + σ2 v`. The bristle state z is integrated exactly over each substep
    /// with v held (ż is linear in z), so it is stable for any substep; the damping term uses
    /// the substep's mean ż = Δz / h.
    LuGre(LuGre),
}

/// The parameters and bristle state of [`Friction::LuGre`].
#[derive(Clone, Debug, PartialEq)]
pub struct LuGre {
    /// F_c (N·m) per joint.
    pub coulomb: Vec<f64>,
    /// F_s − F_c (N·m) per joint.
    pub stiction: Vec<f64>,
    /// σ0 (N·m/rad) per joint.
    pub stiffness: Vec<f64>,
    /// σ1 (N·m·s/rad) per joint.
    pub damping: Vec<f64>,
    /// σ2 (N·m·s/rad) per joint.
    pub viscous: Vec<f64>,
    /// v_s (rad/s), > 0.
    pub stribeck_velocity: f64,
    /// Bristle deflections z (rad) per joint.
    pub z: Vec<f64>,
}

impl Friction {
    /// Clears the internal state (relaxes every bristle).
    pub fn reset(&mut self) {
        if let Friction::LuGre(m) = self {
            m.z.fill(0.0);
        }
    }

    /// The bristle deflections (rad) of a LuGre model, else empty.
    pub fn bristle_state(&self) -> &[f64] {
        match self {
            Friction::LuGre(m) => &m.z,
            _ => &[],
        }
    }

    /// Friction torques (N·m) into `out` for joint velocities `qd` (rad/s) held over a substep
    /// of `h` seconds; advances the internal state over that substep.
    #[inline]
    pub fn torques(&mut self, qd: &[f64], h: f64, out: &mut [f64]) {
        match self {
            Friction::None => out.fill(0.0),
            Friction::ViscousCoulomb {
                viscous,
                coulomb,
                smoothing_velocity,
            } => {
                let inv = 1.0 / *smoothing_velocity;
                for k in 0..out.len() {
                    let v = qd[k];
                    out[k] = viscous[k] * v + coulomb[k] * (v * inv).tanh();
                }
            }
            Friction::LuGre(m) => m.torques(qd, h, out),
        }
    }
}

impl LuGre {
    #[inline]
    fn torques(&mut self, qd: &[f64], h: f64, out: &mut [f64]) {
        let inv_vs = 1.0 / self.stribeck_velocity;
        let inv_h = 1.0 / h;
        for k in 0..out.len() {
            let (fc, dfs, s0) = (self.coulomb[k], self.stiction[k], self.stiffness[k]);
            let v = qd[k];
            let z = self.z[k];
            let u = v * inv_vs;
            let g = fc + dfs * exp_or_underflow(-(u * u));
            let z_new = if v != 0.0 && g > 0.0 {
                let a = s0 * v.abs() / g; // relaxation rate of z (1/s)
                let z_ss = if v > 0.0 { g / s0 } else { -g / s0 };
                z_ss + (z - z_ss) * exp_or_underflow(-a * h)
            } else if g > 0.0 {
                z
            } else {
                0.0
            };
            out[k] = s0 * z_new + self.damping[k] * (z_new - z) * inv_h + self.viscous[k] * v;
            self.z[k] = z_new;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Friction {
        let fc = [0.5, 0.2];
        let s0: Vec<f64> = fc.iter().map(|f| 1.2 * f / 2.045e-5).collect();
        Friction::LuGre(LuGre {
            coulomb: fc.to_vec(),
            stiction: fc.iter().map(|f| 0.2 * f).collect(),
            stiffness: s0,
            damping: vec![30.0, 3.0],
            viscous: vec![0.5, 0.1],
            stribeck_velocity: 0.01,
            z: vec![0.0; 2],
        })
    }

    #[test]
    fn lugre_steady_sliding_is_the_stribeck_curve() {
        for v in [-2.0, -0.02, 0.005, 0.01, 0.3] {
            let mut f = paper();
            let mut out = [0.0; 2];
            for _ in 0..20_000 {
                f.torques(&[v, v], 1e-4, &mut out);
            }
            for (k, (fc, b)) in [(0.5, 0.5), (0.2, 0.1)].into_iter().enumerate() {
                let g = fc + 0.2 * fc * (-(v / 0.01_f64).powi(2)).exp();
                let expect = g * v.signum() + b * v;
                assert!(
                    (out[k] - expect).abs() < 1e-9,
                    "v {v} joint {k}: {} vs {expect}",
                    out[k]
                );
            }
        }
    }

    #[test]
    fn lugre_at_rest_holds_its_bristle_and_reset_clears_it() {
        let mut f = paper();
        let mut out = [0.0; 2];
        f.torques(&[1e-3, -1e-3], 1e-4, &mut out);
        let z = f.bristle_state().to_vec();
        assert!(z[0] > 0.0 && z[1] < 0.0);
        f.torques(&[0.0, 0.0], 1e-4, &mut out);
        assert_eq!(f.bristle_state(), &z[..]);
        f.reset();
        assert_eq!(f.bristle_state(), &[0.0, 0.0]);
    }

    #[test]
    fn viscous_coulomb_and_none() {
        let mut f = Friction::ViscousCoulomb {
            viscous: vec![0.5, 0.1],
            coulomb: vec![0.5, 0.2],
            smoothing_velocity: 0.01,
        };
        let mut out = [0.0; 2];
        f.torques(&[1.0, -2.0], 1e-4, &mut out);
        assert!((out[0] - (0.5 + 0.5 * 100.0_f64.tanh())).abs() < 1e-15);
        assert!((out[1] - (-0.2 - 0.2 * 200.0_f64.tanh())).abs() < 1e-15);
        let mut none = Friction::None;
        none.torques(&[1.0, 1.0], 1e-4, &mut out);
        assert_eq!(out, [0.0, 0.0]);
    }
}
