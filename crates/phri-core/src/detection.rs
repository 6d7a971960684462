//! Collision detection and isolation (`docs/detection.md`).
//!
//! A collision starts when `|r_i| > threshold_i` for some joint (or, optionally, `‖r‖ > norm
//! threshold`). It ends when every `|r_i| < release_i` (and the norm is below its release) for
//! `release_delay` s in a row: a release below the threshold gives hysteresis in level, the
//! release time in time (both on by default: half the threshold, 50 ms).
//!
//! **Isolation by consistency.** A force on link k gives `tau_ext = J_kᵀ F`: joints beyond k
//! carry nothing, and on joints 0..k the torque lies in the range of `J_kᵀ` (for a planar chain
//! the moments of one force about k + 1 points: every torque when k ≤ 2). The colliding link is
//! therefore the highest joint whose residual is not consistent with zero at its noise level,
//! `|r_i| > max(isolation_fraction · threshold_i, release_i)` (plus the velocity scaling; the
//! calibrated threshold is a margin over the largest contact-free residual): every joint beyond
//! it is within its noise. The onset link is
//! that test at the detection tick, where the first joint to cross its threshold is usually the
//! one with the longest lever, not the link touched (a contact on link 1 near the elbow loads
//! joint 0 most). The link is then held for `confirm_delay` s (5 ms by default) and reported as
//! **confirmed**; after that it is re-evaluated every tick of the contact and kept while no
//! joint carries the contact (the error residual leaks into higher joints during the
//! closed-loop transient, it equals tau_ext only at rest, so the isolation settles as the
//! contact does). The hold is what confirms: the reaction acts from the onset on, and its own
//! torque seen through a lagging velocity estimate loads the outer joint for a few ticks.
//! Measured on a 300-run sweep, re-testing the residual 5 ms after the onset isolated 86 % of
//! the contacts, requiring a higher joint to carry the contact on every one of those ticks
//! 93 %, the onset test 99.6 % (`docs/detection.md`).
//!
//! Two options common in practice: a lower **contact level** that only flags (a light
//! touch the robot may tolerate) below the **collision** threshold that reacts; and
//! **velocity-scaled** levels, `level_i + gain_i·|qd_i|`, because model errors (friction,
//! inertia) grow with speed, so a fixed threshold is either blind at rest or noisy in motion.

use crate::defaults::{
    ISOLATION_CONFIRM_DELAY, ISOLATION_FRACTION, RELEASE_DELAY, RELEASE_FRACTION,
};
use crate::error::{
    Error, Result, check_finite_rows, check_len, check_non_negative, check_positive,
    check_positive_scalar, expand_per_joint,
};
use crate::model::dim::{Dim, Dynamic};

/// Detector settings, validated.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DetectorConfig {
    /// Per-joint thresholds (N·m), > 0.
    pub threshold: Vec<f64>,
    /// Per-joint release levels (N·m), `0 ≤ release ≤ threshold`.
    pub release: Vec<f64>,
    /// Optional threshold on ‖r‖ and its release level (N·m).
    pub norm_threshold: Option<(f64, f64)>,
    /// Optional per-joint contact level (N·m), `0 < contact ≤ threshold`: flags only.
    pub contact: Option<Vec<f64>>,
    /// Optional per-joint velocity scaling of every level (N·m·s/rad, ≥ 0).
    pub velocity_gain: Option<Vec<f64>>,
    /// How long every residual must stay below its release level for a collision to end (s,
    /// ≥ 0; 0: the first update below ends it). Default [`RELEASE_DELAY`].
    pub release_delay: f64,
    /// The noise level of each joint for the isolation, as a fraction of its (velocity-scaled)
    /// threshold, in (0, 1]: a joint above it carries the contact. Default
    /// [`ISOLATION_FRACTION`]; 1 isolates on the thresholds themselves.
    pub isolation_fraction: f64,
    /// How long after the detection (s, ≥ 0) the isolated link is confirmed. Default
    /// [`ISOLATION_CONFIRM_DELAY`].
    pub confirm_delay: f64,
}

