//! The residuals stage: the momentum observer and the error-based residual, both every tick
//! (a log can show both), the disturbance or super-twisting observer when it is the residual
//! in use (`Generated`: driven by the same momentum and β as the observer, held torque, the
//! model's friction), and the error residual's solved loop while the reaction strategy acts
//! on it.
//!
//! Under that reaction the arm's stiffness is divided by `I + M K_C` while its damping stays
//! `M K_D`, so it yields on a slow mode (~1 s on the default arm) and the damping force, not
//! the spring, carries part of the contact torque for seconds: the solved estimate
//! `(I + M K_C)⁻¹ M K_P (q − q_d)` is exact at rest only. The estimate the controller reports
//! (and estimates the contact from) adds `M K_D (q̇_f − q̇_d)`, q̇_f the measured velocity
//! low-passed at the reaction filter's cut-off; the reaction itself keeps the solved estimate,
//! so the damping it sees is unchanged (`docs/reaction.md`).

use super::config::ResidualKind;
use super::reference::Setpoint;
use super::terms::Terms;
use crate::error::Result;
use crate::model::Model;
use crate::model::dim::Dim;
use crate::model::friction::JointFriction;
use crate::model::signal::TorqueSignal;
use crate::residuals::{
    Dob, Drive, Generator, Momentum, SuperTwisting, error_residual_terms, reaction_estimate_terms,
};

/// One of the generators other than the momentum observer.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "Dob<D>: crate::model::Persist, SuperTwisting<D>: crate::model::Persist")
)]
enum GeneratorKind<D: Dim> {
    Dob(Dob<D>),
    SuperTwisting(SuperTwisting<D>),
}

/// The generator in use with its drive (`residuals/drive.rs`: held torque) and the model's
/// friction, subtracted from β as the momentum observer subtracts it.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        bound = "D: crate::model::Persist, D::Vector: crate::model::Persist, GeneratorKind<D>: crate::model::Persist, Drive<D>: crate::model::Persist"
    )
)]
pub(crate) struct Generated<D: Dim> {
    dim: D,
    dt: f64,
    kind: GeneratorKind<D>,
    drive: Drive<D>,
    friction: Option<JointFriction>,
    /// β − tau_f(q̇), and the friction torque (scratch).
    net: D::Vector,
    f: D::Vector,
}

impl<D: Dim> Generated<D> {
    /// The generator `kind` selects with the configured gains (validated by the config); None
    /// for the momentum and error residuals.
    pub(crate) fn try_new(dim: D, cfg: &super::config::ControllerConfig) -> Result<Option<Self>> {
        let kind = match cfg.residual {
            ResidualKind::Momentum | ResidualKind::Error => return Ok(None),
            ResidualKind::Dob => GeneratorKind::Dob(Dob::try_new(dim, &cfg.dob_bandwidth, cfg.dt)?),
            ResidualKind::SuperTwisting => {
                GeneratorKind::SuperTwisting(SuperTwisting::new(dim, &cfg.super_twisting))
            }
        };
        Ok(Some(Self {
            dim,
            dt: cfg.dt,
            kind,
            drive: Drive::new(dim, TorqueSignal::Held),
            friction: cfg.friction.clone(),
            net: dim.vector(),
            f: dim.vector(),
        }))
    }

    /// `net = β − tau_f(q̇)`.
    #[inline(always)]
    fn net_beta(&mut self, beta: &[f64], qd: &[f64]) {
        let n = self.dim.n();
        let net = &mut self.net.as_mut()[..n];
        net.copy_from_slice(&beta[..n]);
        if let Some(fr) = &self.friction {
            let f = &mut self.f.as_mut()[..n];
            fr.torque_into(&qd[..n], f);
            for i in 0..n {
                net[i] -= f[i];
            }
        }
    }

