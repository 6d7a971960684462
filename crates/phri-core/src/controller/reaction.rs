//! The reaction stage: the reference the arm tracks and the torque law, nominal or reacting,
//! with the latch of a protective stop.
//!
//! With the momentum residual the reaction strategy acts on its estimate low-passed
//! (`reaction_filter`, `docs/reaction.md`): τ̄ follows the residual while a collision is in
//! progress and decays back to zero after the release, so that the reference moves smoothly
//! both ways.
//!
//! The impedance and the brake are latched too: once engaged they stay until `resume` or
//! `reset`. An impedance that released with the residual switched back to the stiff
//! computed-torque law, pressed the part again and re-engaged: it hammered a clamped part
//! 8–37 times in the collision benchmark.
//!
//! A stop, and the hold after a reflex, is latched: it keeps the position of the arm when the
//! reaction engaged until `resume` or `reset`, even if the residual falls below release (resuming
//! then would drive the arm straight back into whatever it hit) and even if a new contact starts
//! meanwhile (which must not move the hold to wherever the arm has been pushed).

use super::config::Reaction;
use super::reference::Setpoint;
use super::terms::Terms;
use crate::control::{computed_torque_terms, impedance_terms};
use crate::model::Model;
use crate::model::dim::Dim;
use crate::model::friction::JointFriction;

/// The reaction with its per-joint parameters.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = "D::Vector: crate::model::Persist"))]
enum Law<D: Dim> {
    /// Keep tracking q_d.
    None,
    /// Hold the position at detection.
    Stop,
    /// Track `q_d + K_P⁻¹ K_C r` (r: the residual in use, or its low-passed τ̄).
    Strategy {
        kc: D::Vector,
        kc_over_kp: D::Vector,
    },
    /// Joint impedance around q_d.
    Impedance {
        stiffness: D::Vector,
        damping: D::Vector,
    },
    /// `tau = g + K_R r` for `duration` s, then hold.
    Reflex { gain: D::Vector, duration: f64 },
    /// `tau = g − rate · M q̇` (`rate` on every joint), latched.
    Brake { rate: D::Vector },
}

/// The position held by a stop (rad).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = "D::Vector: crate::model::Persist"))]
struct Hold<D: Dim> {
    position: D::Vector,
    set: bool,
}

impl<D: Dim> Hold<D> {
    /// Tracks the held position (taken from `q` the first time) at rest.
    #[inline]
    fn track(&mut self, q: &[f64], tracked: &mut Setpoint<D>) {
        if !self.set {
            self.position.as_mut().copy_from_slice(q);
            self.set = true;
        }
        tracked.hold_at(self.position.as_ref());
    }
}

/// The control law of the tick and the torque it commands.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        bound = "D: crate::model::Persist, D::Vector: crate::model::Persist, Hold<D>: crate::model::Persist, Law<D>: crate::model::Persist, Setpoint<D>: crate::model::Persist"
    )
)]
pub(crate) struct ReactionStage<D: Dim> {
    dim: D,
    law: Law<D>,
    kp: D::Vector,
    kd: D::Vector,
    latched: bool,
    hold: Hold<D>,
    /// The reference tracked this tick: q_d, or the reaction's.
    pub(crate) tracked: Setpoint<D>,
    /// The commanded torque (N·m); saturated by the next stage.
    pub(crate) tau: D::Vector,
    /// The strategy's low-passed estimate τ̄ (N·m), when it filters its estimate.
    pub(crate) estimate: D::Vector,
    /// The filter coefficient of τ̄ (`defaults::reaction_filter_coefficient`), or None when
    /// the strategy acts on the residual itself.
    filter: Option<f64>,
    v: D::Vector,
    /// Zeros: the brake's reference velocity, acceleration and stiffness, and its Coriolis term
    /// (the braking law leaves the Coriolis torque to the arm: it does no work).
    zeros: D::Vector,
    /// The friction the computed-torque law compensates in its feed-forward.
    friction: Option<JointFriction>,
}

