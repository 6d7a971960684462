//! Contact force and contact point from a residual (`docs/contact-estimation.md`, the paper's
//! Section 4).
//!
//! The contact on link k is written as a planar wrench `(Fx, Fy, mu_z)` at a point P at distance
//! `d_P` on link k; its joint torques are `tau_i = ((P − o_i) × F)_z + mu_z` for `i ≤ k`. With the
//! true point at distance d and the force not along the link, `mu_z = (d − d_P) F_y_link`, so
//! `d = d_P + mu_z / F_y_link`.
//!
//! * k ≥ 2: three unknowns from k+1 equations, least squares (`pinv(J_P[:, :k+1]ᵀ) r`), any
//!   direction. Singular when joints 0..k are collinear (the force along that line is lost).
//! * k = 1: two equations; the force is assumed normal to the link (`F = F_n y_1`) as in the
//!   paper; the 2×2 determinant is `l_0 cos q_1` (singular when the force line passes through
//!   joint 0).
//! * k = 0: one equation; only the torque is reported (flagged not valid).
//!
//! **Direct**: P at joint k (`d_P = 0`), d from the formula each step. **Adaptive** (eqs. 22–23):
//! P = the current estimate d̂, then `d̂ += dt k_a mu_z / F_y_link`, which drives the moment at the
//! estimated point to zero (`ḋ̂ = k_a (d − d̂)` for a still contact). d̂ is held while `|F| <
//! min_force` and kept on the link.
//!
//! The adaptive update has two laws ([`AdaptiveLaw`]): the paper's ratio `mu_z / F_y` (eq. 23),
//! and a normalised law `mu_z / F̄_y` that divides by a low-passed normal force. With noise on
//! `F_y` the ratio is biased (`E[1/F] ≠ 1/E[F]`); `mu_z` is linear in the residual, so the
//! normalised law's fixed point is the true point (`docs/contact-estimation.md`).

use nalgebra::Matrix3;

use crate::error::{Error, Result, check_non_negative, check_positive_scalar};
use crate::model::Model;
use crate::model::arm::PlanarArm;
use crate::model::dynamics::{Workspace, with_model};

/// `|l_0 cos q_1| / l_0` below this is singular for the k = 1 model.
const SINGULAR_COS: f64 = 1e-6;
/// Smallest/largest eigenvalue of the (length-scaled) normal matrix below this is singular (k ≥ 2).
const SINGULAR_EIG_RATIO: f64 = 1e-10;

/// Why an estimate is (not) valid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum EstimateStatus {
    /// Force and point estimated.
    Ok,
    /// Estimated, with the point clamped to the link.
    Clamped,
    /// No colliding link given.
    NoContact,
    /// Link 0: one joint torque cannot give a force and a point; only the torque is reported.
    TorqueOnly,
    /// The configuration makes the force (or its point) unobservable.
    Singular,
    /// The force along the link's normal is too small to place the point; the point is held.
    Tangential,
    /// `|F| < min_force`: the point is held.
    BelowMinForce,
    /// An intermediate of the tick was not finite (an input finite but far outside the
    /// model's range, say |qd| = 1e200): nothing is estimated, the numbers are zero.
    NonFinite,
}

impl EstimateStatus {
    /// Every status, in the order of [`EstimateStatus::code`].
    pub const ALL: [Self; 8] = [
        Self::Ok,
        Self::Clamped,
        Self::NoContact,
        Self::TorqueOnly,
        Self::Singular,
        Self::Tangential,
        Self::BelowMinForce,
        Self::NonFinite,
    ];
    /// A small stable integer for logs (the index in [`EstimateStatus::ALL`]).
    pub fn code(self) -> u8 {
        self as u8
    }
    /// Whether force and point are estimates that can be used.
    pub fn is_valid(self) -> bool {
        matches!(self, Self::Ok | Self::Clamped)
    }
    /// A short human-readable reason.
    pub fn reason(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Clamped => "ok (point clamped to the link)",
            Self::NoContact => "no contact",
            Self::TorqueOnly => "link 0: only the joint torque is observable",
            Self::Singular => "singular configuration: force or point not observable",
            Self::Tangential => "force along the link: point not observable, held",
            Self::BelowMinForce => "force below min_force: point held",
            Self::NonFinite => "non-finite intermediate (input far outside the model's range)",
        }
    }
}

