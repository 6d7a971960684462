//! The error-based residual (`docs/residuals.md`), and its solved form under the reaction
//! strategy (`docs/reaction.md`):
//!
//! The **error-based residual** `r_err = M(q) [K_P (q − q_ref) + K_D (qd − qd_ref)]` (the K_D
//! term off by default), with the sign convention of `docs/conventions.md`: a push that makes
//! q exceed q_ref is positive (the paper's eq. 7 prints the opposite sign). With the friction
//! of a computed-torque loop that did not compensate it, `+ tau_f(qd)` (quasi-static).

use super::momentum::check_friction;
use crate::error::{Error, Result, check_positive, expand_per_joint};
use crate::model::Model;
use crate::model::arm::PlanarArm;
use crate::model::dim::Dim;
use crate::model::dynamics::{Workspace, with_model};
use crate::model::friction::JointFriction;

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

/// The exact solution of the error-residual reaction's algebraic loop (`docs/reaction.md`):
/// `tau_ext_hat = (I + M K_C)⁻¹ raw` with `raw = M K_P (q − q_d)`. Since
/// `I + M K_C = (K_C⁻¹ + M) K_C` and `K_C⁻¹ + M` is SPD, this is an SPD solve; `raw` becomes
/// the result. The kinematics of q must be in `ws`.
#[inline]
pub(crate) fn reaction_estimate_terms<M: Model>(
    model: &M,
    ws: &mut M::Workspace,
    q: &[f64],
    kc: &[f64],
    raw: &mut [f64],
) -> Result<()> {
    let n = model.dim().n();
    let (kc, raw) = (&kc[..n], &mut raw[..n]);
    model
        .solve_mass_plus_inverse(q, ws, kc, raw)
        .map_err(|_| Error::Singular { what: "reaction" })?;
    for i in 0..n {
        raw[i] /= kc[i];
    }
    Ok(())
}

/// The exact solution of the error-residual reaction's algebraic loop (`docs/reaction.md`):
/// `tau_ext_hat = (I + M K_C)⁻¹ raw` with `raw = M K_P (q − q_d)`, an SPD solve with
/// `K_C⁻¹ + M`; `raw` becomes the result. The kinematics of q must be in `ws`.
pub fn solve_reaction_estimate(
    arm: &PlanarArm,
    ws: &mut Workspace,
    q: &[f64],
    kc: &[f64],
    raw: &mut [f64],
) -> Result<()> {
    with_model!(arm, &mut ws.inner, (m, w) => reaction_estimate_terms(m, w, q, kc, raw))
}
