//! One controller tick, stage by stage, for one model:
//! reference → kinematics → residuals → detection gate → estimate → reaction → saturation.

use super::config::{ControllerConfig, ResidualKind};
use super::gate::{BiasCapture, DetectionGate};
use super::reaction::ReactionStage;
use super::reference::Reference;
use super::residuals::{Generated, Residuals};
use super::saturation::Saturation;
use super::terms::Terms;
use crate::detection::CollisionDetector;
use crate::error::Result;
use crate::estimation::{ContactEstimate, ContactState};
use crate::model::Model;
use crate::model::dim::Dim;
use crate::model::signal::TorqueSignal;
use crate::residuals::{Momentum, ObserverOptions};

/// The controller's state for one model: each stage owns its own.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        bound = "<M::Dim as Dim>::Vector: crate::model::Persist, DetectionGate<M::Dim>: crate::model::Persist, M: crate::model::Persist, ReactionStage<M::Dim>: crate::model::Persist, Reference<M::Dim>: crate::model::Persist, Residuals<M::Dim>: crate::model::Persist, Saturation<M::Dim>: crate::model::Persist, Terms<M>: crate::model::Persist"
    )
)]
pub(crate) struct ControllerCore<M: Model> {
    pub(crate) model: M,
    dt: f64,
    residual_kind: ResidualKind,
    /// The reaction strategy on the error residual: its algebraic loop is solved exactly.
    solved_loop: bool,
    pub(crate) reference: Reference<M::Dim>,
    terms: Terms<M>,
    pub(crate) residuals: Residuals<M::Dim>,
    pub(crate) gate: DetectionGate<M::Dim>,
    /// The contact estimate (of the last step; none while no collision is in progress).
    pub(crate) estimator: ContactState,
    pub(crate) reaction: ReactionStage<M::Dim>,
    saturation: Saturation<M::Dim>,
    /// What the contact estimator reads when it is not the gate's residual (N·m).
    contact_input: <M::Dim as Dim>::Vector,
    pub(crate) steps: u64,
}

impl<M: Model> ControllerCore<M> {
    /// The stages for `cfg` (validated against the arm), in the order their checks run.
    pub(crate) fn try_new(model: M, cfg: &ControllerConfig) -> Result<Self> {
        let dim = model.dim();
        let observer = Momentum::try_with(
            dim,
            &cfg.observer_gain,
            cfg.dt,
            ObserverOptions {
                torque: TorqueSignal::Held,
                friction: cfg.friction.clone(),
            },
        )?;
        let generator = Generated::try_new(dim, cfg)?;
        let detector = CollisionDetector::try_new(cfg.detector.clone(), cfg.dt)?;
        let estimator = ContactState::try_new(cfg.estimator)?;
        let strategy = matches!(cfg.reaction, super::config::Reaction::Strategy { .. });
        let solved_loop = strategy && cfg.residual == ResidualKind::Error;
        let filter = (strategy && cfg.reaction_filter > 0.0).then(|| {
            crate::control::bound::reaction_filter_coefficient(cfg.reaction_filter, cfg.dt)
        });
        let momentum_filter = filter.filter(|_| cfg.residual == ResidualKind::Momentum);
        // The damping force of the error-based report under its reaction is always added; its
        // velocity low-pass takes the reaction filter's cut-off, or the default one where the
        // reaction filter is off (the two are separate settings of separate estimates).
        let damping_cutoff = if cfg.reaction_filter > 0.0 {
            cfg.reaction_filter
        } else {
            crate::defaults::REACTION_FILTER
        };
        let damping_filter = solved_loop
            .then(|| crate::control::bound::reaction_filter_coefficient(damping_cutoff, cfg.dt));
        Ok(Self {
            dt: cfg.dt,
            residual_kind: cfg.residual,
            solved_loop,
            reference: Reference::new(dim),
            terms: Terms::new(&model),
            residuals: Residuals::new(observer, generator, dim, cfg.error_kd, damping_filter),
            gate: DetectionGate::new(
                dim,
                detector,
                BiasCapture::new(dim, cfg.bias_window, cfg.dt),
                // The minimum engagement: three time constants of the filter.
                momentum_filter.map(|a| (a, (3.0 / (cfg.reaction_filter * cfg.dt)).ceil() as u64)),
            ),
            estimator,
            reaction: ReactionStage::new(
                dim,
                &cfg.reaction,
                &cfg.kp,
                &cfg.kd,
                cfg.friction.clone(),
                momentum_filter,
            ),
            saturation: Saturation::new(dim, cfg.torque_limit.as_deref()),
            contact_input: dim.vector(),
            steps: 0,
            model,
        })
    }

    /// The torque of the last step, and the kinematics of its q with the scratch of the
    /// model's products (which the closed loop's plant uses until the next step).
    #[inline(always)]
    pub(crate) fn torque_and_kinematics(&mut self) -> (&[f64], &mut M::Workspace) {
        (self.reaction.tau.as_ref(), &mut self.terms.ws)
    }
    /// The contact estimate of the last step.
    #[inline(always)]
    pub(crate) fn estimate(&self) -> &ContactEstimate {
        self.estimator.estimate()
    }
    pub(crate) fn momentum_residual(&self) -> &[f64] {
        self.residuals.momentum()
    }
    pub(crate) fn error_residual(&self) -> &[f64] {
        self.residuals.reported.as_ref()
    }
    pub(crate) fn reaction_estimate(&self) -> Option<&[f64]> {
        self.reaction
            .filters_estimate()
            .then(|| self.reaction.estimate.as_ref())
    }
    pub(crate) fn residual(&self) -> &[f64] {
        self.gate.residual.as_ref()
    }
    #[inline(always)]
    pub(crate) fn torque(&self) -> &[f64] {
        self.reaction.tau.as_ref()
    }
    pub(crate) fn bias(&self) -> &[f64] {
        self.gate.bias.bias.as_ref()
    }
    pub(crate) fn tracked(&self) -> &[f64] {
        self.reaction.tracked.q.as_ref()
    }
    pub(crate) fn desired(&self) -> &[f64] {
        self.reference.nominal.q.as_ref()
    }
    /// The torque the observer integrates at the next tick (N·m).
    pub(crate) fn set_applied(&mut self, tau: &[f64]) {
        self.reaction.tau.as_mut().copy_from_slice(tau);
    }

