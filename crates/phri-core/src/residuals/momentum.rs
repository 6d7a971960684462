//! Residuals: estimates of the contact torque `tau_ext` (`docs/residuals.md`).
//!
//! * The **momentum observer** `r = K_I [p − p_0 − ∫ (tau − tau_f + Cᵀ qd − g + r) ds]`,
//!   `p = M qd`, so that `ṙ = K_I (tau_ext − r)`; `tau_f(qd)` is the joint friction the model
//!   knows ([`JointFriction`], none by default). With `β = Cᵀ qd − g − tau_f(qd)`, a function of
//!   the sampled state, and `dt_k = t_k − t_{k−1}`:
//!   - a **held** torque (`tau_{k−1}` applied from sample k−1 to k: a command in a digital loop)
//!     `I_k = I_{k−1} + dt_k (tau_{k−1} + r_{k−1}) + dt_k (β_{k−1} + β_k)/2`;
//!   - a **sampled** torque (`tau_k` the value of a continuous signal at sample k: a measured
//!     torque) `I_k = I_{k−1} + dt_k (tau_{k−1} + tau_k)/2 + dt_k r_{k−1} + dt_k (β_{k−1} + β_k)/2`;
//!
//!   then `r_k = K_I (p_k − p_0 − I_k)`. β always by the trapezoid: the left rectangle leaves a
//!   0.01–0.03 N·m floor at 1 kHz, the trapezoid ~2e-5. Each component follows
//!   `r_k = (1 − k_i dt) r_{k−1} + k_i dt tau_ext` for a constant contact torque: a first-order
//!   low-pass with pole `1 − k_i dt`.
//! * The **error-based residual** `r_err = M(q) [K_P (q − q_ref) + K_D (qd − qd_ref)]` (the K_D
//!   term off by default), with the sign convention of `docs/conventions.md`: a push that makes
//!   q exceed q_ref is positive (the paper's eq. 7 prints the opposite sign). With the friction
//!   of a computed-torque loop that did not compensate it, `+ tau_f(qd)` (quasi-static).

use crate::arm::{PlanarArm, SizedModel};
use crate::dim::Dim;
use crate::dynamics::{SizedWorkspace, Workspace, with_model};
use crate::error::{
    Error, Result, all_finite, check_finite, check_positive, check_positive_scalar,
    expand_per_joint,
};
use crate::friction::JointFriction;
use crate::model::Model;
use crate::model::planar::{PlanarModel, PlanarWorkspace};
use crate::signal::TorqueSignal;
use crate::specialise::{each_size, each_size_triple, map_size, size_mismatch, specialised_enum};

/// What the observer knows beyond the rigid model: how to read the torque and the joint
/// friction. The default is a held torque and no friction (phri's own loop).
#[derive(Debug, Clone, Default, PartialEq)]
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

type MomentumOf<D> = Momentum<D>;
specialised_enum! {
    #[derive(Debug, Clone)]
    enum SizedMomentum of MomentumOf
}

/// The observer's state and arithmetic, without kinematics of its own: the caller feeds it the
/// kinematics (or the terms) it has already computed for the tick, so sin/cos are evaluated
/// once. A held torque and no friction model: a caller with friction subtracts it from β.
#[derive(Debug, Clone)]
pub struct ObserverCore {
    inner: SizedMomentum,
}

impl ObserverCore {
    /// `gain`: K_I (1/s), one value for every joint or one per joint, > 0; `dt`: period (s), > 0.
    pub fn try_new(arm: &PlanarArm, gain: &[f64], dt: f64) -> Result<Self> {
        Ok(Self {
            inner: map_size!(&arm.model, SizedModel => SizedMomentum, m => {
                Momentum::try_new(m.dim(), gain, dt)?
            }),
        })
    }

    /// The observer gains K_I (1/s).
    pub fn gain(&self) -> &[f64] {
        each_size!(&self.inner, SizedMomentum, o => o.gain())
    }
    /// The period (s).
    pub fn dt(&self) -> f64 {
        each_size!(&self.inner, SizedMomentum, o => o.dt())
    }
    /// The current residual r (N·m).
    pub fn residual(&self) -> &[f64] {
        each_size!(&self.inner, SizedMomentum, o => o.residual())
    }
    /// Whether the observer has been started.
    pub fn is_initialized(&self) -> bool {
        each_size!(&self.inner, SizedMomentum, o => o.is_initialized())
    }

