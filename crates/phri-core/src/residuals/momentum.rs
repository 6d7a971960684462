//! The momentum observer's state and arithmetic over any [`Model`] (`docs/residuals.md`):
//!
//! The **momentum observer** `r = K_I [p − p_0 − ∫ (tau − tau_f + Cᵀ qd − g + r) ds]`,
//! `p = M qd`, so that `ṙ = K_I (tau_ext − r)`; `tau_f(qd)` is the joint friction the model
//! knows ([`JointFriction`], none by default). With `β = Cᵀ qd − g − tau_f(qd)`, a function of
//! the sampled state, and `dt_k = t_k − t_{k−1}`:
//! - a **held** torque (`tau_{k−1}` applied from sample k−1 to k: a command in a digital loop)
//!   `I_k = I_{k−1} + dt_k (tau_{k−1} + r_{k−1}) + dt_k (β_{k−1} + β_k)/2`;
//! - a **sampled** torque (`tau_k` the value of a continuous signal at sample k: a measured
//!   torque) `I_k = I_{k−1} + dt_k (tau_{k−1} + tau_k)/2 + dt_k r_{k−1} + dt_k (β_{k−1} + β_k)/2`;
//!
//! then `r_k = K_I (p_k − p_0 − I_k)`. β always by the trapezoid: the left rectangle leaves a
//! 0.01–0.03 N·m floor at 1 kHz, the trapezoid ~2e-5. Each component follows
//! `r_k = (1 − k_i dt) r_{k−1} + k_i dt tau_ext` for a constant contact torque: a first-order
//! low-pass with pole `1 − k_i dt`.
//!
//! [`Momentum`] is the one observer: the controller's residual stage holds one, and the public
//! `MomentumObserver` and `ObserverCore` (`observer.rs`) and the replay (`replay.rs`) run it.

use crate::error::{
    Error, Result, all_finite, check_positive, check_positive_scalar, expand_per_joint,
};
use crate::model::Model;
use crate::model::dim::Dim;
use crate::model::friction::JointFriction;
use crate::model::signal::TorqueSignal;

/// What the observer knows beyond the rigid model: how to read the torque and the joint
/// friction. The default is a held torque and no friction (phri's own loop).
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObserverOptions {
    /// What a torque sample means (`docs/residuals.md`).
    pub torque: TorqueSignal,
    /// The friction torque subtracted from the applied torque; `None`: none.
    pub friction: Option<JointFriction>,
}

impl ObserverOptions {
    /// Checks the friction against an arm of `n` joints.
    pub(crate) fn check(&self, n: usize) -> Result<()> {
        check_friction(self.friction.as_ref(), n)
    }
}

/// A friction model must have one joint per joint of the arm.
pub(crate) fn check_friction(friction: Option<&JointFriction>, n: usize) -> Result<()> {
    match friction {
        Some(f) if f.n() != n => Err(Error::Invalid {
            arg: "friction",
            reason: format!("has {} joints, the arm {n}", f.n()),
        }),
        _ => Ok(()),
    }
}

/// The integrated state of the observer for `D` joints.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "D: crate::model::Persist, D::Vector: crate::model::Persist")
)]
struct State<D: Dim> {
    dim: D,
    torque: TorqueSignal,
    gain: D::Vector,
    p0: D::Vector,
    integral: D::Vector,
    r: D::Vector,
    beta_prev: D::Vector,
    /// The torque sample of the previous update (sampled torque only).
    tau_prev: D::Vector,
    initialized: bool,
}

impl<D: Dim> State<D> {
    /// Starts at a sample with `p = M qd`, `β` and the torque sample `tau` (sampled torque).
    #[inline]
    fn start(&mut self, p: &[f64], beta: &[f64], tau: Option<&[f64]>) {
        let n = self.dim.n();
        self.p0.as_mut().copy_from_slice(&p[..n]);
        self.beta_prev.as_mut().copy_from_slice(&beta[..n]);
        match tau {
            Some(tau) => self.tau_prev.as_mut().copy_from_slice(&tau[..n]),
            None => self.tau_prev.as_mut().fill(0.0),
        }
        self.integral.as_mut().fill(0.0);
        self.r.as_mut().fill(0.0);
        self.initialized = true;
    }