    /// Starts over at the measured state (q, qd) (checked by the caller).
    pub(crate) fn reset(&mut self, q: &[f64], qd: &[f64]) {
        self.terms.evaluate(&self.model, q, qd);
        self.residuals.reset(&self.terms, qd);
        self.gate.reset();
        self.estimator.reset();
        self.reaction.reset();
        self.steps = 0;
    }

    /// One tick with the measured (q, qd) (length n, finite). The observer integrates the
    /// torque in `reaction.tau`: the one commanded at the previous tick, or the one applied.
    #[inline]
    pub(crate) fn step(&mut self, q: &[f64], qd: &[f64]) {
        let n = self.model.dim().n();
        let (q, qd) = (&q[..n], &qd[..n]);
        let model = &self.model;
        self.reference.sample(self.steps, self.dt);
        self.terms.evaluate(model, q, qd);

        // Residuals: both, every tick.
        self.residuals
            .update_momentum(&self.terms, qd, self.reaction.tau.as_ref(), self.steps);
        let (kp, kd) = self.reaction.gains();
        self.residuals.update_error(
            model,
            &mut self.terms,
            q,
            qd,
            &self.reference.nominal,
            kp,
            kd,
        );
        let engaged_solved = self.solved_loop && self.gate.detector.is_active();
        if engaged_solved {
            let kc = self.reaction.kc().unwrap_or(&[]);
            self.residuals.solve_engaged(model, &mut self.terms, q, kc);
        }
        if !self.residuals.finite(engaged_solved) {
            self.gate.skip(self.residuals.selected(self.residual_kind));
            self.fault();
            return;
        }

        // Detection on the residual in use. A filtered strategy's estimate τ̄ follows the
        // residual while the collision detected at the previous tick is in progress.
        let selected = self.residuals.selected(self.residual_kind);
        let was_active = self.gate.detector.is_active();
        self.reaction
            .update_estimate(selected, self.gate.bias.bias.as_ref(), was_active);
        let gate = self
            .gate
            .update(selected, self.residuals.raw.as_ref(), qd, engaged_solved);
        if gate.onset {
            if self.solved_loop {
                // Engage with the consistent estimate from the first reacting tick.
                let kc = self.reaction.kc().unwrap_or(&[]);
                self.residuals.solve(model, &mut self.terms, q, kc);
                self.gate.replace_residual(self.residuals.error.as_ref());
            }
            self.reaction.on_onset();
        }

        // The estimate the controller reports and estimates the contact from: the low-passed
        // residual of a filtered strategy, or the error residual with the damping force under
        // its solved reaction.
        let engaged = self.solved_loop && gate.active;
        self.residuals.report(
            model,
            &mut self.terms,
            &self.reference.nominal,
            self.reaction.gains().1,
            engaged,
        );
        let contact_input: &[f64] = if self.reaction.filters_estimate() {
            self.reaction.estimate.as_ref()
        } else if engaged && self.residuals.adds_damping() {
            let (r, d) = (
                &self.gate.residual.as_ref()[..n],
                &self.residuals.damping.as_ref()[..n],
            );
            let out = &mut self.contact_input.as_mut()[..n];
            for i in 0..n {
                out[i] = r[i] + d[i];
            }
            self.contact_input.as_ref()
        } else {
            self.gate.residual.as_ref()
        };

        // Contact estimate while a collision is in progress.
        if gate.active {
            self.estimator.update(
                model,
                &self.terms.ws,
                contact_input,
                self.gate.detector.link(),
            );
        } else {
            self.estimator.reset();
        }

        // Reaction and saturation.
        // The time since the onset (s), which only a reflex reads.
        let (detector, steps, dt) = (&self.gate.detector, self.steps, self.dt);
        let since_onset = || {
            let onset = detector.onset_step().unwrap_or(steps);
            steps.saturating_sub(onset) as f64 * dt
        };
        self.reaction.command(
            model,
            &mut self.terms,
            q,
            qd,
            &self.reference.nominal,
            self.gate.residual.as_ref(),
            gate.active,
            since_onset,
        );
        if !crate::error::all_finite(&self.reaction.tau.as_ref()[..self.model.dim().n()]) {
            self.fault();
            return;
        }
        self.saturation.apply(self.reaction.tau.as_mut());
        self.steps += 1;
    }

    /// The end of a tick one of whose intermediates was not finite (the measured state, the
    /// reference or the applied torque is finite but far outside the model's range): the
    /// estimate is [`ContactEstimate::NON_FINITE`], the observer starts afresh at the next
    /// sample, and the torque is the fault hold: gravity compensation `g(q)` clamped to the
    /// motor limits (zero where `g(q)` is not finite either), with no feedback term. It feeds
    /// no energy from a state that cannot be trusted into the arm, keeps it from falling, and
    /// stays within the limits (`docs/errors.md`). The detector's and the reaction's state
    /// (an active collision, a latched stop) are kept.
    #[cold]
    #[inline(never)]
    fn fault(&mut self) {
        self.residuals.restart();
        self.estimator.fault();
        self.saturation
            .hold(self.terms.g.as_ref(), self.reaction.tau.as_mut());
        self.steps += 1;
    }
}