    /// Starts at (q, qd) with the kinematics of q in `ws`: `p_0 = M(q) qd`, integral and r cleared.
    pub fn reset(&mut self, arm: &PlanarArm, ws: &mut Workspace, qd: &[f64]) {
        each_size_triple!(
            (&mut self.inner, &arm.model, &mut ws.inner),
            (SizedMomentum, SizedModel, SizedWorkspace),
            (o, m, w) => o.reset(m, w, qd, None),
            else size_mismatch("observer", arm.n())
        )
    }

    /// One update with the kinematics of the new q in `ws`, the new qd and `tau`, the torque
    /// applied over the period that just ended.
    #[inline]
    pub fn update(&mut self, arm: &PlanarArm, ws: &mut Workspace, qd: &[f64], tau: &[f64]) {
        each_size_triple!(
            (&mut self.inner, &arm.model, &mut ws.inner),
            (SizedMomentum, SizedModel, SizedWorkspace),
            (o, m, w) => { let dt = o.dt(); o.update(m, w, qd, tau, dt) },
            else size_mismatch("observer", arm.n())
        )
    }

    /// One update from terms the caller already computed for the new sample: `p = M(q) qd`
    /// and `beta = C(q, qd)ᵀ qd − g(q)` (minus the friction torque, if any).
    #[inline]
    pub fn update_from_terms(&mut self, p: &[f64], beta: &[f64], tau: &[f64]) {
        // No friction model here, so the velocity is never read.
        each_size!(&mut self.inner, SizedMomentum, o => o.update_from_terms(p, beta, &[], tau))
    }
}

/// A model, its workspace and an observer of the same size.
#[derive(Debug, Clone)]
struct ObserverUnit<D: Dim> {
    model: PlanarModel<D>,
    ws: PlanarWorkspace<D>,
    state: Momentum<D>,
    /// The state kept while an update is tried (restored when it overflows).
    saved: [D::Vector; 4],
}

type ObserverUnitOf<D> = ObserverUnit<D>;
specialised_enum! {
    #[derive(Debug, Clone)]
    enum SizedObserver of ObserverUnitOf
}

/// The momentum observer with its own model and scratch space. Allocation-free after
/// construction.
#[derive(Debug, Clone)]
pub struct MomentumObserver {
    arm: PlanarArm,
    unit: SizedObserver,
}

impl MomentumObserver {
    /// `gain`: K_I (1/s), one value for every joint or one per joint, > 0; `dt`: period (s), > 0.
    /// A held torque, no friction.
    pub fn try_new(arm: &PlanarArm, gain: &[f64], dt: f64) -> Result<Self> {
        Self::try_with_options(arm, gain, dt, ObserverOptions::default())
    }

    /// As [`MomentumObserver::try_new`], with the torque convention and the friction model of
    /// `options` (a friction of another number of joints is refused).
    pub fn try_with_options(
        arm: &PlanarArm,
        gain: &[f64],
        dt: f64,
        options: ObserverOptions,
    ) -> Result<Self> {
        let obs = Self {
            arm: arm.clone(),
            unit: map_size!(&arm.model, SizedModel => SizedObserver, m => ObserverUnit {
                model: m.clone(),
                ws: m.workspace(),
                state: Momentum::try_with(m.dim(), gain, dt, options.clone())?,
                saved: [m.dim().vector(), m.dim().vector(), m.dim().vector(), m.dim().vector()],
            }),
        };
        check_observer_gain("gain", obs.gain(), dt)?;
        Ok(obs)
    }
    /// The observer gains K_I (1/s).
    pub fn gain(&self) -> &[f64] {
        each_size!(&self.unit, SizedObserver, u => u.state.gain())
    }
    /// The period (s) of an update without its own `dt`.
    pub fn dt(&self) -> f64 {
        each_size!(&self.unit, SizedObserver, u => u.state.dt())
    }
    /// What a torque sample means to this observer.
    pub fn torque_signal(&self) -> TorqueSignal {
        each_size!(&self.unit, SizedObserver, u => u.state.torque_signal())
    }
    /// The friction model subtracted from the torque, if any.
    pub fn friction(&self) -> Option<&JointFriction> {
        each_size!(&self.unit, SizedObserver, u => u.state.friction())
    }
    /// The current residual r (N·m).
    pub fn residual(&self) -> &[f64] {
        each_size!(&self.unit, SizedObserver, u => u.state.residual())
    }
    /// Whether `reset` (or a first `update`) has started the observer.
    pub fn is_initialized(&self) -> bool {
        each_size!(&self.unit, SizedObserver, u => u.state.is_initialized())
    }

