//! Control laws (`docs/reaction.md`): computed torque, joint impedance, torque saturation, and
//! the pieces of the paper's reaction strategy (its exact solution with the error residual, and
//! the stability bound with the momentum residual).
//!
//! The laws are written once over any [`Model`] (`*_terms`); the `pub` functions taking a
//! [`PlanarArm`] and a [`Workspace`] run them on the arm's specialisation.

use crate::error::{Result, check_overflow_of_state, check_positive, check_vec, expand_per_joint};
use crate::model::Model;
use crate::model::arm::PlanarArm;
use crate::model::dim::Dim;
use crate::model::dynamics::{Workspace, with_model};

pub(crate) mod bound;

pub use bound::{check_momentum_reaction_stability, max_eig_mass_kc};

/// Clamps each torque to `±limit_i`.
#[inline]
pub fn saturate(tau: &mut [f64], limit: Option<&[f64]>) {
    if let Some(limit) = limit {
        for (t, l) in tau.iter_mut().zip(limit) {
            *t = t.clamp(-*l, *l);
        }
    }
}

/// Validates an optional per-joint torque limit (one value or n, each > 0).
pub fn torque_limit_config(limit: Option<&[f64]>, n: usize) -> Result<Option<Vec<f64>>> {
    match limit {
        None => Ok(None),
        Some(l) => {
            let l = expand_per_joint("torque_limit", l, n)?;
            crate::error::check_positive_limit("torque_limit", &l)?;
            Ok(Some(l))
        }
    }
}

/// `out = M(q)[qdd_ref + K_D (qd_ref − qd) + K_P (q_ref − q)] + C qd + g` (eq. 6), with the
/// kinematics of q in `ws` and `C qd`, `g` already computed. `v` is an n-vector of scratch.
#[inline]
pub(crate) fn computed_torque_terms<M: Model>(
    model: &M,
    ws: &mut M::Workspace,
    q: &[f64],
    qd: &[f64],
    q_ref: &[f64],
    qd_ref: &[f64],
    qdd_ref: &[f64],
    kp: &[f64],
    kd: &[f64],
    c_qd: &[f64],
    g: &[f64],
    v: &mut [f64],
    out: &mut [f64],
) {
    let n = model.dim().n();
    let (q, qd, q_ref, qd_ref, qdd_ref) =
        (&q[..n], &qd[..n], &q_ref[..n], &qd_ref[..n], &qdd_ref[..n]);
    let (kp, kd, c_qd, g, v) = (&kp[..n], &kd[..n], &c_qd[..n], &g[..n], &mut v[..n]);
    for i in 0..n {
        v[i] = qdd_ref[i] + kd[i] * (qd_ref[i] - qd[i]) + kp[i] * (q_ref[i] - q[i]);
    }
    let out = &mut out[..n];
    model.mass_times(ws, v, out);
    for i in 0..n {
        out[i] += c_qd[i] + g[i];
    }
}

/// `out = M(q)[qdd_ref + K_D (qd_ref − qd) + K_P (q_ref − q)] + C qd + g` (eq. 6), with the
/// kinematics of q in `ws` and `C qd`, `g` already computed. `v` is an n-vector of scratch.
#[inline]
pub fn computed_torque_law(
    arm: &PlanarArm,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    q_ref: &[f64],
    qd_ref: &[f64],
    qdd_ref: &[f64],
    kp: &[f64],
    kd: &[f64],
    c_qd: &[f64],
    g: &[f64],
    v: &mut [f64],
    out: &mut [f64],
) {
    with_model!(arm, &mut ws.inner, (m, w) => {
        computed_torque_terms(m, w, q, qd, q_ref, qd_ref, qdd_ref, kp, kd, c_qd, g, v, out)
    })
}

