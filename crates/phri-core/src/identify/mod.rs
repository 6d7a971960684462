//! Identification of the rigid-body base parameters and the joint friction from a log of free
//! motion (no contact), by least squares on the filtered inverse dynamics.
//!
//! With the link lengths known, `tau = Y(q, qd, qdd) π`: linear in the base parameters
//! `diag_a = I_a + m_a c_a² + l_a² Σ_{k>a} m_k` (kg·m²) and `G_a = m_a c_a + l_a Σ_{k>a} m_k`
//! (kg·m), which are all the dynamics depend on (`model/arm.rs`), and in the friction coefficients of
//! [`JointFriction`] for fixed smoothing and Stribeck velocities (`model/friction.rs`). `G_0` acts only
//! through gravity: with `gravity == 0` it is not identifiable and is left out (2n − 1 base
//! parameters; 2n with gravity). See `regressor.rs` for the regressor.
//!
//! The pipeline (docs/identification.md has the reasoning and the numbers):
//! 1. an irregularly sampled log is resampled onto a uniform grid (linear interpolation; a held
//!    torque by its exact mean over each grid cell);
//! 2. q, the torque, and (with [`VelocitySource::Measured`]) the logged qd go through the same
//!    zero-phase Butterworth low-pass; qd (by default) and qdd are central differences of the
//!    filtered signals; a held torque is centred on the sample times (the mean over
//!    `[t − dt/2, t + dt/2]`), so that every signal refers to the same instant;
//! 3. the friction regressor is evaluated on the filtered velocity and filtered once more with
//!    the same low-pass (*parallel filtering*): the torque's friction part is discontinuous at
//!    every velocity reversal and is filtered once, so its regressor must be too (filtering the
//!    velocity alone biased the Coulomb levels by 10–30 %, depending on the cut-off, in tests);
//! 4. rows are taken every `1 / (2 f_c)` seconds (the filtered signals have nothing above f_c,
//!    so closer rows are correlated copies that would make the standard errors too small),
//!    skipping the filter's start-up at both ends and, per joint, the samples slower than
//!    `min_speed`, where stiction and pre-sliding make friction a state, not a function of the
//!    velocity;
//! 5. weighted least squares (each joint's rows weighted by the inverse of its residual RMS from
//!    an ordinary first pass), solved by SVD of the column-scaled regressor;
//! 6. one physical arm with the identified base parameters: the masses are not identifiable (the
//!    dynamics depend on diag and G only), so the model's masses are kept, scaled by a common
//!    factor when they admit no arm with centres of mass on the links and positive inertias.

mod excitation;
mod filter;
mod regressor;

pub use excitation::{
    DEFAULT_BASE_FREQUENCY, DEFAULT_CANDIDATES, DEFAULT_HARMONICS, FourierConfig,
    FourierTrajectory, fourier_trajectory,
};

use nalgebra::{DMatrix, DVector};

use crate::error::{Arg, Error, Result, check_finite, check_positive, expand_per_joint};
use crate::model::arm::PlanarArm;
use crate::model::friction::JointFriction;
use crate::model::signal::TorqueSignal;
use filter::{Grid, LowPass};
use regressor::Layout;

/// Default cut-off of the zero-phase low-pass (Hz): 10× the highest harmonic of the default
/// exciting trajectory (5 × 0.1 Hz ×2) and well below the 50 Hz of a typical velocity loop.
pub const DEFAULT_CUTOFF_HZ: f64 = 10.0;
/// Default order of the Butterworth low-pass (applied twice: forward and backward).
pub const DEFAULT_FILTER_ORDER: usize = 4;
/// Default speed (rad/s) below which a joint's samples are left out: under ~0.1 rad/s the
/// simulated LuGre joints stick and pre-slide, and with those samples in, the viscous estimate
/// of a slowly moving joint was off by 5–8 %.
pub const DEFAULT_MIN_SPEED: f64 = 0.1;
/// A regressor whose column-scaled condition number exceeds this is rank deficient.
const MAX_CONDITION: f64 = 1e10;

/// Where the identification takes the joint velocity from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VelocitySource {
    /// The central difference of the filtered position: no lag (the default). A velocity
    /// estimator running on the robot lags (a 50 Hz tracking loop by 2ζ/ω_n ≈ 4.5 ms), which
    /// biased the viscous estimates by 12–20 % in tests.
    Position,
    /// The logged velocity, low-passed like the other signals.
    Measured,
}

impl VelocitySource {
    /// `"position"` or `"measured"`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "position" => Ok(Self::Position),
            "measured" => Ok(Self::Measured),
            other => Err(Error::Invalid {
                arg: "velocity",
                reason: format!("expected \"position\" or \"measured\", got {other:?}"),
            }),
        }
    }
    /// The name accepted by [`VelocitySource::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Position => "position",
            Self::Measured => "measured",
        }
    }
}

