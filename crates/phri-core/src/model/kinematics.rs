//! Forward kinematics of the planar chain: absolute angles, joint positions, point Jacobians.
//!
//! Frames (`docs/conventions.md`): link frame k has its origin at joint k and x_k along the
//! link; a point "at distance d on link k" is `o_k + d·x_k`. A point Jacobian has rows
//! `(vx, vy, omega_z)`. The formulas are in `model/planar.rs`; these are the arm's slice API.

use crate::error::{Result, check_len, check_overflow_of_state};
use crate::model::Model;
use crate::model::arm::PlanarArm;
use crate::model::dynamics::{Workspace, with_model};

impl PlanarArm {
    /// Computes the cosines and sines of the absolute link angles `theta_a = q_0 + ... + q_a`
    /// and the joint origins into `ws`. Every other hot-path routine reads them from there.
    #[inline]
    pub fn update_kinematics(&self, q: &[f64], ws: &mut Workspace) {
        debug_assert_eq!(q.len(), self.n());
        with_model!(self, &mut ws.inner, (m, w) => m.update_kinematics(q, w))
    }

    /// The kinematics of `q + dq` from those of `q` (`base_cos`, `base_sin`: its
    /// absolute angles' cosines and sines), rotating each absolute angle by its small
    /// increment with a Taylor series instead of calling `sin_cos`: an RK4 stage moves the
    /// angles by `a·h·θ̇` (~1e-3 rad at 1 kHz), and for |δ| ≤ 0.01 the series' truncation error
    /// is below 1e-20, far under rounding. Larger increments fall back to `sin_cos`.
    pub fn update_kinematics_from(
        &self,
        q: &[f64],
        base_cos: &[f64],
        base_sin: &[f64],
        dq: &[f64],
        ws: &mut Workspace,
    ) {
        debug_assert!(q.len() == self.n() && dq.len() == self.n() && base_cos.len() == self.n());
        with_model!(self, &mut ws.inner, (m, w) => {
            m.update_kinematics_rotated(q, base_cos, base_sin, dq, w)
        })
    }

    /// Base-frame position of the point at `distance` along link `link`, from the kinematics in `ws`.
    #[inline]
    pub fn point_from_kinematics(&self, ws: &Workspace, link: usize, distance: f64) -> [f64; 2] {
        with_model!(self, &ws.inner, (m, w) => m.point_on_link(w, link, distance))
    }

    /// Joint torques produced by a base-frame force `force` applied at `point` on link `link`:
    /// `tau_i = ((point − o_i) × force)_z` for `i ≤ link`, 0 above (`J_P[:2]ᵀ F`). Adds into `out`
    /// (n entries; those above `link` are left as they are).
    #[inline]
    pub fn add_point_force_torque(
        &self,
        ws: &Workspace,
        link: usize,
        point: [f64; 2],
        force: [f64; 2],
        out: &mut [f64],
    ) {
        with_model!(self, &ws.inner, (m, w) => m.add_point_force_torque(w, link, point, force, out))
    }

    /// Positions of the base, every joint and the tip: `n + 1` rows of `(x, y)` in m.
    pub fn joint_positions(&self, q: &[f64]) -> Result<Vec<[f64; 2]>> {
        self.check_state("q", q)?;
        let mut points = vec![[0.0; 2]; self.n() + 1];
        self.joint_positions_with(q, &mut Workspace::new(self), points.as_flattened_mut())?;
        Ok(points)
    }

    /// [`PlanarArm::joint_positions`] into `out` (`2(n + 1)` values, rows `(x, y)`) with the
    /// caller's workspace: the same checks and numbers, no allocation. `out` is written even
    /// when the result overflows (the error says so).
    pub fn joint_positions_with(
        &self,
        q: &[f64],
        ws: &mut Workspace,
        out: &mut [f64],
    ) -> Result<()> {
        self.check_state("q", q)?;
        self.check_workspace(ws)?;
        let n = self.n();
        check_len("out", out, 2 * (n + 1))?;
        self.update_kinematics(q, ws);
        with_model!(self, &ws.inner, (m, w) => {
            for i in 0..n {
                out[2 * i..2 * i + 2].copy_from_slice(&m.joint_origin(w, i));
            }
            out[2 * n..].copy_from_slice(&m.tip(w));
        });
        check_overflow_of_state("the joint positions", out, &[("q", q)], &[])
    }

    /// The 3×n point Jacobian (rows vx, vy, omega_z) of the point at `distance` on `link`, as a
    /// row-major `3 * n` array. Columns above `link` are zero.
    pub fn point_jacobian(&self, q: &[f64], link: i64, distance: f64) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        self.check_point(link, distance)?;
        let mut jac = vec![0.0; 3 * self.n()];
        self.point_jacobian_with(q, link, distance, &mut Workspace::new(self), &mut jac)?;
        Ok(jac)
    }

    /// [`PlanarArm::point_jacobian`] into `out` (`3n` values, row-major) with the caller's
    /// workspace: the same checks and numbers, no allocation.
    pub fn point_jacobian_with(
        &self,
        q: &[f64],
        link: i64,
        distance: f64,
        ws: &mut Workspace,
        out: &mut [f64],
    ) -> Result<()> {
        self.check_state("q", q)?;
        let k = self.check_point(link, distance)?;
        self.check_workspace(ws)?;
        let n = self.n();
        check_len("out", out, 3 * n)?;
        self.update_kinematics(q, ws);
        let p = self.point_from_kinematics(ws, k, distance);
        out.fill(0.0);
        with_model!(self, &ws.inner, (m, w) => {
            for i in 0..=k {
                let o = m.joint_origin(w, i);
                out[i] = -(p[1] - o[1]);
                out[n + i] = p[0] - o[0];
                out[2 * n + i] = 1.0;
            }
        });
        check_overflow_of_state("the point Jacobian", out, &[("q", q)], &[])
    }

    /// `J(q, link, distance)[:2]ᵀ F`: the joint torques a base-frame force F (N) at the point
    /// produces (N·m).
    pub fn contact_torque(
        &self,
        q: &[f64],
        link: i64,
        distance: f64,
        force: [f64; 2],
    ) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        let k = self.check_point(link, distance)?;
        crate::error::check_finite("force", &force)?;
        let mut ws = Workspace::new(self);
        self.update_kinematics(q, &mut ws);
        let p = self.point_from_kinematics(&ws, k, distance);
        let mut tau = vec![0.0; self.n()];
        self.add_point_force_torque(&ws, k, p, force, &mut tau);
        crate::error::check_overflow_of_state(
            "the contact torque",
            &tau,
            &[("q", q)],
            &[("force", &force)],
        )?;
        Ok(tau)
    }
}
