//! Forward kinematics of the planar chain: absolute angles, joint positions, point Jacobians.
//!
//! Frames (SPEC §1): link frame k has its origin at joint k and x_k along the link; a point "at
//! distance d on link k" is `o_k + d·x_k`. A point Jacobian has rows `(vx, vy, omega_z)`.

use crate::arm::PlanarArm;
use crate::dynamics::Workspace;
use crate::error::Result;

impl PlanarArm {
    /// Computes the cosines and sines of the absolute link angles `theta_a = q_0 + ... + q_a`
    /// and the joint origins into `ws`. Every other hot-path routine reads them from there.
    #[inline]
    pub fn update_kinematics(&self, q: &[f64], ws: &mut Workspace) {
        let n = self.n();
        debug_assert_eq!(q.len(), n);
        let mut theta = 0.0;
        let (mut x, mut y) = (0.0, 0.0);
        ws.origins[0] = [0.0, 0.0];
        let lengths = self.lengths();
        for a in 0..n {
            theta += q[a];
            let (s, c) = theta.sin_cos();
            ws.cos[a] = c;
            ws.sin[a] = s;
            x += lengths[a] * c;
            y += lengths[a] * s;
            ws.origins[a + 1] = [x, y];
        }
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
        let n = self.n();
        debug_assert!(q.len() == n && dq.len() == n && base_cos.len() == n);
        let (mut theta, mut delta) = (0.0, 0.0);
        let (mut x, mut y) = (0.0, 0.0);
        ws.origins[0] = [0.0, 0.0];
        let lengths = self.lengths();
        for a in 0..n {
            theta += q[a];
            delta += dq[a];
            let (s, c) = if delta.abs() <= 0.01 {
                let d2 = delta * delta;
                // sin δ and cos δ − 1 to the δ⁷ and δ⁶ terms.
                let sd = delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
                let cm1 = -d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0));
                let (s0, c0) = (base_sin[a], base_cos[a]);
                (s0 + (s0 * cm1 + c0 * sd), c0 + (c0 * cm1 - s0 * sd))
            } else {
                (theta + delta).sin_cos()
            };
            ws.cos[a] = c;
            ws.sin[a] = s;
            x += lengths[a] * c;
            y += lengths[a] * s;
            ws.origins[a + 1] = [x, y];
        }
    }

    /// Base-frame position of the point at `distance` along link `link`, from the kinematics in `ws`.
    #[inline]
    pub fn point_from_kinematics(&self, ws: &Workspace, link: usize, distance: f64) -> [f64; 2] {
        let o = ws.origins[link];
        [
            o[0] + distance * ws.cos[link],
            o[1] + distance * ws.sin[link],
        ]
    }

    /// Joint torques produced by a base-frame force `force` applied at `point` on link `link`:
    /// `tau_i = ((point − o_i) × force)_z` for `i ≤ link`, 0 above (`J_P[:2]ᵀ F`). Adds into `out`.
    #[inline]
    pub fn add_point_force_torque(
        &self,
        ws: &Workspace,
        link: usize,
        point: [f64; 2],
        force: [f64; 2],
        out: &mut [f64],
    ) {
        for (i, o) in ws.origins[..=link].iter().enumerate() {
            let rx = point[0] - o[0];
            let ry = point[1] - o[1];
            out[i] += rx * force[1] - ry * force[0];
        }
    }

    /// Positions of the base, every joint and the tip: `n + 1` rows of `(x, y)` in m.
    pub fn joint_positions(&self, q: &[f64]) -> Result<Vec<[f64; 2]>> {
        self.check_state("q", q)?;
        let mut ws = Workspace::new(self);
        self.update_kinematics(q, &mut ws);
        Ok(ws.origins.clone())
    }

    /// The 3×n point Jacobian (rows vx, vy, omega_z) of the point at `distance` on `link`, as a
    /// row-major `3 * n` array. Columns above `link` are zero.
    pub fn point_jacobian(&self, q: &[f64], link: i64, distance: f64) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        let k = self.check_point(link, distance)?;
        let n = self.n();
        let mut ws = Workspace::new(self);
        self.update_kinematics(q, &mut ws);
        let p = self.point_from_kinematics(&ws, k, distance);
        let mut jac = vec![0.0; 3 * n];
        for i in 0..=k {
            let o = ws.origins[i];
            jac[i] = -(p[1] - o[1]);
            jac[n + i] = p[0] - o[0];
            jac[2 * n + i] = 1.0;
        }
        Ok(jac)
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
        Ok(tau)
    }
}
