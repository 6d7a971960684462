//! Rigid-body dynamics `M(q) qdd + C(q, qd) qd + g(q) = tau + tau_ext` (`docs/dynamics.md`).
//!
//! The formulas live in `model/planar.rs` (absolute angles, O(n) products; the closed forms for
//! two links). This file is the arm's slice API over them: the allocation-free `*_into` hot-path
//! forms, which read the kinematics left in a [`Workspace`] by [`PlanarArm::update_kinematics`]
//! and write into caller buffers, and the validated, allocating forms the binding exposes.
//! Each call matches once on the arm's size and runs the code compiled for it.

use crate::error::{Error, Result, check_len, check_overflow_of_state};
use crate::model::Model;
use crate::model::arm::{PlanarArm, SizedModel};
use crate::model::dim::Dynamic;
use crate::model::planar::PlanarWorkspace;
use crate::model::specialise::{each_size, map_size, specialised_enum};

type PlanarWorkspaceOf<D> = PlanarWorkspace<D>;
specialised_enum! {
    #[derive(Debug, Clone)]
    #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
    pub(crate) enum SizedWorkspace of PlanarWorkspaceOf
}

/// Scratch buffers sized for one arm, reused by every hot-path routine (no per-step allocation):
/// the kinematics of the last configuration and the scratch of the products. `Default` is an
/// empty placeholder (no allocation) for moving a workspace out of a struct.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Workspace {
    pub(crate) inner: SizedWorkspace,
}

impl Default for Workspace {
    fn default() -> Self {
        Self {
            inner: SizedWorkspace::Dyn(PlanarWorkspace::new(Dynamic(0))),
        }
    }
}

impl Workspace {
    /// Allocates the buffers for `arm` (inline for arms of up to 8 links).
    pub fn new(arm: &PlanarArm) -> Self {
        Self {
            inner: map_size!(&arm.model, SizedModel => SizedWorkspace, m => m.workspace()),
        }
    }
    /// The number of links the workspace was sized for.
    pub fn n(&self) -> usize {
        each_size!(&self.inner, SizedWorkspace, w => w.n())
    }
}

/// Runs `$body` with the arm's model `$m` and the workspace `$w` of the same size.
macro_rules! with_model {
    ($arm:expr, $ws:expr, ($m:ident, $w:ident) => $body:expr) => {
        $crate::model::specialise::each_size_pair!(
            (&$arm.model, $ws),
            ($crate::model::arm::SizedModel, $crate::model::dynamics::SizedWorkspace),
            ($m, $w) => $body,
            else $crate::model::specialise::size_mismatch("workspace", $arm.n())
        )
    };
}
pub(crate) use with_model;

/// Explicit closed forms for n = 2 (`docs/dynamics.md`), 0-based names.
pub mod closed_form2 {
    use crate::model::arm::PlanarArm;
    use crate::model::planar::TwoLink;

    fn params(arm: &PlanarArm) -> TwoLink {
        let (l, m, c, i) = (arm.lengths(), arm.masses(), arm.com(), arm.inertias());
        TwoLink {
            l0: l[0],
            m0: m[0],
            m1: m[1],
            c0: c[0],
            c1: c[1],
            i0: i[0],
            i1: i[1],
            rotor: arm.drives().map(|d| {
                let (ri, gr) = (&d.rotor_inertia, &d.gear_ratio);
                [
                    ri[0] * gr[0] * gr[0] + ri[1],
                    ri[1] * gr[1],
                    ri[1] * gr[1] * gr[1],
                ]
            }),
        }
    }

    /// `M(q)` row-major.
    pub fn mass_matrix(arm: &PlanarArm, q: &[f64]) -> [f64; 4] {
        params(arm).mass_matrix(q[1].cos())
    }

