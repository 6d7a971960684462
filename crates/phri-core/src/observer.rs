//! Residuals: estimates of the contact torque `tau_ext` (`docs/residuals.md`).
//!
//! * The **momentum observer** `r = K_I [p − p_0 − ∫ (tau + Cᵀ qd − g + r) ds]`, `p = M qd`, so
//!   that `ṙ = K_I (tau_ext − r)`. Discretized with the trapezoid on `β = Cᵀ qd − g`
//!   (the left rectangle leaves a 0.01–0.03 N·m floor at 1 kHz; the trapezoid ~2e-5):
//!   `I_k = I_{k−1} + dt (tau_{k−1} + r_{k−1}) + dt (β_{k−1} + β_k)/2`, `r_k = K_I (p_k − p_0 − I_k)`.
//!   Each component then follows `r_k = (1 − k_i dt) r_{k−1} + k_i dt tau_ext` for a constant
//!   contact torque: a first-order low-pass with pole `1 − k_i dt`.
//! * The **error-based residual** `r_err = M(q) [K_P (q − q_ref) + K_D (qd − qd_ref)]` (the K_D
//!   term off by default), with the sign convention of `docs/conventions.md`: a push that makes
//!   q exceed q_ref is positive (the paper's eq. 7 prints the opposite sign).

use crate::arm::{PlanarArm, SizedModel};
use crate::dim::Dim;
use crate::dynamics::{SizedWorkspace, Workspace, with_model};
use crate::error::{Error, Result, check_positive, check_positive_scalar, expand_per_joint};
use crate::model::Model;
use crate::model::planar::{PlanarModel, PlanarWorkspace};
use crate::specialise::{each_size, each_size_triple, map_size, size_mismatch, specialised_enum};

/// The observer's state and arithmetic for `D` joints, without kinematics of its own: the
/// controller feeds it the terms it has already computed for the tick.
#[derive(Debug, Clone)]
pub(crate) struct Momentum<D: Dim> {
    dim: D,
    dt: f64,
    gain: D::Vector,
    p0: D::Vector,
    integral: D::Vector,
    r: D::Vector,
    beta_prev: D::Vector,
    /// Scratch for an update that computes its own terms.
    p: D::Vector,
    beta: D::Vector,
    c_qd: D::Vector,
    g: D::Vector,
    initialized: bool,
}

impl<D: Dim> Momentum<D> {
    /// `gain`: K_I (1/s), one value per joint, > 0 (checked by the caller); `dt` (s).
    pub(crate) fn new(dim: D, gain: &[f64], dt: f64) -> Self {
        Self {
            dim,
            dt,
            gain: dim.vector_from(gain),
            p0: dim.vector(),
            integral: dim.vector(),
            r: dim.vector(),
            beta_prev: dim.vector(),
            p: dim.vector(),
            beta: dim.vector(),
            c_qd: dim.vector(),
            g: dim.vector(),
            initialized: false,
        }
    }

    /// Validated construction (the checks and messages of [`ObserverCore::try_new`]).
    pub(crate) fn try_new(dim: D, gain: &[f64], dt: f64) -> Result<Self> {
        let gain = expand_per_joint("gain", gain, dim.n())?;
        check_positive("gain", &gain)?;
        check_positive_scalar("dt", dt)?;
        Ok(Self::new(dim, &gain, dt))
    }

    pub(crate) fn gain(&self) -> &[f64] {
        self.gain.as_ref()
    }
    pub(crate) fn dt(&self) -> f64 {
        self.dt
    }
    #[inline(always)]
    pub(crate) fn residual(&self) -> &[f64] {
        self.r.as_ref()
    }
    pub(crate) fn is_initialized(&self) -> bool {
        self.initialized
    }

    /// Starts from terms the caller computed at the first sample: `p = M(q) qd`,
    /// `beta = C(q, qd)ᵀ qd − g(q)`.
    #[inline]
    pub(crate) fn reset_from_terms(&mut self, p: &[f64], beta: &[f64]) {
        let n = self.dim.n();
        self.p0.as_mut().copy_from_slice(&p[..n]);
        self.beta_prev.as_mut().copy_from_slice(&beta[..n]);
        self.start();
    }

    fn start(&mut self) {
        self.integral.as_mut().fill(0.0);
        self.r.as_mut().fill(0.0);
        self.initialized = true;
    }

