//! Residuals: estimates of the contact torque `tau_ext` (SPEC §3).
//!
//! * The **momentum observer** `r = K_I [p − p_0 − ∫ (tau + Cᵀ qd − g + r) ds]`, `p = M qd`, so
//!   that `ṙ = K_I (tau_ext − r)`. Discretized with the trapezoid on `β = Cᵀ qd − g`
//!   (the left rectangle leaves a 0.01–0.03 N·m floor at 1 kHz; the trapezoid ~2e-5):
//!   `I_k = I_{k−1} + dt (tau_{k−1} + r_{k−1}) + dt (β_{k−1} + β_k)/2`, `r_k = K_I (p_k − p_0 − I_k)`.
//!   Each component then follows `r_k = (1 − k_i dt) r_{k−1} + k_i dt tau_ext` for a constant
//!   contact torque: a first-order low-pass with pole `1 − k_i dt`.
//! * The **error-based residual** `r_err = M(q) [K_P (q − q_ref) + K_D (qd − qd_ref)]` (the K_D term
//!   off by default), with the sign of SPEC §9: a push that makes q exceed q_ref is positive.

use crate::arm::PlanarArm;
use crate::dynamics::Workspace;
use crate::error::{Error, Result, check_positive, check_positive_scalar, expand_per_joint};
use crate::small::{copy_into, zero};

/// The observer's state and arithmetic, without kinematics of its own: the controller feeds it
/// the kinematics it has already computed for the tick, so sin/cos are evaluated once.
#[derive(Debug, Clone)]
pub struct ObserverCore {
    dt: f64,
    gain: Vec<f64>,
    p0: Vec<f64>,
    integral: Vec<f64>,
    r: Vec<f64>,
    beta_prev: Vec<f64>,
    p: Vec<f64>,
    beta: Vec<f64>,
    c_qd: Vec<f64>,
    g: Vec<f64>,
    initialized: bool,
}

impl ObserverCore {
    /// `gain`: K_I (1/s), one value for every joint or one per joint, > 0; `dt`: period (s), > 0.
    pub fn try_new(arm: &PlanarArm, gain: &[f64], dt: f64) -> Result<Self> {
        let n = arm.n();
        let gain = expand_per_joint("gain", gain, n)?;
        check_positive("gain", &gain)?;
        check_positive_scalar("dt", dt)?;
        let z = || vec![0.0; n];
        Ok(Self {
            dt,
            gain,
            p0: z(),
            integral: z(),
            r: z(),
            beta_prev: z(),
            p: z(),
            beta: z(),
            c_qd: z(),
            g: z(),
            initialized: false,
        })
    }

    /// The observer gains K_I (1/s).
    pub fn gain(&self) -> &[f64] {
        &self.gain
    }
    /// The period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The current residual r (N·m).
    pub fn residual(&self) -> &[f64] {
        &self.r
    }
    /// Whether the observer has been started.
    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    fn momentum_and_beta(&mut self, arm: &PlanarArm, ws: &mut Workspace, qd: &[f64]) {
        arm.mass_times(ws, qd, &mut self.p);
        arm.coriolis_products(ws, qd, &mut self.c_qd, &mut self.beta);
        arm.gravity_into(ws, &mut self.g);
        for (b, g) in self.beta.iter_mut().zip(&self.g) {
            *b -= g;
        }
    }

    /// Starts at (q, qd) with the kinematics of q in `ws`: `p_0 = M(q) qd`, integral and r cleared.
    pub fn reset(&mut self, arm: &PlanarArm, ws: &mut Workspace, qd: &[f64]) {
        self.momentum_and_beta(arm, ws, qd);
        copy_into(&mut self.p0, &self.p);
        copy_into(&mut self.beta_prev, &self.beta);
        zero(&mut self.integral);
        zero(&mut self.r);
        self.initialized = true;
    }

    /// One update with the kinematics of the new q in `ws`, the new qd and `tau`, the torque
    /// applied over the period that just ended.
    #[inline]
    pub fn update(&mut self, arm: &PlanarArm, ws: &mut Workspace, qd: &[f64], tau: &[f64]) {
        self.momentum_and_beta(arm, ws, qd);
        self.integrate(tau);
    }

