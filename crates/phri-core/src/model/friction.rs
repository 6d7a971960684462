//! Joint friction as a static map of the joint velocity: viscous + Coulomb, optionally with a
//! Stribeck dip, smoothed through zero velocity.
//!
//! For joint i with velocity v (rad/s):
//!
//! ```text
//! tau_f = b v + [F_c + (F_s − F_c) exp(−(v / v_st)²)] tanh(v / v_s)
//! ```
//!
//! with viscous coefficient b (N·m·s/rad), Coulomb level F_c (N·m), static level F_s ≥ F_c (N·m)
//! and Stribeck velocity v_st (rad/s) when the Stribeck term is on (`F_s = F_c` otherwise), and
//! smoothing velocity v_s (rad/s). `tau_f` is the torque the friction takes from the motor: the
//! joint receives `tau − tau_f`, so `tau_f` has the sign of v.
//!
//! **Why tanh and not sign.** A measured velocity is noisy around zero (a tracking loop on a
//! ×4 19,200-line encoder jitters by ~0.005 rad/s std at rest, up to 0.02 rad/s): `sign(v)`
//! would flip the Coulomb torque between ±F_c on every sample at rest, a chatter of 2 F_c in
//! any residual that subtracts it. `tanh(v / v_s)` is smooth and odd, reaches 96 % of F_c at
//! |v| = 2 v_s and 99.5 % at 3 v_s, and at rest averages the noise instead of amplifying it.
//! What no static map can give is the friction of a joint at rest (stiction holds anything up
//! to F_s): there the model gives ~0.
//!
//! The map is linear in (b, F_c, F_s) for fixed v_s and v_st: `tau_f = b φ_v + F_c φ_c + F_s φ_s`
//! with `φ_v = v`, `φ_c = (1 − e) t`, `φ_s = e t`, `t = tanh(v / v_s)`, `e = exp(−(v / v_st)²)`
//! (`e = 0` without the Stribeck term). [`basis`] is that one formula; the torque and the
//! identification regressor both use it.

use crate::error::{Arg, Error, Result, check_non_negative, check_positive, expand_per_joint};

/// Default smoothing velocity v_s (rad/s): [`crate::defaults::FRICTION_SMOOTHING_VELOCITY`].
pub const DEFAULT_SMOOTHING_VELOCITY: f64 = crate::defaults::FRICTION_SMOOTHING_VELOCITY;

/// `exp(x)`, with the underflow taken short: below −746 the double result is +0 (−745.13… is
/// the last argument that still rounds to the smallest subnormal), so it is returned without
/// libm's underflow path, which costs about five normal calls. The friction terms reach it at
/// every sliding speed well past their Stribeck velocity; the result is the same bit for bit.
#[inline(always)]
pub fn exp_or_underflow(x: f64) -> f64 {
    if x < -746.0 { 0.0 } else { x.exp() }
}

/// The regressor of one joint's friction at velocity `v`: `[φ_v, φ_c, φ_s]`, so that
/// `tau_f = b φ_v + F_c φ_c + F_s φ_s`. `inv_smoothing = 1 / v_s`; `inv_stribeck = 1 / v_st`, or
/// `None` without the Stribeck term (then `φ_s = 0` and `φ_c = tanh(v / v_s)`).
#[inline(always)]
pub fn basis(v: f64, inv_smoothing: f64, inv_stribeck: Option<f64>) -> [f64; 3] {
    let t = (v * inv_smoothing).tanh();
    match inv_stribeck {
        None => [v, t, 0.0],
        Some(inv) => {
            let x = v * inv;
            let e = exp_or_underflow(-x * x);
            [v, (1.0 - e) * t, e * t]
        }
    }
}

/// One value or one per joint, checked as given (so that an error's index is the caller's),
/// then expanded to `n` values.
fn per_joint(
    arg: &'static str,
    values: &[f64],
    n: usize,
    check: fn(&'static str, &[f64]) -> Result<()>,
) -> Result<Vec<f64>> {
    let expanded = expand_per_joint(arg, values, n)?;
    check(arg, values)?;
    Ok(expanded)
}

/// Per-joint viscous + Coulomb (+ Stribeck) friction, smoothed through zero velocity (see the
/// module docs for the formula). Immutable once built; `Clone` is a few small vectors.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct JointFriction {
    viscous: Vec<f64>,
    coulomb: Vec<f64>,
    /// `Some((F_s, v_st))` with the Stribeck term.
    stribeck: Option<(Vec<f64>, Vec<f64>)>,
    smoothing_velocity: Vec<f64>,
    inv_smoothing: Vec<f64>,
    /// `1 / v_st` per joint (empty without the Stribeck term).
    inv_stribeck: Vec<f64>,
}