/// Joint impedance (`docs/reaction.md`): the closed loop behaves as
/// `M_d ë + B_d ė + K_d e = −tau_ext`, e = q_d − q. `inertia = None` is `M_d = M(q)`, where
/// the estimate cancels (PD + feed-forward); a diagonal `M_d` uses the estimate `tau_ext_hat`
/// as force feedback.
#[inline]
pub(crate) fn impedance_terms<M: Model>(
    model: &M,
    ws: &mut M::Workspace,
    q: &[f64],
    qd: &[f64],
    q_d: &[f64],
    qd_d: &[f64],
    qdd_d: &[f64],
    stiffness: &[f64],
    damping: &[f64],
    inertia: Option<&[f64]>,
    tau_ext_hat: &[f64],
    c_qd: &[f64],
    g: &[f64],
    v: &mut [f64],
    out: &mut [f64],
) {
    let n = model.dim().n();
    let (q, qd, q_d, qd_d, qdd_d) = (&q[..n], &qd[..n], &q_d[..n], &qd_d[..n], &qdd_d[..n]);
    let (stiffness, damping, tau_ext_hat) = (&stiffness[..n], &damping[..n], &tau_ext_hat[..n]);
    let (c_qd, g, v, out) = (&c_qd[..n], &g[..n], &mut v[..n], &mut out[..n]);
    match inertia {
        None => {
            model.mass_times(ws, qdd_d, out);
            for i in 0..n {
                out[i] += c_qd[i]
                    + g[i]
                    + damping[i] * (qd_d[i] - qd[i])
                    + stiffness[i] * (q_d[i] - q[i]);
            }
        }
        Some(md) => {
            let md = &md[..n];
            for i in 0..n {
                v[i] = qdd_d[i]
                    + (damping[i] * (qd_d[i] - qd[i])
                        + stiffness[i] * (q_d[i] - q[i])
                        + tau_ext_hat[i])
                        / md[i];
            }
            model.mass_times(ws, v, out);
            for i in 0..n {
                out[i] += c_qd[i] + g[i] - tau_ext_hat[i];
            }
        }
    }
}

/// Joint impedance (`docs/reaction.md`): the closed loop behaves as
/// `M_d ë + B_d ė + K_d e = −tau_ext`, e = q_d − q. `inertia = None` is `M_d = M(q)`, where
/// the estimate cancels (PD + feed-forward); a diagonal `M_d` uses the estimate `tau_ext_hat`
/// as force feedback.
#[inline]
pub fn impedance_law(
    arm: &PlanarArm,
    ws: &mut Workspace,
    q: &[f64],
    qd: &[f64],
    q_d: &[f64],
    qd_d: &[f64],
    qdd_d: &[f64],
    stiffness: &[f64],
    damping: &[f64],
    inertia: Option<&[f64]>,
    tau_ext_hat: &[f64],
    c_qd: &[f64],
    g: &[f64],
    v: &mut [f64],
    out: &mut [f64],
) {
    with_model!(arm, &mut ws.inner, (m, w) => impedance_terms(
        m, w, q, qd, q_d, qd_d, qdd_d, stiffness, damping, inertia, tau_ext_hat, c_qd, g, v, out,
    ))
}

/// Computed-torque control (eq. 6) with optional torque limits, as a stand-alone object.
#[derive(Debug, Clone)]
pub struct ComputedTorque {
    arm: PlanarArm,
    kp: Vec<f64>,
    kd: Vec<f64>,
    limit: Option<Vec<f64>>,
    terms: LawTerms,
}

/// The scratch a stand-alone control law needs, and the model terms both laws start from.
#[derive(Debug, Clone)]
struct LawTerms {
    ws: Workspace,
    c_qd: Vec<f64>,
    ct_qd: Vec<f64>,
    g: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
}

impl LawTerms {
    fn new(arm: &PlanarArm) -> Self {
        let z = || vec![0.0; arm.n()];
        Self {
            ws: Workspace::new(arm),
            c_qd: z(),
            ct_qd: z(),
            g: z(),
            v: z(),
            tau: z(),
        }
    }

