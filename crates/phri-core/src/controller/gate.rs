//! The detection gate: the residual in use with its bias removed, the bias capture, and when
//! the detector may see it.
//!
//! Detection is held off while a bias is being captured, and after the error residual's solved
//! reaction releases until the raw residual is below release: the raw `M K_P (q − q_d)` still
//! holds the deflection the reaction itself caused, `(I + M K_C)` times its solved estimate,
//! and would re-trigger at once (measured: ~190 toggles per press). While that reaction is
//! engaged and its solved estimate has not yet risen above release, the release is tested on
//! the raw residual: at engagement the arm has not yielded yet, so the solved estimate starts
//! near `raw / (1 + M K_C)`, below release, while the raw one is above it as long as the arm is
//! pushed. `docs/detection.md` and `docs/reaction.md` give the measurements.
//!
//! While the momentum-residual strategy acts on its low-passed estimate (a reaction filter),
//! its engagement is decided on the residual low-passed at the same cut-off, r̃: the residual's
//! noise under contact (with a quantized encoder it exceeds half the threshold) and the
//! transient of the reaction's own torque through a lagging velocity estimate cross the release
//! level many times per press (measured in `phri reproduce` without the filter: 117
//! engagements in one clean press, 262 paper-like). The onset stays on the residual itself
//! (fast); once engaged, the engagement is held for three time constants of the filter (r̃ then
//! holds 95 % of a step of the residual) and then released once r̃ has stayed below half the
//! release level on every joint for as long (the yield of the reaction itself lowers the force
//! of a push that keeps pushing, and a light touch between the hand's impact and its press is
//! one contact); after a release, until r̃ is below a quarter of the release level, a new
//! collision is detected on r̃ crossing the threshold (a contact that still pushes), not on a
//! peak of the residual (hysteresis on the estimate). `docs/reaction.md` has the mechanism and
//! the numbers.

use crate::detection::CollisionDetector;
use crate::model::dim::Dim;

/// The bias of the residual in use, measured at rest over a window (s) with detection off.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "D: crate::model::Persist, D::Vector: crate::model::Persist")
)]
pub(crate) struct BiasCapture<D: Dim> {
    dim: D,
    window_steps: u64,
    /// The bias subtracted from the residual (N·m).
    pub(crate) bias: D::Vector,
    sum: D::Vector,
    count: u64,
    remaining: u64,
}

impl<D: Dim> BiasCapture<D> {
    /// A capture over `window` s at period `dt` (0: none), started.
    pub(crate) fn new(dim: D, window: f64, dt: f64) -> Self {
        let window_steps = (window / dt).round() as u64;
        Self {
            dim,
            window_steps,
            bias: dim.vector(),
            sum: dim.vector(),
            count: 0,
            remaining: window_steps,
        }
    }
    /// Starts a capture (nothing if the window is 0).
    pub(crate) fn start(&mut self) {
        self.sum.as_mut().fill(0.0);
        self.count = 0;
        self.remaining = self.window_steps;
    }
    /// Forgets the bias.
    pub(crate) fn clear(&mut self) {
        self.bias.as_mut().fill(0.0);
    }
    #[inline(always)]
    pub(crate) fn capturing(&self) -> bool {
        self.remaining > 0
    }
    /// Adds one sample; the bias is their mean once the window is full.
    #[inline]
    fn accumulate(&mut self, r: &[f64]) {
        let n = self.dim.n();
        let (r, sum) = (&r[..n], &mut self.sum.as_mut()[..n]);
        for i in 0..n {
            sum[i] += r[i];
        }
        self.count += 1;
        self.remaining -= 1;
        if self.remaining == 0 {
            let bias = &mut self.bias.as_mut()[..n];
            for i in 0..n {
                bias[i] = sum[i] / self.count as f64;
            }
        }
    }
}

/// What the gate decided this tick.
#[derive(Debug, Clone, Copy)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Gate {
    /// A collision is in progress.
    pub(crate) active: bool,
    /// It was detected at this tick.
    pub(crate) onset: bool,
}

