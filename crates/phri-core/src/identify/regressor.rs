//! The regressor: `tau = Y(q, qd, qdd) π` with π the base parameters of the rigid body and the
//! friction parameters.
//!
//! In absolute angles θ (θ_a = q_0 + … + q_a, ω = θ̇, α = θ̈) the torque conjugate to θ_a is
//!
//! ```text
//! τ^θ_a = diag_a α_a + Σ_{b≠a} l_min(a,b) G_max(a,b) [cos(θ_a − θ_b) α_b + sin(θ_a − θ_b) ω_b²]
//!         + g0 G_a cos θ_a
//! ```
//!
//! (the mass matrix `δ_ab diag_a + D_ab cos(θ_a − θ_b)` with `D_ab = l_min G_max`, its
//! Christoffel terms and the gravity torque of `model/dynamics.rs`), and the joint torques are its
//! suffix sums `tau_i = Σ_{a≥i} τ^θ_a`. With the lengths known this is linear in
//! `diag_a = I_a + m_a c_a² + l_a² Σ_{k>a} m_k` and `G_a = m_a c_a + l_a Σ_{k>a} m_k`. `G_0` only
//! ever appears in the gravity term (`D_ab` uses `G_max(a,b)` with `a ≠ b`, so max ≥ 1): in a
//! horizontal plane it has no effect on the dynamics and is left out.
//!
//! Drives (`model/arm.rs`) add the constant tridiagonal `R` to the mass matrix in θ. Its diagonal is
//! indistinguishable from the links' (it is part of `diag_a`); its off-diagonal
//! `R_{j−1,j} = I_r,j N_j (1 − N_j)` is not, and with the gear ratios known it gives the rotor
//! inertia `I_r,j` of every joint j ≥ 1 with `N_j ≠ 1`: one more column, `κ_j α_j` in
//! `τ^θ_{j−1}` and `κ_j α_{j−1}` in `τ^θ_j` with `κ_j = N_j (1 − N_j)`. Joint 0's rotor turns
//! with the base, so its inertia only ever adds to `diag_0`.

use crate::model::friction::basis;

/// Layout of the parameter vector: `[diag_0 … diag_{n−1}, G_first … G_{n−1}]`, the rotor
/// inertias `[I_r,j …]` of the joints in `rotor`, then the friction
/// `[b_0 … b_{n−1}, Fc_0 … Fc_{n−1}]` and, with the Stribeck term, `[Fs_0 … Fs_{n−1}]`.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    pub n: usize,
    /// 0 when G_0 is identifiable (gravity ≠ 0), else 1.
    pub first_g: usize,
    pub stribeck: bool,
    /// The joints whose rotor inertia is a column, with `κ_j = N_j (1 − N_j)` (none without
    /// drives).
    pub rotor: Vec<(usize, f64)>,
}

impl Layout {
    /// The number of base parameters of the rigid body (diag and G), without the rotors.
    pub fn links(&self) -> usize {
        2 * self.n - self.first_g
    }
    /// The rigid-body columns: diag, G and the rotor inertias.
    pub fn rigid(&self) -> usize {
        self.links() + self.rotor.len()
    }
    pub fn friction(&self) -> usize {
        self.n * if self.stribeck { 3 } else { 2 }
    }
    pub fn total(&self) -> usize {
        self.rigid() + self.friction()
    }
    /// Column of G_a (a ≥ first_g).
    fn g_col(&self, a: usize) -> usize {
        self.n + a - self.first_g
    }
    /// Names of every parameter, in column order.
    pub fn names(&self) -> Vec<String> {
        let n = self.n;
        let mut out: Vec<String> = (0..n).map(|a| format!("diag[{a}]")).collect();
        out.extend((self.first_g..n).map(|a| format!("G[{a}]")));
        out.extend(
            self.rotor
                .iter()
                .map(|(j, _)| format!("rotor_inertia[{j}]")),
        );
        out.extend((0..n).map(|i| format!("viscous[{i}]")));
        out.extend((0..n).map(|i| format!("coulomb[{i}]")));
        if self.stribeck {
            out.extend((0..n).map(|i| format!("static[{i}]")));
        }
        out
    }
}

/// The rigid-body rows of one sample: `out` (n × `layout.rigid()`, row-major) such that
/// `tau_rigid = out · [diag, G]`. `scratch` holds 4 n values.
pub(crate) fn rigid_rows(
    layout: &Layout,
    lengths: &[f64],
    gravity: f64,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    scratch: &mut [f64],
    out: &mut [f64],
) {
    let n = layout.n;
    let p = layout.rigid();
    let (cos, rest) = scratch.split_at_mut(n);
    let (sin, rest) = rest.split_at_mut(n);
    let (al, w2) = rest.split_at_mut(n);
    let (mut th, mut om, mut ac) = (0.0, 0.0, 0.0);
    for a in 0..n {
        th += q[a];
        om += qd[a];
        ac += qdd[a];
        cos[a] = th.cos();
        sin[a] = th.sin();
        w2[a] = om * om;
        al[a] = ac;
    }
    out.fill(0.0);
    for a in 0..n {
        let row = &mut out[a * p..(a + 1) * p];
        row[a] = al[a];
        for b in 0..n {
            if b == a {
                continue;
            }
            let m = a.max(b);
            let l = lengths[a.min(b)];
            let c_ab = cos[a] * cos[b] + sin[a] * sin[b];
            let s_ab = sin[a] * cos[b] - cos[a] * sin[b];
            row[layout.g_col(m)] += l * (c_ab * al[b] + s_ab * w2[b]);
        }
        if a >= layout.first_g {
            row[layout.g_col(a)] += gravity * cos[a];
        }
    }
    for (k, &(j, kappa)) in layout.rotor.iter().enumerate() {
        let c = layout.links() + k;
        out[(j - 1) * p + c] += kappa * al[j];
        out[j * p + c] += kappa * al[j - 1];
    }
    // Joint rows: suffix sums over the absolute-angle rows.
    for a in (0..n.saturating_sub(1)).rev() {
        for c in 0..p {
            out[a * p + c] += out[(a + 1) * p + c];
        }
    }
}