impl DetectorConfig {
    /// `threshold`/`release`: one value or one per joint; `release = None` is
    /// [`RELEASE_FRACTION`] of the threshold. `norm = Some((threshold, release))` adds the
    /// paper's ‖r‖ test (its release likewise defaults to that fraction of its threshold).
    pub fn try_new(
        n: usize,
        threshold: &[f64],
        release: Option<&[f64]>,
        norm: Option<(f64, Option<f64>)>,
    ) -> Result<Self> {
        let threshold = expand_per_joint("threshold", threshold, n)?;
        check_positive("threshold", &threshold)?;
        let release = match release {
            Some(r) => {
                let r = expand_per_joint("release", r, n)?;
                check_non_negative("release", &r)?;
                if let Some(i) = (0..n).find(|&i| r[i] > threshold[i]) {
                    return Err(Error::Invalid {
                        arg: "release",
                        reason: format!(
                            "release[{i}] = {:?} must not exceed threshold[{i}] = {:?}",
                            r[i], threshold[i]
                        ),
                    });
                }
                r
            }
            None => threshold.iter().map(|t| RELEASE_FRACTION * t).collect(),
        };
        let norm_threshold = match norm {
            Some((t, r)) => {
                check_positive_scalar("norm_threshold", t)?;
                let r = r.unwrap_or(RELEASE_FRACTION * t);
                if !(r.is_finite() && (0.0..=t).contains(&r)) {
                    return Err(Error::OutOfRange {
                        arg: crate::error::Arg::new("norm_release"),
                        value: r,
                        min: 0.0,
                        max: t,
                    });
                }
                Some((t, r))
            }
            None => None,
        };
        Ok(Self {
            threshold,
            release,
            norm_threshold,
            contact: None,
            velocity_gain: None,
            release_delay: RELEASE_DELAY,
            isolation_fraction: ISOLATION_FRACTION,
            confirm_delay: ISOLATION_CONFIRM_DELAY,
        })
    }

    /// Sets the isolation's noise level as a fraction of the threshold, in (0, 1].
    pub fn with_isolation_fraction(mut self, fraction: f64) -> Result<Self> {
        if !(fraction.is_finite() && fraction > 0.0 && fraction <= 1.0) {
            return Err(Error::OutOfRange {
                arg: crate::error::Arg::new("isolation_fraction"),
                value: fraction,
                min: 0.0,
                max: 1.0,
            });
        }
        self.isolation_fraction = fraction;
        Ok(self)
    }

    /// Sets how long after the detection the isolated link is confirmed (s, 0 to 1).
    pub fn with_confirm_delay(mut self, seconds: f64) -> Result<Self> {
        if !(seconds.is_finite() && (0.0..=1.0).contains(&seconds)) {
            return Err(Error::OutOfRange {
                arg: crate::error::Arg::new("confirm_delay"),
                value: seconds,
                min: 0.0,
                max: 1.0,
            });
        }
        self.confirm_delay = seconds;
        Ok(self)
    }

    /// Sets how long every residual must stay below release for a collision to end (s, ≥ 0).
    pub fn with_release_delay(mut self, seconds: f64) -> Result<Self> {
        if !(seconds.is_finite() && (0.0..=60.0).contains(&seconds)) {
            return Err(Error::OutOfRange {
                arg: crate::error::Arg::new("release_delay"),
                value: seconds,
                min: 0.0,
                max: 60.0,
            });
        }
        self.release_delay = seconds;
        Ok(self)
    }

    /// Adds the contact level (one value or one per joint, `0 < contact ≤ threshold`).
    pub fn with_contact_level(mut self, contact: &[f64]) -> Result<Self> {
        let n = self.threshold.len();
        let c = expand_per_joint("contact_threshold", contact, n)?;
        check_positive("contact_threshold", &c)?;
        if let Some(i) = (0..n).find(|&i| c[i] > self.threshold[i]) {
            return Err(Error::Invalid {
                arg: "contact_threshold",
                reason: format!(
                    "contact_threshold[{i}] = {:?} must not exceed threshold[{i}] = {:?}",
                    c[i], self.threshold[i]
                ),
            });
        }
        self.contact = Some(c);
        Ok(self)
    }