    /// Starts at a sample with momentum `p`, `β` and velocity `qd`: the residual is zero.
    fn start(&mut self, p: &[f64], beta: &[f64], qd: &[f64]) {
        self.net_beta(beta, qd);
        self.drive.start(self.net.as_ref(), None);
        match &mut self.kind {
            GeneratorKind::Dob(g) => g.start(p),
            GeneratorKind::SuperTwisting(g) => g.start(p),
        }
    }

    /// One period that ended at a sample with `p`, `β`, `qd`; `tau` held over it.
    #[inline(always)]
    fn advance(&mut self, p: &[f64], beta: &[f64], qd: &[f64], tau: &[f64]) {
        self.net_beta(beta, qd);
        self.drive.advance(self.net.as_ref(), tau);
        let (u, dt) = (self.drive.u.as_ref(), self.dt);
        match &mut self.kind {
            GeneratorKind::Dob(g) => g.advance(p, u, dt),
            GeneratorKind::SuperTwisting(g) => g.advance(p, u, dt),
        }
    }

    /// The residual (N·m) of the last sample.
    #[inline(always)]
    pub(crate) fn residual(&self) -> &[f64] {
        match &self.kind {
            GeneratorKind::Dob(g) => g.residual(),
            GeneratorKind::SuperTwisting(g) => g.residual(),
        }
    }
}

/// Both residuals (N·m) and the observer's state.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        bound = "D: crate::model::Persist, D::Vector: crate::model::Persist, Momentum<D>: crate::model::Persist, Generated<D>: crate::model::Persist"
    )
)]
pub(crate) struct Residuals<D: Dim> {
    dim: D,
    observer: Momentum<D>,
    /// The disturbance or super-twisting observer, when it is the residual in use.
    generator: Option<Generated<D>>,
    /// The observer starts at the first sample after construction.
    needs_start: bool,
    /// Include the K_D term in the error residual.
    error_kd: bool,
    /// The error residual `M K_P (q − q_d)`, or its solved form while the reaction acts on it.
    pub(crate) error: D::Vector,
    /// The error residual before the solve, while it is solved.
    pub(crate) raw: D::Vector,
    /// The error-based estimate reported: `error`, plus the damping force while the solved
    /// reaction is engaged (when `damping_filter` is set).
    pub(crate) reported: D::Vector,
    /// The coefficient of the velocity low-pass of the damping force, or None: no damping
    /// force (no solved reaction, no reaction filter, or the K_D term already in the residual).
    damping_filter: Option<f64>,
    /// The low-passed measured velocity (rad/s), and whether it has started.
    velocity: D::Vector,
    velocity_started: bool,
    /// `M K_D (q̇_f − q̇_d)` (N·m) of the last engaged tick.
    pub(crate) damping: D::Vector,
    beta: D::Vector,
    v: D::Vector,
}

impl<D: Dim> Residuals<D> {
    /// The momentum residual (N·m) of the last sample.
    #[inline(always)]
    pub(crate) fn momentum(&self) -> &[f64] {
        self.observer.residual()
    }

    /// The residual `kind` (N·m) of the last sample: the momentum residual, the error
    /// residual (its solved form while the reaction acts on it), or the generator's.
    #[inline(always)]
    pub(crate) fn selected(&self, kind: ResidualKind) -> &[f64] {
        match kind {
            ResidualKind::Momentum => self.momentum(),
            ResidualKind::Error => self.error.as_ref(),
            // The stage holds the generator its kind selects (`ControllerCore::try_new`).
            ResidualKind::Dob | ResidualKind::SuperTwisting => self
                .generator
                .as_ref()
                .map_or(self.momentum(), |g| g.residual()),
        }
    }

    /// `damping_filter`: the coefficient of the damping force's velocity low-pass (None: no
    /// damping force); ignored with `error_kd`, whose residual has the K_D term already.
    pub(crate) fn new(
        observer: Momentum<D>,
        generator: Option<Generated<D>>,
        dim: D,
        error_kd: bool,
        damping_filter: Option<f64>,
    ) -> Self {
        Self {
            dim,
            observer,
            generator,
            needs_start: true,
            error_kd,
            error: dim.vector(),
            raw: dim.vector(),
            reported: dim.vector(),
            damping_filter: damping_filter.filter(|_| !error_kd),
            velocity: dim.vector(),
            velocity_started: false,
            damping: dim.vector(),
            beta: dim.vector(),
            v: dim.vector(),
        }
    }