/// One step's estimate. Every number is finite.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactEstimate {
    /// The link the estimate is for.
    pub link: Option<usize>,
    /// Contact force, base frame (N).
    pub force: [f64; 2],
    /// Force component along the link's normal y_k (N).
    pub normal_force: f64,
    /// Estimated contact point, distance along the link from joint k (m).
    pub distance: f64,
    /// That point in the base frame (m).
    pub point: [f64; 2],
    /// Moment of the contact wrench about the point the estimate was computed at (N·m): the
    /// estimated point (adaptive) or joint k (direct).
    pub moment: f64,
    /// Validity and reason.
    pub status: EstimateStatus,
}

impl ContactEstimate {
    /// The estimate when there is no contact.
    pub const NONE: Self = Self {
        link: None,
        force: [0.0; 2],
        normal_force: 0.0,
        distance: 0.0,
        point: [0.0; 2],
        moment: 0.0,
        status: EstimateStatus::NoContact,
    };
    /// Whether force and point are usable.
    pub fn is_valid(&self) -> bool {
        self.status.is_valid()
    }
    /// The estimate of a tick whose intermediates were not finite: zeros, not valid.
    pub const NON_FINITE: Self = Self {
        status: EstimateStatus::NonFinite,
        ..Self::NONE
    };
}

/// Direct or adaptive contact-point estimation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum EstimatorMethod {
    Direct,
    Adaptive,
}

impl EstimatorMethod {
    /// Parses "direct" or "adaptive".
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "direct" => Ok(Self::Direct),
            "adaptive" => Ok(Self::Adaptive),
            other => Err(Error::Invalid {
                arg: "method",
                reason: format!("expected \"direct\" or \"adaptive\", got {other:?}"),
            }),
        }
    }
}

/// The update law of the adaptive point (`docs/contact-estimation.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum AdaptiveLaw {
    /// The paper's eq. 23: `d̂ += dt k_a mu_z / F_y`.
    #[default]
    Ratio,
    /// `d̂ += dt k_a mu_z / F̄_y` with `F̄_y += dt k_a (F_y − F̄_y)`, the normal force low-passed
    /// at the same rate (from 0 at each new contact); the point is held while `|F̄_y| <
    /// min_force`. Unbiased under zero-mean noise on the residual.
    Normalised,
}

/// The adaptive law phri recommends for the contact point: the normalised law, unbiased under
/// residual noise (`docs/contact-estimation.md`). [`AdaptiveLaw::default`] stays the paper's
/// ratio law, which reproducing the paper needs.
pub const RECOMMENDED_ESTIMATOR_LAW: AdaptiveLaw = AdaptiveLaw::Normalised;

impl AdaptiveLaw {
    /// Parses "ratio" or "normalised".
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "ratio" => Ok(Self::Ratio),
            "normalised" => Ok(Self::Normalised),
            other => Err(Error::Invalid {
                arg: "law",
                reason: format!("expected \"ratio\" or \"normalised\", got {other:?}"),
            }),
        }
    }
    /// The law's name ("ratio" or "normalised").
    pub fn name(self) -> &'static str {
        match self {
            Self::Ratio => "ratio",
            Self::Normalised => "normalised",
        }
    }
}

/// Estimator settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EstimatorConfig {
    pub method: EstimatorMethod,
    /// The adaptive point's update law (the paper's ratio by default).
    pub law: AdaptiveLaw,
    /// Adaptation gain k_a (1/s), > 0.
    pub gain: f64,
    /// Period (s), > 0.
    pub dt: f64,
    /// Below this |F| (N) the point is held, ≥ 0.
    pub min_force: f64,
    /// Starting guess of the adaptive point (m along the link, clamped to it); `None` = mid-link.
    pub initial_distance: Option<f64>,
}