    /// Adds velocity scaling: every level of joint i becomes `level_i + gain_i·|qd_i|`.
    pub fn with_velocity_gain(mut self, gain: &[f64]) -> Result<Self> {
        let g = expand_per_joint("threshold_velocity_gain", gain, self.threshold.len())?;
        check_non_negative("threshold_velocity_gain", &g)?;
        self.velocity_gain = Some(g);
        Ok(self)
    }
}

/// The detector's state machine. Allocation-free.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CollisionDetector {
    cfg: DetectorConfig,
    dt: f64,
    active: bool,
    link: Option<usize>,
    /// The link isolated at the detection tick.
    onset_link: Option<usize>,
    /// The link isolated `confirm_delay` after the detection (None before).
    confirmed_link: Option<usize>,
    /// Updates after the onset at which the link is confirmed.
    confirm_updates: u64,
    steps: u64,
    onset_step: Option<u64>,
    release_step: Option<u64>,
    detections: u64,
    contact: bool,
    /// Consecutive updates with every residual below release during a collision.
    below: u64,
    /// Updates below release that end a collision (at least 1).
    release_updates: u64,
}

impl CollisionDetector {
    /// A detector for residual vectors of `cfg.threshold.len()` joints, updated every `dt` s.
    pub fn try_new(cfg: DetectorConfig, dt: f64) -> Result<Self> {
        check_positive_scalar("dt", dt)?;
        let release_updates = Self::release_updates(&cfg, dt);
        let confirm_updates = Self::confirm_updates(&cfg, dt);
        Ok(Self {
            cfg,
            dt,
            active: false,
            link: None,
            onset_link: None,
            confirmed_link: None,
            confirm_updates,
            steps: 0,
            onset_step: None,
            release_step: None,
            detections: 0,
            contact: false,
            below: 0,
            release_updates,
        })
    }

    /// The updates below release that end a collision: `release_delay / dt`, at least 1.
    fn release_updates(cfg: &DetectorConfig, dt: f64) -> u64 {
        ((cfg.release_delay / dt).round() as u64).max(1)
    }

    /// The updates after the onset at which the link is confirmed: `confirm_delay / dt`.
    fn confirm_updates(cfg: &DetectorConfig, dt: f64) -> u64 {
        (cfg.confirm_delay / dt).round() as u64
    }

    /// The settings.
    pub fn config(&self) -> &DetectorConfig {
        &self.cfg
    }
    /// Whether a collision is in progress.
    pub fn is_active(&self) -> bool {
        self.active
    }
    /// Whether some residual is above its contact level (or a collision is in progress).
    /// Without a contact level this is `is_active`.
    pub fn is_contact(&self) -> bool {
        self.contact
    }
    /// The isolated link of the current (or last) collision.
    pub fn link(&self) -> Option<usize> {
        self.link
    }
    /// The link isolated at the detection tick of the current (or last) collision.
    pub fn onset_link(&self) -> Option<usize> {
        self.onset_link
    }
    /// The link confirmed `confirm_delay` after the detection of the current (or last)
    /// collision (the onset link, held until then); None until then (and for a collision that
    /// ended earlier).
    pub fn confirmed_link(&self) -> Option<usize> {
        self.confirmed_link
    }
    /// Index of the update (0-based since reset) at which the current/last collision was
    /// detected.
    pub fn onset_step(&self) -> Option<u64> {
        self.onset_step
    }
    /// Time of that update (s since reset; update k is at time k·dt).
    pub fn detection_time(&self) -> Option<f64> {
        self.onset_step.map(|s| s as f64 * self.dt)
    }
    /// Time of the last release (s since reset).
    pub fn release_time(&self) -> Option<f64> {
        self.release_step.map(|s| s as f64 * self.dt)
    }
    /// How many collisions have started since reset.
    pub fn detections(&self) -> u64 {
        self.detections
    }
    /// Number of updates since reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Clears the state (no collision, counters at zero).
    pub fn reset(&mut self) {
        self.active = false;
        self.link = None;
        self.onset_link = None;
        self.confirmed_link = None;
        self.steps = 0;
        self.onset_step = None;
        self.release_step = None;
        self.detections = 0;
        self.contact = false;
        self.below = 0;
    }

