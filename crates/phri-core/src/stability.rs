//! The linearised stability of the loop a reaction closes through a compliant contact
//! (`docs/reaction.md`, "Stability against a compliant contact").
//!
//! The arm rests at a pose q in contact with a spring-damper (stiffness k, damping c) acting
//! along a unit normal n at a point of one link; the controller's whole tick — the momentum
//! observer (held torque) or the error residual, the reaction filter, the reaction's law — runs
//! once per period dt on the sampled state, and its torque is held over the period (zero-order
//! hold). Linearised about that rest, one period maps the state
//!
//! ```text
//! s_k = (δq_k, δq̇_k, I_{k−1}, r_{k−1}, τ_{k−1}, δq_{k−1}, τ̄_{k−1})
//! ```
//!
//! (the plant's state at sample k; the observer's integral, residual and the torque it
//! integrates next; the previous sample for the trapezoid of its gravity term; the reaction
//! filter's estimate), with the disturbance observer (`residuals/dob.rs`, linear) the states
//! `(ξ_{k−1}, v_{k−1}, r_{k−1})` of its filter in place of the observer's, to
//! `s_{k+1} = A s_k`, with the plant's exact discretisation
//! `exp([[F, G], [0, 0]] dt)` of `M q̈ = τ − g(q) + τ_ext`, `τ_ext = −Jₙᵀ (k Jₙ δq + c Jₙ δq̇)`.
//! The loop is stable iff the spectral radius of A is below 1.
//!
//! Laws with no position feedback (the brake, an impedance of zero stiffness) keep whatever
//! position a contact leaves them in: A then has eigenvalues exactly 1 whose eigenvectors are
//! rest positions (velocity, residual and torque zero). Those *neutral* modes are new
//! equilibria, not growth, and are left out of the spectral radius (and counted).
//!
//! The super-twisting observer's correction `T₁ √|e| sgn e + ∫ T₂ sgn e` has no
//! linearisation at e = 0 (its slope is infinite there): a loop whose law reads that residual
//! (the reflex) is refused, naming `residual`, rather than given a number the linear test
//! cannot certify. Under a law that does not read the residual (none, stop, impedance,
//! brake) no residual is in the loop and the verdict holds whichever one runs beside it.
//!
//! Neglected, and why: the Coriolis terms (quadratic in q̇, zero at rest); the geometric
//! stiffness of the preload (J(q)ᵀ F₀ changing with q: F₀ / link length, small against k);
//! friction (not differentiable at rest); saturation (a linear analysis); the velocity
//! estimator of a real drive (the collision benchmark runs it).

use nalgebra::{DMatrix, DVector};

use crate::controller::{ControllerConfig, Reaction, ResidualKind};
use crate::error::{Error, Result};
use crate::model::arm::PlanarArm;

/// A contact spring-damper at a point of the arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSpring {
    /// The link touched (0-based).
    pub link: usize,
    /// Distance of the point from joint `link` along the link (m).
    pub distance: f64,
    /// Unit direction of the spring in the base frame (the force acts along it).
    pub normal: [f64; 2],
    /// Stiffness (N/m, ≥ 0).
    pub stiffness: f64,
    /// Damping (N·s/m, ≥ 0).
    pub damping: f64,
}

/// The linearised loop's verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopStability {
    /// Largest eigenvalue modulus per period, over the non-neutral modes (< 1: stable).
    pub spectral_radius: f64,
    /// The factor on the reaction's loop gain at which the loop turns unstable (> 1: stable
    /// with that margin; < 1: the largest stable factor); `f64::INFINITY` when no factor up to
    /// [`MARGIN_SEARCH_LIMIT`] destabilises it. See [`reaction_stability`] for the gain scaled.
    pub gain_margin: f64,
    /// The number of neutral modes (eigenvalue exactly 1: rest positions the law does not hold).
    pub neutral_modes: usize,
}

/// The largest gain factor [`reaction_stability`] searches (80 dB).
pub const MARGIN_SEARCH_LIMIT: f64 = 1e4;

/// An eigenvalue this close to 1 may be one of the neutral modes the static null space counts.
const NEUTRAL_TOLERANCE: f64 = 1e-6;

/// Iteration cap of the Schur decomposition (a 7n × 7n matrix converges in a few dozen).
const SCHUR_ITERATIONS: usize = 100_000;

/// Block offsets of the state (each n long).
#[derive(Clone, Copy)]
struct Blocks {
    n: usize,
}

