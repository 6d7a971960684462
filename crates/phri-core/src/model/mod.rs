//! The model interface: everything the residuals, the detector, the contact estimator, the
//! control laws and the plant need of the arm, and nothing else.
//!
//! A [`Model`] evaluates the configuration-dependent quantities once per sample into its
//! [`Model::Workspace`] ([`Model::update_kinematics`]) and then answers the products the 1 kHz
//! path is built from — `M(q)·x`, `C(q, q̇)·q̇` and `C(q, q̇)ᵀ·q̇`, `g(q)`, solves with `M(q)`
//! (and `M(q) + K⁻¹`, the reaction's loop) — and the planar kinematics the contact
//! estimator and the contact force need: joint origins, link axes and lengths, from which a
//! point's contact Jacobian `J_P[:2]` follows (`J_P[:2]ᵀ F` is
//! [`Model::add_point_force_torque`]). No user of the trait sees how the model computes them,
//! so a model of another kind (say with joint friction or a different parameterisation) can be
//! added by implementing this trait, without touching the estimators. `docs/core-architecture.md`
//! describes how.
//!
//! The one implementation is the rigid planar chain, [`planar::PlanarModel`].
//!
//! The room of the model, the lowest layer above the errors and the defaults: the number of
//! joints as a type (`dim.rs`) and the compiled sizes (`specialise.rs`), the chain's kernels
//! (`planar.rs`, `linalg.rs`), the validated arm (`arm.rs`) with its slice API (`dynamics.rs`,
//! `kinematics.rs`), joint friction (`friction.rs`) and what a torque sample means
//! (`signal.rs`). Nothing here uses a layer above.

pub(crate) mod arm;
pub(crate) mod dim;
pub(crate) mod dynamics;
pub(crate) mod friction;
pub(crate) mod kinematics;
pub(crate) mod linalg;
pub(crate) mod planar;
pub(crate) mod signal;
pub(crate) mod specialise;

use crate::error::Result;
use crate::model::dim::Dim;

/// What a field of a generic state type must be for the type to be serialized (the `serde`
/// feature): every compiled size satisfies it (serde implements arrays of up to 32 values).
#[cfg(feature = "serde")]
pub(crate) trait Persist: serde::Serialize + serde::de::DeserializeOwned {}
#[cfg(feature = "serde")]
impl<T: serde::Serialize + serde::de::DeserializeOwned> Persist for T {}

/// A vector of one value per joint of the model `M`.
pub(crate) type Vector<M> = <<M as Model>::Dim as Dim>::Vector;

/// A rigid-body model of a planar serial arm with `dim().n()` revolute joints.
///
/// Conventions (see `docs/conventions.md`): SI units, 0-based joints and links, base frame with
/// gravity along −y, link `k` from joint `k` along its axis. Every slice argument has length
/// `n` (checked by the caller; the hot path does not re-check). The products read the kinematics
/// of the last [`Model::update_kinematics`] on the same workspace; they allocate nothing.
pub(crate) trait Model: Clone + std::fmt::Debug + Send + Sync {
    /// The number of joints, as a type.
    type Dim: Dim;
    /// The per-configuration quantities (kinematics) and the scratch of the products.
    type Workspace: Clone + std::fmt::Debug + Send + Sync;

    /// The number of joints.
    fn dim(&self) -> Self::Dim;
    /// A workspace for this model (allocates for [`crate::model::dim::Dynamic`] only).
    fn workspace(&self) -> Self::Workspace;

    // --- kinematics ------------------------------------------------------------------------
    /// Evaluates the kinematics of `q` (rad) into `ws`.
    fn update_kinematics(&self, q: &[f64], ws: &mut Self::Workspace);
    /// The kinematics of `q + dq` into `ws`, given those of `q` in `base`. A model may
    /// use the small increment to avoid trigonometry (the plant's Runge–Kutta stages); it must
    /// agree with `update_kinematics(q + dq)` to rounding.
    fn update_kinematics_near(
        &self,
        q: &[f64],
        base: &Self::Workspace,
        dq: &[f64],
        ws: &mut Self::Workspace,
    );
    /// Base-frame position of joint `joint` (m).
    fn joint_origin(&self, ws: &Self::Workspace, joint: usize) -> [f64; 2];
    /// Unit vector along link `link` in the base frame.
    fn link_axis(&self, ws: &Self::Workspace, link: usize) -> [f64; 2];
    /// Length of link `link` (m).
    fn link_length(&self, link: usize) -> f64;

    /// Base-frame position of the point at `distance` (m) along link `link`.
    #[inline(always)]
    fn point_on_link(&self, ws: &Self::Workspace, link: usize, distance: f64) -> [f64; 2] {
        let o = self.joint_origin(ws, link);
        let x = self.link_axis(ws, link);
        [o[0] + distance * x[0], o[1] + distance * x[1]]
    }

    /// Adds `J_P[:2]ᵀ force` into `out`: the joint torques (N·m) of a base-frame force (N) at
    /// `point` on link `link`, `((point − o_i) × force)_z` for `i ≤ link`.
    #[inline(always)]
    fn add_point_force_torque(
        &self,
        ws: &Self::Workspace,
        link: usize,
        point: [f64; 2],
        force: [f64; 2],
        out: &mut [f64],
    ) {
        // Over all n joints with a select rather than up to `link` only: for a fixed n every
        // index is then a constant, so a caller's local `out` (the plant's stage torque) stays
        // in registers instead of going through memory.
        let n = self.dim().n();
        for (i, t) in out[..n].iter_mut().enumerate() {
            let o = self.joint_origin(ws, i);
            let (rx, ry) = (point[0] - o[0], point[1] - o[1]);
            let with_force = *t + (rx * force[1] - ry * force[0]);
            *t = if i <= link { with_force } else { *t };
        }
    }

    // --- dynamics --------------------------------------------------------------------------
    /// `out = M(q) x`.
    fn mass_times(&self, ws: &mut Self::Workspace, x: &[f64], out: &mut [f64]);
    /// `c_qd = C(q, q̇) q̇` and `ct_qd = C(q, q̇)ᵀ q̇` (N·m).
    fn coriolis_products(
        &self,
        ws: &mut Self::Workspace,
        qd: &[f64],
        c_qd: &mut [f64],
        ct_qd: &mut [f64],
    );
    /// `out = g(q)` (N·m).
    fn gravity(&self, ws: &Self::Workspace, out: &mut [f64]);
    /// Solves `M(q) x = b` in place (`b` becomes x), `q` the configuration of the kinematics.
    fn solve_mass(&self, q: &[f64], ws: &mut Self::Workspace, b: &mut [f64]) -> Result<()>;
    /// Solves `(M(q) + K⁻¹) x = b` in place for a diagonal `K = diag(k)`, `k > 0` (the
    /// reaction's algebraic loop).
    fn solve_mass_plus_inverse(
        &self,
        q: &[f64],
        ws: &mut Self::Workspace,
        k: &[f64],
        b: &mut [f64],
    ) -> Result<()>;
}