    /// One step of the discrete observer (module docs) over a period of `dt` s: `p` and `β`
    /// at the new sample, `tau` the held torque of the period that ended or the new sample.
    #[inline(always)]
    fn advance(&mut self, p: &[f64], beta: &[f64], tau: &[f64], dt: f64) {
        let n = self.dim.n();
        let (gain, p0, p, beta, tau) = (
            &self.gain.as_ref()[..n],
            &self.p0.as_ref()[..n],
            &p[..n],
            &beta[..n],
            &tau[..n],
        );
        let integral = &mut self.integral.as_mut()[..n];
        let r = &mut self.r.as_mut()[..n];
        let beta_prev = &mut self.beta_prev.as_mut()[..n];
        match self.torque {
            TorqueSignal::Held => {
                for i in 0..n {
                    integral[i] += dt * (tau[i] + r[i]) + 0.5 * dt * (beta_prev[i] + beta[i]);
                    r[i] = gain[i] * (p[i] - p0[i] - integral[i]);
                }
            }
            TorqueSignal::Sampled => {
                let tau_prev = &mut self.tau_prev.as_mut()[..n];
                for i in 0..n {
                    integral[i] += 0.5 * dt * (tau_prev[i] + tau[i])
                        + dt * r[i]
                        + 0.5 * dt * (beta_prev[i] + beta[i]);
                    r[i] = gain[i] * (p[i] - p0[i] - integral[i]);
                }
                tau_prev.copy_from_slice(tau);
            }
        }
        beta_prev.copy_from_slice(beta);
    }
}

/// `out = beta − tau_f(qd)`, with `f` as scratch for the friction torque.
#[inline(always)]
fn subtract_friction(
    friction: &JointFriction,
    n: usize,
    qd: &[f64],
    beta: &[f64],
    f: &mut [f64],
    out: &mut [f64],
) {
    let f = &mut f[..n];
    friction.torque_into(&qd[..n], f);
    let (beta, out) = (&beta[..n], &mut out[..n]);
    for i in 0..n {
        out[i] = beta[i] - f[i];
    }
}

/// The `beta` the observer integrates: `beta − tau_f(qd)` (written into `out`, with `f` as
/// scratch) when there is a friction model, `beta` itself otherwise.
#[inline(always)]
fn net_beta<'a>(
    friction: Option<&JointFriction>,
    n: usize,
    qd: &[f64],
    beta: &'a [f64],
    f: &mut [f64],
    out: &'a mut [f64],
) -> &'a [f64] {
    match friction {
        Some(fr) => {
            subtract_friction(fr, n, qd, beta, f, out);
            out
        }
        None => beta,
    }
}

/// The observer's state and arithmetic for `D` joints, without kinematics of its own: the
/// controller feeds it the terms it has already computed for the tick.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        bound = "D: crate::model::Persist, D::Vector: crate::model::Persist, State<D>: crate::model::Persist"
    )
)]
pub(crate) struct Momentum<D: Dim> {
    dim: D,
    dt: f64,
    state: State<D>,
    friction: Option<JointFriction>,
    /// Scratch for an update that computes its own terms, and for the friction.
    p: D::Vector,
    beta: D::Vector,
    c_qd: D::Vector,
    g: D::Vector,
    f: D::Vector,
}

impl<D: Dim> Momentum<D> {
    /// `gain`: K_I (1/s), one value per joint, > 0 (checked by the caller); `dt` (s).
    pub(crate) fn new(dim: D, gain: &[f64], dt: f64, options: ObserverOptions) -> Self {
        Self {
            dim,
            dt,
            state: State {
                dim,
                torque: options.torque,
                gain: dim.vector_from(gain),
                p0: dim.vector(),
                integral: dim.vector(),
                r: dim.vector(),
                beta_prev: dim.vector(),
                tau_prev: dim.vector(),
                initialized: false,
            },
            friction: options.friction,
            p: dim.vector(),
            beta: dim.vector(),
            c_qd: dim.vector(),
            g: dim.vector(),
            f: dim.vector(),
        }
    }