impl Blocks {
    const Q: usize = 0;
    const V: usize = 1;
    const I: usize = 2;
    const R: usize = 3;
    const T: usize = 4;
    const P: usize = 5;
    const F: usize = 6;
    /// The disturbance observer's ξ, v and r.
    const XI: usize = 7;
    const DV: usize = 8;
    const DR: usize = 9;
    const COUNT: usize = 10;

    fn size(self) -> usize {
        Self::COUNT * self.n
    }
    /// The n × size matrix selecting block `b`.
    fn select(self, b: usize) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.n, self.size());
        for i in 0..self.n {
            m[(i, b * self.n + i)] = 1.0;
        }
        m
    }
}

/// The pieces of the loop that do not depend on the gain factor.
struct Linearised {
    b: Blocks,
    /// M(q) and ∂g/∂q at the pose.
    m: DMatrix<f64>,
    dg: DMatrix<f64>,
    /// Zero-order-hold discretisation of the plant: x' = phi x + gamma τ, x = (δq, δq̇).
    phi: DMatrix<f64>,
    gamma: DMatrix<f64>,
    /// The static stiffness of the contact, k Jₙᵀ Jₙ.
    contact_k: DMatrix<f64>,
}

fn check(arm: &PlanarArm, cfg: &ControllerConfig, q: &[f64], c: &ContactSpring) -> Result<()> {
    arm.check_state("q", q)?;
    cfg.validate(arm)?;
    arm.check_point(c.link as i64, c.distance)?;
    let [nx, ny] = c.normal;
    let norm = nx.hypot(ny);
    if !(norm.is_finite() && (norm - 1.0).abs() < 1e-9) {
        return Err(Error::Invalid {
            arg: "normal",
            reason: format!("must be a unit vector, got [{nx:?}, {ny:?}] (norm {norm:?})"),
        });
    }
    for (arg, v) in [("stiffness", c.stiffness), ("damping", c.damping)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::Invalid {
                arg,
                reason: format!("must be finite and ≥ 0, got {v:?}"),
            });
        }
    }
    Ok(())
}

fn linearise(
    arm: &PlanarArm,
    cfg: &ControllerConfig,
    q: &[f64],
    c: &ContactSpring,
) -> Result<Linearised> {
    let n = arm.n();
    let b = Blocks { n };
    let m = DMatrix::from_row_slice(n, n, &arm.mass_matrix(q)?);
    // ∂g/∂q by central differences (g is a sum of sines and cosines: h = 1e-6 rad leaves an
    // error of ~1e-12 relative).
    let mut dg = DMatrix::zeros(n, n);
    let h = 1e-6;
    let mut qp = q.to_vec();
    for j in 0..n {
        qp[j] = q[j] + h;
        let gp = arm.gravity_torque(&qp)?;
        qp[j] = q[j] - h;
        let gm = arm.gravity_torque(&qp)?;
        qp[j] = q[j];
        for i in 0..n {
            dg[(i, j)] = (gp[i] - gm[i]) / (2.0 * h);
        }
    }
    let jac = arm.point_jacobian(q, c.link as i64, c.distance)?;
    // Rows (v_x, v_y, ω): the normal row Jₙ = n_x J_x + n_y J_y.
    let jn = DVector::from_iterator(
        n,
        (0..n).map(|j| c.normal[0] * jac[j] + c.normal[1] * jac[n + j]),
    );
    let jtj = &jn * jn.transpose();
    let contact_k = &jtj * c.stiffness;
    let minv = m
        .clone()
        .cholesky()
        .ok_or(Error::Singular {
            what: "mass matrix",
        })?
        .inverse();
    // Continuous plant with the held torque as a state: d/dt (δq, δq̇, τ) = [[0, I, 0],
    // [−M⁻¹(∂g/∂q + k JₙᵀJₙ), −c M⁻¹ JₙᵀJₙ, M⁻¹], [0, 0, 0]] (…); its exponential over dt gives
    // the zero-order-hold map.
    let mut aug = DMatrix::zeros(3 * n, 3 * n);
    let stiff = -&minv * (&dg + &contact_k);
    let damp = -&minv * (&jtj * c.damping);
    for i in 0..n {
        aug[(i, n + i)] = 1.0;
        for j in 0..n {
            aug[(n + i, j)] = stiff[(i, j)];
            aug[(n + i, n + j)] = damp[(i, j)];
            aug[(n + i, 2 * n + j)] = minv[(i, j)];
        }
    }
    let e = (aug * cfg.dt).exp();
    if !e.iter().all(|v| v.is_finite()) {
        return Err(Error::Invalid {
            arg: "stiffness",
            reason: "the contact's discretised dynamics overflow".into(),
        });
    }
    let phi = e.view((0, 0), (2 * n, 2 * n)).into_owned();
    let gamma = e.view((0, 2 * n), (2 * n, n)).into_owned();
    Ok(Linearised {
        b,
        m,
        dg,
        phi,
        gamma,
        contact_k,
    })
}

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(v))
}

