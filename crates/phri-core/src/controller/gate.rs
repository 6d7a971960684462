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

use crate::detect::CollisionDetector;
use crate::dim::Dim;

/// The bias of the residual in use, measured at rest over a window (s) with detection off.
#[derive(Debug, Clone)]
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
pub(crate) struct Gate {
    /// A collision is in progress.
    pub(crate) active: bool,
    /// It was detected at this tick.
    pub(crate) onset: bool,
}

/// The detector, the bias capture and the re-arming state.
#[derive(Debug, Clone)]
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
    v: D::Vector,
}

impl<D: Dim> DetectionGate<D> {
    pub(crate) fn new(dim: D, detector: CollisionDetector, bias: BiasCapture<D>) -> Self {
        Self {
            dim,
            detector,
            bias,
            residual: dim.vector(),
            rearm_pending: false,
            release_armed: false,
            v: dim.vector(),
        }
    }

    /// Back to no collision, residual zero, a new bias capture started.
    pub(crate) fn reset(&mut self) {
        self.detector.reset();
        self.residual.as_mut().fill(0.0);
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
        // What the detector sees: nothing while held off, the raw residual until the solved
        // estimate has risen above release, else the residual in use.
        let v = &mut self.v.as_mut()[..n];
        let (seen, velocity): (&[f64], Option<&[f64]>) = if capturing || self.rearm_pending {
            v.fill(0.0);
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
        let onset = active && !was_active;
        if onset {
            self.release_armed = false;
        }
        Gate { active, onset }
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