    /// Starts the observer at state (q, qd): `p_0 = M(q) qd`, integral and r cleared. With a
    /// sampled torque the observer also needs the torque sample there: use
    /// [`MomentumObserver::reset_with_torque`] (refused here, nothing changes).
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        if self.torque_signal() == TorqueSignal::Sampled {
            return Err(Error::Invalid {
                arg: "tau",
                reason: "required: with torque = \"sampled\" the observer starts from the \
                         torque sample at (q, qd)"
                    .into(),
            });
        }
        self.start(q, qd, None)
    }

    /// Starts the observer at state (q, qd) with `tau`, the torque sample there (N·m; read by
    /// a sampled torque, checked and ignored by a held one).
    pub fn reset_with_torque(&mut self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<()> {
        self.arm.check_state("tau", tau)?;
        self.start(q, qd, Some(tau))
    }

    fn start(&mut self, q: &[f64], qd: &[f64], tau: Option<&[f64]>) -> Result<()> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        each_size!(&mut self.unit, SizedObserver, u => {
            u.model.update_kinematics(q, &mut u.ws);
            u.state.try_reset(&u.model, &mut u.ws, q, qd, tau)
        })
    }

    /// One update with the new measurement (q, qd) and `tau` (N·m): with a held torque the
    /// torque applied over the period that just ended, with a sampled one the torque sample at
    /// (q, qd). The period is the observer's `dt`. Returns r (N·m). Validated; on error
    /// (including a finite state so large that the residual overflows) nothing changes. If the
    /// observer was never reset, this call resets it at (q, qd) (and `tau`) and returns r = 0.
    pub fn update(&mut self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<&[f64]> {
        let dt = self.dt();
        self.update_dt(q, qd, tau, dt)
    }

    /// [`MomentumObserver::update`] over a period of `dt` s since the last sample (> 0,
    /// finite): irregular sampling.
    pub fn update_dt(&mut self, q: &[f64], qd: &[f64], tau: &[f64], dt: f64) -> Result<&[f64]> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        self.arm.check_state("tau", tau)?;
        check_positive_scalar("dt", dt)?;
        // The same bound as at construction, for this period: K_I·dt ≥ 2 would diverge.
        check_observer_gain("dt", self.gain(), dt)?;
        each_size!(&mut self.unit, SizedObserver, u => {
            u.model.update_kinematics(q, &mut u.ws);
            if u.state.is_initialized() {
                u.state.try_update(&u.model, &mut u.ws, q, qd, tau, dt, &mut u.saved)?;
            } else {
                u.state.try_reset(&u.model, &mut u.ws, q, qd, Some(tau))?;
            }
            Ok(u.state.residual())
        })
    }
}

/// The sample times of a log: a fixed period or one time stamp per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampling<'a> {
    /// Every sample `dt` s after the previous one (> 0).
    Period(f64),
    /// The time of every sample (s): T values, finite, strictly increasing.
    Times(&'a [f64]),
}

/// Runs the observer over a whole log: `q`, `qd`, `tau` are T×n row-major, `tau[k]` the torque
/// applied from sample k to k+1. Returns r (T×n), `r[0] = 0` (the observer starts at sample 0).
pub fn replay_observer(
    arm: &PlanarArm,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    gain: &[f64],
    dt: f64,
) -> Result<Vec<f64>> {
    replay_observer_with(
        arm,
        q,
        qd,
        tau,
        gain,
        Sampling::Period(dt),
        &ObserverOptions::default(),
    )
}