/// The one-period map A of the loop with the reaction's gain scaled by `scale`.
fn loop_matrix(lin: &Linearised, cfg: &ControllerConfig, scale: f64) -> DMatrix<f64> {
    let b = lin.b;
    let n = b.n;
    let dt = cfg.dt;
    let (sq, sv, si, sr, st, sp, sf) = (
        b.select(Blocks::Q),
        b.select(Blocks::V),
        b.select(Blocks::I),
        b.select(Blocks::R),
        b.select(Blocks::T),
        b.select(Blocks::P),
        b.select(Blocks::F),
    );
    let m = &lin.m;
    // The observer (held torque): I_k = I + dt (τ_{k−1} + r_{k−1}) + dt/2 (β_{k−1} + β_k),
    // β = Cᵀq̇ − g ≈ −∂g/∂q δq; r_k = K_I (M δq̇_k − I_k).
    let drive = &st - &lin.dg * (&sp + &sq) * 0.5;
    let integral = &si + (&drive + &sr) * dt;
    let r_mom = diag(&cfg.observer_gain) * (m * &sv - &integral);
    // The disturbance observer on the same drive ū = τ_{k−1} + (β_{k−1} + β_k)/2:
    // ξ_k = ξ − dt (ω² (ū + r) + 2ζω v), v_k = ξ_k + ω² M δq̇_k, r_k = r + dt v_k.
    let (sxi, sdv, sdr) = (
        b.select(Blocks::XI),
        b.select(Blocks::DV),
        b.select(Blocks::DR),
    );
    let w = diag(&cfg.dob_bandwidth);
    let w2 = &w * &w;
    let xi =
        &sxi - (&w2 * (&drive + &sdr) + &w * &sdv * (2.0 * crate::residuals::DOB_DAMPING)) * dt;
    let v_dob = &xi + &w2 * m * &sv;
    let r_dob = &sdr + &v_dob * dt;
    // The error residual M (K_P δq [+ K_D δq̇]).
    let kp = diag(&cfg.kp);
    let kd = diag(&cfg.kd);
    let mut r_err = m * &kp * &sq;
    if cfg.error_kd {
        r_err += m * &kd * &sv;
    }
    let r_use = match cfg.residual {
        ResidualKind::Momentum => r_mom.clone(),
        ResidualKind::Error => r_err.clone(),
        ResidualKind::Dob => r_dob.clone(),
        // Refused by `check_linearisable` wherever it would enter the loop; the momentum
        // residual stands in for a block the loop does not read.
        ResidualKind::SuperTwisting => r_mom.clone(),
    };
    // τ̄ is a state of the filtered momentum strategy only; elsewhere it stays zero.
    let mut filtered = DMatrix::zeros(n, b.size());
    // The controller's torque, linearised: every law includes g(q) of the measured q.
    let gravity = &lin.dg * &sq;
    let pd = |kp_s: &DMatrix<f64>, kd_s: &DMatrix<f64>| -(m * (kp_s * &sq + kd_s * &sv));
    let tau = match &cfg.reaction {
        Reaction::None | Reaction::Stop => pd(&(&kp * scale), &(&kd * scale)) + &gravity,
        Reaction::Strategy { kc } => {
            let kc = diag(kc) * scale;
            let source = match cfg.residual {
                ResidualKind::Momentum if cfg.reaction_filter > 0.0 => {
                    let a =
                        crate::control::bound::reaction_filter_coefficient(cfg.reaction_filter, dt);
                    filtered = &sf + (&r_use - &sf) * a;
                    filtered.clone()
                }
                ResidualKind::Momentum | ResidualKind::Dob | ResidualKind::SuperTwisting => {
                    r_use.clone()
                }
                // The algebraic loop solved: (I + M K_C)⁻¹ times the raw residual.
                ResidualKind::Error => {
                    let lhs = DMatrix::identity(n, n) + m * &kc;
                    let inv = lhs.try_inverse().unwrap_or_else(|| DMatrix::zeros(n, n));
                    inv * &r_err
                }
            };
            m * (kc * source) + pd(&kp, &kd) + &gravity
        }
        Reaction::Impedance { stiffness, damping } => {
            -(diag(stiffness) * &sq + diag(damping) * &sv) * scale + &gravity
        }
        Reaction::Reflex { gain, .. } => diag(gain) * &r_use * scale + &gravity,
        Reaction::Brake { rate } => -(m * &sv) * (rate * scale) + &gravity,
    };
    let plant = &lin.phi
        * (DMatrix::from_fn(2 * n, b.size(), |i, j| {
            if i < n { sq[(i, j)] } else { sv[(i - n, j)] }
        }))
        + &lin.gamma * &tau;
    let mut a = DMatrix::zeros(b.size(), b.size());
    a.view_mut((0, 0), (2 * n, b.size())).copy_from(&plant);
    a.view_mut((Blocks::I * n, 0), (n, b.size()))
        .copy_from(&integral);
    a.view_mut((Blocks::R * n, 0), (n, b.size()))
        .copy_from(&r_mom);
    a.view_mut((Blocks::T * n, 0), (n, b.size()))
        .copy_from(&tau);
    a.view_mut((Blocks::P * n, 0), (n, b.size())).copy_from(&sq);
    a.view_mut((Blocks::F * n, 0), (n, b.size()))
        .copy_from(&filtered);
    a.view_mut((Blocks::XI * n, 0), (n, b.size()))
        .copy_from(&xi);
    a.view_mut((Blocks::DV * n, 0), (n, b.size()))
        .copy_from(&v_dob);
    a.view_mut((Blocks::DR * n, 0), (n, b.size()))
        .copy_from(&r_dob);
    a
}