    /// Whether the damping force is added to the reported estimate while engaged.
    #[inline(always)]
    pub(crate) fn adds_damping(&self) -> bool {
        self.damping_filter.is_some()
    }

    /// Advances the velocity low-pass of the damping force (`start`: set it to `qd`).
    #[inline(always)]
    fn update_velocity(&mut self, qd: &[f64], start: bool) {
        let Some(a) = self.damping_filter else {
            return;
        };
        let n = self.dim.n();
        let (qd, v) = (&qd[..n], &mut self.velocity.as_mut()[..n]);
        for i in 0..n {
            v[i] = if start {
                qd[i]
            } else {
                v[i] + a * (qd[i] - v[i])
            };
        }
        self.velocity_started = true;
    }

    /// The estimate reported this tick: `error`, plus `M K_D (q̇_f − q̇_d)` while the solved
    /// reaction is `engaged` (the damping force, `damping`).
    #[inline(always)]
    pub(crate) fn report<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        terms: &mut Terms<M>,
        nominal: &Setpoint<D>,
        kd: &[f64],
        engaged: bool,
    ) {
        let n = self.dim.n();
        self.reported.as_mut().copy_from_slice(self.error.as_ref());
        if !(engaged && self.damping_filter.is_some()) {
            return;
        }
        {
            let (vf, qd_d, kd) = (
                &self.velocity.as_ref()[..n],
                &nominal.qd.as_ref()[..n],
                &kd[..n],
            );
            let x = &mut self.v.as_mut()[..n];
            for i in 0..n {
                x[i] = kd[i] * (vf[i] - qd_d[i]);
            }
        }
        model.mass_times(&mut terms.ws, self.v.as_ref(), self.damping.as_mut());
        let (d, out) = (
            &self.damping.as_ref()[..n],
            &mut self.reported.as_mut()[..n],
        );
        for i in 0..n {
            out[i] += d[i];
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
        if let Some(g) = &mut self.generator {
            g.start(terms.p.as_ref(), self.beta.as_ref(), qd);
        }
        self.needs_start = false;
        self.error.as_mut().fill(0.0);
        self.reported.as_mut().fill(0.0);
        self.update_velocity(qd, true);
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
            if let Some(g) = &mut self.generator {
                g.start(terms.p.as_ref(), self.beta.as_ref(), qd);
            }
            self.needs_start = false;
        } else if steps > 0 {
            self.beta(terms);
            self.observer
                .update_from_terms(terms.p.as_ref(), self.beta.as_ref(), qd, tau);
            if let Some(g) = &mut self.generator {
                g.advance(terms.p.as_ref(), self.beta.as_ref(), qd, tau);
            }
        }
    }

    /// Whether both residuals (and the raw error residual while it is solved, and the
    /// generator's residual in use) are finite.
    #[inline(always)]
    pub(crate) fn finite(&self, solved: bool) -> bool {
        let n = self.dim.n();
        // `&` rather than `&&`: one branch for the whole test (this is on every tick's path).
        crate::error::all_finite(&self.observer.residual()[..n])
            & crate::error::all_finite(&self.error.as_ref()[..n])
            & (!solved || crate::error::all_finite(&self.raw.as_ref()[..n]))
            & self
                .generator
                .as_ref()
                .is_none_or(|g| crate::error::all_finite(&g.residual()[..n]))
    }

    /// After a tick whose residuals were not finite: the observer (and the generator) start
    /// afresh at the next sample (r = 0 there), since their state no longer describes the
    /// motion.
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
        self.update_velocity(qd, !self.velocity_started);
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
