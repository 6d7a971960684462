//! Detection, isolation and the contact estimate over a whole recorded residual: the
//! controller's gate and estimate stages (`controller/cycle.rs`) run on a log, for analysing a
//! recorded run offline (`docs/detection.md`, `docs/contact-estimation.md`).

use crate::arm::PlanarArm;
use crate::contact::{ContactEstimate, ContactEstimator};
use crate::detect::CollisionDetector;
use crate::dynamics::Workspace;
use crate::error::{Error, Result, check_finite};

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