/// Options of [`identify`]. `torque` has no default: it is a property of the log, and the wrong
/// choice shifts the torque by half a period.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyOptions {
    pub torque: TorqueSignal,
    pub velocity: VelocitySource,
    /// Cut-off of the zero-phase low-pass (Hz), below the Nyquist frequency of the log.
    pub cutoff_hz: f64,
    /// Order of the Butterworth low-pass: even, 2 to 8.
    pub filter_order: usize,
    /// Smoothing velocity v_s of the identified friction (rad/s): one value or one per joint.
    pub smoothing_velocity: Vec<f64>,
    /// With `Some`, the Stribeck term is identified too (its static level) at this fixed
    /// Stribeck velocity (rad/s; one value or one per joint).
    pub stribeck_velocity: Option<Vec<f64>>,
    /// Samples of a joint slower than this (rad/s) are left out of that joint's rows.
    pub min_speed: f64,
    /// Use every k-th filtered sample; `None`: the Nyquist spacing of the cut-off,
    /// `floor(rate / (2 cutoff))`.
    pub decimation: Option<usize>,
    /// The masses of the physical arm that is rebuilt (kg), exactly; `None`: those of the model
    /// arm, scaled by a common factor if they give no physical arm.
    pub masses: Option<Vec<f64>>,
    /// Each joint's torque noise σ_i (N·m; one value or one per joint): the rows of joint i are
    /// weighted by 1/σ_i. `None`: by the inverse of each joint's residual RMS in an ordinary
    /// first fit.
    pub torque_noise: Option<Vec<f64>>,
    /// Logs (0-based indices into the campaign) that are not fitted but predicted: their
    /// prediction error is `Identification::holdout_rms`.
    pub holdout: Vec<usize>,
}

impl IdentifyOptions {
    /// The defaults for a log whose torque is `torque`.
    pub fn new(torque: TorqueSignal) -> Self {
        Self {
            torque,
            velocity: VelocitySource::Position,
            cutoff_hz: DEFAULT_CUTOFF_HZ,
            filter_order: DEFAULT_FILTER_ORDER,
            smoothing_velocity: vec![crate::model::friction::DEFAULT_SMOOTHING_VELOCITY],
            stribeck_velocity: None,
            min_speed: DEFAULT_MIN_SPEED,
            decimation: None,
            masses: None,
            torque_noise: None,
            holdout: Vec::new(),
        }
    }
}

/// Named base parameters: `diag[a]` (kg·m²) for every link, `G[a]` (kg·m) for every link but
/// link 0 in a horizontal plane (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct BaseParameters {
    pub names: Vec<String>,
    pub values: Vec<f64>,
}

/// `(diag, G)` of every link of `arm`, computed from its public parameters. `diag_a` is the
/// whole constant diagonal of the mass matrix in absolute angles: with drives it includes the
/// rotors' `I_r,a N_a² + I_r,a+1 (1 − N_a+1)²` (`model/planar.rs`).
pub(crate) fn base_of(arm: &PlanarArm) -> (Vec<f64>, Vec<f64>) {
    let (l, m, c, i) = (arm.lengths(), arm.masses(), arm.com(), arm.inertias());
    let n = arm.n();
    let (mut diag, mut g) = (vec![0.0; n], vec![0.0; n]);
    let mut outboard = 0.0;
    for a in (0..n).rev() {
        g[a] = m[a] * c[a] + l[a] * outboard;
        diag[a] = i[a] + m[a] * c[a] * c[a] + l[a] * l[a] * outboard;
        outboard += m[a];
    }
    if let Some(d) = arm.drives() {
        add_rotor_diag(&d.rotor_inertia, &d.gear_ratio, &mut diag, 1.0);
    }
    (diag, g)
}

/// Adds `sign ×` the rotors' part of the diagonal in absolute angles to `diag`.
fn add_rotor_diag(rotor: &[f64], ratio: &[f64], diag: &mut [f64], sign: f64) {
    for j in 0..diag.len() {
        let (i, g) = (rotor[j], ratio[j]);
        diag[j] += sign * i * g * g;
        if j >= 1 {
            diag[j - 1] += sign * i * (1.0 - g) * (1.0 - g);
        }
    }
}

pub(crate) fn layout_of(arm: &PlanarArm, stribeck: bool) -> Layout {
    let rotor = match arm.gear_ratio() {
        Some(gr) => (1..arm.n())
            .map(|j| (j, gr[j] * (1.0 - gr[j])))
            .filter(|&(_, k)| k != 0.0)
            .collect(),
        None => Vec::new(),
    };
    Layout {
        n: arm.n(),
        first_g: if arm.gravity() != 0.0 { 0 } else { 1 },
        stribeck,
        rotor,
    }
}

/// The identifiable base parameters of `arm` (what [`identify`] estimates for it): `diag[a]`,
/// `G[a]` and, for an arm with drives, `rotor_inertia[j]` of every joint j ≥ 1 whose gear
/// ratio is not 1.
pub fn base_parameters(arm: &PlanarArm) -> BaseParameters {
    let layout = layout_of(arm, false);
    let (diag, g) = base_of(arm);
    let mut values = diag;
    values.extend_from_slice(&g[layout.first_g..]);
    if let Some(ri) = arm.rotor_inertia() {
        values.extend(layout.rotor.iter().map(|&(j, _)| ri[j]));
    }
    let mut names = layout.names();
    names.truncate(layout.rigid());
    BaseParameters { names, values }
}

/// Splits base parameters (as [`base_parameters`] orders them) into the links' own
/// `[diag, G]` (the rotors' share of diag removed) and the rotor inertias of every joint
/// (those not in the layout, such as joint 0's, kept from `arm`). `None` for the rotors
/// without drives.
fn split_base(arm: &PlanarArm, base: &[f64]) -> (Vec<f64>, Option<Vec<f64>>) {
    let layout = layout_of(arm, false);
    let mut links = base[..layout.links()].to_vec();
    let rotor = arm.drives().map(|d| {
        let mut ri = d.rotor_inertia.clone();
        for (k, &(j, _)) in layout.rotor.iter().enumerate() {
            ri[j] = base[layout.links() + k];
        }
        add_rotor_diag(&ri, &d.gear_ratio, &mut links[..arm.n()], -1.0);
        ri
    });
    (links, rotor)
}

