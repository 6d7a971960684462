//! The saturation stage: the motors' torque limits.

use crate::model::dim::Dim;

/// Per-joint limits (N·m), or none.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "D: crate::model::Persist, Option<D::Vector>: crate::model::Persist")
)]
pub(crate) struct Saturation<D: Dim> {
    dim: D,
    limit: Option<D::Vector>,
}

impl<D: Dim> Saturation<D> {
    pub(crate) fn new(dim: D, limit: Option<&[f64]>) -> Self {
        Self {
            dim,
            limit: limit.map(|l| dim.vector_from(l)),
        }
    }

    /// The fault hold: `g(q)` clamped to the limits, zero where `g` itself is not finite.
    #[inline]
    pub(crate) fn hold(&self, g: &[f64], tau: &mut [f64]) {
        let n = self.dim.n();
        let (g, out) = (&g[..n], &mut tau[..n]);
        for i in 0..n {
            out[i] = if g[i].is_finite() { g[i] } else { 0.0 };
        }
        self.apply(out);
    }

    /// Clamps each torque to `±limit_i`.
    #[inline(always)]
    pub(crate) fn apply(&self, tau: &mut [f64]) {
        if let Some(limit) = &self.limit {
            let n = self.dim.n();
            let (tau, limit) = (&mut tau[..n], &limit.as_ref()[..n]);
            // Comparisons, not `clamp`: `clamp` checks its bounds with a branch to a panic, which
            // keeps the loop scalar, and the plant then reads the torque back as a vector that
            // has to wait for the separate scalar stores (measured: ~5 % of a closed-loop tick);
            // nor `max`/`min`, which also test for NaN: the torque is finite here (a step
            // tests it before), the limits are positive.
            for i in 0..n {
                let (lo, hi) = (-limit[i], limit[i]);
                let t = if tau[i] < lo { lo } else { tau[i] };
                tau[i] = if t > hi { hi } else { t };
            }
        }
    }
}