impl EstimatorConfig {
    /// Validated settings.
    pub fn try_new(
        method: EstimatorMethod,
        gain: f64,
        dt: f64,
        min_force: f64,
        initial_distance: Option<f64>,
    ) -> Result<Self> {
        check_positive_scalar("gain", gain)?;
        check_positive_scalar("dt", dt)?;
        check_non_negative("min_force", &[min_force])?;
        if let Some(d) = initial_distance {
            check_non_negative("initial_distance", &[d])?;
        }
        if method == EstimatorMethod::Adaptive && gain * dt >= 2.0 {
            return Err(Error::Invalid {
                arg: "gain",
                reason: format!(
                    "gain·dt = {:?} must be < 2 for the adaptive update to be stable",
                    gain * dt
                ),
            });
        }
        Ok(Self {
            method,
            law: AdaptiveLaw::Ratio,
            gain,
            dt,
            min_force,
            initial_distance,
        })
    }

    /// The same settings with the adaptive update law `law`. Both laws share the stability
    /// condition `gain·dt < 2` checked by [`EstimatorConfig::try_new`]: for a still contact
    /// the ratio law's error obeys `e_k = (1 − gain·dt) e_{k−1}`; the normalised law's
    /// `e_k = (1 − gain·dt F_y/F̄_y) e_{k−1}` with the filter `F̄_y` itself converging iff
    /// `gain·dt < 2`, so that `F_y/F̄_y → 1` (`docs/contact-estimation.md` has the noisy case).
    pub fn with_law(mut self, law: AdaptiveLaw) -> Self {
        self.law = law;
        self
    }
}

/// The estimator's state (the adaptive point; nothing per joint) and its arithmetic over any
/// [`Model`]. Allocation-free.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct ContactState {
    cfg: EstimatorConfig,
    d_hat: f64,
    /// The low-passed normal force of the normalised law (N).
    f_bar: f64,
    last_link: Option<usize>,
    estimate: ContactEstimate,
}

/// The wrench at a point, or why it cannot be had.
struct Wrench {
    force: [f64; 2],
    moment: f64,
}

impl ContactState {
    /// Validates `cfg` (its fields are public) and starts with no contact.
    pub(crate) fn try_new(cfg: EstimatorConfig) -> Result<Self> {
        let cfg = EstimatorConfig::try_new(
            cfg.method,
            cfg.gain,
            cfg.dt,
            cfg.min_force,
            cfg.initial_distance,
        )?
        .with_law(cfg.law);
        Ok(Self {
            cfg,
            d_hat: 0.0,
            f_bar: 0.0,
            last_link: None,
            estimate: ContactEstimate::NONE,
        })
    }

    /// Forgets the contact: the next update starts the adaptive point afresh.
    #[inline]
    pub(crate) fn reset(&mut self) {
        self.last_link = None;
        self.estimate = ContactEstimate::NONE;
    }

    /// A tick whose inputs were not finite: the contact is forgotten and the estimate is
    /// [`ContactEstimate::NON_FINITE`].
    #[inline]
    pub(crate) fn fault(&mut self) -> ContactEstimate {
        self.last_link = None;
        self.estimate = ContactEstimate::NON_FINITE;
        self.estimate
    }

    fn initial_distance<M: Model>(&self, model: &M, k: usize) -> f64 {
        let l = model.link_length(k);
        self.cfg
            .initial_distance
            .map_or(0.5 * l, |d| d.clamp(0.0, l))
    }

    /// The last estimate.
    #[inline(always)]
    pub(crate) fn estimate(&self) -> &ContactEstimate {
        &self.estimate
    }