/// The blocks of the state the law's loop runs through: the plant's always, the observer's
/// (or the disturbance observer's) when the law acts on its residual, τ̄ when it filters it. The others (the
/// observer running beside a law that ignores it) do not feed back into the loop: their
/// eigenvalues, 0 and 1 − K_I·dt (stable by the observer's own bound), are left out.
fn loop_blocks(cfg: &ControllerConfig) -> Vec<usize> {
    let mut blocks = vec![Blocks::Q, Blocks::V];
    let momentum = cfg.residual == ResidualKind::Momentum;
    if cfg.residual == ResidualKind::Dob
        && matches!(
            cfg.reaction,
            Reaction::Strategy { .. } | Reaction::Reflex { .. }
        )
    {
        blocks.extend([Blocks::XI, Blocks::DV, Blocks::DR, Blocks::T, Blocks::P]);
        return blocks;
    }
    match &cfg.reaction {
        Reaction::Strategy { .. } if momentum => {
            blocks.extend([Blocks::I, Blocks::R, Blocks::T, Blocks::P]);
            if cfg.reaction_filter > 0.0 {
                blocks.push(Blocks::F);
            }
        }
        Reaction::Reflex { .. } if momentum => {
            blocks.extend([Blocks::I, Blocks::R, Blocks::T, Blocks::P]);
        }
        _ => {}
    }
    blocks
}

/// The rows and columns of `a` in `blocks`.
fn restrict(a: &DMatrix<f64>, n: usize, blocks: &[usize]) -> DMatrix<f64> {
    let idx: Vec<usize> = blocks.iter().flat_map(|b| (b * n)..((b + 1) * n)).collect();
    DMatrix::from_fn(idx.len(), idx.len(), |i, j| a[(idx[i], idx[j])])
}

/// The number of rest positions the law does not hold: the null space of the loop's static
/// stiffness. At rest every law compensates gravity, so that stiffness is the law's own
/// position feedback plus the contact's: none for the brake, K for the impedance, and for the
/// reflex (whose torque K_R r at rest is K_R times the contact's) a multiple of the contact's.
/// The computed-torque laws ("none", "stop", the strategy) hold every joint (M K_P > 0).
fn neutral_count(lin: &Linearised, cfg: &ControllerConfig) -> usize {
    let n = lin.b.n;
    let total = match &cfg.reaction {
        Reaction::Brake { .. } | Reaction::Reflex { .. } => lin.contact_k.clone(),
        Reaction::Impedance { stiffness, .. } => diag(stiffness) + &lin.contact_k,
        Reaction::None | Reaction::Stop | Reaction::Strategy { .. } => return 0,
    };
    let scale = total.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if scale == 0.0 {
        return n;
    }
    total
        .symmetric_eigenvalues()
        .iter()
        .filter(|v| v.abs() <= 1e-12 * scale)
        .count()
}

