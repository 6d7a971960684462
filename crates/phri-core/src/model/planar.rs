//! The rigid planar chain: its constants sized for `D` joints and the O(n) kernels.
//!
//! In absolute link angles `θ_a = q_0 + … + q_a` the kinetic energy of a planar chain is
//! `T = ½ Σ_ab θ̇_a θ̇_b [δ_ab I_a + D_ab cos(θ_a − θ_b)]` with a **constant** symmetric matrix
//! `D_ab = l_min(a,b) G_max(a,b)` off the diagonal, `G_a = m_a c_a + l_a Σ_{k>a} m_k` (the
//! same `G` as in the gravity torque) and `M^θ_aa = I_a + m_a c_a² + l_a² Σ_{k>a} m_k`. The
//! Christoffel matrix is `C^θ_ab = D_ab sin(θ_a − θ_b) θ̇_b`. With `θ = T q` (T lower-triangular
//! ones, constant) the joint-space quantities are `M = Tᵀ M^θ T`, `C = Tᵀ C^θ T` (Christoffel
//! symbols transform as a tensor under a constant linear change of coordinates, so `Ṁ − 2C`
//! stays skew) and `g = Tᵀ g^θ`. Products with T and Tᵀ are prefix and suffix sums and
//! products with D are O(n) because of its `l_min G_max` structure, so `M x`, `C q̇`, `Cᵀ q̇`
//! and `g` cost O(n) and the explicit matrices O(n²). `docs/dynamics.md` derives all of it.
//!
//! The drives (motor rotors behind gears, `arm.rs`) add a **constant** tridiagonal matrix R to
//! `M^θ`: the rotor of joint j turns at `θ̇_{j−1} + N_j q̇_j = (1 − N_j) θ̇_{j−1} + N_j θ̇_j`, so
//! `R_jj += I_r,j N_j²`, `R_{j−1,j−1} += I_r,j (1 − N_j)²` and
//! `R_{j−1,j} = R_{j,j−1} += I_r,j N_j (1 − N_j)`. The diagonal part is folded into
//! `M^θ_aa`, the off-diagonal part is `coupling`; being constant, R adds no Coriolis term and
//! no gravity.
//!
//! Two joints take the same absolute-angle formulas written out, reading `cos q_1` and
//! `sin q_1` from the absolute angles (no extra trigonometry); the general code serves every
//! other size. For a [`Fixed`](crate::model::dim::Fixed) size the branch on `n` is resolved when the
//! code is compiled.

use super::Model;
use super::linalg::{
    cholesky_solve_in_place, prefix_sum, suffix_sum, suffix_sum_2d, symmetrize_upper,
};
use crate::error::{Error, Result};
use crate::model::dim::Dim;

/// The constants of a planar chain of `D` links (SI units).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "D: crate::model::Persist, D::Vector: crate::model::Persist")
)]
pub(crate) struct PlanarModel<D: Dim> {
    dim: D,
    lengths: D::Vector,
    masses: D::Vector,
    com: D::Vector,
    inertias: D::Vector,
    gravity: f64,
    /// `G_a = m_a c_a + l_a Σ_{k>a} m_k` (kg·m).
    g_coef: D::Vector,
    /// `M^θ_aa = I_a + m_a c_a² + l_a² Σ_{k>a} m_k` (kg·m²).
    diag: D::Vector,
    /// `D_01 = l_0 G_1` (kg·m²; 0 for one link).
    d01: f64,
    /// The rotors' constant off-diagonal `R_{a,a+1}` of `M^θ` (kg·m²; the last entry 0), used
    /// only when `coupled`.
    coupling: D::Vector,
    /// Whether the arm has drives (otherwise every kernel is the rigid chain's, bit for bit).
    coupled: bool,
    /// The rotors' joint-space terms of the two-link closed form `(M00, M01, M11)`.
    rotor2: Option<[f64; 3]>,
}