/// One physical arm with the base parameters `base` (as [`base_parameters`] orders them) and
/// the lengths and gravity of `arm`, with exactly the masses `masses` (kg):
/// `c_a = (G_a − l_a Σ_{k>a} m_k) / m_a` and `I_a = diag_a − m_a c_a² − l_a² Σ_{k>a} m_k`. In a
/// horizontal plane `G_0` has no effect, and `c_0` is kept from `arm`. Every such arm has
/// exactly the same M, C and g: the masses only choose which one. Refused (naming the link)
/// when a centre of mass falls off its link or an inertia is not positive.
pub fn arm_from_base(arm: &PlanarArm, base: &[f64], masses: &[f64]) -> Result<PlanarArm> {
    let layout = layout_of(arm, false);
    crate::error::check_vec("base", base, layout.rigid())?;
    crate::error::check_len("masses", masses, arm.n())?;
    check_positive("masses", masses)?;
    let (links, rotor) = split_base(arm, base);
    if let Some(ri) = &rotor
        && let Some(j) = ri.iter().position(|&v| v < 0.0)
    {
        return Err(Error::Invalid {
            arg: "base",
            reason: format!("rotor_inertia[{j}] would be {:.4e} kg·m², not >= 0", ri[j]),
        });
    }
    let rigid = arm_from_link_base(arm, &links, masses)?;
    match rotor {
        Some(ri) => rigid.with_drives(Some(&ri), arm.gear_ratio()),
        None => Ok(rigid),
    }
}

/// [`arm_from_base`] from the links' own `[diag, G]` (no rotors), without drives.
fn arm_from_link_base(arm: &PlanarArm, base: &[f64], masses: &[f64]) -> Result<PlanarArm> {
    let n = arm.n();
    let layout = layout_of(arm, false);
    let l = arm.lengths();
    let (mut com, mut inertia) = (vec![0.0; n], vec![0.0; n]);
    let mut outboard = 0.0;
    for a in (0..n).rev() {
        let m = masses[a];
        let c = if a >= layout.first_g {
            (base[n + a - layout.first_g] - l[a] * outboard) / m
        } else {
            arm.com()[a]
        };
        let i = base[a] - m * c * c - l[a] * l[a] * outboard;
        let problem = if !(0.0..=l[a]).contains(&c) {
            Some(format!(
                "the centre of mass of link {a} would be at {c:.4} m, off the link [0, {}] m",
                l[a]
            ))
        } else if !(i > 0.0) {
            Some(format!(
                "the inertia of link {a} would be {i:.4e} kg·m², not > 0"
            ))
        } else {
            None
        };
        if let Some(problem) = problem {
            return Err(Error::Invalid {
                arg: "masses",
                reason: format!(
                    "no arm with masses {masses:?} kg has the base parameters {base:?}: {problem}"
                ),
            });
        }
        com[a] = c;
        inertia[a] = i;
        outboard += m;
    }
    PlanarArm::try_new(l, masses, &com, &inertia, arm.gravity())
}

/// The range `(lo, hi)` of common factors s for which the masses `s · masses` give a physical
/// arm with the base parameters `base` ([`arm_from_base`]); `lo >= hi` when there is none.
///
/// With outboard mass `s M` and own mass `s m`, link a needs `c_a ≥ 0` (`s ≤ G_a / (l_a M)`),
/// `c_a ≤ l_a` (`s ≥ G_a / (l_a (m + M))`) and `I_a > 0`, which is
/// `−l_a² M (m + M) s² + (m diag_a + 2 G_a l_a M) s − G_a² > 0`: a concave quadratic, positive
/// between its roots. Link 0 in a horizontal plane keeps `c_0`: `I_0 > 0` is
/// `s < diag_0 / (m c_0² + l_0² M)`. Every condition is an interval, so the range is one too.
fn mass_scale_range(arm: &PlanarArm, base: &[f64], masses: &[f64]) -> (f64, f64) {
    let n = arm.n();
    let layout = layout_of(arm, false);
    let l = arm.lengths();
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    let mut outboard = 0.0;
    for a in (0..n).rev() {
        let (m, big_m, diag) = (masses[a], outboard, base[a]);
        if a < layout.first_g {
            let k = m * arm.com()[a].powi(2) + l[a] * l[a] * big_m;
            if k > 0.0 {
                hi = hi.min(diag / k);
            } else if !(diag > 0.0) {
                return (1.0, 0.0);
            }
        } else {
            let g = base[n + a - layout.first_g];
            if big_m > 0.0 {
                hi = hi.min(g / (l[a] * big_m));
            } else if g < 0.0 {
                return (1.0, 0.0);
            }
            lo = lo.max(g / (l[a] * (m + big_m)));
            let qa = l[a] * l[a] * big_m * (m + big_m);
            let qb = m * diag + 2.0 * g * l[a] * big_m;
            let qc = g * g;
            if qa > 0.0 {
                let disc = qb * qb - 4.0 * qa * qc;
                if !(disc > 0.0) {
                    return (1.0, 0.0);
                }
                let root = disc.sqrt();
                lo = lo.max((qb - root) / (2.0 * qa));
                hi = hi.min((qb + root) / (2.0 * qa));
            } else if qb > 0.0 {
                lo = lo.max(qc / qb);
            } else {
                return (1.0, 0.0);
            }
        }
        outboard += m;
    }
    (lo, hi)
}