    /// The update with the kinematics of q in `ws` (r finite, link < n).
    #[inline]
    pub(crate) fn update<M: Model>(
        &mut self,
        model: &M,
        ws: &M::Workspace,
        r: &[f64],
        link: Option<usize>,
    ) -> ContactEstimate {
        let Some(k) = link else {
            self.reset();
            return self.estimate;
        };
        if self.last_link != Some(k) {
            self.d_hat = self.initial_distance(model, k);
            self.f_bar = 0.0;
            self.last_link = Some(k);
        }
        let l = model.link_length(k);
        let [c, s] = model.link_axis(ws, k);
        let d_p = match self.cfg.method {
            EstimatorMethod::Adaptive => self.d_hat,
            EstimatorMethod::Direct => 0.0,
        };
        // The point is filled in below, once the distance is known.
        let mut est = ContactEstimate {
            link: Some(k),
            force: [0.0; 2],
            normal_force: 0.0,
            distance: self.d_hat,
            point: [0.0; 2],
            moment: 0.0,
            status: EstimateStatus::Ok,
        };
        let wrench = match k {
            0 => {
                est.moment = r[0];
                est.status = EstimateStatus::TorqueOnly;
                None
            }
            1 => Self::wrench_normal_model(model, ws, d_p, r),
            _ => Self::wrench_least_squares(model, ws, k, d_p, r),
        };
        let Some(w) = wrench else {
            if est.status == EstimateStatus::Ok {
                est.status = EstimateStatus::Singular;
            }
            est.point = model.point_on_link(ws, k, self.d_hat);
            if !crate::error::all_finite(&[est.moment, est.point[0], est.point[1]]) {
                return self.fault();
            }
            self.estimate = est;
            return est;
        };
        // A residual far outside the model's range can overflow the solve: nothing is
        // committed from it (the adaptive point keeps its value).
        if !crate::error::all_finite(&[w.force[0], w.force[1], w.moment]) {
            return self.fault();
        }
        est.force = w.force;
        est.moment = w.moment;
        est.normal_force = -w.force[0] * s + w.force[1] * c;
        // A plain square root, several times cheaper than hypot: a |F| that overflows (a
        // residual far outside the model's range) reads as tangential, never as valid.
        let f_abs = (w.force[0] * w.force[0] + w.force[1] * w.force[1]).sqrt();
        let rate = self.cfg.dt * self.cfg.gain;
        let normalised =
            self.cfg.method == EstimatorMethod::Adaptive && self.cfg.law == AdaptiveLaw::Normalised;
        if normalised {
            self.f_bar += rate * (est.normal_force - self.f_bar);
        }
        // The force that scales the update: the normal force, or its low-passed value.
        let divisor = if normalised {
            self.f_bar
        } else {
            est.normal_force
        };
        if f_abs < self.cfg.min_force
            || f_abs == 0.0
            || (normalised && divisor.abs() < self.cfg.min_force)
        {
            est.status = EstimateStatus::BelowMinForce;
        } else if est.normal_force.abs() <= 1e-9 * f_abs {
            est.status = EstimateStatus::Tangential;
        } else {
            let target = match self.cfg.method {
                EstimatorMethod::Adaptive => self.d_hat + rate * w.moment / divisor,
                EstimatorMethod::Direct => d_p + w.moment / est.normal_force,
            };
            if !target.is_finite() {
                return self.fault();
            }
            // `max`/`min` rather than `clamp`, which checks its bounds (a branch to a panic).
            let clamped = target.max(0.0).min(l);
            if clamped != target {
                est.status = EstimateStatus::Clamped;
            }
            self.d_hat = clamped;
        }
        est.distance = self.d_hat;
        est.point = model.point_on_link(ws, k, self.d_hat);
        if !crate::error::all_finite(&[est.normal_force, est.point[0], est.point[1]]) {
            return self.fault();
        }
        self.estimate = est;
        est
    }