    /// Replaces the thresholds (e.g. after a calibration run); the state is kept.
    pub fn set_config(&mut self, cfg: DetectorConfig) -> Result<()> {
        if cfg.threshold.len() != self.cfg.threshold.len() {
            return Err(Error::Length {
                arg: "threshold",
                expected: self.cfg.threshold.len(),
                got: cfg.threshold.len(),
            });
        }
        self.release_updates = Self::release_updates(&cfg, self.dt);
        self.confirm_updates = Self::confirm_updates(&cfg, self.dt);
        self.cfg = cfg;
        Ok(())
    }

    /// A tick the detector does not see (its input was not finite): the state is kept and
    /// only the clock advances, so that update k stays at time k·dt.
    #[inline]
    pub(crate) fn skip(&mut self) {
        self.steps += 1;
    }

    /// Validated update; returns whether a collision is in progress after it.
    pub fn update(&mut self, r: &[f64]) -> Result<bool> {
        crate::error::check_vec("r", r, self.cfg.threshold.len())?;
        Ok(self.update_unchecked(r))
    }

    /// Steps [`CollisionDetector::update`] over every row of a row-major T×n residual log
    /// (`r.len()` = T·n) and writes, per row, whether a collision is in progress after it and
    /// the isolated link (−1 while none is in progress, or none is isolated). The whole log is
    /// validated before the first row: on error nothing is written and the state is unchanged.
    /// Afterwards the state is the one the row-by-row updates leave.
    pub fn run(&mut self, r: &[f64], active: &mut [bool], link: &mut [i64]) -> Result<()> {
        let n = self.cfg.threshold.len();
        let rows = active.len();
        if link.len() != rows {
            return Err(Error::Length {
                arg: "link",
                expected: rows,
                got: link.len(),
            });
        }
        check_len("r", r, rows.saturating_mul(n))?;
        check_finite_rows("r", r, n)?;
        // n ≥ 1 (a detector has a threshold per joint); `max` keeps `chunks_exact` total.
        let rows_of_r = r.chunks_exact(n.max(1));
        for ((row, a), l) in rows_of_r.zip(active.iter_mut()).zip(link.iter_mut()) {
            let on = self.update_unchecked(row);
            *a = on;
            *l = match (on, self.link) {
                (true, Some(k)) => k as i64,
                _ => -1,
            };
        }
        Ok(())
    }

    /// The hot-path update (r has the right length and is finite), fixed levels.
    #[inline]
    pub fn update_unchecked(&mut self, r: &[f64]) -> bool {
        self.update_scaled_unchecked(r, None)
    }

    /// Validated update with the joint velocities that scale the levels (rad/s).
    pub fn update_with_velocity(&mut self, r: &[f64], qd: &[f64]) -> Result<bool> {
        crate::error::check_vec("r", r, self.cfg.threshold.len())?;
        crate::error::check_vec("qd", qd, self.cfg.threshold.len())?;
        Ok(self.update_scaled_unchecked(r, Some(qd)))
    }

    /// The hot-path update; `qd` (rad/s) scales the levels when a velocity gain is set.
    #[inline]
    pub fn update_scaled_unchecked(&mut self, r: &[f64], qd: Option<&[f64]>) -> bool {
        self.update_sized(Dynamic(r.len()), r, qd)
    }