    /// Validates the state, the reference and any `extra` law inputs (length n, finite, in that
    /// order).
    fn prepare(
        &mut self,
        arm: &PlanarArm,
        q: &[f64],
        qd: &[f64],
        q_d: &[f64],
        qd_d: &[f64],
        qdd_d: &[f64],
        extra: &[(&'static str, &[f64])],
    ) -> Result<()> {
        let n = arm.n();
        check_vec("q", q, n)?;
        check_vec("qd", qd, n)?;
        check_vec("q_d", q_d, n)?;
        check_vec("qd_d", qd_d, n)?;
        check_vec("qdd_d", qdd_d, n)?;
        for (name, v) in extra {
            check_vec(name, v, n)?;
        }
        Ok(())
    }
}

/// Runs `$law` after the kinematics, `C qd` and `g` at the state, on the arm's specialisation
/// (one dispatch per call); `$m`, `$w` and `$t` name the model, its workspace and the terms.
macro_rules! with_terms {
    ($arm:expr, $terms:expr, $q:expr, $qd:expr, ($m:ident, $w:ident, $t:ident) => $law:expr) => {{
        let $t = &mut $terms;
        with_model!($arm, &mut $t.ws.inner, ($m, $w) => {
            $m.update_kinematics($q, $w);
            $m.coriolis_products($w, $qd, &mut $t.c_qd, &mut $t.ct_qd);
            $m.gravity($w, &mut $t.g);
            $law
        })
    }};
}

impl ComputedTorque {
    /// `kp` (1/s²) and `kd` (1/s) are acceleration gains, one value or one per joint, > 0;
    /// `torque_limit` (N·m) one value or one per joint, > 0.
    pub fn try_new(
        arm: &PlanarArm,
        kp: &[f64],
        kd: &[f64],
        torque_limit: Option<&[f64]>,
    ) -> Result<Self> {
        let n = arm.n();
        let kp = expand_per_joint("kp", kp, n)?;
        check_positive("kp", &kp)?;
        let kd = expand_per_joint("kd", kd, n)?;
        check_positive("kd", &kd)?;
        let limit = torque_limit_config(torque_limit, n)?;
        Ok(Self {
            arm: arm.clone(),
            kp,
            kd,
            limit,
            terms: LawTerms::new(arm),
        })
    }

    /// The saturated torque (N·m) tracking (q_d, qd_d, qdd_d) from the state (q, qd).
    pub fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        q_d: &[f64],
        qd_d: &[f64],
        qdd_d: &[f64],
    ) -> Result<&[f64]> {
        self.terms
            .prepare(&self.arm, q, qd, q_d, qd_d, qdd_d, &[])?;
        let (kp, kd) = (&self.kp, &self.kd);
        with_terms!(self.arm, self.terms, q, qd, (m, w, t) => computed_torque_terms(
            m, w, q, qd, q_d, qd_d, qdd_d, kp, kd, &t.c_qd, &t.g, &mut t.v, &mut t.tau,
        ));
        let t = &mut self.terms;
        // Before the saturation, which would clamp an overflow to the limit. The angles enter
        // linearly too (K_P (q_d − q)), so they are blamed like any input.
        check_overflow_of_state(
            "tau",
            &t.tau,
            &[],
            &[
                ("q", q),
                ("q_d", q_d),
                ("qd", qd),
                ("qd_d", qd_d),
                ("qdd_d", qdd_d),
            ],
        )?;
        saturate(&mut t.tau, self.limit.as_deref());
        Ok(&t.tau)
    }
}

/// Joint impedance control (`docs/reaction.md`) as a stand-alone object.
#[derive(Debug, Clone)]
pub struct JointImpedance {
    arm: PlanarArm,
    stiffness: Vec<f64>,
    damping: Vec<f64>,
    inertia: Option<Vec<f64>>,
    limit: Option<Vec<f64>>,
    terms: LawTerms,
}

impl JointImpedance {
    /// `stiffness` K_d (N·m/rad) and `damping` B_d (N·m·s/rad) ≥ 0 … > 0, `inertia` M_d diagonal
    /// (kg·m², > 0) or None for M_d = M(q); each one value or one per joint.
    pub fn try_new(
        arm: &PlanarArm,
        stiffness: &[f64],
        damping: &[f64],
        inertia: Option<&[f64]>,
        torque_limit: Option<&[f64]>,
    ) -> Result<Self> {
        let n = arm.n();
        let stiffness = expand_per_joint("stiffness", stiffness, n)?;
        crate::error::check_non_negative("stiffness", &stiffness)?;
        let damping = expand_per_joint("damping", damping, n)?;
        check_positive("damping", &damping)?;
        let inertia = match inertia {
            Some(m) => {
                let m = expand_per_joint("inertia", m, n)?;
                check_positive("inertia", &m)?;
                Some(m)
            }
            None => None,
        };
        let limit = torque_limit_config(torque_limit, n)?;
        Ok(Self {
            arm: arm.clone(),
            stiffness,
            damping,
            inertia,
            limit,
            terms: LawTerms::new(arm),
        })
    }