    /// Validated construction (the checks and messages of [`ObserverCore::try_new`], including
    /// the stability bound `K_I·dt < 2`): held torque, no friction.
    pub(crate) fn try_new(dim: D, gain: &[f64], dt: f64) -> Result<Self> {
        let obs = Self::try_with(dim, gain, dt, ObserverOptions::default())?;
        check_observer_gain("gain", obs.gain(), dt)?;
        Ok(obs)
    }

    /// Validated construction with `options` (the friction checked against `dim`).
    pub(crate) fn try_with(
        dim: D,
        gain: &[f64],
        dt: f64,
        options: ObserverOptions,
    ) -> Result<Self> {
        let gain = expand_per_joint("gain", gain, dim.n())?;
        check_positive("gain", &gain)?;
        check_positive_scalar("dt", dt)?;
        options.check(dim.n())?;
        Ok(Self::new(dim, &gain, dt, options))
    }

    pub(crate) fn gain(&self) -> &[f64] {
        self.state.gain.as_ref()
    }
    pub(crate) fn dt(&self) -> f64 {
        self.dt
    }
    pub(crate) fn torque_signal(&self) -> TorqueSignal {
        self.state.torque
    }
    pub(crate) fn friction(&self) -> Option<&JointFriction> {
        self.friction.as_ref()
    }
    #[inline(always)]
    pub(crate) fn residual(&self) -> &[f64] {
        self.state.r.as_ref()
    }
    pub(crate) fn is_initialized(&self) -> bool {
        self.state.initialized
    }

    /// Starts from terms the caller computed at the first sample: `p = M(q) qd`,
    /// `beta = C(q, qd)ᵀ qd − g(q)` (the friction at `qd` is subtracted here). Held torque.
    #[inline]
    pub(crate) fn reset_from_terms(&mut self, p: &[f64], beta: &[f64], qd: &[f64]) {
        let beta = net_beta(
            self.friction.as_ref(),
            self.dim.n(),
            qd,
            beta,
            self.f.as_mut(),
            self.beta.as_mut(),
        );
        self.state.start(p, beta, None);
    }

    /// One update from terms the caller computed for the new sample (`p`, `beta` and `qd` as in
    /// [`Momentum::reset_from_terms`]) and `tau`, the torque applied over the period that just
    /// ended (held), over the observer's period.
    #[inline]
    pub(crate) fn update_from_terms(&mut self, p: &[f64], beta: &[f64], qd: &[f64], tau: &[f64]) {
        let beta = net_beta(
            self.friction.as_ref(),
            self.dim.n(),
            qd,
            beta,
            self.f.as_mut(),
            self.beta.as_mut(),
        );
        self.state.advance(p, beta, tau, self.dt);
    }

    /// `p = M qd` and `beta = Cᵀ qd − g − tau_f(qd)` into the scratch, with the kinematics of
    /// q in `ws`.
    fn own_terms<M: Model<Dim = D>>(&mut self, model: &M, ws: &mut M::Workspace, qd: &[f64]) {
        model.mass_times(ws, qd, self.p.as_mut());
        model.coriolis_products(ws, qd, self.c_qd.as_mut(), self.beta.as_mut());
        model.gravity(ws, self.g.as_mut());
        for (b, g) in self.beta.as_mut().iter_mut().zip(self.g.as_ref()) {
            *b -= g;
        }
        if let Some(fr) = &self.friction {
            let n = self.dim.n();
            let f = &mut self.f.as_mut()[..n];
            fr.torque_into(&qd[..n], f);
            for (b, f) in self.beta.as_mut().iter_mut().zip(f.iter()) {
                *b -= f;
            }
        }
    }