    /// `C(q, qd)` row-major (Christoffel form).
    pub fn coriolis_matrix(arm: &PlanarArm, q: &[f64], qd: &[f64]) -> [f64; 4] {
        let p = params(arm);
        let h = -p.m1 * p.l0 * p.c1 * q[1].sin();
        [h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0]
    }

    /// `g(q)`.
    pub fn gravity_torque(arm: &PlanarArm, q: &[f64]) -> [f64; 2] {
        let TwoLink {
            l0, m0, m1, c0, c1, ..
        } = params(arm);
        let g0 = arm.gravity();
        let c01 = (q[0] + q[1]).cos();
        [
            g0 * ((m0 * c0 + m1 * l0) * q[0].cos() + m1 * c1 * c01),
            g0 * m1 * c1 * c01,
        ]
    }
}

impl PlanarArm {
    /// `out = M(q) x` in O(n), from the kinematics in `ws`.
    #[inline]
    pub fn mass_times(&self, ws: &mut Workspace, x: &[f64], out: &mut [f64]) {
        with_model!(self, &mut ws.inner, (m, w) => m.mass_times(w, x, out))
    }

    /// `c_qd = C(q, qd) qd` and `ct_qd = C(q, qd)ᵀ qd`, both O(n), from the kinematics in `ws`.
    /// `C qd` is what computed torque cancels; `Cᵀ qd` is what the momentum observer integrates.
    #[inline]
    pub fn coriolis_products(
        &self,
        ws: &mut Workspace,
        qd: &[f64],
        c_qd: &mut [f64],
        ct_qd: &mut [f64],
    ) {
        with_model!(self, &mut ws.inner, (m, w) => m.coriolis_products(w, qd, c_qd, ct_qd))
    }

    /// `out = g(q)` in O(n), from the kinematics in `ws`.
    #[inline]
    pub fn gravity_into(&self, ws: &Workspace, out: &mut [f64]) {
        with_model!(self, &ws.inner, (m, w) => m.gravity(w, out))
    }

    /// Explicit `M(q)` (row-major n×n) by the general O(n²) path, from the kinematics in `ws`.
    pub fn mass_matrix_general_into(&self, ws: &Workspace, out: &mut [f64]) {
        with_model!(self, &ws.inner, (m, w) => m.mass_matrix_general(w, out))
    }

    /// Explicit `C(q, qd)` (row-major n×n) by the general O(n²) path, from the kinematics in `ws`.
    pub fn coriolis_matrix_general_into(&self, ws: &mut Workspace, qd: &[f64], out: &mut [f64]) {
        with_model!(self, &mut ws.inner, (m, w) => m.coriolis_matrix_general(w, qd, out))
    }

    /// Explicit `M(q)` (row-major): the closed form for n = 2, the general path otherwise.
    pub fn mass_matrix_into(&self, q: &[f64], ws: &mut Workspace, out: &mut [f64]) {
        if self.n() == 2 {
            out[..4].copy_from_slice(&closed_form2::mass_matrix(self, q));
        } else {
            with_model!(self, &mut ws.inner, (m, w) => {
                m.update_kinematics(q, w);
                m.mass_matrix_general(w, out)
            })
        }
    }

    /// Solves `M(q) x = b` in place (`b` becomes x), with the kinematics of `q` current in `ws`.
    /// Cholesky for n > 2 (M is SPD), the explicit inverse for n ≤ 2.
    pub fn solve_mass_in_place(&self, q: &[f64], ws: &mut Workspace, b: &mut [f64]) -> Result<()> {
        debug_assert_eq!(q.len(), self.n());
        with_model!(self, &mut ws.inner, (m, w) => m.solve_mass(q, w, b))
    }

    /// `qdd = M⁻¹ (tau + tau_ext − C qd − g)` into `qdd`; `scratch` is an n-vector.
    pub fn forward_dynamics_into(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        ws: &mut Workspace,
        scratch: &mut [f64],
        qdd: &mut [f64],
    ) -> Result<()> {
        with_model!(self, &mut ws.inner, (m, w) => {
            m.update_kinematics(q, w);
            forward_dynamics(m, q, qd, tau, w, scratch, qdd)
        })
    }