    /// The saturated torque (N·m); `tau_ext_hat` is the contact-torque estimate (N·m).
    #[allow(clippy::too_many_arguments)]
    pub fn torque(
        &mut self,
        q: &[f64],
        qd: &[f64],
        q_d: &[f64],
        qd_d: &[f64],
        qdd_d: &[f64],
        tau_ext_hat: &[f64],
    ) -> Result<&[f64]> {
        self.terms.prepare(
            &self.arm,
            q,
            qd,
            q_d,
            qd_d,
            qdd_d,
            &[("tau_ext_hat", tau_ext_hat)],
        )?;
        let (stiffness, damping, inertia) =
            (&self.stiffness, &self.damping, self.inertia.as_deref());
        with_terms!(self.arm, self.terms, q, qd, (m, w, t) => impedance_terms(
            m, w, q, qd, q_d, qd_d, qdd_d, stiffness, damping, inertia, tau_ext_hat, &t.c_qd,
            &t.g, &mut t.v, &mut t.tau,
        ));
        let t = &mut self.terms;
        check_overflow_of_state(
            "tau",
            &t.tau,
            &[],
            &[
                ("q", q),
                ("q_d", q_d),
                ("qd", qd),
                ("qd_d", qd_d),
                ("qdd_d", qdd_d),
                ("tau_ext_hat", tau_ext_hat),
            ],
        )?;
        saturate(&mut t.tau, self.limit.as_deref());
        Ok(&t.tau)
    }
}

/// The static deflection `q − q_d` (rad) the reaction strategy assigns under a contact torque
/// `tau_ext` (N·m) at pose `q` (`docs/reaction.md`): `(M K_P)⁻¹ (I + M K_C) tau_ext`, computed as
/// `K_P⁻¹ (M⁻¹ tau_ext + K_C tau_ext)`. `kp` (1/s²) and `kc` per joint (one value or n);
/// `kc = 0` is plain computed torque's compliance `(M K_P)⁻¹ tau_ext`.
pub fn assigned_deflection(
    arm: &PlanarArm,
    q: &[f64],
    tau_ext: &[f64],
    kp: &[f64],
    kc: &[f64],
) -> Result<Vec<f64>> {
    let n = arm.n();
    arm.check_state("q", q)?;
    arm.check_state("tau_ext", tau_ext)?;
    let kp = expand_per_joint("kp", kp, n)?;
    check_positive("kp", &kp)?;
    let kc = expand_per_joint("kc", kc, n)?;
    crate::error::check_non_negative("kc", &kc)?;
    let mut ws = Workspace::new(arm);
    let mut x = tau_ext.to_vec();
    arm.update_kinematics(q, &mut ws);
    arm.solve_mass_in_place(q, &mut ws, &mut x)?;
    for i in 0..n {
        x[i] = (x[i] + kc[i] * tau_ext[i]) / kp[i];
    }
    check_overflow_of_state(
        "the deflection",
        &x,
        &[("q", q)],
        &[("tau_ext", tau_ext), ("kc", &kc), ("kp", &kp)],
    )?;
    Ok(x)
}