    /// One update from terms the caller already computed for the new sample: `p = M(q) qd`
    /// and `beta = C(q, qd)ᵀ qd − g(q)`.
    #[inline]
    pub fn update_from_terms(&mut self, p: &[f64], beta: &[f64], tau: &[f64]) {
        copy_into(&mut self.p, p);
        copy_into(&mut self.beta, beta);
        self.integrate(tau);
    }

    #[inline]
    fn integrate(&mut self, tau: &[f64]) {
        let dt = self.dt;
        for i in 0..self.r.len() {
            self.integral[i] +=
                dt * (tau[i] + self.r[i]) + 0.5 * dt * (self.beta_prev[i] + self.beta[i]);
            self.r[i] = self.gain[i] * (self.p[i] - self.p0[i] - self.integral[i]);
        }
        std::mem::swap(&mut self.beta_prev, &mut self.beta);
    }
}

/// The momentum observer with its own model and scratch space. Allocation-free after
/// construction.
#[derive(Debug, Clone)]
pub struct MomentumObserver {
    arm: PlanarArm,
    ws: Workspace,
    core: ObserverCore,
}

impl MomentumObserver {
    /// `gain`: K_I (1/s), one value for every joint or one per joint, > 0; `dt`: period (s), > 0.
    pub fn try_new(arm: &PlanarArm, gain: &[f64], dt: f64) -> Result<Self> {
        Ok(Self {
            arm: arm.clone(),
            ws: Workspace::new(arm),
            core: ObserverCore::try_new(arm, gain, dt)?,
        })
    }
    /// The observer gains K_I (1/s).
    pub fn gain(&self) -> &[f64] {
        self.core.gain()
    }
    /// The period (s).
    pub fn dt(&self) -> f64 {
        self.core.dt()
    }
    /// The current residual r (N·m).
    pub fn residual(&self) -> &[f64] {
        self.core.residual()
    }
    /// Whether `reset` (or a first `update`) has started the observer.
    pub fn is_initialized(&self) -> bool {
        self.core.is_initialized()
    }

    /// Starts the observer at state (q, qd): `p_0 = M(q) qd`, integral and r cleared.
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        self.arm.update_kinematics(q, &mut self.ws);
        self.core.reset(&self.arm, &mut self.ws, qd);
        Ok(())
    }

    /// One update with the new measurement (q, qd) and `tau`, the torque applied over the
    /// period that just ended (N·m). Returns r (N·m). Validated; on error nothing changes.
    /// If the observer was never reset, this call resets it at (q, qd) and returns r = 0.
    pub fn update(&mut self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<&[f64]> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        self.arm.check_state("tau", tau)?;
        self.arm.update_kinematics(q, &mut self.ws);
        if self.core.is_initialized() {
            self.core.update(&self.arm, &mut self.ws, qd, tau);
        } else {
            self.core.reset(&self.arm, &mut self.ws, qd);
        }
        Ok(self.core.residual())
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
    let mut obs = ObserverCore::try_new(arm, gain, dt)?;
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
    let steps = q.len() / n;
    let mut out = vec![0.0; q.len()];
    let mut ws = Workspace::new(arm);
    arm.update_kinematics(&q[..n], &mut ws);
    obs.reset(arm, &mut ws, &qd[..n]);
    for k in 1..steps {
        let row = k * n..(k + 1) * n;
        arm.update_kinematics(&q[row.clone()], &mut ws);
        obs.update(arm, &mut ws, &qd[row.clone()], &tau[(k - 1) * n..k * n]);
        copy_into(&mut out[row], obs.residual());
    }
    Ok(out)
}

/// `r_err = M(q) [K_P (q − q_ref) + K_D (qd − qd_ref)]` (SPEC §3, sign of §9) into `out`, with the
/// kinematics of q in `ws`. `kd = None` is the paper's K_P-only form. `scratch` is an n-vector.
#[allow(clippy::too_many_arguments)]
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
    for i in 0..q.len() {
        scratch[i] = kp[i] * (q[i] - q_ref[i]);
        if let Some(kd) = kd {
            scratch[i] += kd[i] * (qd[i] - qd_ref[i]);
        }
    }
    arm.mass_times(ws, scratch, out);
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
