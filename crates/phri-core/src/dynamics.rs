//! Rigid-body dynamics `M(q) qdd + C(q, qd) qd + g(q) = tau + tau_ext` (SPEC §2).
//!
//! Everything is derived in absolute angles `theta = T q` (T = lower-triangular ones), where
//! `M^θ = diag(I) + D ∘ cos(θ_a − θ_b)` and the Christoffel matrix is
//! `C^θ_ab = D_ab sin(θ_a − θ_b) θ̇_b` (see `arm.rs` for D). With T constant the joint-space
//! quantities are `M = Tᵀ M^θ T`, `C = Tᵀ C^θ T` (Christoffel symbols transform as a tensor
//! under a constant linear change of coordinates, so `Ṁ − 2C` stays skew) and `g = Tᵀ g^θ`.
//! Products with T and Tᵀ are prefix and suffix sums, and products with D are O(n) because of
//! its `l_min G_max` structure, so `M x`, `C qd`, `Cᵀ qd` and `g` cost O(n) and the explicit
//! matrices O(n²). For n = 2 the explicit matrices use the closed form of SPEC §2 instead
//! (`closed_form2`), which the tests check against the general path.
//!
//! The `*_into` routines are the hot path: they read the kinematics left in a [`Workspace`] by
//! [`PlanarArm::update_kinematics`], write into caller buffers and allocate nothing.

use crate::arm::PlanarArm;
use crate::error::{Error, Result, check_finite};
use crate::small::copy_into;

/// Scratch buffers sized for one arm, reused by every hot-path routine (no per-step allocation).
/// `Default` is an empty placeholder (no allocation) for moving a workspace out of a struct.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    n: usize,
    pub(crate) cos: Vec<f64>,
    pub(crate) sin: Vec<f64>,
    pub(crate) origins: Vec<[f64; 2]>,
    w: Vec<f64>,
    y1: Vec<f64>,
    y2: Vec<f64>,
    z1: Vec<f64>,
    z2: Vec<f64>,
    /// n×n row-major scratch matrix (explicit M, its Cholesky factor).
    pub(crate) mat: Vec<f64>,
}

impl Workspace {
    /// Allocates the buffers for `arm`.
    pub fn new(arm: &PlanarArm) -> Self {
        let n = arm.n();
        Self {
            n,
            cos: vec![1.0; n],
            sin: vec![0.0; n],
            origins: vec![[0.0; 2]; n + 1],
            w: vec![0.0; n],
            y1: vec![0.0; n],
            y2: vec![0.0; n],
            z1: vec![0.0; n],
            z2: vec![0.0; n],
            mat: vec![0.0; n * n],
        }
    }
    /// The number of links the workspace was sized for.
    pub fn n(&self) -> usize {
        self.n
    }
}

/// `z_a = Σ_{b≠a} D_ab y_b` in O(n), using `D_ab = l_min(a,b) G_max(a,b)`.
#[inline]
fn d_offdiag_mul(lengths: &[f64], g_coef: &[f64], y: &[f64], z: &mut [f64]) {
    let n = y.len();
    let mut prefix = 0.0;
    for a in 0..n {
        z[a] = g_coef[a] * prefix;
        prefix += lengths[a] * y[a];
    }
    let mut suffix = 0.0;
    for a in (0..n).rev() {
        z[a] += lengths[a] * suffix;
        suffix += g_coef[a] * y[a];
    }
}

/// In-place prefix sum: `x_a ← Σ_{i≤a} x_i` (multiplication by T).
#[inline]
fn prefix_sum(x: &mut [f64]) {
    let mut acc = 0.0;
    for v in x.iter_mut() {
        acc += *v;
        *v = acc;
    }
}

/// In-place suffix sum: `x_i ← Σ_{a≥i} x_a` (multiplication by Tᵀ).
#[inline]
fn suffix_sum(x: &mut [f64]) {
    let mut acc = 0.0;
    for v in x.iter_mut().rev() {
        acc += *v;
        *v = acc;
    }
}

/// Explicit closed forms for n = 2 (SPEC §2), 0-based names.
pub mod closed_form2 {
    use crate::arm::PlanarArm;

    fn params(arm: &PlanarArm) -> (f64, f64, f64, f64, f64, f64, f64, f64) {
        let (l, m, c, i) = (arm.lengths(), arm.masses(), arm.com(), arm.inertias());
        (l[0], m[0], m[1], c[0], c[1], i[0], i[1], arm.gravity())
    }