/// Runs the observer over a whole log (`q`, `qd`, `tau` T×n row-major) sampled as `sampling`
/// says, with the torque convention and friction of `options`: with a held torque `tau[k]` is
/// applied from sample k to k+1, with a sampled one it is the torque at sample k. Returns r
/// (T×n), `r[0] = 0` (the observer starts at sample 0).
pub fn replay_observer_with(
    arm: &PlanarArm,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    gain: &[f64],
    sampling: Sampling<'_>,
    options: &ObserverOptions,
) -> Result<Vec<f64>> {
    let n = arm.n();
    // Validates the gains and the period first (the order of the checks is part of the API).
    match sampling {
        Sampling::Period(dt) => {
            ObserverCore::try_new(arm, gain, dt)?;
        }
        // An irregular log is not refused for a long gap (K_I·dt ≥ 2 over one step): a
        // residual that diverges is refused below.
        Sampling::Times(_) => {
            check_positive("gain", &expand_per_joint("gain", gain, n)?)?;
        }
    }
    options.check(n)?;
    if q.len() % n != 0 || q.is_empty() {
        return Err(Error::Invalid {
            arg: "q",
            reason: format!("expected a T×{n} array with T ≥ 1, got {} values", q.len()),
        });
    }
    for (name, v) in [("qd", qd), ("tau", tau)] {
        if v.len() != q.len() {
            return Err(Error::Length {
                arg: name,
                expected: q.len(),
                got: v.len(),
            });
        }
    }
    if let Sampling::Times(t) = sampling {
        check_times(t, q.len() / n)?;
    }
    check_finite("q", q)?;
    check_finite("qd", qd)?;
    check_finite("tau", tau)?;
    let mut out = crate::error::try_buffer("q", "the residual log", q.len())?;
    each_size!(&arm.model, SizedModel, m => {
        replay(m, q, qd, tau, gain, sampling, options, &mut out)
    })?;
    if let Sampling::Times(t) = sampling
        && !all_finite(&out)
    {
        // A residual that diverged over irregular samples: blame the gain when a step was too
        // long for it (the bound a fixed period checks at construction).
        let longest = t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        check_observer_gain("gain", &expand_per_joint("gain", gain, n)?, longest)?;
    }
    crate::error::check_overflow_of_state(
        "the momentum residual",
        &out,
        &[("q", q)],
        &[("qd", qd), ("tau", tau)],
    )?;
    Ok(out)
}