    /// One update from terms the caller computed for the new sample (`p`, `beta` as in
    /// [`Momentum::reset_from_terms`]) and `tau`, the torque applied over the period that just
    /// ended.
    #[inline]
    pub(crate) fn update_from_terms(&mut self, p: &[f64], beta: &[f64], tau: &[f64]) {
        integrate(
            self.dim.n(),
            self.dt,
            self.gain.as_ref(),
            self.p0.as_ref(),
            self.integral.as_mut(),
            self.r.as_mut(),
            self.beta_prev.as_mut(),
            p,
            beta,
            tau,
        );
    }

    /// `p = M qd` and `beta = Cᵀ qd − g` into the scratch, with the kinematics of q in `ws`.
    fn own_terms<M: Model<Dim = D>>(&mut self, model: &M, ws: &mut M::Workspace, qd: &[f64]) {
        model.mass_times(ws, qd, self.p.as_mut());
        model.coriolis_products(ws, qd, self.c_qd.as_mut(), self.beta.as_mut());
        model.gravity(ws, self.g.as_mut());
        for (b, g) in self.beta.as_mut().iter_mut().zip(self.g.as_ref()) {
            *b -= g;
        }
    }

    /// Starts at (q, qd) with the kinematics of q in `ws`.
    pub(crate) fn reset<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        ws: &mut M::Workspace,
        qd: &[f64],
    ) {
        self.own_terms(model, ws, qd);
        self.p0.as_mut().copy_from_slice(self.p.as_ref());
        self.beta_prev.as_mut().copy_from_slice(self.beta.as_ref());
        self.start();
    }

    /// One update with the kinematics of the new q in `ws`, the new qd and `tau`.
    #[inline]
    pub(crate) fn update<M: Model<Dim = D>>(
        &mut self,
        model: &M,
        ws: &mut M::Workspace,
        qd: &[f64],
        tau: &[f64],
    ) {
        self.own_terms(model, ws, qd);
        integrate(
            self.dim.n(),
            self.dt,
            self.gain.as_ref(),
            self.p0.as_ref(),
            self.integral.as_mut(),
            self.r.as_mut(),
            self.beta_prev.as_mut(),
            self.p.as_ref(),
            self.beta.as_ref(),
            tau,
        );
    }
}

/// The trapezoid step of the observer (module docs): `I += dt (tau + r) + dt (β_prev + β)/2`,
/// `r = K_I (p − p_0 − I)`, then `β_prev = β`.
#[inline(always)]
fn integrate(
    n: usize,
    dt: f64,
    gain: &[f64],
    p0: &[f64],
    integral: &mut [f64],
    r: &mut [f64],
    beta_prev: &mut [f64],
    p: &[f64],
    beta: &[f64],
    tau: &[f64],
) {
    let (gain, p0, p, beta, tau) = (&gain[..n], &p0[..n], &p[..n], &beta[..n], &tau[..n]);
    let (integral, r, beta_prev) = (&mut integral[..n], &mut r[..n], &mut beta_prev[..n]);
    for i in 0..n {
        integral[i] += dt * (tau[i] + r[i]) + 0.5 * dt * (beta_prev[i] + beta[i]);
        r[i] = gain[i] * (p[i] - p0[i] - integral[i]);
    }
    beta_prev.copy_from_slice(beta);
}

type MomentumOf<D> = Momentum<D>;
specialised_enum! {
    #[derive(Debug, Clone)]
    enum SizedMomentum of MomentumOf
}

/// The observer's state and arithmetic, without kinematics of its own: the caller feeds it the
/// kinematics (or the terms) it has already computed for the tick, so sin/cos are evaluated
/// once.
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
            (o, m, w) => o.reset(m, w, qd),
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
            (o, m, w) => o.update(m, w, qd, tau),
            else size_mismatch("observer", arm.n())
        )
    }

    /// One update from terms the caller already computed for the new sample: `p = M(q) qd`
    /// and `beta = C(q, qd)ᵀ qd − g(q)`.
    #[inline]
    pub fn update_from_terms(&mut self, p: &[f64], beta: &[f64], tau: &[f64]) {
        each_size!(&mut self.inner, SizedMomentum, o => o.update_from_terms(p, beta, tau))
    }
}