/// The kinematics of one configuration (cosines and sines of the absolute link angles, joint
/// origins) and the scratch of the O(n) products.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        bound = "D::Matrix: crate::model::Persist, D::Points: crate::model::Persist, D::Vector: crate::model::Persist"
    )
)]
pub(crate) struct PlanarWorkspace<D: Dim> {
    pub(crate) cos: D::Vector,
    pub(crate) sin: D::Vector,
    /// Joint origins `o_0 = 0, …, o_{n−1}` (m).
    pub(crate) origins: D::Points,
    /// For n = 2: `(cos q_1, sin q_1)` of the relative angle, formed once with the absolute
    /// angles' cosines and sines (every two-link product reads them).
    rel2: [f64; 2],
    w: D::Vector,
    y1: D::Vector,
    y2: D::Vector,
    z1: D::Vector,
    z2: D::Vector,
    /// n×n row-major scratch (explicit M, its Cholesky factor).
    mat: D::Matrix,
}

impl<D: Dim> PlanarWorkspace<D> {
    /// The number of links it is sized for.
    pub(crate) fn n(&self) -> usize {
        self.cos.as_ref().len()
    }

    /// The workspace of a straight arm (cos 1, sin 0).
    pub(crate) fn new(dim: D) -> Self {
        let mut cos = dim.vector();
        cos.as_mut().fill(1.0);
        Self {
            cos,
            sin: dim.vector(),
            origins: dim.points(),
            rel2: [1.0, 0.0],
            w: dim.vector(),
            y1: dim.vector(),
            y2: dim.vector(),
            z1: dim.vector(),
            z2: dim.vector(),
            mat: dim.matrix(),
        }
    }
}

/// The parameters of a two-link arm, in which the textbook closed forms are written.
pub(crate) struct TwoLink {
    pub l0: f64,
    pub m0: f64,
    pub m1: f64,
    pub c0: f64,
    pub c1: f64,
    pub i0: f64,
    pub i1: f64,
    /// The rotors' constant terms `(M00, M01, M11)`: `I_r,0 N_0² + I_r,1`, `I_r,1 N_1`,
    /// `I_r,1 N_1²`; `None` without drives.
    pub rotor: Option<[f64; 3]>,
}

impl TwoLink {
    /// `M(q)` row-major from `cos q_1` (the textbook closed form, `docs/dynamics.md`).
    #[inline(always)]
    pub(crate) fn mass_matrix(&self, cq1: f64) -> [f64; 4] {
        let Self {
            l0,
            m0,
            m1,
            c0,
            c1,
            i0,
            i1,
            rotor,
        } = *self;
        let m00 = i0 + i1 + m0 * c0 * c0 + m1 * (l0 * l0 + c1 * c1 + 2.0 * l0 * c1 * cq1);
        let m01 = i1 + m1 * (c1 * c1 + l0 * c1 * cq1);
        let m11 = i1 + m1 * c1 * c1;
        match rotor {
            None => [m00, m01, m01, m11],
            Some([r00, r01, r11]) => [m00 + r00, m01 + r01, m01 + r01, m11 + r11],
        }
    }
}

// The Taylor coefficients of the rotated kinematics.
const SIXTH: f64 = 1.0 / 6.0;
const TWENTIETH: f64 = 1.0 / 20.0;
const FORTY_SECOND: f64 = 1.0 / 42.0;
const TWELFTH: f64 = 1.0 / 12.0;
const THIRTIETH: f64 = 1.0 / 30.0;

/// `z_a = Σ_{b≠a} D_ab y_b` in O(n), using `D_ab = l_min(a,b) G_max(a,b)`.
#[inline(always)]
fn d_offdiag_mul(lengths: &[f64], g_coef: &[f64], y: &[f64], z: &mut [f64]) {
    let n = y.len();
    let (lengths, g_coef, z) = (&lengths[..n], &g_coef[..n], &mut z[..n]);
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

/// The scratch vectors of a workspace, each cut to `n`.
struct Scratch<'a> {
    cos: &'a [f64],
    sin: &'a [f64],
    w: &'a mut [f64],
    y1: &'a mut [f64],
    y2: &'a mut [f64],
    z1: &'a mut [f64],
    z2: &'a mut [f64],
}