    /// Starts at (q, qd) with the kinematics of q in `ws`; `tau` is the torque sample there
    /// (used by a sampled torque only).
    pub(crate) fn reset<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        ws: &mut M::Workspace,
        qd: &[f64],
        tau: Option<&[f64]>,
    ) {
        self.own_terms(model, ws, qd);
        self.state.start(self.p.as_ref(), self.beta.as_ref(), tau);
    }

    /// [`Momentum::reset`] refusing (changing nothing) when the terms at (q, qd) are not
    /// finite; `q` is for the message.
    pub(crate) fn try_reset<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        ws: &mut M::Workspace,
        q: &[f64],
        qd: &[f64],
        tau: Option<&[f64]>,
    ) -> Result<()> {
        self.own_terms(model, ws, qd);
        let finite = all_finite(self.p.as_ref()) && all_finite(self.beta.as_ref());
        overflow_unless(finite, "the momentum M(q) qd", q, &[("qd", qd)])?;
        self.state.start(self.p.as_ref(), self.beta.as_ref(), tau);
        Ok(())
    }

    /// [`Momentum::update`] refusing (changing nothing) when the new residual is not finite;
    /// `q` is for the message. `saved` holds the state while the update is tried.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn try_update<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        ws: &mut M::Workspace,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        dt: f64,
        saved: &mut [D::Vector; 4],
    ) -> Result<()> {
        let st = &self.state;
        saved[0].as_mut().copy_from_slice(st.integral.as_ref());
        saved[1].as_mut().copy_from_slice(st.r.as_ref());
        saved[2].as_mut().copy_from_slice(st.beta_prev.as_ref());
        saved[3].as_mut().copy_from_slice(st.tau_prev.as_ref());
        self.update(model, ws, qd, tau, dt);
        let st = &mut self.state;
        let finite = all_finite(st.r.as_ref()) && all_finite(st.integral.as_ref());
        if !finite {
            st.integral.as_mut().copy_from_slice(saved[0].as_ref());
            st.r.as_mut().copy_from_slice(saved[1].as_ref());
            st.beta_prev.as_mut().copy_from_slice(saved[2].as_ref());
            st.tau_prev.as_mut().copy_from_slice(saved[3].as_ref());
        }
        overflow_unless(
            finite,
            "the momentum residual",
            q,
            &[("qd", qd), ("tau", tau)],
        )
    }

    /// One update with the kinematics of the new q in `ws`, the new qd, `tau` (held: the torque
    /// of the period that ended; sampled: the sample at the new q) over a period of `dt` s.
    #[inline]
    pub(crate) fn update<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        ws: &mut M::Workspace,
        qd: &[f64],
        tau: &[f64],
        dt: f64,
    ) {
        self.own_terms(model, ws, qd);
        self.state
            .advance(self.p.as_ref(), self.beta.as_ref(), tau, dt);
    }
}

/// `Ok` if `finite`, else the overflow of `what` blamed on the largest input (q as an angle).
fn overflow_unless(
    finite: bool,
    what: &'static str,
    q: &[f64],
    inputs: &[(&'static str, &[f64])],
) -> Result<()> {
    if finite {
        return Ok(());
    }
    crate::error::check_overflow_of_state(what, &[f64::NAN], &[("q", q)], inputs)
}

/// Refuses `K_I dt ≥ 2` on any joint: the discrete observer's pole `1 − K_I dt` is then on or
/// outside the unit circle and the residual diverges instead of tracking `tau_ext`
/// (`docs/residuals.md`). `arg` names the gain as the caller knows it (`gain`,
/// `observer_gain`).
pub fn check_observer_gain(arg: &'static str, gain: &[f64], dt: f64) -> Result<()> {
    match gain.iter().position(|&k| !(k * dt < 2.0)) {
        None => Ok(()),
        Some(i) => {
            let joint = if gain.iter().all(|&k| k == gain[i]) {
                String::new()
            } else {
                format!(" on joint {i}")
            };
            Err(Error::Invalid {
                arg,
                reason: format!(
                    "K_I·dt = {:?}{joint} must be < 2 for the discrete observer to be stable \
                     (K_I < {:?} 1/s at dt = {dt:?} s)",
                    gain[i] * dt,
                    2.0 / dt
                ),
            })
        }
    }
}