impl<D: Dim> ReactionStage<D> {
    /// `reaction`, `kp`, `kd` of length n and `friction` of n joints (validated); `filter` is
    /// the coefficient of the strategy's low-pass on its estimate (None: it acts on the
    /// residual itself).
    pub(crate) fn new(
        dim: D,
        reaction: &Reaction,
        kp: &[f64],
        kd: &[f64],
        friction: Option<JointFriction>,
        filter: Option<f64>,
    ) -> Self {
        let law = match reaction {
            Reaction::None => Law::None,
            Reaction::Stop => Law::Stop,
            Reaction::Strategy { kc } => {
                let mut kc_over_kp = dim.vector();
                for (r, (c, p)) in kc_over_kp.as_mut().iter_mut().zip(kc.iter().zip(kp)) {
                    *r = c / p;
                }
                Law::Strategy {
                    kc: dim.vector_from(kc),
                    kc_over_kp,
                }
            }
            Reaction::Impedance { stiffness, damping } => Law::Impedance {
                stiffness: dim.vector_from(stiffness),
                damping: dim.vector_from(damping),
            },
            Reaction::Reflex { gain, duration } => Law::Reflex {
                gain: dim.vector_from(gain),
                duration: *duration,
            },
            Reaction::Brake { rate } => {
                let mut v = dim.vector();
                v.as_mut().fill(*rate);
                Law::Brake { rate: v }
            }
        };
        Self {
            dim,
            law,
            kp: dim.vector_from(kp),
            kd: dim.vector_from(kd),
            latched: false,
            hold: Hold {
                position: dim.vector(),
                set: false,
            },
            tracked: Setpoint::zeros(dim),
            tau: dim.vector(),
            estimate: dim.vector(),
            filter: filter.filter(|_| matches!(reaction, Reaction::Strategy { .. })),
            v: dim.vector(),
            zeros: dim.vector(),
            friction,
        }
    }

    /// Whether the strategy acts on its low-passed estimate τ̄ (read it in `estimate`).
    #[inline(always)]
    pub(crate) fn filters_estimate(&self) -> bool {
        self.filter.is_some()
    }

    /// Advances τ̄ by one tick towards `residual − bias` while `engaged` (a collision in
    /// progress at the previous tick), towards zero otherwise (nothing when the strategy does
    /// not filter its estimate).
    #[inline(always)]
    pub(crate) fn update_estimate(&mut self, residual: &[f64], bias: &[f64], engaged: bool) {
        let Some(a) = self.filter else {
            return;
        };
        let n = self.dim.n();
        estimate_step(
            a,
            &residual[..n],
            &bias[..n],
            engaged,
            &mut self.estimate.as_mut()[..n],
        );
    }

    /// K_P and K_D (1/s², 1/s).
    #[inline(always)]
    pub(crate) fn gains(&self) -> (&[f64], &[f64]) {
        (self.kp.as_ref(), self.kd.as_ref())
    }
    /// K_C of the reaction strategy.
    #[inline(always)]
    pub(crate) fn kc(&self) -> Option<&[f64]> {
        match &self.law {
            Law::Strategy { kc, .. } => Some(kc.as_ref()),
            _ => None,
        }
    }
    pub(crate) fn is_latched(&self) -> bool {
        self.latched
    }
    /// Clears a latched stop.
    pub(crate) fn resume(&mut self) {
        self.latched = false;
        self.hold.set = false;
    }
    /// No latch, no hold, zero torque, τ̄ zero.
    pub(crate) fn reset(&mut self) {
        self.tau.as_mut().fill(0.0);
        self.estimate.as_mut().fill(0.0);
        self.hold.set = false;
        self.latched = false;
    }
    /// A collision was detected at this tick: a hold not latched is taken afresh.
    #[inline]
    pub(crate) fn on_onset(&mut self) {
        if !self.latched {
            self.hold.set = false;
        }
    }