impl<D: Dim> PlanarWorkspace<D> {
    #[inline(always)]
    fn scratch(&mut self, n: usize) -> Scratch<'_> {
        Scratch {
            cos: &self.cos.as_ref()[..n],
            sin: &self.sin.as_ref()[..n],
            w: &mut self.w.as_mut()[..n],
            y1: &mut self.y1.as_mut()[..n],
            y2: &mut self.y2.as_mut()[..n],
            z1: &mut self.z1.as_mut()[..n],
            z2: &mut self.z2.as_mut()[..n],
        }
    }
}

impl<D: Dim> PlanarModel<D> {
    /// The model of the chain with these (already validated) parameters.
    pub(crate) fn new(
        dim: D,
        lengths: &[f64],
        masses: &[f64],
        com: &[f64],
        inertias: &[f64],
        gravity: f64,
        drives: Option<&crate::model::arm::Drives>,
    ) -> Self {
        let n = dim.n();
        let mut g_coef = dim.vector();
        let mut diag = dim.vector();
        let (gc, dg) = (g_coef.as_mut(), diag.as_mut());
        let mut outboard_mass = 0.0;
        for a in (0..n).rev() {
            gc[a] = masses[a] * com[a] + lengths[a] * outboard_mass;
            dg[a] =
                inertias[a] + masses[a] * com[a] * com[a] + lengths[a] * lengths[a] * outboard_mass;
            outboard_mass += masses[a];
        }
        let d01 = if n >= 2 { lengths[0] * gc[1] } else { 0.0 };
        let mut coupling = dim.vector();
        let mut rotor2 = None;
        if let Some(d) = drives {
            let (ri, gr) = (&d.rotor_inertia, &d.gear_ratio);
            let cp = coupling.as_mut();
            for j in 0..n {
                let (i, g) = (ri[j], gr[j]);
                dg[j] += i * g * g;
                if j >= 1 {
                    dg[j - 1] += i * (1.0 - g) * (1.0 - g);
                    cp[j - 1] += i * g * (1.0 - g);
                }
            }
            if n == 2 {
                rotor2 = Some([
                    ri[0] * gr[0] * gr[0] + ri[1],
                    ri[1] * gr[1],
                    ri[1] * gr[1] * gr[1],
                ]);
            }
        }
        Self {
            dim,
            lengths: dim.vector_from(lengths),
            masses: dim.vector_from(masses),
            com: dim.vector_from(com),
            inertias: dim.vector_from(inertias),
            gravity,
            g_coef,
            diag,
            d01,
            coupling,
            coupled: drives.is_some(),
            rotor2,
        }
    }

    #[inline(always)]
    fn n(&self) -> usize {
        self.dim.n()
    }
    #[inline(always)]
    fn lengths(&self) -> &[f64] {
        &self.lengths.as_ref()[..self.n()]
    }
    #[inline(always)]
    fn g_coef(&self) -> &[f64] {
        &self.g_coef.as_ref()[..self.n()]
    }
    #[inline(always)]
    fn diag(&self) -> &[f64] {
        &self.diag.as_ref()[..self.n()]
    }

    /// The parameters of the closed forms (n = 2 only).
    pub(crate) fn two_link(&self) -> TwoLink {
        let (l, m, c, i) = (
            self.lengths.as_ref(),
            self.masses.as_ref(),
            self.com.as_ref(),
            self.inertias.as_ref(),
        );
        TwoLink {
            l0: l[0],
            m0: m[0],
            m1: m[1],
            c0: c[0],
            c1: c[1],
            i0: i[0],
            i1: i[1],
            rotor: self.rotor2,
        }
    }

    /// The end of the last link (m): `o_{n−1} + l_{n−1} x_{n−1}`, from the kinematics in `ws`
    /// (formed where it is asked for, not on every update).
    pub(crate) fn tip(&self, ws: &PlanarWorkspace<D>) -> [f64; 2] {
        let last = self.n() - 1;
        let (o, l) = (ws.origins.as_ref()[last], self.lengths()[last]);
        [
            o[0] + l * ws.cos.as_ref()[last],
            o[1] + l * ws.sin.as_ref()[last],
        ]
    }