    /// k = 1 with `F = F_n y_1`: `r_0 = a_0 F_n + mu`, `r_1 = a_1 F_n + mu`, `a_i = (P − o_i)·x_1`.
    #[inline]
    fn wrench_normal_model<M: Model>(
        model: &M,
        ws: &M::Workspace,
        d_p: f64,
        r: &[f64],
    ) -> Option<Wrench> {
        let [c, s] = model.link_axis(ws, 1);
        let o1 = model.joint_origin(ws, 1);
        // (o_1 − o_0)·x_1 = l_0 cos q_1.
        let det = o1[0] * c + o1[1] * s;
        if det.abs() < SINGULAR_COS * model.link_length(0) {
            return None;
        }
        // The reciprocal of the configuration's term is ready before the residual is.
        let f_n = (r[0] - r[1]) * (1.0 / det);
        let moment = r[1] - d_p * f_n;
        Some(Wrench {
            force: [-f_n * s, f_n * c],
            moment,
        })
    }

    /// k ≥ 2: least squares over joints 0..=k for `(Fx, Fy, mu/L)` with L the chain length up to
    /// k (so the three columns share a unit and the conditioning test is scale-free). Out of
    /// line, so that the k = 1 path of the update stays compact (measured: inlined, it slows the
    /// 2-link estimator update by ~40 %).
    #[inline(never)]
    fn wrench_least_squares<M: Model>(
        model: &M,
        ws: &M::Workspace,
        k: usize,
        d_p: f64,
        r: &[f64],
    ) -> Option<Wrench> {
        let p = model.point_on_link(ws, k, d_p);
        let scale: f64 = (0..=k).map(|i| model.link_length(i)).sum();
        // The normal matrix Σ rowᵀ row (symmetric: its lower triangle) and Σ rowᵀ r_i.
        let (mut n00, mut n10, mut n11, mut n20, mut n21, mut n22) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut rhs = [0.0; 3];
        for i in 0..=k {
            let o = model.joint_origin(ws, i);
            let row = [-(p[1] - o[1]), p[0] - o[0], scale];
            n00 += row[0] * row[0];
            n10 += row[1] * row[0];
            n11 += row[1] * row[1];
            n20 += row[2] * row[0];
            n21 += row[2] * row[1];
            n22 += row[2] * row[2];
            for (s, x) in rhs.iter_mut().zip(row) {
                *s += x * r[i];
            }
        }
        let normal = Matrix3::new(n00, n10, n20, n10, n11, n21, n20, n21, n22);
        if !well_conditioned(&normal) {
            return None;
        }
        let gamma = cholesky3_solve(&normal, rhs)?;
        Some(Wrench {
            force: [gamma[0], gamma[1]],
            moment: gamma[2] * scale,
        })
    }
}

/// Whether the symmetric positive semi-definite `a` has `λ_min > SINGULAR_EIG_RATIO · λ_max`.
/// The eigenvalues cost an `acos` and two `cos`, so a sufficient condition decides first:
/// `λ_max ≤ tr a` and `λ_mid λ_max ≤ (tr a / 2)²`, so `λ_min ≥ 4 det a / (tr a)²`, and
/// `4 det a > 2 SINGULAR_EIG_RATIO (tr a)³` implies the test with a factor 2 to spare for
/// rounding. Only configurations near the singular ones take the closed-form eigenvalues, which
/// decide exactly as before.
#[inline]
fn well_conditioned(a: &Matrix3<f64>) -> bool {
    let tr = a[(0, 0)] + a[(1, 1)] + a[(2, 2)];
    let det = a[(0, 0)] * (a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)])
        - a[(0, 1)] * (a[(1, 0)] * a[(2, 2)] - a[(1, 2)] * a[(2, 0)])
        + a[(0, 2)] * (a[(1, 0)] * a[(2, 1)] - a[(1, 1)] * a[(2, 0)]);
    if tr > 0.0 && 4.0 * det > 2.0 * SINGULAR_EIG_RATIO * tr * tr * tr {
        return true;
    }
    let (lmin, lmax) = sym3_eig_min_max(a);
    lmax > 0.0 && lmin > SINGULAR_EIG_RATIO * lmax
}