/// `time`: `steps` values, finite, strictly increasing.
fn check_times(t: &[f64], steps: usize) -> Result<()> {
    if t.len() != steps {
        return Err(Error::Length {
            arg: "time",
            expected: steps,
            got: t.len(),
        });
    }
    check_finite("time", t)?;
    if let Some(k) = (1..t.len()).find(|&k| !(t[k] > t[k - 1])) {
        return Err(Error::Invalid {
            arg: "time",
            reason: format!(
                "must be strictly increasing: time[{k}] = {} after time[{}] = {}",
                t[k],
                k - 1,
                t[k - 1]
            ),
        });
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn replay<M: Model>(
    model: &M,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    gain: &[f64],
    sampling: Sampling<'_>,
    options: &ObserverOptions,
    out: &mut [f64],
) -> Result<()> {
    let n = model.dim().n();
    let period = match sampling {
        Sampling::Period(dt) => dt,
        Sampling::Times(_) => 1.0,
    };
    let mut obs = Momentum::try_with(model.dim(), gain, period, options.clone())?;
    let mut ws = model.workspace();
    let sampled = options.torque == TorqueSignal::Sampled;
    model.update_kinematics(&q[..n], &mut ws);
    obs.reset(model, &mut ws, &qd[..n], Some(&tau[..n]));
    for k in 1..q.len() / n {
        let row = k * n..(k + 1) * n;
        let dt = match sampling {
            Sampling::Period(dt) => dt,
            Sampling::Times(t) => t[k] - t[k - 1],
        };
        // Held: the torque of the period that ended at sample k; sampled: the sample at k.
        let tau_k = if sampled {
            &tau[row.clone()]
        } else {
            &tau[(k - 1) * n..k * n]
        };
        model.update_kinematics(&q[row.clone()], &mut ws);
        obs.update(model, &mut ws, &qd[row.clone()], tau_k, dt);
        out[row].copy_from_slice(obs.residual());
    }
    Ok(())
}

/// `r_err = M(q) [K_P (q − q_ref) + K_D (qd − qd_ref)]` with the kinematics of q in `ws`.
#[inline]
pub(crate) fn error_residual_terms<M: Model>(
    model: &M,
    ws: &mut M::Workspace,
    q: &[f64],
    qd: &[f64],
    q_ref: &[f64],
    qd_ref: &[f64],
    kp: &[f64],
    kd: Option<&[f64]>,
    scratch: &mut [f64],
    out: &mut [f64],
) {
    let n = model.dim().n();
    let (q, qd, q_ref, qd_ref, kp) = (&q[..n], &qd[..n], &q_ref[..n], &qd_ref[..n], &kp[..n]);
    let scratch = &mut scratch[..n];
    for i in 0..n {
        scratch[i] = kp[i] * (q[i] - q_ref[i]);
        if let Some(kd) = kd {
            scratch[i] += kd[i] * (qd[i] - qd_ref[i]);
        }
    }
    model.mass_times(ws, scratch, out);
}

/// `r_err = M(q) [K_P (q − q_ref) + K_D (qd − qd_ref)]` (`docs/residuals.md`) into `out`, with
/// the kinematics of q in `ws`. `kd = None` is the paper's K_P-only form. With `friction`, the
/// friction a computed-torque loop left uncompensated: `+ tau_f(qd)` (the static balance
/// `M K_P (q − q_ref) = tau_ext − tau_f`). `scratch` is an n-vector.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn error_residual_into(
    arm: &PlanarArm,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    q_ref: &[f64],
    qd_ref: &[f64],
    kp: &[f64],
    kd: Option<&[f64]>,
    friction: Option<&JointFriction>,
    scratch: &mut [f64],
    out: &mut [f64],
) {
    with_model!(arm, &mut ws.inner, (m, w) => {
        error_residual_terms(m, w, q, qd, q_ref, qd_ref, kp, kd, scratch, out)
    });
    if let Some(f) = friction {
        let n = arm.n();
        let (scratch, out) = (&mut scratch[..n], &mut out[..n]);
        f.torque_into(&qd[..n], scratch);
        for i in 0..n {
            out[i] += scratch[i];
        }
    }
}

/// Validated, allocating form of [`error_residual_into`] without friction. `kp`, `kd`: one
/// value or one per joint.
pub fn error_residual(
    arm: &PlanarArm,
    q: &[f64],
    qd: &[f64],
    q_ref: &[f64],
    qd_ref: &[f64],
    kp: &[f64],
    kd: Option<&[f64]>,
) -> Result<Vec<f64>> {
    error_residual_with(arm, q, qd, q_ref, qd_ref, kp, kd, None)
}

/// Validated, allocating form of [`error_residual_into`]. `kp`, `kd`: one value or one per
/// joint; `friction` of the arm's number of joints.
#[allow(clippy::too_many_arguments)]
pub fn error_residual_with(
    arm: &PlanarArm,
    q: &[f64],
    qd: &[f64],
    q_ref: &[f64],
    qd_ref: &[f64],
    kp: &[f64],
    kd: Option<&[f64]>,
    friction: Option<&JointFriction>,
) -> Result<Vec<f64>> {
    let n = arm.n();
    arm.check_state("q", q)?;
    arm.check_state("qd", qd)?;
    arm.check_state("q_ref", q_ref)?;
    arm.check_state("qd_ref", qd_ref)?;
    let kp = expand_per_joint("kp", kp, n)?;
    check_positive("kp", &kp)?;
    let kd = match kd {
        Some(kd) => {
            let kd = expand_per_joint("kd", kd, n)?;
            crate::error::check_non_negative("kd", &kd)?;
            Some(kd)
        }
        None => None,
    };
    check_friction(friction, n)?;
    let mut ws = Workspace::new(arm);
    arm.update_kinematics(q, &mut ws);
    let mut scratch = vec![0.0; n];
    let mut out = vec![0.0; n];
    error_residual_into(
        arm,
        &mut ws,
        q,
        qd,
        q_ref,
        qd_ref,
        &kp,
        kd.as_deref(),
        friction,
        &mut scratch,
        &mut out,
    );
    crate::error::check_overflow_of_state(
        "the error residual",
        &out,
        &[],
        &[
            ("q", q),
            ("q_ref", q_ref),
            ("qd", qd),
            ("qd_ref", qd_ref),
            ("kp", &kp),
            ("kd", kd.as_deref().unwrap_or(&[])),
        ],
    )?;
    Ok(out)
}
