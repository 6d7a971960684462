//! `phri.CollisionDetector`.

use phri_core::{CollisionDetector, DetectorConfig};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::conv::{read_vec, read_vec_into};
use crate::errors::{IntoPyResult, PhriError};

/// Threshold detection with hysteresis and isolation (`docs/detection.md`). `threshold`, `release` (N·m):
/// one value (every joint) or one per joint; `release=None` is half the threshold;
/// `release_delay` (s): how long every residual stays below release before a collision ends.
/// With scalar settings the number of joints is taken from the first residual.
#[pyclass(name = "CollisionDetector", module = "phri._core")]
pub struct PyCollisionDetector {
    threshold: Vec<f64>,
    release: Option<Vec<f64>>,
    norm: Option<(f64, Option<f64>)>,
    release_delay: f64,
    dt: f64,
    inner: Option<CollisionDetector>,
    buf: Vec<f64>,
}

impl PyCollisionDetector {
    fn build(&mut self, n: usize) -> PyResult<&mut CollisionDetector> {
        if self.inner.is_none() {
            let cfg =
                DetectorConfig::try_new(n, &self.threshold, self.release.as_deref(), self.norm)
                    .and_then(|c| c.with_release_delay(self.release_delay))
                    .py()?;
            self.inner = Some(CollisionDetector::try_new(cfg, self.dt).py()?);
            self.buf = vec![0.0; n];
        }
        Ok(self.inner.as_mut().expect("built above"))
    }
}

#[pymethods]
impl PyCollisionDetector {
    #[new]
    #[pyo3(signature = (threshold, release = None, *, norm_threshold = None, norm_release = None, dt = phri_core::defaults::DT, release_delay = phri_core::defaults::RELEASE_DELAY, **kwargs))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        threshold: &Bound<'_, PyAny>,
        release: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::conv::args::norm_threshold)] norm_threshold: Option<f64>,
        #[pyo3(from_py_with = crate::conv::args::norm_release)] norm_release: Option<f64>,
        #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
        #[pyo3(from_py_with = crate::conv::args::release_delay)] release_delay: f64,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("CollisionDetector", || {
            crate::entry::reject_unknown(kwargs, "CollisionDetector", None)?;
            let threshold = read_vec(threshold, "threshold")?;
            let release = release.map(|r| read_vec(r, "release")).transpose()?;
            if norm_release.is_some() && norm_threshold.is_none() {
                return Err(PhriError::new_err(
                    "norm_release: given without norm_threshold",
                ));
            }
            let norm = norm_threshold.map(|t| (t, norm_release));
            // Validate now (with the widest n the settings allow) so that bad settings fail here.
            let n = threshold.len().max(release.as_ref().map_or(1, |r| r.len()));
            DetectorConfig::try_new(n, &threshold, release.as_deref(), norm)
                .and_then(|c| c.with_release_delay(release_delay))
                .py()?;
            let mut det = Self {
                threshold,
                release,
                norm,
                release_delay,
                dt,
                inner: None,
                buf: Vec::new(),
            };
            phri_core::check_positive_scalar("dt", dt).py()?;
            if n > 1 {
                det.build(n)?;
            }
            Ok(det)
        })
    }

    /// One update with the residual r (N·m); returns whether a collision is in progress.
    #[pyo3(signature = (r, **kwargs))]
    fn update(
        &mut self,
        r: &Bound<'_, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<bool> {
        crate::entry::guard("CollisionDetector.update", || {
            crate::entry::reject_unknown(kwargs, "CollisionDetector", Some("update"))?;
            let n = match &self.inner {
                Some(_) => self.buf.len(),
                None => read_vec(r, "r")?.len(),
            };
            // The first residual fixes the number of joints for good: it must have some.
            if n == 0 {
                return Err(crate::errors::ShapeError::new_err(
                    "r: expected at least 1 value (one per joint), got 0",
                ));
            }
            self.build(n)?;
            let mut buf = std::mem::take(&mut self.buf);
            let res = read_vec_into(r, "r", &mut buf);
            let out = match res {
                Ok(()) => self.inner.as_mut().expect("built").update(&buf).py(),
                Err(e) => Err(e),
            };
            self.buf = buf;
            out
        })
    }

    /// Clears the state.
    #[pyo3(signature = (**kwargs))]
    fn reset(&mut self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        crate::entry::guard("CollisionDetector.reset", || {
            crate::entry::reject_unknown(kwargs, "CollisionDetector", Some("reset"))?;
            if let Some(d) = self.inner.as_mut() {
                d.reset();
            }
            Ok(())
        })
    }

    /// Whether a collision is in progress.
    #[getter]
    fn active(&self) -> bool {
        self.inner.as_ref().is_some_and(|d| d.is_active())
    }
    /// The isolated link (0-based) of the current collision, or None.
    #[getter]
    fn link(&self) -> Option<usize> {
        self.inner
            .as_ref()
            .filter(|d| d.is_active())
            .and_then(|d| d.link())
    }
    /// The isolated link of the last collision (kept after release), or None.
    #[getter]
    fn last_link(&self) -> Option<usize> {
        self.inner.as_ref().and_then(|d| d.link())
    }
    /// The link isolated at the detection tick of the current/last collision, or None.
    #[getter]
    fn onset_link(&self) -> Option<usize> {
        self.inner.as_ref().and_then(|d| d.onset_link())
    }
    /// The link confirmed a few ticks after the detection (`docs/detection.md`), or None
    /// until then.
    #[getter]
    fn confirmed_link(&self) -> Option<usize> {
        self.inner.as_ref().and_then(|d| d.confirmed_link())
    }
    /// Time (s since reset; update k at k·dt) at which the current/last collision was detected.
    #[getter]
    fn detection_time(&self) -> Option<f64> {
        self.inner.as_ref().and_then(|d| d.detection_time())
    }
    /// Index of the update at which the current/last collision was detected.
    #[getter]
    fn detection_step(&self) -> Option<u64> {
        self.inner.as_ref().and_then(|d| d.onset_step())
    }
    /// Time of the last release (s).
    #[getter]
    fn release_time(&self) -> Option<f64> {
        self.inner.as_ref().and_then(|d| d.release_time())
    }
    /// Collisions started since reset.
    #[getter]
    fn detections(&self) -> u64 {
        self.inner.as_ref().map_or(0, |d| d.detections())
    }
    /// Per-joint thresholds (N·m) as given.
    #[getter]
    fn threshold(&self) -> Vec<f64> {
        self.inner
            .as_ref()
            .map_or(self.threshold.clone(), |d| d.config().threshold.clone())
    }
    /// Per-joint release levels (N·m).
    #[getter]
    fn release(&self) -> Vec<f64> {
        self.inner.as_ref().map_or_else(
            || {
                self.release
                    .clone()
                    .unwrap_or_else(|| self.threshold.clone())
            },
            |d| d.config().release.clone(),
        )
    }
    /// The period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }
}
