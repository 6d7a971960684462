//! The saturation stage: the motors' torque limits.

use crate::dim::Dim;

/// Per-joint limits (N·m), or none.
#[derive(Debug, Clone)]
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

    /// Clamps each torque to `±limit_i`.
    #[inline(always)]
    pub(crate) fn apply(&self, tau: &mut [f64]) {
        if let Some(limit) = &self.limit {
            let n = self.dim.n();
            let (tau, limit) = (&mut tau[..n], &limit.as_ref()[..n]);
            for i in 0..n {
                tau[i] = tau[i].clamp(-limit[i], limit[i]);
            }
        }
    }
}
