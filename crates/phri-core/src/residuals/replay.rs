//! Residuals and what follows them over a whole recorded log, for analysing a recorded run
//! offline: the momentum observer ([`replay_observer`], [`replay_observer_with`]), and the
//! controller's gate and estimate stages (`controller/cycle.rs`) over a recorded residual
//! ([`replay_contact`]; `docs/detection.md`, `docs/contact-estimation.md`).

use super::dob::Dob;
use super::drive::{Drive, Generator};
use super::momentum::{Momentum, ObserverOptions, check_observer_gain};
use super::observer::ObserverCore;
use super::super_twisting::{SuperTwisting, SuperTwistingGains};
use crate::detection::CollisionDetector;
use crate::error::{Error, Result, all_finite, check_finite, check_positive, expand_per_joint};
use crate::estimation::{ContactEstimate, ContactEstimator};
use crate::model::Model;
use crate::model::arm::{PlanarArm, SizedModel};
use crate::model::dim::Dim;
use crate::model::dynamics::Workspace;
use crate::model::signal::TorqueSignal;
use crate::model::specialise::each_size;

/// The sample times of a log: a fixed period or one time stamp per sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampling<'a> {
    /// Every sample `dt` s after the previous one (> 0).
    Period(f64),
    /// The time of every sample (s): T values, finite, strictly increasing.
    Times(&'a [f64]),
}

/// Runs the observer over a whole log: `q`, `qd`, `tau` are T×n row-major, `tau[k]` the torque
/// applied from sample k to k+1. Returns r (T×n), `r[0] = 0` (the observer starts at sample 0).
pub fn replay_observer(
    arm: &PlanarArm,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    gain: &[f64],
    dt: f64,
) -> Result<Vec<f64>> {
    replay_observer_with(
        arm,
        q,
        qd,
        tau,
        gain,
        Sampling::Period(dt),
        &ObserverOptions::default(),
    )
}

/// Runs the observer over a whole log (`q`, `qd`, `tau` T×n row-major) sampled as `sampling`
/// says, with the torque convention and friction of `options`: with a held torque `tau[k]` is
/// applied from sample k to k+1, with a sampled one it is the torque at sample k. Returns r
/// (T×n), `r[0] = 0` (the observer starts at sample 0).
pub fn replay_observer_with(
    arm: &PlanarArm,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    gain: &[f64],
    sampling: Sampling<'_>,
    options: &ObserverOptions,
) -> Result<Vec<f64>> {
    let n = arm.n();
    // Validates the gains and the period first (the order of the checks is part of the API).
    match sampling {
        Sampling::Period(dt) => {
            ObserverCore::try_new(arm, gain, dt)?;
        }
        // An irregular log is not refused for a long gap (K_I·dt ≥ 2 over one step): a
        // residual that diverges is refused below.
        Sampling::Times(_) => {
            check_positive("gain", &expand_per_joint("gain", gain, n)?)?;
        }
    }
    options.check(n)?;
    check_log_rows(n, q, qd, tau)?;
    if let Sampling::Times(t) = sampling {
        check_times(t, q.len() / n)?;
    }
    check_finite("q", q)?;
    check_finite("qd", qd)?;
    check_finite("tau", tau)?;
    let mut out = crate::error::try_buffer("q", "the residual log", q.len())?;
    each_size!(&arm.model, SizedModel, m => {
        replay(m, q, qd, tau, gain, sampling, options, &mut out)
    })?;
    if let Sampling::Times(t) = sampling
        && !all_finite(&out)
    {
        // A residual that diverged over irregular samples: blame the gain when a step was too
        // long for it (the bound a fixed period checks at construction).
        let longest = t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        check_observer_gain("gain", &expand_per_joint("gain", gain, n)?, longest)?;
    }
    crate::error::check_overflow_of_state(
        "the momentum residual",
        &out,
        &[("q", q)],
        &[("qd", qd), ("tau", tau)],
    )?;
    Ok(out)
}