/// The detector, the bias capture and the re-arming state.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        bound = "BiasCapture<D>: crate::model::Persist, D: crate::model::Persist, D::Vector: crate::model::Persist"
    )
)]
pub(crate) struct DetectionGate<D: Dim> {
    dim: D,
    pub(crate) detector: CollisionDetector,
    pub(crate) bias: BiasCapture<D>,
    /// The residual in use minus the bias (N·m).
    pub(crate) residual: D::Vector,
    /// Detection held off after a solved-loop release until the raw residual is below release.
    rearm_pending: bool,
    /// Whether the solved estimate has been above release since the reaction engaged.
    release_armed: bool,
    /// The filtered strategy's engagement logic: the coefficient of r̃'s low-pass and the
    /// minimum engagement (ticks); None without a filtered strategy.
    smoothing: Option<(f64, u64)>,
    /// r̃, the residual in use minus the bias, low-passed (N·m).
    pub(crate) smooth: D::Vector,
    /// After a filtered release, until r̃ is below a quarter of the release level: detection
    /// on r̃.
    smooth_rearm_pending: bool,
    /// The detector's step since which r̃ has been below half the release level (engaged).
    below_since: Option<u64>,
    v: D::Vector,
}

impl<D: Dim> DetectionGate<D> {
    /// `smoothing`: the filter coefficient and the minimum engagement (ticks) of a filtered
    /// strategy, or None.
    pub(crate) fn new(
        dim: D,
        detector: CollisionDetector,
        bias: BiasCapture<D>,
        smoothing: Option<(f64, u64)>,
    ) -> Self {
        Self {
            dim,
            detector,
            bias,
            residual: dim.vector(),
            rearm_pending: false,
            release_armed: false,
            smoothing,
            smooth: dim.vector(),
            smooth_rearm_pending: false,
            below_since: None,
            v: dim.vector(),
        }
    }

    /// Back to no collision, residual zero, a new bias capture started.
    pub(crate) fn reset(&mut self) {
        self.detector.reset();
        self.residual.as_mut().fill(0.0);
        self.smooth.as_mut().fill(0.0);
        self.smooth_rearm_pending = false;
        self.below_since = None;
        self.rearm_pending = false;
        self.release_armed = false;
        self.bias.clear();
        self.bias.start();
    }

    /// One tick: `selected` is the residual in use, `raw` the unsolved error residual (read
    /// while the solved reaction is `engaged_solved`), `qd` the joint velocities that scale the
    /// levels.
    #[inline(always)]
    pub(crate) fn update(
        &mut self,
        selected: &[f64],
        raw: &[f64],
        qd: &[f64],
        engaged_solved: bool,
    ) -> Gate {
        if self.smoothing.is_none() && !engaged_solved && !self.rearm_pending {
            return self.update_plain(selected, qd);
        }
        let n = self.dim.n();
        let was_active = self.detector.is_active();
        let selected = &selected[..n];
        let capturing = self.bias.capturing();
        if capturing {
            // The detector still counts the tick below, so its clock stays the controller's.
            self.bias.accumulate(selected);
        }
        let bias = &self.bias.bias.as_ref()[..n];
        let residual = &mut self.residual.as_mut()[..n];
        for i in 0..n {
            residual[i] = selected[i] - bias[i];
        }
        // The filtered strategy's r̃, its re-arming, and whether its minimum engagement holds.
        let mut hold = false;
        if let Some((a, min_steps)) = self.smoothing.filter(|_| !capturing) {
            let smooth = &mut self.smooth.as_mut()[..n];
            for i in 0..n {
                smooth[i] += a * (residual[i] - smooth[i]);
            }
            let release = &self.detector.config().release[..n];
            if self.smooth_rearm_pending && (0..n).all(|i| smooth[i].abs() < 0.25 * release[i]) {
                self.smooth_rearm_pending = false;
            }
            if was_active {
                let onset = self.detector.onset_step().unwrap_or(0);
                hold = self.detector.steps().saturating_sub(onset) < min_steps;
            }
        }
        if !capturing {
            let release = &self.detector.config().release[..n];
            if engaged_solved
                && !self.release_armed
                && (0..n).any(|i| residual[i].abs() >= release[i])
            {
                self.release_armed = true;
            }
            if self.rearm_pending && (0..n).all(|i| residual[i].abs() < release[i]) {
                self.rearm_pending = false;
            }
        }
        // What the detector sees: nothing while held off; with a filtered strategy r̃ or the
        // release levels (above); the raw residual until the solved estimate has risen above
        // release; else the residual in use.
        let v = &mut self.v.as_mut()[..n];
        let filtered = self.smoothing.is_some();
        let (seen, velocity): (&[f64], Option<&[f64]>) = if capturing || self.rearm_pending {
            v.fill(0.0);
            (v, None)
        } else if filtered && was_active && !hold {
            // Engaged after the minimum engagement: released once r̃ has been below half the
            // (velocity-scaled) release level on every joint for the minimum engagement, else r̃
            // with each component raised to at least the release level (kept; the link
            // isolated on r̃).
            let cfg = self.detector.config();
            let smooth = &self.smooth.as_ref()[..n];
            let level = |i: usize| {
                cfg.release[i]
                    + cfg
                        .velocity_gain
                        .as_ref()
                        .map_or(0.0, |g| g[i] * qd[i].abs())
            };
            let below = (0..n).all(|i| smooth[i].abs() < 0.5 * level(i));
            let now = self.detector.steps();
            if !below {
                self.below_since = None;
            } else if self.below_since.is_none() {
                self.below_since = Some(now);
            }
            let min_steps = self.smoothing.map_or(0, |(_, m)| m);
            if below && now - self.below_since.unwrap_or(now) >= min_steps {
                v.fill(0.0);
            } else {
                for i in 0..n {
                    v[i] = if smooth[i].abs() < level(i) {
                        level(i)
                    } else {
                        smooth[i]
                    };
                }
            }
            (v, Some(qd))
        } else if filtered && self.smooth_rearm_pending {
            // Released and not yet re-armed: detected again only if r̃ itself crosses the
            // threshold (a contact still pushing), not on a peak of the residual.
            (&self.smooth.as_ref()[..n], Some(qd))
        } else if filtered && was_active {
            // Exactly the release levels, unscaled: not below release, not above threshold,
            // so the collision and its isolated link are kept.
            v.copy_from_slice(&self.detector.config().release[..n]);
            (v, None)
        } else if engaged_solved && !self.release_armed {
            let raw = &raw[..n];
            for i in 0..n {
                v[i] = raw[i] - bias[i];
            }
            (v, Some(qd))
        } else {
            (residual, Some(qd))
        };
        let active = self.detector.update_sized(self.dim, seen, velocity);
        if engaged_solved && !active {
            // The solved error-residual reaction has just released.
            self.rearm_pending = true;
        }
        if filtered && was_active && !active {
            // The filtered strategy has just released.
            self.smooth_rearm_pending = true;
        }
        let onset = active && !was_active;
        if onset {
            self.release_armed = false;
            self.smooth_rearm_pending = false;
            self.below_since = None;
        }
        Gate { active, onset }
    }

