//! The kinematics stage: the configuration-dependent terms of one sample, evaluated once per
//! tick and shared by the residuals, the estimator and the control laws.

use crate::model::dim::Dim;
use crate::model::{Model, Vector};

/// Kinematics and `M q̇`, `C q̇`, `Cᵀ q̇`, `g` at the measured state.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "M::Workspace: crate::model::Persist, Vector<M>: crate::model::Persist")
)]
pub(crate) struct Terms<M: Model> {
    /// The kinematics of q (and the scratch of the model's products).
    pub(crate) ws: M::Workspace,
    /// `p = M(q) q̇` (kg·m²/s).
    pub(crate) p: Vector<M>,
    /// `C(q, q̇) q̇` (N·m).
    pub(crate) c_qd: Vector<M>,
    /// `C(q, q̇)ᵀ q̇` (N·m).
    pub(crate) ct_qd: Vector<M>,
    /// `g(q)` (N·m).
    pub(crate) g: Vector<M>,
}

impl<M: Model> Terms<M> {
    pub(crate) fn new(model: &M) -> Self {
        let dim = model.dim();
        Self {
            ws: model.workspace(),
            p: dim.vector(),
            c_qd: dim.vector(),
            ct_qd: dim.vector(),
            g: dim.vector(),
        }
    }

    /// Evaluates every term at (q, q̇).
    #[inline(always)]
    pub(crate) fn evaluate(&mut self, model: &M, q: &[f64], qd: &[f64]) {
        model.update_kinematics(q, &mut self.ws);
        model.mass_times(&mut self.ws, qd, self.p.as_mut());
        model.coriolis_products(&mut self.ws, qd, self.c_qd.as_mut(), self.ct_qd.as_mut());
        model.gravity(&self.ws, self.g.as_mut());
    }
}