/// `time`: `steps` values, finite, strictly increasing.
fn check_times(t: &[f64], steps: usize) -> Result<()> {
    if t.len() != steps {
        return Err(Error::Length {
            arg: "time",
            expected: steps,
            got: t.len(),
        });
    }
    check_finite("time", t)?;
    if let Some(k) = (1..t.len()).find(|&k| !(t[k] > t[k - 1])) {
        return Err(Error::Invalid {
            arg: "time",
            reason: format!(
                "must be strictly increasing: time[{k}] = {} after time[{}] = {}",
                t[k],
                k - 1,
                t[k - 1]
            ),
        });
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn replay<M: Model>(
    model: &M,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    gain: &[f64],
    sampling: Sampling<'_>,
    options: &ObserverOptions,
    out: &mut [f64],
) -> Result<()> {
    let n = model.dim().n();
    let period = match sampling {
        Sampling::Period(dt) => dt,
        Sampling::Times(_) => 1.0,
    };
    let mut obs = Momentum::try_with(model.dim(), gain, period, options.clone())?;
    let mut ws = model.workspace();
    let sampled = options.torque == TorqueSignal::Sampled;
    model.update_kinematics(&q[..n], &mut ws);
    obs.reset(model, &mut ws, &qd[..n], Some(&tau[..n]));
    for k in 1..q.len() / n {
        let row = k * n..(k + 1) * n;
        let dt = match sampling {
            Sampling::Period(dt) => dt,
            Sampling::Times(t) => t[k] - t[k - 1],
        };
        // Held: the torque of the period that ended at sample k; sampled: the sample at k.
        let tau_k = if sampled {
            &tau[row.clone()]
        } else {
            &tau[(k - 1) * n..k * n]
        };
        model.update_kinematics(&q[row.clone()], &mut ws);
        obs.update(model, &mut ws, &qd[row.clone()], tau_k, dt);
        out[row].copy_from_slice(obs.residual());
    }
    Ok(())
}

/// Every tick of a replayed detection and estimate (T values per signal; 2-vectors T×2
/// row-major).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactReplay {
    pub steps: usize,
    /// A collision in progress.
    pub active: Vec<bool>,
    /// Some residual above its contact level (or a collision in progress).
    pub contact: Vec<bool>,
    /// The isolated link (−1: none).
    pub link: Vec<i64>,
    /// The link isolated at the detection tick and the confirmed link of the collision in
    /// progress (−1: none, or not yet confirmed; `docs/detection.md`).
    pub onset_link: Vec<i64>,
    pub confirmed_link: Vec<i64>,
    /// The estimate (zeros while no collision is in progress): force (N, base frame), normal
    /// force (N), distance along the link (m), point (m, base frame), moment (N·m).
    pub force: Vec<f64>,
    pub normal_force: Vec<f64>,
    pub distance: Vec<f64>,
    pub point: Vec<f64>,
    pub moment: Vec<f64>,
    /// Whether force and point are usable, and why not (`EstimateStatus::code`).
    pub valid: Vec<bool>,
    pub status: Vec<u8>,
}

impl ContactReplay {
    fn with_capacity(steps: usize) -> Self {
        Self {
            steps,
            active: Vec::with_capacity(steps),
            contact: Vec::with_capacity(steps),
            link: Vec::with_capacity(steps),
            onset_link: Vec::with_capacity(steps),
            confirmed_link: Vec::with_capacity(steps),
            force: Vec::with_capacity(2 * steps),
            normal_force: Vec::with_capacity(steps),
            distance: Vec::with_capacity(steps),
            point: Vec::with_capacity(2 * steps),
            moment: Vec::with_capacity(steps),
            valid: Vec::with_capacity(steps),
            status: Vec::with_capacity(steps),
        }
    }

    fn push(&mut self, detector: &CollisionDetector, e: &ContactEstimate) {
        self.active.push(detector.is_active());
        self.contact.push(detector.is_contact());
        let link = if detector.is_active() {
            detector.link()
        } else {
            None
        };
        self.link.push(link.map_or(-1, |l| l as i64));
        let (onset, confirmed) = if detector.is_active() {
            (detector.onset_link(), detector.confirmed_link())
        } else {
            (None, None)
        };
        self.onset_link.push(onset.map_or(-1, |l| l as i64));
        self.confirmed_link.push(confirmed.map_or(-1, |l| l as i64));
        self.force.extend_from_slice(&e.force);
        self.normal_force.push(e.normal_force);
        self.distance.push(e.distance);
        self.point.extend_from_slice(&e.point);
        self.moment.push(e.moment);
        self.valid.push(e.is_valid());
        self.status.push(e.status.code());
    }
}

/// Runs `detector` and `estimator` (from their current state; both are left in their final
/// one) over a log: `q` (rad) and `r` (N·m, the residual in use, bias already removed) T×n
/// row-major, and `qd` (rad/s, T×n) for a detector with velocity-scaled levels. Per tick, as
/// the controller does: the detector sees r; while a collision is in progress the estimator
/// updates on the isolated link, otherwise it is reset.
pub fn replay_contact(
    arm: &PlanarArm,
    detector: &mut CollisionDetector,
    estimator: &mut ContactEstimator,
    q: &[f64],
    r: &[f64],
    qd: Option<&[f64]>,
) -> Result<ContactReplay> {
    let n = arm.n();
    if detector.config().threshold.len() != n {
        return Err(Error::Length {
            arg: "detector",
            expected: n,
            got: detector.config().threshold.len(),
        });
    }
    if estimator.arm().n() != n {
        return Err(Error::Invalid {
            arg: "estimator",
            reason: format!(
                "is for an arm of {} links, the log has {n} joints",
                estimator.arm().n()
            ),
        });
    }
    if q.len() % n != 0 || q.is_empty() {
        return Err(Error::Invalid {
            arg: "q",
            reason: format!("expected a T×{n} array with T ≥ 1, got {} values", q.len()),
        });
    }
    let needs_velocity = detector.config().velocity_gain.is_some();
    let mut rows: Vec<(&'static str, &[f64])> = vec![("q", q), ("r", r)];
    match (qd, needs_velocity) {
        (Some(v), _) => rows.push(("qd", v)),
        (None, true) => {
            return Err(Error::Invalid {
                arg: "qd",
                reason: "required: the detector scales its levels with the joint velocity".into(),
            });
        }
        (None, false) => {}
    }
    for &(name, v) in &rows[1..] {
        if v.len() != q.len() {
            return Err(Error::Length {
                arg: name,
                expected: q.len(),
                got: v.len(),
            });
        }
    }
    for &(name, v) in &rows {
        check_finite(name, v)?;
    }
    let steps = q.len() / n;
    let mut out = ContactReplay::with_capacity(steps);
    let mut ws = Workspace::new(arm);
    for k in 0..steps {
        let row = k * n..(k + 1) * n;
        let rk = &r[row.clone()];
        let active = detector
            .update_scaled_unchecked(rk, qd.filter(|_| needs_velocity).map(|v| &v[row.clone()]));
        let e = if active {
            arm.update_kinematics(&q[row], &mut ws);
            estimator.update_with_kinematics(&ws, rk, detector.link())
        } else {
            estimator.reset();
            *estimator.estimate()
        };
        out.push(detector, &e);
    }
    Ok(out)
}

/// The contact estimate of every tick of a log, from [`replay_estimate`]: force and point T×2
/// row-major, the rest one value per tick.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimateReplay {
    /// Number of ticks T.
    pub steps: usize,
    /// Force (N, base frame); zero on ticks without a link.
    pub force: Vec<f64>,
    /// Force along the link normal (N); zero on ticks without a link.
    pub normal_force: Vec<f64>,
    /// Contact point distance along the link (m); NaN on ticks without a link.
    pub distance: Vec<f64>,
    /// The contact point in the base frame (m); NaN on ticks without a link.
    pub point: Vec<f64>,
    /// Moment about the point the estimate is computed at (N·m); zero on ticks without a link.
    pub moment: Vec<f64>,
    /// Whether force and point are usable; false on ticks without a link.
    pub valid: Vec<bool>,
}

/// Runs `estimator` (from its current state, left in its final one) over a log: `q` (rad) and
/// `r` (N·m) T×n row-major and the colliding `link` of every tick (−1: none). Each tick is one
/// [`ContactEstimator::update`] with that link (`None` for −1, which forgets the contact so the
/// adaptive point restarts at the next one). On ticks without a link the outputs hold force,
/// normal force and moment 0, distance and point NaN, valid false. Every input is checked
/// before the first update, so an error leaves the estimator as it was.
pub fn replay_estimate(
    estimator: &mut ContactEstimator,
    q: &[f64],
    r: &[f64],
    link: &[i64],
) -> Result<EstimateReplay> {
    let n = estimator.arm().n();
    if q.len() % n != 0 {
        return Err(Error::Invalid {
            arg: "q",
            reason: format!("expected a T×{n} array, got {} values", q.len()),
        });
    }
    let steps = q.len() / n;
    if r.len() != q.len() {
        return Err(Error::Length {
            arg: "r",
            expected: q.len(),
            got: r.len(),
        });
    }
    if link.len() != steps {
        return Err(Error::Length {
            arg: "link",
            expected: steps,
            got: link.len(),
        });
    }
    crate::error::check_finite_rows("q", q, n)?;
    crate::error::check_finite_rows("r", r, n)?;
    if let Some(k) = link.iter().position(|&l| l < -1 || l >= n as i64) {
        return Err(Error::Row {
            arg: "link",
            row: k,
            reason: format!(
                "expected -1 (no contact) or a link in 0..={}, got {}",
                n - 1,
                link[k]
            ),
        });
    }
    let mut out = EstimateReplay {
        steps,
        force: vec![0.0; 2 * steps],
        normal_force: vec![0.0; steps],
        distance: vec![f64::NAN; steps],
        point: vec![f64::NAN; 2 * steps],
        moment: vec![0.0; steps],
        valid: vec![false; steps],
    };
    for (k, &l) in link.iter().enumerate() {
        let row = k * n..(k + 1) * n;
        let e = estimator.update(&q[row.clone()], &r[row], (l >= 0).then_some(l))?;
        if l < 0 {
            continue;
        }
        out.force[2 * k..2 * k + 2].copy_from_slice(&e.force);
        out.normal_force[k] = e.normal_force;
        out.distance[k] = e.distance;
        out.point[2 * k..2 * k + 2].copy_from_slice(&e.point);
        out.moment[k] = e.moment;
        out.valid[k] = e.is_valid();
    }
    Ok(out)
}

/// A residual generator other than the momentum observer, for [`replay_generator`].
#[derive(Debug, Clone, PartialEq)]
pub enum GeneratorSpec {
    /// The disturbance observer on the filtered momentum dynamics (`dob.rs`): ω (rad/s) per
    /// joint.
    Dob { bandwidth: Vec<f64> },
    /// The super-twisting momentum observer (`super_twisting.rs`).
    SuperTwisting(SuperTwistingGains),
}

/// Runs `generator` over a whole log (`q`, `qd`, `tau` T×n row-major, samples `dt` s apart),
/// with the torque convention and friction of `options` (as [`replay_observer_with`]).
/// Returns r (T×n), `r[0] = 0`.
#[allow(clippy::too_many_arguments)]
pub fn replay_generator(
    arm: &PlanarArm,
    generator: &GeneratorSpec,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    dt: f64,
    options: &ObserverOptions,
) -> Result<Vec<f64>> {
    let n = arm.n();
    crate::error::check_positive_scalar("dt", dt)?;
    options.check(n)?;
    check_log_rows(n, q, qd, tau)?;
    check_finite("q", q)?;
    check_finite("qd", qd)?;
    check_finite("tau", tau)?;
    let mut out = crate::error::try_buffer("q", "the residual log", q.len())?;
    each_size!(&arm.model, SizedModel, m => {
        match generator {
            GeneratorSpec::Dob { bandwidth } => {
                let g = Dob::try_new(m.dim(), bandwidth, dt)?;
                replay_with(m, g, q, qd, tau, dt, options, &mut out)
            }
            GeneratorSpec::SuperTwisting(gains) => {
                let g = SuperTwistingGains::try_new(
                    n, &gains.k1, &gains.k2, &gains.t1, &gains.t2, dt,
                )?;
                replay_with(m, SuperTwisting::new(m.dim(), &g), q, qd, tau, dt, options, &mut out)
            }
        }
    });
    crate::error::check_overflow_of_state(
        "the residual",
        &out,
        &[("q", q)],
        &[("qd", qd), ("tau", tau)],
    )?;
    Ok(out)
}

/// `p = M qd` and `β = Cᵀ qd − g − tau_f(qd)` at a sample whose kinematics are in `ws`.
#[allow(clippy::too_many_arguments)]
fn momentum_terms<M: Model>(
    model: &M,
    ws: &mut M::Workspace,
    friction: Option<&crate::model::friction::JointFriction>,
    qd: &[f64],
    p: &mut [f64],
    beta: &mut [f64],
    c_qd: &mut [f64],
    g: &mut [f64],
) {
    model.mass_times(ws, qd, p);
    model.coriolis_products(ws, qd, c_qd, beta);
    model.gravity(ws, g);
    for (b, g) in beta.iter_mut().zip(g.iter()) {
        *b -= g;
    }
    if let Some(fr) = friction {
        fr.torque_into(qd, g);
        for (b, f) in beta.iter_mut().zip(g.iter()) {
            *b -= f;
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn replay_with<M: Model, G: Generator>(
    model: &M,
    mut generator: G,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    dt: f64,
    options: &ObserverOptions,
    out: &mut [f64],
) {
    let dim = model.dim();
    let n = dim.n();
    let (mut p, mut beta, mut c_qd, mut g) =
        (dim.vector(), dim.vector(), dim.vector(), dim.vector());
    let mut drive = Drive::new(dim, options.torque);
    let friction = options.friction.as_ref();
    let sampled = options.torque == TorqueSignal::Sampled;
    let mut ws = model.workspace();
    model.update_kinematics(&q[..n], &mut ws);
    momentum_terms(
        model,
        &mut ws,
        friction,
        &qd[..n],
        p.as_mut(),
        beta.as_mut(),
        c_qd.as_mut(),
        g.as_mut(),
    );
    drive.start(beta.as_ref(), Some(&tau[..n]));
    generator.start(p.as_ref());
    for k in 1..q.len() / n {
        let row = k * n..(k + 1) * n;
        let tau_k = if sampled {
            &tau[row.clone()]
        } else {
            &tau[(k - 1) * n..k * n]
        };
        model.update_kinematics(&q[row.clone()], &mut ws);
        momentum_terms(
            model,
            &mut ws,
            friction,
            &qd[row.clone()],
            p.as_mut(),
            beta.as_mut(),
            c_qd.as_mut(),
            g.as_mut(),
        );
        drive.advance(beta.as_ref(), tau_k);
        generator.advance(p.as_ref(), drive.u.as_ref(), dt);
        out[row].copy_from_slice(&generator.residual()[..n]);
    }
}

/// A log of T rows of `n` joints: `q` T×n with T ≥ 1, `qd` and `tau` as long.
fn check_log_rows(n: usize, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<()> {
    if q.len() % n != 0 || q.is_empty() {
        return Err(Error::Invalid {
            arg: "q",
            reason: format!("expected a T×{n} array with T ≥ 1, got {} values", q.len()),
        });
    }
    for (name, v) in [("qd", qd), ("tau", tau)] {
        if v.len() != q.len() {
            return Err(Error::Length {
                arg: name,
                expected: q.len(),
                got: v.len(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::{EstimatorConfig, EstimatorMethod};

    fn estimator(arm: &PlanarArm) -> ContactEstimator {
        let cfg = EstimatorConfig::try_new(EstimatorMethod::Adaptive, 10.0, 1e-3, 0.5, None);
        ContactEstimator::try_new(arm, cfg.unwrap()).unwrap()
    }

    /// A 2-link log whose residual is a contact torque on varying links, with gaps.
    fn log(steps: usize) -> (Vec<f64>, Vec<f64>, Vec<i64>) {
        let mut q = Vec::new();
        let mut r = Vec::new();
        let mut link = Vec::new();
        for k in 0..steps {
            let s = k as f64 * 1e-2;
            q.extend_from_slice(&[0.3 + s, -0.5 + 0.5 * s]);
            r.extend_from_slice(&[2.0 + s.sin(), 1.0 + 0.3 * s.cos()]);
            link.push(match (k / 7) % 4 {
                0 | 2 => -1,
                1 => 1,
                _ => (k % 2) as i64,
            });
        }
        (q, r, link)
    }

    #[test]
    fn replay_estimate_equals_one_update_per_tick() {
        let arm = PlanarArm::default_robot();
        let (q, r, link) = log(60);
        let mut batch = estimator(&arm);
        let out = replay_estimate(&mut batch, &q, &r, &link).unwrap();
        let mut single = estimator(&arm);
        for (k, &l) in link.iter().enumerate() {
            let e = single
                .update(
                    &q[2 * k..2 * k + 2],
                    &r[2 * k..2 * k + 2],
                    (l >= 0).then_some(l),
                )
                .unwrap();
            if l < 0 {
                assert_eq!(out.force[2 * k..2 * k + 2], [0.0, 0.0]);
                assert!(out.distance[k].is_nan() && out.point[2 * k].is_nan());
                assert!(!out.valid[k] && out.moment[k] == 0.0 && out.normal_force[k] == 0.0);
            } else {
                assert_eq!(out.force[2 * k..2 * k + 2], e.force);
                assert_eq!(out.point[2 * k..2 * k + 2], e.point);
                assert_eq!(out.distance[k].to_bits(), e.distance.to_bits());
                assert_eq!(out.moment[k].to_bits(), e.moment.to_bits());
                assert_eq!(out.valid[k], e.is_valid());
            }
        }
        assert_eq!(batch.estimate(), single.estimate());
        assert!(out.valid.iter().any(|&v| v));
    }

    #[test]
    fn replay_estimate_refuses_bad_links_and_lengths_before_updating() {
        let arm = PlanarArm::default_robot();
        let (q, r, mut link) = log(10);
        let mut est = estimator(&arm);
        let before = *est.estimate();
        for bad in [2, -2, i64::MAX, i64::MIN] {
            link[4] = bad;
            let e = replay_estimate(&mut est, &q, &r, &link).unwrap_err();
            assert_eq!(e.arg(), Some("link"), "{bad}");
        }
        assert_eq!(
            replay_estimate(&mut est, &q, &r, &link[..9])
                .unwrap_err()
                .arg(),
            Some("link")
        );
        assert_eq!(
            replay_estimate(&mut est, &q, &r[..18], &link)
                .unwrap_err()
                .arg(),
            Some("r")
        );
        assert_eq!(
            replay_estimate(&mut est, &q[..19], &r, &link)
                .unwrap_err()
                .arg(),
            Some("q")
        );
        let mut nan = r.clone();
        nan[7] = f64::NAN;
        link[4] = 0;
        assert_eq!(
            replay_estimate(&mut est, &q, &nan, &link)
                .unwrap_err()
                .arg(),
            Some("r")
        );
        assert_eq!(*est.estimate(), before);
    }
}
