//! The residuals stage: the momentum observer and the error-based residual, both every tick
//! (a log can show both), and the error residual's solved loop while the reaction strategy
//! acts on it.

use super::reference::Setpoint;
use super::terms::Terms;
use crate::control::reaction_estimate_terms;
use crate::dim::Dim;
use crate::model::Model;
use crate::observer::{Momentum, error_residual_terms};

/// Both residuals (N·m) and the observer's state.
#[derive(Debug, Clone)]
pub(crate) struct Residuals<D: Dim> {
    dim: D,
    observer: Momentum<D>,
    /// The observer starts at the first sample after construction.
    needs_start: bool,
    /// Include the K_D term in the error residual.
    error_kd: bool,
    /// The error residual `M K_P (q − q_d)`, or its solved form while the reaction acts on it.
    pub(crate) error: D::Vector,
    /// The error residual before the solve, while it is solved.
    pub(crate) raw: D::Vector,
    beta: D::Vector,
    v: D::Vector,
}

impl<D: Dim> Residuals<D> {
    /// The momentum residual (N·m) of the last sample.
    #[inline(always)]
    pub(crate) fn momentum(&self) -> &[f64] {
        self.observer.residual()
    }

    pub(crate) fn new(observer: Momentum<D>, dim: D, error_kd: bool) -> Self {
        Self {
            dim,
            observer,
            needs_start: true,
            error_kd,
            error: dim.vector(),
            raw: dim.vector(),
            beta: dim.vector(),
            v: dim.vector(),
        }
    }

    /// `β = Cᵀ q̇ − g` from the terms.
    #[inline(always)]
    fn beta<M: Model<Dim = D>>(&mut self, terms: &Terms<M>) {
        let n = self.dim.n();
        let (ct, g) = (&terms.ct_qd.as_ref()[..n], &terms.g.as_ref()[..n]);
        let beta = &mut self.beta.as_mut()[..n];
        for i in 0..n {
            beta[i] = ct[i] - g[i];
        }
    }

    /// Starts the observer at the sample of `terms` (velocity `qd`), both residuals zero.
    pub(crate) fn reset<M: Model<Dim = D>>(&mut self, terms: &Terms<M>, qd: &[f64]) {
        self.beta(terms);
        self.observer
            .reset_from_terms(terms.p.as_ref(), self.beta.as_ref(), qd);
        self.needs_start = false;
        self.error.as_mut().fill(0.0);
    }

    /// The momentum residual at the sample of `terms` (velocity `qd`); `tau` is the torque
    /// applied over the period that just ended. On the first tick after construction the
    /// observer starts here (r = 0); on the first tick after a reset it has started at this
    /// sample already.
    #[inline(always)]
    pub(crate) fn update_momentum<M: Model<Dim = D>>(
        &mut self,
        terms: &Terms<M>,
        qd: &[f64],
        tau: &[f64],
        steps: u64,
    ) {
        if self.needs_start {
            self.beta(terms);
            self.observer
                .reset_from_terms(terms.p.as_ref(), self.beta.as_ref(), qd);
            self.needs_start = false;
        } else if steps > 0 {
            self.beta(terms);
            self.observer
                .update_from_terms(terms.p.as_ref(), self.beta.as_ref(), qd, tau);
        }
    }

    /// Whether both residuals (and the raw error residual while it is solved) are finite.
    #[inline(always)]
    pub(crate) fn finite(&self, solved: bool) -> bool {
        let n = self.dim.n();
        crate::error::all_finite(&self.observer.residual()[..n])
            && crate::error::all_finite(&self.error.as_ref()[..n])
            && (!solved || crate::error::all_finite(&self.raw.as_ref()[..n]))
    }

    /// After a tick whose residuals were not finite: the observer starts afresh at the next
    /// sample (r = 0 there), since its integral no longer describes the motion.
    #[inline]
    pub(crate) fn restart(&mut self) {
        self.needs_start = true;
    }

    /// The error residual with respect to the nominal reference.
    #[inline(always)]
    pub(crate) fn update_error<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        terms: &mut Terms<M>,
        q: &[f64],
        qd: &[f64],
        nominal: &Setpoint<D>,
        kp: &[f64],
        kd: &[f64],
    ) {
        let kd = self.error_kd.then_some(kd);
        error_residual_terms(
            model,
            &mut terms.ws,
            q,
            qd,
            nominal.q.as_ref(),
            nominal.qd.as_ref(),
            kp,
            kd,
            self.v.as_mut(),
            self.error.as_mut(),
        );
    }

    /// Keeps the raw error residual and replaces it by the solution of the reaction's
    /// algebraic loop (while that reaction is engaged).
    #[inline]
    pub(crate) fn solve_engaged<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        terms: &mut Terms<M>,
        q: &[f64],
        kc: &[f64],
    ) {
        self.raw.as_mut().copy_from_slice(self.error.as_ref());
        self.solve(model, terms, q, kc);
    }

    /// The solved error-residual loop in place. `K_C⁻¹ + M` is SPD for kc > 0 (validated), so
    /// the solve cannot fail; if it ever did, the residual is left as the raw one (never NaN).
    #[inline]
    pub(crate) fn solve<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        terms: &mut Terms<M>,
        q: &[f64],
        kc: &[f64],
    ) {
        let solved = reaction_estimate_terms(model, &mut terms.ws, q, kc, self.error.as_mut());
        debug_assert!(solved.is_ok());
    }
}