    /// [`DetectionGate::update`] without a filtered strategy, outside the solved reaction's
    /// engagement and re-arming: the detector sees the residual in use (nothing while a bias is
    /// captured), as in the general update, without its other stages' bookkeeping.
    #[inline(always)]
    fn update_plain(&mut self, selected: &[f64], qd: &[f64]) -> Gate {
        let n = self.dim.n();
        let was_active = self.detector.is_active();
        let selected = &selected[..n];
        let capturing = self.bias.capturing();
        if capturing {
            self.bias.accumulate(selected);
        }
        let bias = &self.bias.bias.as_ref()[..n];
        let residual = &mut self.residual.as_mut()[..n];
        for i in 0..n {
            residual[i] = selected[i] - bias[i];
        }
        let (seen, velocity): (&[f64], Option<&[f64]>) = if capturing {
            let v = &mut self.v.as_mut()[..n];
            v.fill(0.0);
            (v, None)
        } else {
            (residual, Some(qd))
        };
        let active = self.detector.update_sized(self.dim, seen, velocity);
        let onset = active && !was_active;
        if onset {
            self.release_armed = false;
            self.smooth_rearm_pending = false;
            self.below_since = None;
        }
        Gate { active, onset }
    }

    /// A tick whose residuals were not finite: the detector and the bias capture do not see it
    /// (their state is kept, the detector's clock advances); the residual in use becomes
    /// `selected` minus the bias, as it is (not finite).
    #[inline]
    pub(crate) fn skip(&mut self, selected: &[f64]) {
        self.detector.skip();
        self.replace_residual(selected);
    }

    /// Replaces the residual in use by `r` minus the bias (the solved estimate at engagement).
    #[inline]
    pub(crate) fn replace_residual(&mut self, r: &[f64]) {
        let n = self.dim.n();
        let (r, bias) = (&r[..n], &self.bias.bias.as_ref()[..n]);
        let residual = &mut self.residual.as_mut()[..n];
        for i in 0..n {
            residual[i] = r[i] - bias[i];
        }
    }
}