/// A model, its workspace and an observer of the same size.
#[derive(Debug, Clone)]
struct ObserverUnit<D: Dim> {
    model: PlanarModel<D>,
    ws: PlanarWorkspace<D>,
    state: Momentum<D>,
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
    pub fn try_new(arm: &PlanarArm, gain: &[f64], dt: f64) -> Result<Self> {
        Ok(Self {
            arm: arm.clone(),
            unit: map_size!(&arm.model, SizedModel => SizedObserver, m => ObserverUnit {
                model: m.clone(),
                ws: m.workspace(),
                state: Momentum::try_new(m.dim(), gain, dt)?,
            }),
        })
    }
    /// The observer gains K_I (1/s).
    pub fn gain(&self) -> &[f64] {
        each_size!(&self.unit, SizedObserver, u => u.state.gain())
    }
    /// The period (s).
    pub fn dt(&self) -> f64 {
        each_size!(&self.unit, SizedObserver, u => u.state.dt())
    }
    /// The current residual r (N·m).
    pub fn residual(&self) -> &[f64] {
        each_size!(&self.unit, SizedObserver, u => u.state.residual())
    }
    /// Whether `reset` (or a first `update`) has started the observer.
    pub fn is_initialized(&self) -> bool {
        each_size!(&self.unit, SizedObserver, u => u.state.is_initialized())
    }

    /// Starts the observer at state (q, qd): `p_0 = M(q) qd`, integral and r cleared.
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        each_size!(&mut self.unit, SizedObserver, u => {
            u.model.update_kinematics(q, &mut u.ws);
            u.state.reset(&u.model, &mut u.ws, qd);
        });
        Ok(())
    }

    /// One update with the new measurement (q, qd) and `tau`, the torque applied over the
    /// period that just ended (N·m). Returns r (N·m). Validated; on error nothing changes.
    /// If the observer was never reset, this call resets it at (q, qd) and returns r = 0.
    pub fn update(&mut self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<&[f64]> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        self.arm.check_state("tau", tau)?;
        Ok(each_size!(&mut self.unit, SizedObserver, u => {
            u.model.update_kinematics(q, &mut u.ws);
            if u.state.is_initialized() {
                u.state.update(&u.model, &mut u.ws, qd, tau);
            } else {
                u.state.reset(&u.model, &mut u.ws, qd);
            }
            u.state.residual()
        }))
    }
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
    let n = arm.n();
    // Validates the gains and dt first (the order of the checks is part of the API).
    ObserverCore::try_new(arm, gain, dt)?;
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
    crate::error::check_finite("q", q)?;
    crate::error::check_finite("qd", qd)?;
    crate::error::check_finite("tau", tau)?;
    let mut out = vec![0.0; q.len()];
    each_size!(&arm.model, SizedModel, m => replay(m, q, qd, tau, gain, dt, &mut out))?;
    Ok(out)
}

fn replay<M: Model>(
    model: &M,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    gain: &[f64],
    dt: f64,
    out: &mut [f64],
) -> Result<()> {
    let n = model.dim().n();
    let mut obs = Momentum::try_new(model.dim(), gain, dt)?;
    let mut ws = model.workspace();
    model.update_kinematics(&q[..n], &mut ws);
    obs.reset(model, &mut ws, &qd[..n]);
    for k in 1..q.len() / n {
        let row = k * n..(k + 1) * n;
        model.update_kinematics(&q[row.clone()], &mut ws);
        obs.update(model, &mut ws, &qd[row.clone()], &tau[(k - 1) * n..k * n]);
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
/// the kinematics of q in `ws`. `kd = None` is the paper's K_P-only form. `scratch` is an
/// n-vector.
#[inline]
pub fn error_residual_into(
    arm: &PlanarArm,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    q_ref: &[f64],
    qd_ref: &[f64],
    kp: &[f64],
    kd: Option<&[f64]>,
    scratch: &mut [f64],
    out: &mut [f64],
) {
    with_model!(arm, &mut ws.inner, (m, w) => {
        error_residual_terms(m, w, q, qd, q_ref, qd_ref, kp, kd, scratch, out)
    })
}

/// Validated, allocating form of [`error_residual_into`]. `kp`, `kd`: one value or one per joint.
pub fn error_residual(
    arm: &PlanarArm,
    q: &[f64],
    qd: &[f64],
    q_ref: &[f64],
    qd_ref: &[f64],
    kp: &[f64],
    kd: Option<&[f64]>,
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
        &mut scratch,
        &mut out,
    );
    Ok(out)
}