/// The spectral radius over all but the `neutral` eigenvalues closest to 1; NaN when the
/// Schur iteration does not converge (nalgebra's default would iterate without bound).
fn spectral_radius(a: &DMatrix<f64>, neutral: usize) -> f64 {
    let Some(schur) = nalgebra::linalg::Schur::try_new(a.clone(), f64::EPSILON, SCHUR_ITERATIONS)
    else {
        return f64::NAN;
    };
    let eig = schur.complex_eigenvalues();
    let mut mods: Vec<(f64, f64)> = eig
        .iter()
        .map(|z| (z.norm(), (z - nalgebra::Complex::new(1.0, 0.0)).norm()))
        .collect();
    // Leave out the `neutral` eigenvalues closest to 1 (when they are within tolerance).
    mods.sort_by(|x, y| x.1.total_cmp(&y.1));
    let skip = mods
        .iter()
        .take(neutral)
        .take_while(|(_, d)| *d <= NEUTRAL_TOLERANCE)
        .count();
    mods[skip..].iter().map(|(m, _)| *m).fold(0.0, f64::max)
}

/// The linearised stability of the loop `cfg` closes on `arm` at pose `q` against `contact`.
///
/// The gain the margin scales is the reaction's: K_C for the strategy, K_R for the reflex
/// (its phase of `reflex_duration`), the rate for the brake, stiffness and damping together
/// for the impedance, and K_P and K_D together for "none" and "stop" (whose loop is the
/// computed-torque law itself). The state is resting (q̇ = 0) with the reaction engaged.
pub fn reaction_stability(
    arm: &PlanarArm,
    cfg: &ControllerConfig,
    q: &[f64],
    contact: &ContactSpring,
) -> Result<LoopStability> {
    check(arm, cfg, q, contact)?;
    check_linearisable(cfg)?;
    let lin = linearise(arm, cfg, q, contact)?;
    let neutral = neutral_count(&lin, cfg);
    let blocks = loop_blocks(cfg);
    let rho = |s: f64| {
        let a = restrict(&loop_matrix(&lin, cfg, s), lin.b.n, &blocks);
        spectral_radius(&a, neutral)
    };
    let spectral = rho(1.0);
    if !spectral.is_finite() {
        return Err(Error::Invalid {
            arg: "stiffness",
            reason: "the eigenvalues of the linearised loop could not be computed".into(),
        });
    }
    let gain_margin = margin(&rho, spectral);
    Ok(LoopStability {
        spectral_radius: spectral,
        gain_margin,
        neutral_modes: neutral,
    })
}

/// Refuses a loop through the super-twisting residual (module docs): its correction has no
/// linearisation at the origin, so no spectral radius describes that loop.
fn check_linearisable(cfg: &ControllerConfig) -> Result<()> {
    let reads_residual = matches!(
        cfg.reaction,
        Reaction::Strategy { .. } | Reaction::Reflex { .. }
    );
    if cfg.residual == ResidualKind::SuperTwisting && reads_residual {
        return Err(Error::Invalid {
            arg: "residual",
            reason: "\"super_twisting\" is nonlinear at rest (√|e| sgn e has no slope at e = 0): \
                     the linearised loop does not describe a reaction that reads it, and its \
                     stability is not certified by this test"
                .into(),
        });
    }
    Ok(())
}

/// The gain factor at which ρ crosses 1: upwards from 1 when stable, downwards otherwise; a
/// geometric scan in steps of 2^(1/8) (0.75 dB), then bisection to 1e-6 relative.
fn margin(rho: &dyn Fn(f64) -> f64, at_one: f64) -> f64 {
    let step = 2f64.powf(0.125);
    // A loop whose eigenvalues cannot be computed is not called stable.
    let stable = |s: f64| rho(s) < 1.0;
    if at_one < 1.0 {
        let mut lo = 1.0;
        while lo < MARGIN_SEARCH_LIMIT {
            let hi = lo * step;
            if !stable(hi) {
                return bisect(&stable, lo, hi);
            }
            lo = hi;
        }
        f64::INFINITY
    } else {
        let mut hi = 1.0;
        while hi > 1.0 / MARGIN_SEARCH_LIMIT {
            let lo = hi / step;
            if stable(lo) {
                return bisect(&stable, lo, hi);
            }
            hi = lo;
        }
        0.0
    }
}

/// The boundary between `lo` (stable) and `hi` (unstable).
fn bisect(stable: &dyn Fn(f64) -> bool, mut lo: f64, mut hi: f64) -> f64 {
    while hi - lo > 1e-6 * lo {
        let mid = (lo * hi).sqrt();
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}