    /// [`CollisionDetector::update_scaled_unchecked`] for residuals of `dim` joints: with a
    /// fixed `dim` the loops over the joints compile to straight-line code.
    #[inline(always)]
    pub(crate) fn update_sized<D: Dim>(&mut self, dim: D, r: &[f64], qd: Option<&[f64]>) -> bool {
        let n = dim.n();
        let r = &r[..n];
        let cfg = &self.cfg;
        let (threshold, release) = (&cfg.threshold[..n], &cfg.release[..n]);
        let scaling = match (&cfg.velocity_gain, qd) {
            (Some(g), Some(v)) => Some((&g[..n], &v[..n])),
            _ => None,
        };
        let extra = |i: usize| match scaling {
            Some((g, v)) => g[i] * v[i].abs(),
            None => 0.0,
        };
        // The highest joint not consistent with zero at its noise level (module docs).
        // The level is never below the release level: a value held at the release level (the
        // gate's "collision kept") carries nothing. Formed only where it is read (an onset, a
        // confirmed collision), over every joint without an early exit: for a fixed size the
        // scan is straight-line code.
        let fraction = cfg.isolation_fraction;
        let carrying = || highest_carrying(n, r, threshold, release, fraction, &extra);
        // Evaluated only where a norm threshold is set (the square root is not free).
        let norm = || r.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !self.active {
            let any_above = (0..n).any(|i| r[i].abs() > threshold[i] + extra(i));
            let by_norm = cfg.norm_threshold.is_some_and(|(t, _)| norm() > t);
            if any_above || by_norm {
                self.active = true;
                self.below = 0;
                self.detections += 1;
                self.onset_step = Some(self.steps);
                // With only the norm over its threshold and no joint above its noise level, the
                // joint with the largest residual relative to its threshold.
                self.link = carrying().or_else(|| {
                    (0..n).max_by(|&a, &b| {
                        let ra = r[a].abs() / threshold[a];
                        let rb = r[b].abs() / threshold[b];
                        ra.total_cmp(&rb)
                    })
                });
                self.onset_link = self.link;
                self.confirmed_link = None;
                if self.confirm_updates == 0 {
                    self.confirmed_link = self.link;
                }
            }
        } else {
            let since_onset = self.steps - self.onset_step.unwrap_or(self.steps);
            if self.confirmed_link.is_none() {
                // Until the confirmation the link is the onset's (module docs).
                if since_onset >= self.confirm_updates {
                    self.confirmed_link = self.onset_link;
                }
            } else if let Some(link) = carrying() {
                // After the confirmation the link is re-evaluated every tick of the contact.
                self.link = Some(link);
            }
            let below = (0..n).all(|i| r[i].abs() < release[i] + extra(i))
                && cfg.norm_threshold.is_none_or(|(_, rel)| norm() < rel);
            self.below = if below { self.below + 1 } else { 0 };
            if self.below >= self.release_updates {
                self.active = false;
                self.below = 0;
                self.release_step = Some(self.steps);
            }
        }
        self.contact = self.active
            || cfg
                .contact
                .as_ref()
                .is_some_and(|c| (0..n).any(|i| r[i].abs() > c[i] + extra(i)));
        self.steps += 1;
        self.active
    }
}

/// The highest joint `i < n` with `|r_i| > max(fraction · threshold_i, release_i) + extra(i)`,
/// scanning every joint without an early exit (for a fixed `n`, straight-line code).
#[inline(always)]
fn highest_carrying(
    n: usize,
    r: &[f64],
    threshold: &[f64],
    release: &[f64],
    fraction: f64,
    extra: &impl Fn(usize) -> f64,
) -> Option<usize> {
    let (r, threshold, release) = (&r[..n], &threshold[..n], &release[..n]);
    let mut highest = None;
    for i in 0..n {
        // The larger of the two by a comparison: both are finite (validated), where `max`
        // would also test for NaN.
        let noise = fraction * threshold[i];
        let noise = if noise > release[i] {
            noise
        } else {
            release[i]
        };
        if r[i].abs() > noise + extra(i) {
            highest = Some(i);
        }
    }
    highest
}
