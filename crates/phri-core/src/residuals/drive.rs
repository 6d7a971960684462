//! What every momentum-based generator integrates over one sample period: the applied torque
//! (held or sampled, `model/signal.rs`) plus `β = Cᵀ q̇ − g − tau_f(q̇)` by the trapezoid, the
//! same conventions as the momentum observer (`momentum.rs`).

use crate::model::dim::Dim;
use crate::model::signal::TorqueSignal;

/// The previous sample's β and torque, and the period's mean drive `ū` (N·m).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "D: crate::model::Persist, D::Vector: crate::model::Persist")
)]
pub(crate) struct Drive<D: Dim> {
    dim: D,
    torque: TorqueSignal,
    beta_prev: D::Vector,
    tau_prev: D::Vector,
    /// The mean of `tau + β` over the period that ended at the last sample (N·m).
    pub(crate) u: D::Vector,
}

impl<D: Dim> Drive<D> {
    pub(crate) fn new(dim: D, torque: TorqueSignal) -> Self {
        Self {
            dim,
            torque,
            beta_prev: dim.vector(),
            tau_prev: dim.vector(),
            u: dim.vector(),
        }
    }

    /// Starts at a sample with `β` and the torque sample `tau` (sampled torque only).
    pub(crate) fn start(&mut self, beta: &[f64], tau: Option<&[f64]>) {
        let n = self.dim.n();
        self.beta_prev.as_mut().copy_from_slice(&beta[..n]);
        match tau {
            Some(t) => self.tau_prev.as_mut().copy_from_slice(&t[..n]),
            None => self.tau_prev.as_mut().fill(0.0),
        }
        self.u.as_mut().fill(0.0);
    }

    /// The mean drive of the period that ended at a sample with `β`: held, `tau` is that
    /// period's torque; sampled, the new sample.
    #[inline(always)]
    pub(crate) fn advance(&mut self, beta: &[f64], tau: &[f64]) {
        let n = self.dim.n();
        let (beta, tau) = (&beta[..n], &tau[..n]);
        let beta_prev = &mut self.beta_prev.as_mut()[..n];
        let tau_prev = &mut self.tau_prev.as_mut()[..n];
        let u = &mut self.u.as_mut()[..n];
        let sampled = self.torque == TorqueSignal::Sampled;
        for i in 0..n {
            let t = if sampled {
                0.5 * (tau_prev[i] + tau[i])
            } else {
                tau[i]
            };
            u[i] = t + 0.5 * (beta_prev[i] + beta[i]);
        }
        beta_prev.copy_from_slice(beta);
        tau_prev.copy_from_slice(tau);
    }
}

/// A residual generator driven by the momentum `p = M q̇` at each sample and the period's mean
/// drive `ū` (`Drive`): the disturbance observer (`dob.rs`) and the super-twisting observer
/// (`super_twisting.rs`).
pub(crate) trait Generator {
    /// Starts at a sample with momentum `p`: the residual is zero there.
    fn start(&mut self, p: &[f64]);
    /// One period of `dt` s that ended at a sample with momentum `p`, mean drive `u`.
    fn advance(&mut self, p: &[f64], u: &[f64], dt: f64);
    /// The residual (N·m) at the last sample.
    fn residual(&self) -> &[f64];
}