    /// The torque of this tick into `tau`: `residual` is the contact-torque estimate in use,
    /// `since_onset` gives the time since the collision was detected (s; evaluated only by a
    /// reflex).
    #[inline(always)]
    pub(crate) fn command<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        terms: &mut Terms<M>,
        q: &[f64],
        qd: &[f64],
        nominal: &Setpoint<D>,
        residual: &[f64],
        active: bool,
        since_onset: impl FnOnce() -> f64,
    ) {
        let n = self.dim.n();
        self.tracked.copy_from(nominal);
        if active
            && matches!(
                self.law,
                Law::Stop | Law::Reflex { .. } | Law::Brake { .. } | Law::Impedance { .. }
            )
        {
            self.latched = true;
        }
        let mut law_done = false;
        // The filtered strategy keeps shifting the reference after the release, while τ̄
        // decays (τ̄ = 0 leaves q_d exactly).
        if active || self.latched || self.filter.is_some() {
            match &self.law {
                Law::None => {}
                Law::Strategy { kc_over_kp, .. } => {
                    let source = if self.filter.is_some() {
                        self.estimate.as_ref()
                    } else {
                        residual
                    };
                    let (q_d, k, r) = (
                        &nominal.q.as_ref()[..n],
                        &kc_over_kp.as_ref()[..n],
                        &source[..n],
                    );
                    let q_ref = &mut self.tracked.q.as_mut()[..n];
                    for i in 0..n {
                        q_ref[i] = q_d[i] + k[i] * r[i];
                    }
                }
                Law::Stop => self.hold.track(q, &mut self.tracked),
                Law::Impedance { stiffness, damping } => {
                    impedance_terms(
                        model,
                        &mut terms.ws,
                        q,
                        qd,
                        nominal.q.as_ref(),
                        nominal.qd.as_ref(),
                        nominal.qdd.as_ref(),
                        stiffness.as_ref(),
                        damping.as_ref(),
                        None,
                        residual,
                        terms.c_qd.as_ref(),
                        terms.g.as_ref(),
                        self.v.as_mut(),
                        self.tau.as_mut(),
                    );
                    law_done = true;
                }
                Law::Brake { rate } => {
                    // τ = M (0 + rate (0 − q̇) + 0) + 0 + g: the computed-torque law with a zero
                    // reference velocity and no stiffness, without the Coriolis term, so that
                    // q̇ᵀ τ_feedback = −rate q̇ᵀ M q̇ ≤ 0: the law only takes energy out.
                    let z = self.zeros.as_ref();
                    computed_torque_terms(
                        model,
                        &mut terms.ws,
                        q,
                        qd,
                        q,
                        z,
                        z,
                        z,
                        rate.as_ref(),
                        z,
                        terms.g.as_ref(),
                        self.v.as_mut(),
                        self.tau.as_mut(),
                    );
                    law_done = true;
                }
                Law::Reflex { gain, duration } => {
                    if active && since_onset() < *duration {
                        let (g, k, r) =
                            (&terms.g.as_ref()[..n], &gain.as_ref()[..n], &residual[..n]);
                        let tau = &mut self.tau.as_mut()[..n];
                        for i in 0..n {
                            tau[i] = g[i] + k[i] * r[i];
                        }
                        law_done = true;
                    } else {
                        self.hold.track(q, &mut self.tracked);
                    }
                }
            }
        }
        if !law_done {
            let t = &self.tracked;
            computed_torque_terms(
                model,
                &mut terms.ws,
                q,
                qd,
                t.q.as_ref(),
                t.qd.as_ref(),
                t.qdd.as_ref(),
                self.kp.as_ref(),
                self.kd.as_ref(),
                terms.c_qd.as_ref(),
                terms.g.as_ref(),
                self.v.as_mut(),
                self.tau.as_mut(),
            );
            // Friction compensation: the feed-forward also supplies what the friction takes,
            // so that the tracking error is driven by the contact alone.
            if let Some(f) = &self.friction {
                let v = &mut self.v.as_mut()[..n];
                f.torque_into(&qd[..n], v);
                let tau = &mut self.tau.as_mut()[..n];
                for i in 0..n {
                    tau[i] += v[i];
                }
            }
        }
    }
}

/// One tick of the reaction filter's estimate τ̄ (`estimate`, N·m): towards `residual − bias`
/// while `engaged`, towards zero otherwise, with coefficient `a`
/// ([`crate::control::bound::reaction_filter_coefficient`]).
#[inline(always)]
fn estimate_step(a: f64, residual: &[f64], bias: &[f64], engaged: bool, estimate: &mut [f64]) {
    for i in 0..estimate.len() {
        let target = if engaged { residual[i] - bias[i] } else { 0.0 };
        estimate[i] += a * (target - estimate[i]);
    }
}

/// The estimate τ̄ (N·m) a momentum-residual reaction strategy with a reaction filter acted on,
/// recomputed from a log: `residual` (T·n values, row-major, N·m, bias already removed) and
/// `detected` (T, whether a collision was in progress after each tick), the filter's cut-off
/// `reaction_filter` (1/s, > 0) and the period `dt` (s). τ̄ starts at zero and follows the
/// residual at tick k while a collision was in progress after tick k − 1, exactly as the
/// controller's reaction stage does. `out` has T·n values.
pub fn replay_reaction_estimate(
    n: usize,
    residual: &[f64],
    detected: &[bool],
    reaction_filter: f64,
    dt: f64,
    out: &mut [f64],
) -> crate::error::Result<()> {
    crate::error::check_positive_scalar("reaction_filter", reaction_filter)?;
    crate::error::check_positive_scalar("dt", dt)?;
    let t = detected.len();
    if n == 0 || residual.len() != t * n || out.len() != t * n {
        return Err(crate::error::Error::Invalid {
            arg: "residual",
            reason: format!(
                "expected {t} rows of {n} values (and as many out), got {} and {}",
                residual.len(),
                out.len()
            ),
        });
    }
    let a = crate::control::bound::reaction_filter_coefficient(reaction_filter, dt);
    let zero = vec![0.0; n];
    let mut state = vec![0.0; n];
    let mut was_active = false;
    for k in 0..t {
        estimate_step(
            a,
            &residual[k * n..(k + 1) * n],
            &zero,
            was_active,
            &mut state,
        );
        out[k * n..(k + 1) * n].copy_from_slice(&state);
        was_active = detected[k];
    }
    Ok(())
}