    /// `M(q)` row-major.
    pub fn mass_matrix(arm: &PlanarArm, q: &[f64]) -> [f64; 4] {
        let (l0, m0, m1, c0, c1, i0, i1, _) = params(arm);
        let cq1 = q[1].cos();
        let m00 = i0 + i1 + m0 * c0 * c0 + m1 * (l0 * l0 + c1 * c1 + 2.0 * l0 * c1 * cq1);
        let m01 = i1 + m1 * (c1 * c1 + l0 * c1 * cq1);
        let m11 = i1 + m1 * c1 * c1;
        [m00, m01, m01, m11]
    }

    /// `C(q, qd)` row-major (Christoffel form).
    pub fn coriolis_matrix(arm: &PlanarArm, q: &[f64], qd: &[f64]) -> [f64; 4] {
        let (l0, _, m1, _, c1, _, _, _) = params(arm);
        let h = -m1 * l0 * c1 * q[1].sin();
        [h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0]
    }

    /// `g(q)`.
    pub fn gravity_torque(arm: &PlanarArm, q: &[f64]) -> [f64; 2] {
        let (l0, m0, m1, c0, c1, _, _, g0) = params(arm);
        let c01 = (q[0] + q[1]).cos();
        [
            g0 * ((m0 * c0 + m1 * l0) * q[0].cos() + m1 * c1 * c01),
            g0 * m1 * c1 * c01,
        ]
    }
}

/// For n = 2: `(D_01, cos q1, sin q1)` from the absolute angles in `ws` (no trigonometry: the
/// relative angle's cosine and sine follow from those of the absolute ones).
#[inline(always)]
fn two_link_terms(arm: &PlanarArm, ws: &Workspace) -> (f64, f64, f64) {
    let d01 = arm.lengths()[0] * arm.g_coef[1];
    match (&ws.cos[..], &ws.sin[..]) {
        (&[c0, c1], &[s0, s1]) => (d01, c0 * c1 + s0 * s1, s1 * c0 - c1 * s0),
        // Callers check n == 2; a mismatched workspace is a bug, not a panic in production.
        _ => {
            debug_assert!(false, "two_link_terms on {} links", ws.cos.len());
            (d01, 1.0, 0.0)
        }
    }
}

impl PlanarArm {
    /// `out = M(q) x` in O(n), from the kinematics in `ws`.
    #[inline]
    pub fn mass_times(&self, ws: &mut Workspace, x: &[f64], out: &mut [f64]) {
        if self.n() == 2 {
            // The same absolute-angle formulas, unrolled (the 1 kHz path of the default robot).
            let (d01, cq1, _) = two_link_terms(self, ws);
            let (w0, w1) = (x[0], x[0] + x[1]);
            let y1 = d01 * cq1 * w0 + self.diag[1] * w1;
            let y0 = self.diag[0] * w0 + d01 * cq1 * w1;
            out[0] = y0 + y1;
            out[1] = y1;
            return;
        }
        let Workspace {
            cos,
            sin,
            w,
            y1,
            y2,
            z1,
            z2,
            ..
        } = ws;
        copy_into(w, x);
        prefix_sum(w);
        for a in 0..self.n() {
            y1[a] = cos[a] * w[a];
            y2[a] = sin[a] * w[a];
        }
        d_offdiag_mul(self.lengths(), &self.g_coef, y1, z1);
        d_offdiag_mul(self.lengths(), &self.g_coef, y2, z2);
        for a in 0..self.n() {
            out[a] = self.diag[a] * w[a] + cos[a] * z1[a] + sin[a] * z2[a];
        }
        suffix_sum(out);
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
        if self.n() == 2 {
            let (d01, _, sq1) = two_link_terms(self, ws);
            let (w0, w1) = (qd[0], qd[0] + qd[1]);
            let k = d01 * sq1;
            let v1 = k * w0 * w0;
            c_qd[0] = v1 - k * w1 * w1;
            c_qd[1] = v1;
            ct_qd[0] = 0.0;
            ct_qd[1] = -k * w0 * w1;
            return;
        }
        let Workspace {
            cos,
            sin,
            w,
            y1,
            y2,
            z1,
            z2,
            ..
        } = ws;
        let n = self.n();
        copy_into(w, qd);
        prefix_sum(w); // absolute angular velocities θ̇
        // (C^θ θ̇)_a = Σ_b D_ab sin(θ_a − θ_b) θ̇_b² = s_a Σ D c θ̇² − c_a Σ D s θ̇².
        for a in 0..n {
            let w2 = w[a] * w[a];
            y1[a] = cos[a] * w2;
            y2[a] = sin[a] * w2;
        }
        d_offdiag_mul(self.lengths(), &self.g_coef, y1, z1);
        d_offdiag_mul(self.lengths(), &self.g_coef, y2, z2);
        for a in 0..n {
            c_qd[a] = sin[a] * z1[a] - cos[a] * z2[a];
        }
        suffix_sum(c_qd);
        // (C^θᵀ θ̇)_b = θ̇_b Σ_a D_ab sin(θ_a − θ_b) θ̇_a = θ̇_b (c_b Σ D s θ̇ − s_b Σ D c θ̇).
        for a in 0..n {
            y1[a] = sin[a] * w[a];
            y2[a] = cos[a] * w[a];
        }
        d_offdiag_mul(self.lengths(), &self.g_coef, y1, z1);
        d_offdiag_mul(self.lengths(), &self.g_coef, y2, z2);
        for b in 0..n {
            ct_qd[b] = w[b] * (cos[b] * z1[b] - sin[b] * z2[b]);
        }
        suffix_sum(ct_qd);
    }