/// Solves `a x = b` for a symmetric positive definite 3×3 `a` (its lower triangle is read) by
/// Cholesky, `None` if `a` is not positive definite: nalgebra's `Cholesky::new` and `solve`
/// (column-wise factorisation, forward then transposed substitution) written out, because the
/// generic version costs more than the rest of the estimate, with each pivot's reciprocal taken
/// once: the six divisions by the pivots, each waiting for the one before, become three
/// divisions and multiplications (the same to rounding; ~6 ns of a 7-link tick).
#[inline]
fn cholesky3_solve(a: &Matrix3<f64>, b: [f64; 3]) -> Option<[f64; 3]> {
    let pivot = |d: f64| (d > 0.0).then(|| 1.0 / d.sqrt());
    let i00 = pivot(a[(0, 0)])?;
    let (l10, l20) = (a[(1, 0)] * i00, a[(2, 0)] * i00);
    let i11 = pivot(a[(1, 1)] - l10 * l10)?;
    let l21 = (a[(2, 1)] - l10 * l20) * i11;
    let i22 = pivot(a[(2, 2)] - l20 * l20 - l21 * l21)?;
    // L y = b
    let y0 = b[0] * i00;
    let (b1, b2) = (b[1] - y0 * l10, b[2] - y0 * l20);
    let y1 = b1 * i11;
    let y2 = (b2 - y1 * l21) * i22;
    // Lᵀ x = y
    let x2 = y2 * i22;
    let x1 = (y1 - l21 * x2) * i11;
    let x0 = (y0 - (l10 * x1 + l20 * x2)) * i00;
    Some([x0, x1, x2])
}

/// Contact force and point from a residual, with its own model (a stand-alone estimator; the
/// controller runs the same code on the kinematics of its tick). Allocation-free.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactEstimator {
    arm: PlanarArm,
    ws: Workspace,
    state: ContactState,
}

impl ContactEstimator {
    /// The arm model this estimator was built for.
    pub fn arm(&self) -> &PlanarArm {
        &self.arm
    }
    pub fn try_new(arm: &PlanarArm, cfg: EstimatorConfig) -> Result<Self> {
        Ok(Self {
            arm: arm.clone(),
            ws: Workspace::new(arm),
            state: ContactState::try_new(cfg)?,
        })
    }

    /// The settings.
    pub fn config(&self) -> &EstimatorConfig {
        &self.state.cfg
    }
    /// The last estimate.
    pub fn estimate(&self) -> &ContactEstimate {
        &self.state.estimate
    }
    /// Forgets the contact: the next update starts the adaptive point afresh.
    pub fn reset(&mut self) {
        self.state.reset();
    }

    /// Validated update from the state q, a residual r (N·m) and the colliding link (None: no
    /// contact).
    pub fn update(&mut self, q: &[f64], r: &[f64], link: Option<i64>) -> Result<ContactEstimate> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("r", r)?;
        let link = match link {
            Some(l) => Some(crate::error::check_link("link", l, self.arm.n())?),
            None => None,
        };
        let state = &mut self.state;
        Ok(with_model!(self.arm, &mut self.ws.inner, (m, w) => {
            m.update_kinematics(q, w);
            state.update(m, w, r, link)
        }))
    }

    /// The hot-path update with the kinematics of q in `ws` (r finite, link < n).
    pub fn update_with_kinematics(
        &mut self,
        ws: &Workspace,
        r: &[f64],
        link: Option<usize>,
    ) -> ContactEstimate {
        let state = &mut self.state;
        with_model!(self.arm, &ws.inner, (m, w) => state.update(m, w, r, link))
    }
}