    /// For n = 2: `(cos q1, sin q1)` from the absolute angles in `ws`, as the kinematics
    /// update stored them.
    #[inline(always)]
    fn relative_angle2(ws: &PlanarWorkspace<D>) -> (f64, f64) {
        (ws.rel2[0], ws.rel2[1])
    }

    /// For n = 2, stores `(cos q1, sin q1)` from the absolute angles just written in `ws`
    /// (`cos(θ1 − θ0)`, `sin(θ1 − θ0)`); nothing for other sizes.
    #[inline(always)]
    fn store_relative_angle2(&self, ws: &mut PlanarWorkspace<D>) {
        if self.n() == 2 {
            let (c, s) = (ws.cos.as_ref(), ws.sin.as_ref());
            let (c0, c1, s0, s1) = (c[0], c[1], s[0], s[1]);
            ws.rel2 = [c0 * c1 + s0 * s1, s1 * c0 - c1 * s0];
        }
    }

    /// Explicit `M(q)` (row-major n×n) by the general O(n²) path.
    #[inline]
    fn mass_matrix_general_parts(&self, cos: &[f64], sin: &[f64], out: &mut [f64]) {
        let n = self.n();
        let (l, gc, dg) = (self.lengths(), self.g_coef(), self.diag());
        let (cos, sin, out) = (&cos[..n], &sin[..n], &mut out[..n * n]);
        for a in 0..n {
            out[a * n + a] = dg[a];
            for b in a + 1..n {
                let v = l[a] * gc[b] * (cos[a] * cos[b] + sin[a] * sin[b]);
                out[a * n + b] = v;
                out[b * n + a] = v;
            }
        }
        if self.coupled {
            let cp = &self.coupling.as_ref()[..n];
            for a in 0..n.saturating_sub(1) {
                out[a * n + a + 1] += cp[a];
                out[(a + 1) * n + a] += cp[a];
            }
        }
        suffix_sum_2d(out, n);
        symmetrize_upper(out, n);
    }

    /// Explicit `M(q)` by the general path, from the kinematics in `ws`.
    pub(crate) fn mass_matrix_general(&self, ws: &PlanarWorkspace<D>, out: &mut [f64]) {
        self.mass_matrix_general_parts(ws.cos.as_ref(), ws.sin.as_ref(), out);
    }

    /// Explicit `C(q, qd)` (row-major n×n) by the general O(n²) path.
    pub(crate) fn coriolis_matrix_general(
        &self,
        ws: &mut PlanarWorkspace<D>,
        qd: &[f64],
        out: &mut [f64],
    ) {
        let n = self.n();
        let (l, gc) = (self.lengths(), self.g_coef());
        let Scratch { cos, sin, w, .. } = ws.scratch(n);
        let out = &mut out[..n * n];
        w.copy_from_slice(&qd[..n]);
        prefix_sum(w);
        for a in 0..n {
            out[a * n + a] = 0.0;
            for b in a + 1..n {
                let d = l[a] * gc[b];
                // sin(θ_a − θ_b)
                let s = sin[a] * cos[b] - cos[a] * sin[b];
                out[a * n + b] = d * s * w[b];
                out[b * n + a] = -d * s * w[a];
            }
        }
        suffix_sum_2d(out, n);
    }