impl JointFriction {
    /// Viscous + Coulomb friction on `n` joints. Each argument is one value (every joint) or one
    /// per joint: `viscous` b (N·m·s/rad, finite, ≥ 0), `coulomb` F_c (N·m, finite, ≥ 0),
    /// `smoothing_velocity` v_s (rad/s, finite, > 0; [`DEFAULT_SMOOTHING_VELOCITY`] is a good
    /// start).
    pub fn try_new(
        n: usize,
        viscous: &[f64],
        coulomb: &[f64],
        smoothing_velocity: &[f64],
    ) -> Result<Self> {
        if n == 0 {
            return Err(Error::Empty { arg: "n" });
        }
        crate::error::check_links("n", n)?;
        let viscous = per_joint("viscous", viscous, n, check_non_negative)?;
        let coulomb = per_joint("coulomb", coulomb, n, check_non_negative)?;
        let smoothing_velocity =
            per_joint("smoothing_velocity", smoothing_velocity, n, check_positive)?;
        let inv_smoothing: Vec<f64> = smoothing_velocity.iter().map(|v| 1.0 / v).collect();
        if let Some(i) = inv_smoothing.iter().position(|v| !v.is_finite()) {
            return Err(Error::Invalid {
                arg: "smoothing_velocity",
                reason: format!(
                    "{:?} rad/s is too small: its inverse overflows",
                    smoothing_velocity[i]
                ),
            });
        }
        Ok(Self {
            viscous,
            coulomb,
            stribeck: None,
            smoothing_velocity,
            inv_smoothing,
            inv_stribeck: Vec::new(),
        })
    }

    /// No friction on `n` joints (every coefficient 0, default smoothing).
    pub fn none(n: usize) -> Result<Self> {
        Self::try_new(n, &[0.0], &[0.0], &[DEFAULT_SMOOTHING_VELOCITY])
    }

    /// The same friction with the Stribeck term: `static_level` F_s (N·m, finite, ≥ F_c of the
    /// joint) and `stribeck_velocity` v_st (rad/s, finite, > 0), one value or one per joint.
    pub fn with_stribeck(
        mut self,
        static_level: &[f64],
        stribeck_velocity: &[f64],
    ) -> Result<Self> {
        let n = self.n();
        let fs = per_joint("static", static_level, n, crate::error::check_finite)?;
        for (i, (&s, &c)) in fs.iter().zip(&self.coulomb).enumerate() {
            if s < c {
                return Err(Error::OutOfRange {
                    arg: if n == 1 {
                        Arg::new("static")
                    } else {
                        Arg::at("static", i)
                    },
                    value: s,
                    min: c,
                    max: f64::INFINITY,
                });
            }
        }
        let vst = per_joint("stribeck_velocity", stribeck_velocity, n, check_positive)?;
        self.inv_stribeck = vst.iter().map(|v| 1.0 / v).collect();
        if let Some(i) = self.inv_stribeck.iter().position(|v| !v.is_finite()) {
            return Err(Error::Invalid {
                arg: "stribeck_velocity",
                reason: format!("{:?} rad/s is too small: its inverse overflows", vst[i]),
            });
        }
        self.stribeck = Some((fs, vst));
        Ok(self)
    }

    /// Number of joints.
    #[inline]
    pub fn n(&self) -> usize {
        self.viscous.len()
    }
    /// Viscous coefficients b (N·m·s/rad).
    pub fn viscous(&self) -> &[f64] {
        &self.viscous
    }
    /// Coulomb levels F_c (N·m).
    pub fn coulomb(&self) -> &[f64] {
        &self.coulomb
    }
    /// Static levels F_s (N·m), with the Stribeck term only.
    pub fn static_level(&self) -> Option<&[f64]> {
        self.stribeck.as_ref().map(|(fs, _)| fs.as_slice())
    }
    /// Stribeck velocities v_st (rad/s), with the Stribeck term only.
    pub fn stribeck_velocity(&self) -> Option<&[f64]> {
        self.stribeck.as_ref().map(|(_, v)| v.as_slice())
    }
    /// Smoothing velocities v_s (rad/s).
    pub fn smoothing_velocity(&self) -> &[f64] {
        &self.smoothing_velocity
    }
    /// Whether every coefficient is zero (the model adds nothing).
    pub fn is_zero(&self) -> bool {
        let zero = |v: &[f64]| v.iter().all(|&x| x == 0.0);
        zero(&self.viscous) && zero(&self.coulomb) && self.static_level().is_none_or(zero)
    }