    /// `out = g(q)` in O(n), from the kinematics in `ws`.
    #[inline]
    pub fn gravity_into(&self, ws: &Workspace, out: &mut [f64]) {
        let g0 = self.gravity();
        for a in 0..self.n() {
            out[a] = g0 * ws.cos[a] * self.g_coef[a];
        }
        suffix_sum(out);
    }

    /// Explicit `M(q)` (row-major n×n) by the general O(n²) path, from the kinematics in `ws`.
    pub fn mass_matrix_general_into(&self, ws: &Workspace, out: &mut [f64]) {
        let n = self.n();
        let (l, gc) = (self.lengths(), &self.g_coef);
        for a in 0..n {
            out[a * n + a] = self.diag[a];
            for b in a + 1..n {
                let v = l[a] * gc[b] * (ws.cos[a] * ws.cos[b] + ws.sin[a] * ws.sin[b]);
                out[a * n + b] = v;
                out[b * n + a] = v;
            }
        }
        suffix_sum_2d(out, n);
        symmetrize_upper(out, n);
    }

    /// Explicit `C(q, qd)` (row-major n×n) by the general O(n²) path, from the kinematics in `ws`.
    pub fn coriolis_matrix_general_into(&self, ws: &mut Workspace, qd: &[f64], out: &mut [f64]) {
        let n = self.n();
        let (l, gc) = (self.lengths(), &self.g_coef);
        copy_into(&mut ws.w, qd);
        prefix_sum(&mut ws.w);
        for a in 0..n {
            out[a * n + a] = 0.0;
            for b in a + 1..n {
                let d = l[a] * gc[b];
                // sin(θ_a − θ_b)
                let s = ws.sin[a] * ws.cos[b] - ws.cos[a] * ws.sin[b];
                out[a * n + b] = d * s * ws.w[b];
                out[b * n + a] = -d * s * ws.w[a];
            }
        }
        suffix_sum_2d(out, n);
    }

    /// Explicit `M(q)` (row-major): the closed form for n = 2, the general path otherwise.
    pub fn mass_matrix_into(&self, q: &[f64], ws: &mut Workspace, out: &mut [f64]) {
        if self.n() == 2 {
            copy_into(out, &closed_form2::mass_matrix(self, q));
        } else {
            self.update_kinematics(q, ws);
            self.mass_matrix_general_into(ws, out);
        }
    }

    /// Solves `M(q) x = b` in place (`b` becomes x), with the kinematics of `q` current in `ws`.
    /// Cholesky for n > 2 (M is SPD), the explicit inverse for n ≤ 2.
    pub fn solve_mass_in_place(&self, q: &[f64], ws: &mut Workspace, b: &mut [f64]) -> Result<()> {
        debug_assert_eq!(q.len(), self.n());
        let n = self.n();
        match n {
            1 => {
                b[0] /= self.diag[0];
                Ok(())
            }
            2 => {
                let (d01, cq1, _) = two_link_terms(self, ws);
                let m11 = self.diag[1];
                let m01 = m11 + d01 * cq1;
                let m = [self.diag[0] + m11 + 2.0 * d01 * cq1, m01, m01, m11];
                let det = m[0] * m[3] - m[1] * m[2];
                if !(det > 0.0) {
                    return Err(Error::Singular {
                        what: "mass_matrix",
                    });
                }
                let (b0, b1) = (b[0], b[1]);
                b[0] = (m[3] * b0 - m[1] * b1) / det;
                b[1] = (m[0] * b1 - m[2] * b0) / det;
                Ok(())
            }
            _ => {
                let mut mat = std::mem::take(&mut ws.mat);
                self.mass_matrix_general_into(ws, &mut mat);
                let r = cholesky_solve_in_place(&mut mat, n, b);
                ws.mat = mat;
                r.map_err(|()| Error::Singular {
                    what: "mass_matrix",
                })
            }
        }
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
        self.update_kinematics(q, ws);
        self.forward_dynamics_with_kinematics(q, qd, tau, ws, scratch, qdd)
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
        // qdd ← C qd (ct into scratch, unused here), then rhs = tau − C qd − g.
        self.coriolis_products(ws, qd, qdd, scratch);
        self.gravity_into(ws, scratch);
        for i in 0..self.n() {
            qdd[i] = tau[i] - qdd[i] - scratch[i];
        }
        self.solve_mass_in_place(q, ws, qdd)
    }