/// The physical arm [`identify`] reports: the given masses (or `arm`'s) scaled by one common
/// factor, 1 when that works (see [`mass_scale_range`] for the others), and that factor.
/// With `exact` masses (given by the caller) no scaling is tried.
fn physical_arm(
    arm: &PlanarArm,
    base: &[f64],
    masses: &[f64],
    exact: bool,
) -> Result<(PlanarArm, f64)> {
    if exact {
        return arm_from_base(arm, base, masses).map(|a| (a, 1.0));
    }
    let (lo, hi) = mass_scale_range(arm, &split_base(arm, base).0, masses);
    if !(lo < hi) {
        // No scale works: report why the unscaled masses fail.
        arm_from_base(arm, base, masses)?;
        return Err(Error::Invalid {
            arg: "masses",
            reason: format!("no physical arm has the base parameters {base:?}"),
        });
    }
    let scale = if (lo..=hi).contains(&1.0) && arm_from_base(arm, base, masses).is_ok() {
        1.0
    } else {
        // 5 % inside the feasible range, on the side nearest to 1 (an edge is a zero inertia or
        // a centre of mass at the end of its link).
        let (inner_lo, inner_hi) = (lo * 1.05, if hi.is_finite() { hi / 1.05 } else { hi });
        if inner_lo < inner_hi {
            1.0f64.clamp(inner_lo, inner_hi)
        } else {
            (lo * hi).sqrt()
        }
    };
    let scaled: Vec<f64> = masses.iter().map(|m| m * scale).collect();
    arm_from_base(arm, base, &scaled).map(|a| (a, scale))
}

/// The result of [`identify`].
#[derive(Debug, Clone)]
pub struct Identification {
    /// The identified base parameters (`diag[a]` kg·m², `G[a]` kg·m).
    pub base: BaseParameters,
    /// Their standard errors (same units).
    pub base_std: Vec<f64>,
    /// The identified friction (coefficients clamped at their physical bounds, see `warnings`).
    pub friction: JointFriction,
    /// Names of the friction parameters: `viscous[i]`, `coulomb[i]` (and `static[i]`).
    pub friction_names: Vec<String>,
    /// The least-squares friction estimates before clamping (N·m·s/rad, N·m).
    pub friction_values: Vec<f64>,
    /// Their standard errors.
    pub friction_std: Vec<f64>,
    /// One physical arm with the identified base parameters ([`arm_from_base`]): the masses of
    /// `IdentifyOptions::masses` exactly, or else the model arm's scaled by `mass_scale`.
    pub arm: PlanarArm,
    /// The common factor applied to the model arm's masses (1 when they give a physical arm).
    pub mass_scale: f64,
    /// Condition number of the weighted, column-scaled regressor that was solved.
    pub condition_number: f64,
    /// RMS of the torque residual per joint over the rows used (N·m, filtered torque).
    pub residual_rms: Vec<f64>,
    /// Number of rows used per joint.
    pub rows: Vec<usize>,
    /// The grid the log was filtered on: period (s) and number of samples.
    pub dt: f64,
    pub samples: usize,
    /// Whether the log was resampled onto a uniform grid (irregular timestamps).
    pub resampled: bool,
    /// The row spacing used (samples).
    pub decimation: usize,
    /// Things the caller should know (clamped estimates).
    pub warnings: Vec<String>,
    /// With held-out logs ([`IdentifyOptions::holdout`]): the RMS of their torque prediction
    /// error per joint (N·m, filtered torque, over their rows; NaN for a joint without rows).
    pub holdout_rms: Option<Vec<f64>>,
}

fn check_rows(arg: &'static str, v: &[f64], steps: usize, n: usize) -> Result<()> {
    if v.len() != steps * n {
        return Err(Error::Invalid {
            arg,
            reason: format!(
                "expected a T×{n} array with T = {steps} (the length of t), got {} values",
                v.len()
            ),
        });
    }
    check_finite(arg, v)
}

/// Checks the time stamps and chooses the uniform grid: `(grid, resampled)`.
fn time_grid(t: &[f64]) -> Result<(Grid, bool)> {
    check_finite("t", t)?;
    if let Some(k) = (1..t.len()).find(|&k| !(t[k] > t[k - 1])) {
        return Err(Error::Invalid {
            arg: "t",
            reason: format!(
                "must be strictly increasing: t[{k}] = {} after t[{}] = {}",
                t[k],
                k - 1,
                t[k - 1]
            ),
        });
    }
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    steps.sort_by(f64::total_cmp);
    let median = steps[steps.len() / 2];
    let largest = steps[steps.len() - 1];
    if largest > 10.0 * median {
        let k = (1..t.len())
            .find(|&k| t[k] - t[k - 1] == largest)
            .unwrap_or(1);
        return Err(Error::Invalid {
            arg: "t",
            reason: format!(
                "a gap of {largest} s at t = {} s, more than 10 median periods ({median} s): \
                 identify the parts before and after it separately",
                t[k - 1]
            ),
        });
    }
    let span = t[t.len() - 1] - t[0];
    if !(span.is_finite() && median > 0.0) {
        return Err(Error::Invalid {
            arg: "t",
            reason: format!(
                "the samples span {span:?} s with a median period of {median:?} s: not a \
                 usable time grid"
            ),
        });
    }
    let uniform_h = span / (t.len() - 1) as f64;
    let uniform = steps[0] >= uniform_h * (1.0 - 1e-6) && largest <= uniform_h * (1.0 + 1e-6);
    if uniform {
        return Ok((
            Grid {
                t0: t[0],
                h: uniform_h,
                len: t.len(),
            },
            false,
        ));
    }
    let len = (span / median * (1.0 + 1e-12)).floor() as usize + 1;
    Ok((
        Grid {
            t0: t[0],
            h: median,
            len,
        },
        true,
    ))
}