/// Smallest and largest eigenvalue of a symmetric 3×3 matrix in closed form (the trigonometric
/// solution of the characteristic cubic, Smith 1961): a few flops, a square root, an `acos` and
/// two `cos`, instead of an iterative `SymmetricEigen` (~10× the cost of the whole 2-link cycle).
/// Absolute error ~1e-16 of the largest eigenvalue, far below the `SINGULAR_EIG_RATIO` test.
fn sym3_eig_min_max(a: &Matrix3<f64>) -> (f64, f64) {
    let (a01, a02, a12) = (a[(0, 1)], a[(0, 2)], a[(1, 2)]);
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let q = (a[(0, 0)] + a[(1, 1)] + a[(2, 2)]) / 3.0;
    let (d0, d1, d2) = (a[(0, 0)] - q, a[(1, 1)] - q, a[(2, 2)] - q);
    let p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1;
    if !(p2 > 0.0) {
        return (q, q); // a multiple of the identity (or NaN, which the caller rejects)
    }
    let p = (p2 / 6.0).sqrt();
    let (b00, b11, b22, b01, b02, b12) = (d0 / p, d1 / p, d2 / p, a01 / p, a02 / p, a12 / p);
    let det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02)
        + b02 * (b01 * b12 - b11 * b02);
    let phi = (0.5 * det).clamp(-1.0, 1.0).acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    (smallest, largest)
}

#[cfg(test)]
mod eig_tests {
    use super::*;
    use nalgebra::{SymmetricEigen, Vector3};

    #[test]
    fn closed_form_eigenvalues_match_nalgebra() {
        let mut seed = 0x1234_5678_9abc_def0u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for case in 0..2000 {
            let m = Matrix3::from_fn(|_, _| next());
            let mut a = m * m.transpose();
            if case % 3 == 0 {
                // rank-deficient: the singular configurations the estimator must flag
                let v = Vector3::new(next(), next(), next());
                a = v * v.transpose() + m.column(0) * m.column(0).transpose();
            }
            let eig = SymmetricEigen::new(a).eigenvalues;
            let (lo, hi) = sym3_eig_min_max(&a);
            let scale = eig.max().abs().max(1e-300);
            assert!(
                (lo - eig.min()).abs() <= 1e-12 * scale,
                "{case}: {lo} vs {}",
                eig.min()
            );
            assert!(
                (hi - eig.max()).abs() <= 1e-12 * scale,
                "{case}: {hi} vs {}",
                eig.max()
            );
        }
        assert_eq!(sym3_eig_min_max(&(2.0 * Matrix3::identity())), (2.0, 2.0));
    }

    /// The written-out Cholesky solve agrees with nalgebra's to the rounding a backward-stable
    /// solve allows (16 ε times the condition number; 1.25 ε at worst here) on every matrix the
    /// estimator solves with; the conditioning pre-test never accepts a matrix the eigenvalue
    /// test rejects.
    #[test]
    fn cholesky3_and_conditioning_match_nalgebra() {
        let mut seed = 0x0bad_cafe_1234_5678u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut near_singular = 0;
        for case in 0..20000 {
            let m = Matrix3::from_fn(|_, _| next());
            let mut a = m * m.transpose();
            if case % 2 == 0 {
                let v = Vector3::new(next(), next(), next());
                let eps = 10f64.powi(-(case % 28));
                a = v * v.transpose() + m.column(0) * m.column(0).transpose() + eps * a;
            }
            let b = [next(), next(), next()];
            let (lo, hi) = sym3_eig_min_max(&a);
            let exact = hi > 0.0 && lo > SINGULAR_EIG_RATIO * hi;
            if exact {
                // The estimator solves only with well-conditioned matrices (checked first).
                let x = cholesky3_solve(&a, b).unwrap_or_else(|| panic!("case {case}: refused"));
                let y = a.cholesky().unwrap().solve(&Vector3::from(b));
                let err = (Vector3::from(x) - y).norm();
                let bound = 16.0 * f64::EPSILON * (hi / lo) * y.norm();
                assert!(err <= bound, "case {case}: {err:e} > {bound:e}");
            }
            assert_eq!(well_conditioned(&a), exact, "case {case}: {lo} {hi}");
            near_singular += usize::from(!exact);
        }
        assert!(
            near_singular > 100,
            "the singular side is exercised ({near_singular})"
        );
    }
}
