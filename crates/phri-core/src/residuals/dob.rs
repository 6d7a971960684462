//! The disturbance observer on the filtered momentum dynamics (`docs/residuals.md`): the
//! external torque `ṗ − tau − β` passed through a second-order low-pass
//! `Q(s) = ω² / (s² + 2ζω s + ω²)` (critically damped, ζ = 1), per joint. The derivative of
//! the momentum is never formed: with `v = ṙ` and `ξ = v − ω² p`,
//! `ξ̇ = −ω² (ū + r) − 2ζω v`, `v = ξ + ω² p`, `ṙ = v`; each period integrates ξ, then v
//! from the new momentum, then r with the new v (semi-implicit Euler, stable for `ω dt ≤ 1`).
//! For a constant contact torque every component follows the second-order step response
//! `r(t) = tau_ext (1 − (1 + ω t) e^{−ω t})`: no overshoot, and noise above ω falls at
//! 40 dB/decade where the momentum observer's falls at 20.

use super::drive::Generator;
use crate::error::{Error, Result, check_positive, expand_per_joint};
use crate::model::dim::Dim;

/// The damping ratio of the filter: critically damped.
pub const DOB_DAMPING: f64 = 1.0;

/// Refuses a bandwidth that is not positive, or `ω dt > 1` on a joint (the semi-implicit
/// discretisation then rings and diverges).
pub(crate) fn check_dob_bandwidth(omega: &[f64], dt: f64) -> Result<()> {
    check_positive("bandwidth", omega)?;
    if let Some(i) = omega.iter().position(|&w| !(w * dt <= 1.0)) {
        return Err(Error::Invalid {
            arg: "bandwidth",
            reason: format!(
                "ω·dt = {:?} on joint {i} must be ≤ 1 for the discrete filter to be stable",
                omega[i] * dt
            ),
        });
    }
    Ok(())
}

/// The disturbance observer's state for `D` joints. Allocation-free.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "D: crate::model::Persist, D::Vector: crate::model::Persist")
)]
pub(crate) struct Dob<D: Dim> {
    dim: D,
    omega: D::Vector,
    xi: D::Vector,
    v: D::Vector,
    r: D::Vector,
}

impl<D: Dim> Dob<D> {
    /// `bandwidth`: ω (rad/s) per joint (one value or one per joint), `ω dt ≤ 1`.
    pub(crate) fn try_new(dim: D, bandwidth: &[f64], dt: f64) -> Result<Self> {
        let omega = expand_per_joint("bandwidth", bandwidth, dim.n())?;
        check_dob_bandwidth(&omega, dt)?;
        Ok(Self {
            dim,
            omega: dim.vector_from(&omega),
            xi: dim.vector(),
            v: dim.vector(),
            r: dim.vector(),
        })
    }
}

impl<D: Dim> Generator for Dob<D> {
    fn start(&mut self, p: &[f64]) {
        let n = self.dim.n();
        let (w, p) = (&self.omega.as_ref()[..n], &p[..n]);
        let xi = &mut self.xi.as_mut()[..n];
        for i in 0..n {
            xi[i] = -w[i] * w[i] * p[i];
        }
        self.v.as_mut().fill(0.0);
        self.r.as_mut().fill(0.0);
    }

    #[inline(always)]
    fn advance(&mut self, p: &[f64], u: &[f64], dt: f64) {
        let n = self.dim.n();
        let (w, p, u) = (&self.omega.as_ref()[..n], &p[..n], &u[..n]);
        let xi = &mut self.xi.as_mut()[..n];
        let v = &mut self.v.as_mut()[..n];
        let r = &mut self.r.as_mut()[..n];
        for i in 0..n {
            let w2 = w[i] * w[i];
            xi[i] -= dt * (w2 * (u[i] + r[i]) + 2.0 * DOB_DAMPING * w[i] * v[i]);
            v[i] = xi[i] + w2 * p[i];
            r[i] += dt * v[i];
        }
    }

    fn residual(&self) -> &[f64] {
        self.r.as_ref()
    }
}