/// The joint velocity (rad/s, T×n) that [`identify`] uses by default: the central difference of
/// the zero-phase Butterworth low-pass (`cutoff_hz`, `filter_order`) of the position `q` (rad,
/// T×n, sampled at `t`, irregular sampling allowed), at the sample times `t`. Free of a velocity
/// estimator's lag, and non-causal: a step in the motion shows ~1/`cutoff_hz` s early. For
/// replaying a log offline; an online observer has only the causal estimate.
pub fn zero_phase_velocity(
    t: &[f64],
    q: &[f64],
    n: usize,
    cutoff_hz: f64,
    filter_order: usize,
) -> Result<Vec<f64>> {
    if n == 0 {
        return Err(Error::Empty { arg: "q" });
    }
    check_filter(cutoff_hz, filter_order)?;
    if t.len() < 3 {
        return Err(Error::Invalid {
            arg: "t",
            reason: format!("expected at least 3 samples, got {}", t.len()),
        });
    }
    check_rows("q", q, t.len(), n)?;
    let (grid, resampled) = time_grid(t)?;
    check_cutoff(cutoff_hz, grid)?;
    let lp = LowPass::butterworth(filter_order, cutoff_hz, 1.0 / grid.h);
    let v = if !resampled {
        filter::derivative_columns(&lp.filtfilt_columns(q, n), n, grid.h)
    } else {
        let v = filter::derivative_columns(
            &lp.filtfilt_columns(&filter::interpolate(t, q, n, grid), n),
            n,
            grid.h,
        );
        let grid_t: Vec<f64> = (0..grid.len).map(|j| grid.t0 + j as f64 * grid.h).collect();
        filter::interpolate_at(&grid_t, &v, n, t)
    };
    crate::error::check_overflow("the velocity", &v, &[("q", q)])?;
    Ok(v)
}

fn check_filter(cutoff_hz: f64, filter_order: usize) -> Result<()> {
    crate::error::check_positive_scalar("cutoff_hz", cutoff_hz)?;
    if !(2..=8).contains(&filter_order) || filter_order % 2 != 0 {
        return Err(Error::Invalid {
            arg: "filter_order",
            reason: format!("expected an even order from 2 to 8, got {filter_order}"),
        });
    }
    Ok(())
}

fn check_cutoff(cutoff_hz: f64, grid: Grid) -> Result<()> {
    let nyquist = 0.5 / grid.h;
    if cutoff_hz < nyquist {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            arg: Arg::new("cutoff_hz"),
            value: cutoff_hz,
            min: 0.0,
            max: nyquist,
        })
    }
}

/// The least-squares solution of the scaled, weighted system.
struct Solution {
    x: Vec<f64>,
    std: Vec<f64>,
    condition: f64,
}

/// Solves `a x ≈ b` by SVD of `a` with unit-norm columns; the covariance of x is
/// `σ² (aᵀa)⁻¹` with σ² the residual variance.
fn least_squares(a: &DMatrix<f64>, b: &DVector<f64>, names: &[String]) -> Result<Solution> {
    let (rows, cols) = a.shape();
    let mut scale = vec![0.0; cols];
    let mut scaled = a.clone();
    for c in 0..cols {
        let norm = a.column(c).norm();
        if !(norm > 0.0) {
            return Err(Error::Invalid {
                arg: "q",
                reason: format!(
                    "the log does not excite {}: its regressor column is zero (a joint that \
                     never moves faster than min_speed, or never accelerates)",
                    names[c]
                ),
            });
        }
        scale[c] = norm;
        scaled.column_mut(c).scale_mut(1.0 / norm);
    }
    let svd = scaled.clone().svd(true, true);
    let s = &svd.singular_values;
    let (smax, smin) = (s.max(), s.min());
    let condition = smax / smin;
    let v_t = svd.v_t.as_ref().expect("V requested");
    if !(condition < MAX_CONDITION) {
        // The right singular vector of the smallest singular value: the unexcited combination.
        let k = s.imin();
        let row = v_t.row(k);
        let worst = (0..cols)
            .max_by(|&i, &j| row[i].abs().total_cmp(&row[j].abs()))
            .unwrap_or(0);
        return Err(Error::Invalid {
            arg: "q",
            reason: format!(
                "the motion does not excite every parameter (regressor condition number \
                 {condition:.3e}); the least excited involves {}: move every joint over a \
                 range of velocities and accelerations",
                names[worst]
            ),
        });
    }
    let u = svd.u.as_ref().expect("U requested");
    let ub = u.transpose() * b;
    let mut y = DVector::zeros(cols);
    for k in 0..cols {
        y[k] = ub[k] / s[k];
    }
    let xs = v_t.transpose() * y;
    let residual = b - &scaled * &xs;
    let dof = rows.saturating_sub(cols).max(1) as f64;
    let sigma2 = residual.norm_squared() / dof;
    let mut x = vec![0.0; cols];
    let mut std = vec![0.0; cols];
    for c in 0..cols {
        x[c] = xs[c] / scale[c];
        // (VΣ⁻²Vᵀ)_cc = Σ_k V_ck² / s_k².
        let var: f64 = (0..cols).map(|k| (v_t[(k, c)] / s[k]).powi(2)).sum();
        std[c] = (sigma2 * var).sqrt() / scale[c];
    }
    Ok(Solution { x, std, condition })
}

/// One log's rows of the regression and the grid it was filtered on.
struct LogRows {
    rows: regressor::Rows,
    /// The samples the rows were taken from (before the per-joint speed rule).
    candidates: usize,
    grid: Grid,
    resampled: bool,
    decimation: usize,
}