    /// The kinematics of `q + dq` from those of `q` (`base_cos`, `base_sin`: its absolute
    /// angles' cosines and sines), rotating each absolute angle by its small increment with a
    /// Taylor series instead of calling `sin_cos`: an RK4 stage moves the angles by `a·h·θ̇`
    /// (~1e-3 rad at 1 kHz), and for |δ| ≤ 0.01 the series' truncation error is below 1e-20,
    /// far under rounding. Larger increments fall back to `sin_cos`.
    #[inline]
    pub(crate) fn update_kinematics_rotated(
        &self,
        q: &[f64],
        base_cos: &[f64],
        base_sin: &[f64],
        dq: &[f64],
        ws: &mut PlanarWorkspace<D>,
    ) {
        let n = self.n();
        let (q, dq, base_cos, base_sin) = (&q[..n], &dq[..n], &base_cos[..n], &base_sin[..n]);
        let lengths = self.lengths();
        let (cos, sin) = (&mut ws.cos.as_mut()[..n], &mut ws.sin.as_mut()[..n]);
        let origins = &mut ws.origins.as_mut()[..n];
        let (mut theta, mut delta) = (0.0, 0.0);
        let (mut x, mut y) = (0.0, 0.0);
        for a in 0..n {
            origins[a] = [x, y];
            theta += q[a];
            delta += dq[a];
            let (s, c) = if delta.abs() <= 0.01 {
                let d2 = delta * delta;
                // sin δ and cos δ − 1 to the δ⁷ and δ⁶ terms, multiplying by the reciprocals
                // (six divisions cost more than the `sin_cos` the series replaces).
                let sd =
                    delta * (1.0 - d2 * SIXTH * (1.0 - d2 * TWENTIETH * (1.0 - d2 * FORTY_SECOND)));
                let cm1 = -d2 * 0.5 * (1.0 - d2 * TWELFTH * (1.0 - d2 * THIRTIETH));
                let (s0, c0) = (base_sin[a], base_cos[a]);
                (s0 + (s0 * cm1 + c0 * sd), c0 + (c0 * cm1 - s0 * sd))
            } else {
                (theta + delta).sin_cos()
            };
            cos[a] = c;
            sin[a] = s;
            x += lengths[a] * c;
            y += lengths[a] * s;
        }
        self.store_relative_angle2(ws);
    }

    /// [`Model::mass_times`] for n ≠ 2.
    #[inline(always)]
    fn mass_times_general(&self, ws: &mut PlanarWorkspace<D>, x: &[f64], out: &mut [f64]) {
        let n = self.n();
        let (x, out) = (&x[..n], &mut out[..n]);
        let diag = self.diag();
        let Scratch {
            cos,
            sin,
            w,
            y1,
            y2,
            z1,
            z2,
        } = ws.scratch(n);
        w.copy_from_slice(x);
        prefix_sum(w);
        for a in 0..n {
            y1[a] = cos[a] * w[a];
            y2[a] = sin[a] * w[a];
        }
        d_offdiag_mul(self.lengths(), self.g_coef(), y1, z1);
        d_offdiag_mul(self.lengths(), self.g_coef(), y2, z2);
        for a in 0..n {
            out[a] = diag[a] * w[a] + cos[a] * z1[a] + sin[a] * z2[a];
        }
        if self.coupled {
            let cp = &self.coupling.as_ref()[..n];
            for a in 0..n.saturating_sub(1) {
                out[a] += cp[a] * w[a + 1];
                out[a + 1] += cp[a] * w[a];
            }
        }
        suffix_sum(out);
    }

    /// [`Model::coriolis_products`] for n ≠ 2.
    #[inline]
    fn coriolis_products_general(
        &self,
        ws: &mut PlanarWorkspace<D>,
        qd: &[f64],
        c_qd: &mut [f64],
        ct_qd: &mut [f64],
    ) {
        let n = self.n();
        let (qd, c_qd, ct_qd) = (&qd[..n], &mut c_qd[..n], &mut ct_qd[..n]);
        let (l, gc) = (self.lengths(), self.g_coef());
        let Scratch {
            cos,
            sin,
            w,
            y1,
            y2,
            z1,
            z2,
        } = ws.scratch(n);
        w.copy_from_slice(qd);
        prefix_sum(w); // absolute angular velocities θ̇
        // (C^θ θ̇)_a = Σ_b D_ab sin(θ_a − θ_b) θ̇_b² = s_a Σ D c θ̇² − c_a Σ D s θ̇².
        for a in 0..n {
            let w2 = w[a] * w[a];
            y1[a] = cos[a] * w2;
            y2[a] = sin[a] * w2;
        }
        d_offdiag_mul(l, gc, y1, z1);
        d_offdiag_mul(l, gc, y2, z2);
        for a in 0..n {
            c_qd[a] = sin[a] * z1[a] - cos[a] * z2[a];
        }
        suffix_sum(c_qd);
        // (C^θᵀ θ̇)_b = θ̇_b Σ_a D_ab sin(θ_a − θ_b) θ̇_a = θ̇_b (c_b Σ D s θ̇ − s_b Σ D c θ̇).
        for a in 0..n {
            y1[a] = sin[a] * w[a];
            y2[a] = cos[a] * w[a];
        }
        d_offdiag_mul(l, gc, y1, z1);
        d_offdiag_mul(l, gc, y2, z2);
        for b in 0..n {
            ct_qd[b] = w[b] * (cos[b] * z1[b] - sin[b] * z2[b]);
        }
        suffix_sum(ct_qd);
    }
}