    /// `out = tau_f(qd)` (N·m) for joint velocities `qd` (rad/s). The per-tick path: no checks
    /// beyond debug assertions, no allocation. `qd` and `out` have `n` elements.
    #[inline]
    pub fn torque_into(&self, qd: &[f64], out: &mut [f64]) {
        debug_assert_eq!(qd.len(), self.n());
        debug_assert_eq!(out.len(), self.n());
        match &self.stribeck {
            None => {
                for i in 0..out.len() {
                    let [pv, pc, _] = basis(qd[i], self.inv_smoothing[i], None);
                    out[i] = self.viscous[i] * pv + self.coulomb[i] * pc;
                }
            }
            Some((fs, _)) => {
                for i in 0..out.len() {
                    let [pv, pc, ps] =
                        basis(qd[i], self.inv_smoothing[i], Some(self.inv_stribeck[i]));
                    out[i] = self.viscous[i] * pv + self.coulomb[i] * pc + fs[i] * ps;
                }
            }
        }
    }

    /// `tau_f(qd)` (N·m), validated: `qd` (rad/s) of length n, finite.
    pub fn torque(&self, qd: &[f64]) -> Result<Vec<f64>> {
        crate::error::check_vec("qd", qd, self.n())?;
        let mut out = vec![0.0; self.n()];
        self.torque_into(qd, &mut out);
        crate::error::check_overflow("the friction torque", &out, &[("qd", qd)])?;
        Ok(out)
    }

    /// `tau_f` of every row of a T×n row-major velocity log (rad/s), validated.
    pub fn torque_rows(&self, qd: &[f64]) -> Result<Vec<f64>> {
        let n = self.n();
        if qd.len() % n != 0 {
            return Err(Error::Invalid {
                arg: "qd",
                reason: format!("expected a T×{n} array, got {} values", qd.len()),
            });
        }
        crate::error::check_finite_rows("qd", qd, n)?;
        let mut out = crate::error::try_buffer("qd", "the friction torques", qd.len())?;
        for (v, o) in qd.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
            self.torque_into(v, o);
        }
        crate::error::check_overflow("the friction torque", &out, &[("qd", qd)])?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_underflow_short_cut_is_exp_bit_for_bit() {
        // Every 1e-4 from −800 to 0, and the edges of the subnormal range.
        let mut x = -800.0_f64;
        while x <= 0.0 {
            assert_eq!(exp_or_underflow(x).to_bits(), x.exp().to_bits(), "x = {x}");
            x += 1e-4;
        }
        for x in [-746.0, -745.5, -745.13, -708.4, f64::NEG_INFINITY, -0.0] {
            assert_eq!(exp_or_underflow(x).to_bits(), x.exp().to_bits(), "x = {x}");
        }
        assert!(exp_or_underflow(f64::NAN).is_nan());
    }

    #[test]
    fn matches_the_formula_and_is_odd() {
        let f = JointFriction::try_new(2, &[0.5, 0.1], &[0.5, 0.2], &[0.02])
            .unwrap()
            .with_stribeck(&[0.6, 0.3], &[0.05])
            .unwrap();
        for &v in &[-2.0, -0.03, 0.0, 1e-4, 0.01, 0.05, 1.5] {
            let t = f.torque(&[v, v]).unwrap();
            let m = f.torque(&[-v, -v]).unwrap();
            for i in 0..2 {
                let (b, fc, fs) = ([0.5, 0.1][i], [0.5, 0.2][i], [0.6, 0.3][i]);
                let want =
                    b * v + (fc + (fs - fc) * (-(v / 0.05f64).powi(2)).exp()) * (v / 0.02).tanh();
                assert!((t[i] - want).abs() < 1e-15, "{v}: {} vs {want}", t[i]);
                assert_eq!(t[i], -m[i]);
            }
        }
    }

    #[test]
    fn validates_parameters() {
        let msg = |r: Result<JointFriction>| r.unwrap_err().to_string();
        assert_eq!(
            msg(JointFriction::try_new(2, &[0.5, -0.1], &[0.5], &[0.02])),
            "viscous[1]: must be in [0.0, inf], got -0.1"
        );
        assert_eq!(
            msg(JointFriction::try_new(2, &[0.5], &[0.5, 0.2, 0.1], &[0.02])),
            "coulomb: expected 1 value (every joint) or 2 values (one per joint), got 3"
        );
        assert_eq!(
            msg(JointFriction::try_new(2, &[0.5], &[0.5], &[0.0])),
            "smoothing_velocity: must be > 0, got 0.0"
        );
        assert_eq!(
            msg(JointFriction::try_new(1, &[f64::NAN], &[0.5], &[0.02])),
            "viscous: must be finite, got NaN"
        );
        let base = JointFriction::try_new(2, &[0.5], &[0.5, 0.2], &[0.02]).unwrap();
        assert_eq!(
            msg(base.clone().with_stribeck(&[0.6, 0.1], &[0.05])),
            "static[1]: must be in [0.2, inf], got 0.1"
        );
        assert_eq!(
            msg(base.with_stribeck(&[0.6], &[-1.0])),
            "stribeck_velocity: must be > 0, got -1.0"
        );
        assert!(JointFriction::none(0).is_err());
        assert!(JointFriction::none(3).unwrap().is_zero());
    }
}