/// The pipeline of [`identify`] for one log, up to its rows: the time grid, the filters, the
/// derivatives and the regressor rows (the options already checked).
#[allow(clippy::too_many_arguments)]
fn log_rows(
    arm: &PlanarArm,
    layout: &Layout,
    log: &LogRef<'_>,
    opts: &IdentifyOptions,
    smoothing: &[f64],
    stribeck: Option<&[f64]>,
    single: bool,
) -> Result<LogRows> {
    let n = arm.n();
    let LogRef { t, q, qd, tau } = *log;
    let steps = t.len();
    if steps < 3 {
        return Err(Error::Invalid {
            arg: "t",
            reason: format!("expected at least 3 samples, got {steps}"),
        });
    }
    check_rows("q", q, steps, n)?;
    check_rows("tau", tau, steps, n)?;
    let qd = match (qd, opts.velocity) {
        (Some(v), _) => {
            check_rows("qd", v, steps, n)?;
            Some(v)
        }
        (None, VelocitySource::Measured) => {
            return Err(Error::Invalid {
                arg: "qd",
                reason: "required with velocity = \"measured\"".into(),
            });
        }
        (None, VelocitySource::Position) => None,
    };
    let (grid, resampled) = time_grid(t)?;
    check_cutoff(opts.cutoff_hz, grid)?;
    let rate = 1.0 / grid.h;
    let p = layout.total();
    let trim = (rate / opts.cutoff_hz).ceil() as usize;
    let decimation = opts
        .decimation
        .unwrap_or_else(|| ((0.5 * rate / opts.cutoff_hz).floor() as usize).max(1));
    let usable = grid.len.saturating_sub(2 * trim);
    let samples_used = usable.div_ceil(decimation);
    // One log must carry the whole regression; a log of a campaign only has to yield rows.
    let needed = if single { 2 * p } else { 1 };
    if samples_used * n < needed {
        return Err(Error::Invalid {
            arg: "t",
            reason: format!(
                "the log is too short: {} s gives {samples_used} rows per joint after dropping \
                 {trim} samples at each end for the filter and taking every {decimation}th; \
                 {p} parameters need at least {} rows in all",
                t[steps - 1] - t[0],
                2 * p
            ),
        });
    }

    // ---- uniform grid, filtering
    let on_grid = |x: &[f64]| {
        if resampled {
            filter::interpolate(t, x, n, grid)
        } else {
            x.to_vec()
        }
    };
    let tau_u = match opts.torque {
        TorqueSignal::Held => filter::held_cell_means(t, tau, n, grid),
        TorqueSignal::Sampled => on_grid(tau),
    };
    let lp = LowPass::butterworth(opts.filter_order, opts.cutoff_hz, rate);
    let q_f = lp.filtfilt_columns(&on_grid(q), n);
    let v = match (opts.velocity, qd) {
        (VelocitySource::Measured, Some(qd)) => lp.filtfilt_columns(&on_grid(qd), n),
        _ => filter::derivative_columns(&q_f, n, grid.h),
    };
    let acc = filter::derivative_columns(&v, n, grid.h);
    let tau_f = lp.filtfilt_columns(&tau_u, n);
    let inv_s: Vec<f64> = smoothing.iter().map(|v| 1.0 / v).collect();
    let inv_st: Option<Vec<f64>> = stribeck
        .as_ref()
        .map(|v| v.iter().map(|x| 1.0 / x).collect());
    let phi = regressor::friction_basis_rows(&v, n, &inv_s, inv_st.as_deref());
    let phi_f = lp.filtfilt_columns(&phi, 3 * n);

    // ---- rows
    let rows = regressor::assemble(
        layout,
        arm.lengths(),
        arm.gravity(),
        [&q_f, &v, &acc],
        &phi_f,
        Some(&tau_f),
        (trim..grid.len - trim).step_by(decimation),
        opts.min_speed,
    );
    Ok(LogRows {
        rows,
        candidates: samples_used,
        grid,
        resampled,
        decimation,
    })
}

/// Identifies the base parameters and the friction of `arm`'s robot from a log of free motion.
///
/// `t` (s, T values, strictly increasing), `q` (rad), `qd` (rad/s; needed only with
/// [`VelocitySource::Measured`]) and `tau` (N·m, the joint torques, meaning as
/// `opts.torque` says), each T×n row-major. The lengths and gravity of `arm` are taken as
/// known; its masses are kept when the physical arm is rebuilt (see [`arm_from_base`]).
pub fn identify(
    arm: &PlanarArm,
    t: &[f64],
    q: &[f64],
    qd: Option<&[f64]>,
    tau: &[f64],
    opts: &IdentifyOptions,
) -> Result<Identification> {
    identify_logs(arm, &[LogRef { t, q, qd, tau }], opts)
}

/// One log of free motion, as [`identify`] takes it.
#[derive(Debug, Clone, Copy)]
pub struct LogRef<'a> {
    pub t: &'a [f64],
    pub q: &'a [f64],
    pub qd: Option<&'a [f64]>,
    pub tau: &'a [f64],
}

/// Says which log (0-based) an error of a campaign of several logs comes from.
fn in_log(e: Error, k: usize) -> Error {
    match e {
        Error::Invalid { arg, reason } => Error::Invalid {
            arg,
            reason: format!("log {k}: {reason}"),
        },
        other => Error::Invalid {
            arg: "logs",
            reason: format!("log {k}: {other}"),
        },
    }
}

