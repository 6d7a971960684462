//! The super-twisting (second-order sliding-mode) momentum observer (`docs/residuals.md`):
//! the momentum is estimated as `p̂̇ = ū + r` with the correction, per joint, of the
//! momentum error `e = p − p̂`:
//! `r = K₁ e + T₁ √|e| sgn e + σ`, `σ̇ = T₂ sgn e + K₂ e`.
//! The linear terms give a second-order linear observer (K₂ = K₁²/4 by default: critically
//! damped), the sliding terms a finite-time convergence of e to zero whatever the contact
//! torque's rate below T₂. At rest on e = 0, `r = σ = tau_ext` exactly. With `T₁ = T₂ = K₂ = 0`
//! it is the momentum observer with `K_I = K₁`, sample for sample (the same discretisation:
//! p̂ integrates ū and the previous r over the period, e is taken at the new sample).

use super::drive::Generator;
use crate::error::{Result, check_non_negative, check_positive, expand_per_joint};
use crate::model::dim::Dim;

/// The super-twisting observer's gains, one value per joint each.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SuperTwistingGains {
    /// K₁ (1/s), > 0, `K₁ dt < 2`.
    pub k1: Vec<f64>,
    /// K₂ (1/s²), ≥ 0.
    pub k2: Vec<f64>,
    /// T₁ (√(N·m/s)), ≥ 0.
    pub t1: Vec<f64>,
    /// T₂ (N·m/s), ≥ 0.
    pub t2: Vec<f64>,
}

impl SuperTwistingGains {
    /// Each gain one value or one per joint of `n`; checked.
    pub fn try_new(
        n: usize,
        k1: &[f64],
        k2: &[f64],
        t1: &[f64],
        t2: &[f64],
        dt: f64,
    ) -> Result<Self> {
        let k1 = expand_per_joint("k1", k1, n)?;
        check_positive("k1", &k1)?;
        super::check_observer_gain("k1", &k1, dt)?;
        let k2 = expand_per_joint("k2", k2, n)?;
        check_non_negative("k2", &k2)?;
        let t1 = expand_per_joint("t1", t1, n)?;
        check_non_negative("t1", &t1)?;
        let t2 = expand_per_joint("t2", t2, n)?;
        check_non_negative("t2", &t2)?;
        Ok(Self { k1, k2, t1, t2 })
    }
}

/// The observer's state for `D` joints. Allocation-free.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "D: crate::model::Persist, D::Vector: crate::model::Persist")
)]
pub(crate) struct SuperTwisting<D: Dim> {
    dim: D,
    k1: D::Vector,
    k2: D::Vector,
    t1: D::Vector,
    t2: D::Vector,
    p_hat: D::Vector,
    sigma: D::Vector,
    r: D::Vector,
}

impl<D: Dim> SuperTwisting<D> {
    pub(crate) fn new(dim: D, gains: &SuperTwistingGains) -> Self {
        Self {
            dim,
            k1: dim.vector_from(&gains.k1),
            k2: dim.vector_from(&gains.k2),
            t1: dim.vector_from(&gains.t1),
            t2: dim.vector_from(&gains.t2),
            p_hat: dim.vector(),
            sigma: dim.vector(),
            r: dim.vector(),
        }
    }
}

impl<D: Dim> Generator for SuperTwisting<D> {
    fn start(&mut self, p: &[f64]) {
        let n = self.dim.n();
        self.p_hat.as_mut()[..n].copy_from_slice(&p[..n]);
        self.sigma.as_mut().fill(0.0);
        self.r.as_mut().fill(0.0);
    }

    #[inline(always)]
    fn advance(&mut self, p: &[f64], u: &[f64], dt: f64) {
        let n = self.dim.n();
        let (p, u) = (&p[..n], &u[..n]);
        let (k1, k2) = (&self.k1.as_ref()[..n], &self.k2.as_ref()[..n]);
        let (t1, t2) = (&self.t1.as_ref()[..n], &self.t2.as_ref()[..n]);
        let p_hat = &mut self.p_hat.as_mut()[..n];
        let sigma = &mut self.sigma.as_mut()[..n];
        let r = &mut self.r.as_mut()[..n];
        for i in 0..n {
            p_hat[i] += dt * (u[i] + r[i]);
            let e = p[i] - p_hat[i];
            let s = if e > 0.0 {
                1.0
            } else if e < 0.0 {
                -1.0
            } else {
                0.0
            };
            sigma[i] += dt * (t2[i] * s + k2[i] * e);
            r[i] = k1[i] * e + t1[i] * e.abs().sqrt() * s + sigma[i];
        }
    }

    fn residual(&self) -> &[f64] {
        self.r.as_ref()
    }
}