    // ---------------------------------------------------------------------------------------
    // Validated, allocating convenience API (what the Python binding exposes).
    // ---------------------------------------------------------------------------------------

    /// `M(q)`, row-major n×n (kg·m²).
    pub fn mass_matrix(&self, q: &[f64]) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        let mut ws = Workspace::new(self);
        let mut out = vec![0.0; self.n() * self.n()];
        self.mass_matrix_into(q, &mut ws, &mut out);
        Ok(out)
    }

    /// `C(q, qd)` in the Christoffel form, row-major n×n (kg·m²/s).
    pub fn coriolis_matrix(&self, q: &[f64], qd: &[f64]) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        self.check_state("qd", qd)?;
        if self.n() == 2 {
            return Ok(closed_form2::coriolis_matrix(self, q, qd).to_vec());
        }
        let mut ws = Workspace::new(self);
        self.update_kinematics(q, &mut ws);
        let mut out = vec![0.0; self.n() * self.n()];
        self.coriolis_matrix_general_into(&mut ws, qd, &mut out);
        Ok(out)
    }

    /// `g(q) = ∂U/∂q` (N·m).
    pub fn gravity_torque(&self, q: &[f64]) -> Result<Vec<f64>> {
        self.check_state("q", q)?;
        if self.n() == 2 {
            return Ok(closed_form2::gravity_torque(self, q).to_vec());
        }
        let mut ws = Workspace::new(self);
        self.update_kinematics(q, &mut ws);
        let mut out = vec![0.0; self.n()];
        self.gravity_into(&ws, &mut out);
        Ok(out)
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
        self.forward_dynamics_into(q, qd, tau, &mut ws, &mut scratch, &mut qdd)?;
        check_finite("qdd", &qdd)?;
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
        Ok(0.5 * p.iter().zip(qd).map(|(a, b)| a * b).sum::<f64>())
    }

    /// Potential energy `U = Σ m_k g0 y_com,k` (J), zero at y = 0.
    pub fn potential_energy(&self, q: &[f64]) -> Result<f64> {
        self.check_state("q", q)?;
        let mut ws = Workspace::new(self);
        self.update_kinematics(q, &mut ws);
        let mut u = 0.0;
        for k in 0..self.n() {
            let y = ws.origins[k][1] + self.com()[k] * ws.sin[k];
            u += self.masses()[k] * self.gravity() * y;
        }
        Ok(u)
    }
}

/// 2-D suffix sum of a row-major n×n matrix: `X_ij ← Σ_{a≥i} Σ_{b≥j} X_ab` (`Tᵀ X T`).
fn suffix_sum_2d(x: &mut [f64], n: usize) {
    for row in x.chunks_exact_mut(n) {
        suffix_sum(row);
    }
    for i in (0..n.saturating_sub(1)).rev() {
        for j in 0..n {
            x[i * n + j] += x[(i + 1) * n + j];
        }
    }
}

/// Copies the upper triangle onto the lower one, so that M is symmetric to the last bit.
fn symmetrize_upper(x: &mut [f64], n: usize) {
    for i in 0..n {
        for j in i + 1..n {
            x[j * n + i] = x[i * n + j];
        }
    }
}

/// In-place Cholesky factorization and solve of an SPD row-major matrix; `a` is overwritten
/// with the factor. Written out (rather than nalgebra's `Cholesky`, which takes its matrix by
/// value) so that the plant's step allocates nothing.
pub(crate) fn cholesky_solve_in_place(
    a: &mut [f64],
    n: usize,
    b: &mut [f64],
) -> std::result::Result<(), ()> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0) {
            return Err(());
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    Ok(())
}