/// [`identify`] over several logs at once: each log is resampled, filtered and differentiated
/// on its own time grid (its own period, its own filter start-up dropped at both ends), and the
/// rows of every log form one regression. The result's `dt` and `decimation` are the first
/// log's, `samples` the total over the logs, `resampled` whether any log was.
pub fn identify_logs(
    arm: &PlanarArm,
    logs: &[LogRef<'_>],
    opts: &IdentifyOptions,
) -> Result<Identification> {
    let n = arm.n();
    // ---- options
    check_filter(opts.cutoff_hz, opts.filter_order)?;
    if !(opts.min_speed.is_finite() && opts.min_speed >= 0.0) {
        return Err(Error::OutOfRange {
            arg: Arg::new("min_speed"),
            value: opts.min_speed,
            min: 0.0,
            max: f64::INFINITY,
        });
    }
    let smoothing = expand_per_joint("smoothing_velocity", &opts.smoothing_velocity, n)?;
    check_positive("smoothing_velocity", &smoothing)?;
    let stribeck = match &opts.stribeck_velocity {
        Some(v) => {
            let v = expand_per_joint("stribeck_velocity", v, n)?;
            check_positive("stribeck_velocity", &v)?;
            Some(v)
        }
        None => None,
    };
    if let Some(m) = &opts.masses {
        crate::error::check_len("masses", m, n)?;
        check_positive("masses", m)?;
    }
    let torque_noise = match &opts.torque_noise {
        Some(v) => {
            let v = expand_per_joint("torque_noise", v, n)?;
            check_positive("torque_noise", &v)?;
            Some(v)
        }
        None => None,
    };
    if opts.decimation == Some(0) {
        return Err(Error::NotPositive {
            arg: Arg::new("decimation"),
            value: 0.0,
        });
    }
    // ---- data: every log's rows, one after the other (each on its own time grid)
    let layout = layout_of(arm, stribeck.is_some());
    let names = layout.names();
    let p = layout.total();
    let rigid = layout.rigid();
    if logs.is_empty() {
        return Err(Error::Invalid {
            arg: "logs",
            reason: "expected at least one log".into(),
        });
    }
    let single = logs.len() == 1;
    if let Some(&k) = opts.holdout.iter().find(|&&k| k >= logs.len()) {
        return Err(Error::Invalid {
            arg: "holdout",
            reason: format!("log {k} does not exist: there are {} logs", logs.len()),
        });
    }
    if (0..logs.len()).all(|k| opts.holdout.contains(&k)) {
        return Err(Error::Invalid {
            arg: "holdout",
            reason: format!(
                "every one of the {} logs is held out: none is left to fit",
                logs.len()
            ),
        });
    }
    let mut per_log = Vec::with_capacity(logs.len());
    for (k, log) in logs.iter().enumerate() {
        let r = log_rows(
            arm,
            &layout,
            log,
            opts,
            &smoothing,
            stribeck.as_deref(),
            single,
        )
        .map_err(|e| if single { e } else { in_log(e, k) })?;
        per_log.push(r);
    }
    // The held-out logs are predicted, not fitted.
    let mut held_out = Vec::new();
    for (k, r) in std::mem::take(&mut per_log).into_iter().enumerate() {
        if opts.holdout.contains(&k) {
            held_out.push(r);
        } else {
            per_log.push(r);
        }
    }
    let (mut data, mut target, mut joint_of_row) = (Vec::new(), Vec::new(), Vec::new());
    for r in &per_log {
        data.extend_from_slice(&r.rows.data);
        target.extend_from_slice(&r.rows.target);
        joint_of_row.extend_from_slice(&r.rows.joint);
    }
    let first = &per_log[0];
    let (grid, decimation) = (first.grid, first.decimation);
    let resampled = per_log.iter().any(|r| r.resampled);
    let samples: usize = per_log.iter().map(|r| r.grid.len).sum();
    let m = target.len();
    let mut rows = vec![0usize; n];
    for &i in &joint_of_row {
        rows[i] += 1;
    }
    // A joint that is barely driven leaves its columns (its friction, and whatever only its
    // motion shows) to a handful of rows: refuse, naming it, rather than fit noise.
    let candidates: usize = per_log.iter().map(|r| r.candidates).sum();
    let least = (candidates / 50).max(10);
    if let Some(i) = (0..n).find(|&i| rows[i] < least) {
        return Err(Error::Invalid {
            arg: "q",
            reason: format!(
                "the log does not excite joint {i}: it moves faster than min_speed = {} rad/s \
                 in only {} of {candidates} samples (at least {least}, 2 %, needed); drive \
                 joint {i} over a range of velocities and accelerations of both signs",
                opts.min_speed, rows[i]
            ),
        });
    }
    if m < 2 * p {
        return Err(Error::Invalid {
            arg: "q",
            reason: format!(
                "only {m} rows have a joint moving faster than min_speed = {} rad/s (per joint: \
                 {rows:?}); {p} parameters need at least {}",
                opts.min_speed,
                2 * p
            ),
        });
    }
    if let Some(vst) = &stribeck {
        // The static level acts only near the Stribeck velocity: its regressor
        // exp(−(v/v_st)²) tanh(v/v_s) is ≥ 1e-3 only for |v| < ~2.6 v_st. Without rows there its
        // column is numerically non-zero but meaningless.
        let col = rigid + 2 * n;
        for i in 0..n {
            let near = joint_of_row
                .iter()
                .enumerate()
                .filter(|&(k, &j)| j == i && data[k * p + col + i].abs() >= 1e-3)
                .count();
            if near < 10 {
                return Err(Error::Invalid {
                    arg: "stribeck_velocity",
                    reason: format!(
                        "static[{i}] is not excited: only {near} rows of joint {i} have a speed \
                         between min_speed = {} and ~2.6 v_st = {:.4} rad/s, where the Stribeck \
                         term acts (at least 10 needed)",
                        opts.min_speed,
                        2.6 * vst[i]
                    ),
                });
            }
        }
    }
    let a = DMatrix::from_row_slice(m, p, &data);
    let b = DVector::from_vec(target);

    // ---- weighted least squares: the first pass sets each joint's weight.
    let first = least_squares(&a, &b, &names)?;
    let per_joint_rms = |x: &[f64]| {
        let xv = DVector::from_column_slice(x);
        let r = &b - &a * xv;
        let mut ss = vec![0.0; n];
        for (k, &i) in joint_of_row.iter().enumerate() {
            ss[i] += r[k] * r[k];
        }
        (0..n)
            .map(|i| {
                if rows[i] > 0 {
                    (ss[i] / rows[i] as f64).sqrt()
                } else {
                    0.0
                }
            })
            .collect::<Vec<f64>>()
    };
    // Each joint's weight: the inverse of its torque noise when given, else of its residual
    // RMS in the ordinary fit.
    let rms0 = match &torque_noise {
        Some(sigma) => sigma.clone(),
        None => per_joint_rms(&first.x),
    };
    let floor = rms0.iter().cloned().fold(0.0, f64::max) * 1e-6 + f64::MIN_POSITIVE;
    let mut aw = a.clone();
    let mut bw = b.clone();
    for (k, &i) in joint_of_row.iter().enumerate() {
        let w = 1.0 / rms0[i].max(floor);
        aw.row_mut(k).scale_mut(w);
        bw[k] *= w;
    }
    let sol = least_squares(&aw, &bw, &names)?;
    let residual_rms = per_joint_rms(&sol.x);
    // The prediction error on the held-out logs, with the same filtering and rows.
    let holdout_rms = (!held_out.is_empty()).then(|| {
        let (mut ss, mut count) = (vec![0.0; n], vec![0usize; n]);
        for r in &held_out {
            for (k, &i) in r.rows.joint.iter().enumerate() {
                let row = &r.rows.data[k * p..(k + 1) * p];
                let pred: f64 = row.iter().zip(&sol.x).map(|(a, b)| a * b).sum();
                let e = r.rows.target[k] - pred;
                ss[i] += e * e;
                count[i] += 1;
            }
        }
        (0..n)
            .map(|i| {
                if count[i] > 0 {
                    (ss[i] / count[i] as f64).sqrt()
                } else {
                    f64::NAN
                }
            })
            .collect::<Vec<f64>>()
    });

    // ---- results
    let base = BaseParameters {
        names: names[..rigid].to_vec(),
        values: sol.x[..rigid].to_vec(),
    };
    let friction_values = sol.x[rigid..].to_vec();
    let friction_std = sol.std[rigid..].to_vec();
    let mut warnings = Vec::new();
    let mut clamped = |k: usize, lower: f64| -> f64 {
        let v = friction_values[k];
        if v < lower {
            warnings.push(format!(
                "{} = {v:.4e} ± {:.1e} is below its bound {lower}; the friction model uses {lower}",
                names[rigid + k],
                friction_std[k]
            ));
            lower
        } else {
            v
        }
    };
    let viscous: Vec<f64> = (0..n).map(|i| clamped(i, 0.0)).collect();
    let coulomb: Vec<f64> = (0..n).map(|i| clamped(n + i, 0.0)).collect();
    let static_level: Option<Vec<f64>> = stribeck
        .as_ref()
        .map(|_| (0..n).map(|i| clamped(2 * n + i, coulomb[i])).collect());
    let mut friction = JointFriction::try_new(n, &viscous, &coulomb, &smoothing)?;
    if let (Some(fs), Some(vst)) = (&static_level, &stribeck) {
        friction = friction.with_stribeck(fs, vst)?;
    }
    for (k, name) in names.iter().enumerate() {
        if sol.std[k] > sol.x[k].abs() {
            warnings.push(format!(
                "{name} = {:.4e} ± {:.1e}: not determined by this log (its standard error \
                 exceeds its value)",
                sol.x[k], sol.std[k]
            ));
        }
    }
    // A rotor inertia below 0 (a joint whose motor is light against the noise) is built as 0.
    let mut physical_base = base.values.clone();
    for k in layout.links()..rigid {
        if physical_base[k] < 0.0 {
            warnings.push(format!(
                "{} = {:.4e} ± {:.1e} is below its bound 0; `arm` uses 0",
                names[k], sol.x[k], sol.std[k]
            ));
            physical_base[k] = 0.0;
        }
    }
    let (identified, mass_scale) = match &opts.masses {
        Some(m) => physical_arm(arm, &physical_base, m, true)?,
        None => physical_arm(arm, &physical_base, arm.masses(), false)?,
    };
    if mass_scale != 1.0 {
        warnings.push(format!(
            "the model's masses {:?} kg give no physical arm with the identified base \
             parameters; `arm` has them scaled by {mass_scale:.4} (the masses are not \
             identifiable: the dynamics depend on the base parameters only)",
            arm.masses()
        ));
    }
    Ok(Identification {
        base,
        base_std: sol.std[..rigid].to_vec(),
        friction,
        friction_names: names[rigid..].to_vec(),
        friction_values,
        friction_std,
        arm: identified,
        mass_scale,
        condition_number: sol.condition,
        residual_rms,
        rows,
        dt: grid.h,
        samples,
        resampled,
        decimation,
        warnings,
        holdout_rms,
    })
}