    /// [`PlanarArm::forward_dynamics_into`] with the kinematics of `q` already in `ws` (the
    /// plant's RK stages, which need them for the contact force too, evaluate them once).
    pub fn forward_dynamics_with_kinematics(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        ws: &mut Workspace,
        scratch: &mut [f64],
        qdd: &mut [f64],
    ) -> Result<()> {
        with_model!(self, &mut ws.inner, (m, w) => forward_dynamics(m, q, qd, tau, w, scratch, qdd))
    }

    // ---------------------------------------------------------------------------------------
    // Validated, allocating convenience API (what the Python binding exposes).
    // ---------------------------------------------------------------------------------------

    /// `M(q)`, row-major n×n (kg·m²).
    pub fn mass_matrix(&self, q: &[f64]) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        let mut out = vec![0.0; self.n() * self.n()];
        self.mass_matrix_with(q, &mut Workspace::new(self), &mut out)?;
        Ok(out)
    }

    /// [`PlanarArm::mass_matrix`] into `out` (n·n values) with the caller's workspace `ws`: the
    /// same checks and numbers, no allocation (the form for a real-time thread). `out` is
    /// written even when the result overflows (the error says so).
    pub fn mass_matrix_with(&self, q: &[f64], ws: &mut Workspace, out: &mut [f64]) -> Result<()> {
        self.check_state("q", q)?;
        self.check_workspace(ws)?;
        check_len("out", out, self.n() * self.n())?;
        self.mass_matrix_into(q, ws, out);
        check_overflow_of_state("M(q)", out, &[("q", q)], &[])
    }

    /// `Ok` when `ws` was made for an arm of this one's size ([`Workspace::new`]).
    pub fn check_workspace(&self, ws: &Workspace) -> Result<()> {
        if ws.n() == self.n() {
            Ok(())
        } else {
            Err(Error::Length {
                arg: "workspace",
                expected: self.n(),
                got: ws.n(),
            })
        }
    }

    /// `C(q, qd)` in the Christoffel form, row-major n×n (kg·m²/s).
    pub fn coriolis_matrix(&self, q: &[f64], qd: &[f64]) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        self.check_state("qd", qd)?;
        let out = if self.n() == 2 {
            closed_form2::coriolis_matrix(self, q, qd).to_vec()
        } else {
            let mut ws = Workspace::new(self);
            self.update_kinematics(q, &mut ws);
            let mut out = vec![0.0; self.n() * self.n()];
            self.coriolis_matrix_general_into(&mut ws, qd, &mut out);
            out
        };
        check_overflow_of_state("C(q, qd)", &out, &[("q", q)], &[("qd", qd)])?;
        Ok(out)
    }

    /// `g(q) = ∂U/∂q` (N·m).
    pub fn gravity_torque(&self, q: &[f64]) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        let mut out = vec![0.0; self.n()];
        self.gravity_torque_with(q, &mut Workspace::new(self), &mut out)?;
        Ok(out)
    }

    /// [`PlanarArm::gravity_torque`] into `out` (n values) with the caller's workspace: the same
    /// checks and numbers, no allocation.
    pub fn gravity_torque_with(
        &self,
        q: &[f64],
        ws: &mut Workspace,
        out: &mut [f64],
    ) -> Result<()> {
        self.check_state("q", q)?;
        self.check_workspace(ws)?;
        check_len("out", out, self.n())?;
        if self.n() == 2 {
            out.copy_from_slice(&closed_form2::gravity_torque(self, q));
        } else {
            self.update_kinematics(q, ws);
            self.gravity_into(ws, out);
        }
        check_overflow_of_state("g(q)", out, &[("q", q)], &[])
    }

    /// `tau = M qdd + C qd + g` (N·m).
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        self.check_state("qd", qd)?;
        self.check_state("qdd", qdd)?;
        let n = self.n();
        let mut ws = Workspace::new(self);
        self.update_kinematics(q, &mut ws);
        let mut tau = vec![0.0; n];
        let mut c_qd = vec![0.0; n];
        let mut ct_qd = vec![0.0; n];
        let mut g = vec![0.0; n];
        self.mass_times(&mut ws, qdd, &mut tau);
        self.coriolis_products(&mut ws, qd, &mut c_qd, &mut ct_qd);
        self.gravity_into(&ws, &mut g);
        for i in 0..n {
            tau[i] += c_qd[i] + g[i];
        }
        check_overflow_of_state("tau", &tau, &[("q", q)], &[("qd", qd), ("qdd", qdd)])?;
        Ok(tau)
    }

    /// `qdd = M⁻¹ (tau − C qd − g)` (rad/s²).
    pub fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        self.check_state("qd", qd)?;
        self.check_state("tau", tau)?;
        let n = self.n();
        let mut ws = Workspace::new(self);
        let mut scratch = vec![0.0; n];
        let mut qdd = vec![0.0; n];
        // Absolute angles that overflow make M(q) not finite: say so, rather than "singular".
        check_overflow_of_state(
            "the absolute link angles",
            &[q.iter().sum()],
            &[("q", q)],
            &[],
        )?;
        self.forward_dynamics_into(q, qd, tau, &mut ws, &mut scratch, &mut qdd)?;
        check_overflow_of_state("qdd", &qdd, &[("q", q)], &[("qd", qd), ("tau", tau)])?;
        Ok(qdd)
    }

    /// Kinetic energy `½ qdᵀ M qd` (J).
    pub fn kinetic_energy(&self, q: &[f64], qd: &[f64]) -> Result<f64> {
        self.check_state("q", q)?;
        self.check_state("qd", qd)?;
        let mut ws = Workspace::new(self);
        self.update_kinematics(q, &mut ws);
        let mut p = vec![0.0; self.n()];
        self.mass_times(&mut ws, qd, &mut p);
        let energy = 0.5 * p.iter().zip(qd).map(|(a, b)| a * b).sum::<f64>();
        check_overflow_of_state("the kinetic energy", &[energy], &[("q", q)], &[("qd", qd)])?;
        Ok(energy)
    }

    /// Potential energy `U = Σ m_k g0 y_com,k` (J), zero at y = 0.
    pub fn potential_energy(&self, q: &[f64]) -> Result<f64> {
        self.check_state("q", q)?;
        let mut ws = Workspace::new(self);
        self.update_kinematics(q, &mut ws);
        let mut u = 0.0;
        for k in 0..self.n() {
            let y = self.point_from_kinematics(&ws, k, self.com()[k])[1];
            u += self.masses()[k] * self.gravity() * y;
        }
        check_overflow_of_state("the potential energy", &[u], &[("q", q)], &[])?;
        Ok(u)
    }
}

/// `qdd = M⁻¹ (tau − C qd − g)` with the kinematics of `q` in `ws`; `scratch` is an n-vector.
#[inline]
pub(crate) fn forward_dynamics<M: Model>(
    model: &M,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    ws: &mut M::Workspace,
    scratch: &mut [f64],
    qdd: &mut [f64],
) -> Result<()> {
    use crate::model::dim::Dim;
    let n = model.dim().n();
    let (tau, scratch, qdd) = (&tau[..n], &mut scratch[..n], &mut qdd[..n]);
    // qdd ← C qd (ct into scratch, unused here), then rhs = tau − C qd − g.
    model.coriolis_products(ws, qd, qdd, scratch);
    model.gravity(ws, scratch);
    for i in 0..n {
        qdd[i] = tau[i] - qdd[i] - scratch[i];
    }
    model.solve_mass(q, ws, qdd)
}