/// The friction regressor of every joint at every sample: T×(3n) row-major,
/// `[φ_v, φ_c, φ_s]` of joint i in columns 3i..3i+3 (see [`basis`]).
pub(crate) fn friction_basis_rows(
    qd: &[f64],
    n: usize,
    inv_smoothing: &[f64],
    inv_stribeck: Option<&[f64]>,
) -> Vec<f64> {
    let mut out = vec![0.0; qd.len() * 3];
    for (v, o) in qd.chunks_exact(n).zip(out.chunks_exact_mut(3 * n)) {
        for i in 0..n {
            let phi = basis(v[i], inv_smoothing[i], inv_stribeck.map(|s| s[i]));
            o[3 * i..3 * i + 3].copy_from_slice(&phi);
        }
    }
    out
}

/// Writes the friction part of joint i's row (`layout.friction()` values) from its basis.
pub(crate) fn friction_row(layout: &Layout, i: usize, phi: &[f64], out: &mut [f64]) {
    let n = layout.n;
    out.fill(0.0);
    out[i] = phi[0];
    out[n + i] = phi[1];
    if layout.stribeck {
        out[2 * n + i] = phi[2];
    }
}

/// The rows of a regression: every selected sample contributes one row per joint moving at
/// least `min_speed` (rad/s).
pub(crate) struct Rows {
    /// rows × `layout.total()`, row-major.
    pub data: Vec<f64>,
    /// The torque of each row (empty without `tau`).
    pub target: Vec<f64>,
    /// The joint of each row.
    pub joint: Vec<usize>,
}

/// Assembles the regression over `samples` of T×n signals `q`, `v`, `acc`, the friction basis
/// `phi` (T×3n, [`friction_basis_rows`]) and optionally the torque `tau` (T×n).
pub(crate) fn assemble(
    layout: &Layout,
    lengths: &[f64],
    gravity: f64,
    signals: [&[f64]; 3],
    phi: &[f64],
    tau: Option<&[f64]>,
    samples: impl Iterator<Item = usize>,
    min_speed: f64,
) -> Rows {
    let n = layout.n;
    let rigid = layout.rigid();
    let [q, v, acc] = signals;
    let mut rows = Rows {
        data: Vec::new(),
        target: Vec::new(),
        joint: Vec::new(),
    };
    let mut rigid_part = vec![0.0; n * rigid];
    let mut friction_part = vec![0.0; layout.friction()];
    let mut scratch = vec![0.0; 4 * n];
    for j in samples {
        let span = j * n..(j + 1) * n;
        let vj = &v[span.clone()];
        if vj.iter().all(|x| x.abs() < min_speed) {
            continue;
        }
        rigid_rows(
            layout,
            lengths,
            gravity,
            &q[span.clone()],
            vj,
            &acc[span],
            &mut scratch,
            &mut rigid_part,
        );
        for i in 0..n {
            if vj[i].abs() < min_speed {
                continue;
            }
            let at = 3 * (j * n + i);
            friction_row(layout, i, &phi[at..at + 3], &mut friction_part);
            rows.data
                .extend_from_slice(&rigid_part[i * rigid..(i + 1) * rigid]);
            rows.data.extend_from_slice(&friction_part);
            if let Some(tau) = tau {
                rows.target.push(tau[j * n + i]);
            }
            rows.joint.push(i);
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::arm::PlanarArm;

    /// The regressor times the arm's base parameters is the arm's inverse dynamics, with and
    /// without drives.
    #[test]
    fn reproduces_inverse_dynamics() {
        for (gravity, geared) in [(0.0, false), (9.81, false), (0.0, true), (9.81, true)] {
            let mut arm = PlanarArm::try_new(
                &[0.5, 0.4, 0.3],
                &[8.0, 3.0, 1.5],
                &[0.2, 0.15, 0.1],
                &[0.2, 0.05, 0.01],
                gravity,
            )
            .unwrap();
            if geared {
                arm = arm
                    .with_drives(Some(&[1e-4, 8e-5, 3e-5]), Some(&[6.0, -9.0, 50.0]))
                    .unwrap();
            }
            let layout = super::super::layout_of(&arm, false);
            assert_eq!(layout.rotor.len(), if geared { 2 } else { 0 });
            let pi = super::super::base_parameters(&arm).values;
            let (q, qd, qdd) = ([0.3, -1.1, 2.0], [0.7, -0.4, 1.9], [-2.0, 3.0, 0.5]);
            let mut scratch = vec![0.0; 12];
            let mut rows = vec![0.0; 3 * layout.rigid()];
            rigid_rows(
                &layout,
                arm.lengths(),
                gravity,
                &q,
                &qd,
                &qdd,
                &mut scratch,
                &mut rows,
            );
            let tau = arm.inverse_dynamics(&q, &qd, &qdd).unwrap();
            for i in 0..3 {
                let y: f64 = (0..layout.rigid())
                    .map(|c| rows[i * layout.rigid() + c] * pi[c])
                    .sum();
                assert!((y - tau[i]).abs() < 1e-12, "joint {i}: {y} vs {}", tau[i]);
            }
        }
    }
}