impl<D: Dim> Model for PlanarModel<D> {
    type Dim = D;
    type Workspace = PlanarWorkspace<D>;

    #[inline(always)]
    fn dim(&self) -> D {
        self.dim
    }
    fn workspace(&self) -> PlanarWorkspace<D> {
        PlanarWorkspace::new(self.dim)
    }

    /// Cosines and sines of `θ_a = q_0 + … + q_a`, and the joint origins.
    #[inline]
    fn update_kinematics(&self, q: &[f64], ws: &mut PlanarWorkspace<D>) {
        let n = self.n();
        let q = &q[..n];
        let lengths = self.lengths();
        let (cos, sin) = (&mut ws.cos.as_mut()[..n], &mut ws.sin.as_mut()[..n]);
        let origins = &mut ws.origins.as_mut()[..n];
        let mut theta = 0.0;
        let (mut x, mut y) = (0.0, 0.0);
        for a in 0..n {
            origins[a] = [x, y];
            theta += q[a];
            let (s, c) = theta.sin_cos();
            cos[a] = c;
            sin[a] = s;
            x += lengths[a] * c;
            y += lengths[a] * s;
        }
        self.store_relative_angle2(ws);
    }

    #[inline]
    fn update_kinematics_near(
        &self,
        q: &[f64],
        base: &PlanarWorkspace<D>,
        dq: &[f64],
        ws: &mut PlanarWorkspace<D>,
    ) {
        self.update_kinematics_rotated(q, base.cos.as_ref(), base.sin.as_ref(), dq, ws);
    }

    #[inline(always)]
    fn joint_origin(&self, ws: &PlanarWorkspace<D>, joint: usize) -> [f64; 2] {
        ws.origins.as_ref()[joint]
    }
    #[inline(always)]
    fn link_axis(&self, ws: &PlanarWorkspace<D>, link: usize) -> [f64; 2] {
        [ws.cos.as_ref()[link], ws.sin.as_ref()[link]]
    }
    #[inline(always)]
    fn link_length(&self, link: usize) -> f64 {
        self.lengths()[link]
    }

    /// `out = M(q) x` in O(n).
    #[inline(always)]
    fn mass_times(&self, ws: &mut PlanarWorkspace<D>, x: &[f64], out: &mut [f64]) {
        let n = self.n();
        let (x, out) = (&x[..n], &mut out[..n]);
        let diag = self.diag();
        if n == 2 {
            // The same absolute-angle formulas, unrolled.
            let (cq1, _) = Self::relative_angle2(ws);
            let off = if self.coupled {
                self.d01 * cq1 + self.coupling.as_ref()[0]
            } else {
                self.d01 * cq1
            };
            let (w0, w1) = (x[0], x[0] + x[1]);
            let y1 = off * w0 + diag[1] * w1;
            let y0 = diag[0] * w0 + off * w1;
            out[0] = y0 + y1;
            out[1] = y1;
            return;
        }
        self.mass_times_general(ws, x, out);
    }

    /// `C q̇` (what computed torque cancels) and `Cᵀ q̇` (what the momentum observer
    /// integrates), both O(n).
    #[inline(always)]
    fn coriolis_products(
        &self,
        ws: &mut PlanarWorkspace<D>,
        qd: &[f64],
        c_qd: &mut [f64],
        ct_qd: &mut [f64],
    ) {
        let n = self.n();
        let (qd, c_qd, ct_qd) = (&qd[..n], &mut c_qd[..n], &mut ct_qd[..n]);
        if n == 2 {
            let (_, sq1) = Self::relative_angle2(ws);
            let (w0, w1) = (qd[0], qd[0] + qd[1]);
            let k = self.d01 * sq1;
            let v1 = k * w0 * w0;
            c_qd[0] = v1 - k * w1 * w1;
            c_qd[1] = v1;
            ct_qd[0] = 0.0;
            ct_qd[1] = -k * w0 * w1;
            return;
        }
        self.coriolis_products_general(ws, qd, c_qd, ct_qd);
    }

    /// `out = g(q)` in O(n).
    #[inline(always)]
    fn gravity(&self, ws: &PlanarWorkspace<D>, out: &mut [f64]) {
        let n = self.n();
        let (cos, gc, out) = (&ws.cos.as_ref()[..n], self.g_coef(), &mut out[..n]);
        let g0 = self.gravity;
        for a in 0..n {
            out[a] = g0 * cos[a] * gc[a];
        }
        suffix_sum(out);
    }

    /// Cholesky for n > 2 (M is SPD), the explicit inverse for n ≤ 2.
    #[inline(always)]
    fn solve_mass(&self, _q: &[f64], ws: &mut PlanarWorkspace<D>, b: &mut [f64]) -> Result<()> {
        let n = self.n();
        let diag = self.diag();
        let singular = Error::Singular {
            what: "mass_matrix",
        };
        match n {
            1 => {
                b[0] /= diag[0];
                Ok(())
            }
            2 => {
                let (cq1, _) = Self::relative_angle2(ws);
                let m11 = diag[1];
                let off = if self.coupled {
                    self.d01 * cq1 + self.coupling.as_ref()[0]
                } else {
                    self.d01 * cq1
                };
                let m01 = m11 + off;
                let m = [diag[0] + m11 + 2.0 * off, m01, m01, m11];
                let det = m[0] * m[3] - m[1] * m[2];
                if !(det > 0.0) {
                    return Err(singular);
                }
                // The reciprocal depends on the configuration only, so it is computed while
                // the right-hand side is: one multiplication, not a division, then follows it.
                let inv_det = 1.0 / det;
                let (b0, b1) = (b[0], b[1]);
                b[0] = (m[3] * b0 - m[1] * b1) * inv_det;
                b[1] = (m[0] * b1 - m[2] * b0) * inv_det;
                Ok(())
            }
            _ => {
                let PlanarWorkspace { cos, sin, mat, .. } = ws;
                let mat = mat.as_mut();
                self.mass_matrix_general_parts(cos.as_ref(), sin.as_ref(), mat);
                cholesky_solve_in_place(mat, n, b).map_err(|()| singular)
            }
        }
    }

    /// The closed-form M (from `cos q_1`) for n = 2, Cholesky otherwise.
    #[inline]
    fn solve_mass_plus_inverse(
        &self,
        q: &[f64],
        ws: &mut PlanarWorkspace<D>,
        k: &[f64],
        b: &mut [f64],
    ) -> Result<()> {
        let n = self.n();
        let singular = Error::Singular {
            what: "mass_matrix",
        };
        if n == 2 {
            let m = self.two_link().mass_matrix(q[1].cos());
            let (a, o, d) = (m[0] + 1.0 / k[0], m[1], m[3] + 1.0 / k[1]);
            let det = a * d - o * o;
            if !(det > 0.0) {
                return Err(singular);
            }
            let (r0, r1) = (b[0], b[1]);
            b[0] = (d * r0 - o * r1) / det;
            b[1] = (a * r1 - o * r0) / det;
            return Ok(());
        }
        let PlanarWorkspace { cos, sin, mat, .. } = ws;
        let mat = mat.as_mut();
        self.mass_matrix_general_parts(cos.as_ref(), sin.as_ref(), mat);
        for i in 0..n {
            mat[i * n + i] += 1.0 / k[i];
        }
        cholesky_solve_in_place(mat, n, b).map_err(|()| singular)
    }
}
