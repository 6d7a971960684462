//! `phri.CollisionDetector`.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use phri_core::{CollisionDetector, DetectorConfig};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::conv::{read_rows, read_vec, read_vec_into};
use crate::errors::IntoPyResult;

#[doc = doc!(CollisionDetector)]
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

/// What `run` returns: per row, whether a collision is in progress, and the isolated link.
type Detections<'py> = (Bound<'py, PyArray1<bool>>, Bound<'py, PyArray1<i64>>);

impl PyCollisionDetector {
    /// [`CollisionDetector::run`] over `rows` rows of `cols` residuals (row-major `values`).
    /// The detector is built (its number of joints fixed) only by a log it accepts.
    fn run_rows<'py>(
        &mut self,
        py: Python<'py>,
        values: &[f64],
        rows: usize,
        cols: usize,
    ) -> PyResult<Detections<'py>> {
        let n = match &self.inner {
            Some(_) => self.buf.len(),
            None => cols,
        };
        if n == 0 || cols != n {
            return Err(crate::errors::shape_error(
                "r",
                format!(
                    "r: expected an array of shape (T, {}), got shape {:?}",
                    n.max(1),
                    [rows, cols]
                ),
            ));
        }
        phri_core::check_finite_rows("r", values, n).py()?;
        let mut active = vec![false; rows];
        let mut link = vec![-1_i64; rows];
        if rows > 0 {
            self.build(n)?;
            let det = self.inner.as_mut().expect("built");
            det.run(values, &mut active, &mut link).py()?;
        }
        Ok((PyArray1::from_vec(py, active), PyArray1::from_vec(py, link)))
    }
}

/// The number of columns of a 2-D array-like (a residual log), refused by name otherwise.
fn width(r: &Bound<'_, PyAny>) -> PyResult<usize> {
    let np = PyModule::import(r.py(), "numpy")?;
    let shape: Vec<usize> = np
        .getattr("shape")?
        .call1((r,))
        .and_then(|s| s.extract())
        .map_err(|_| {
            crate::errors::type_error("r", "r: expected a (T, n) array of numbers".to_owned())
        })?;
    match shape[..] {
        [_, cols] => Ok(cols),
        _ => Err(crate::errors::shape_error(
            "r",
            format!("r: expected an array of shape (T, n), got shape {shape:?}"),
        )),
    }
}

#[pymethods]
impl PyCollisionDetector {
    #[new]
    #[pyo3(signature = (threshold, release = None, *, norm_threshold = None, norm_release = None, dt = phri_core::defaults::DT, release_delay = phri_core::defaults::RELEASE_DELAY, **kwargs))]
    #[pyo3(text_signature = None)]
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
                return Err(crate::errors::arg_error(
                    "norm_release",
                    "norm_release: given without norm_threshold".to_owned(),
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

    #[doc = doc!(CollisionDetector.update)]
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
                return Err(crate::errors::shape_error(
                    "r",
                    "r: expected at least 1 value (one per joint), got 0".to_owned(),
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

    #[doc = doc!(CollisionDetector.run)]
    #[pyo3(signature = (r, **kwargs))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        r: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Detections<'py>> {
        crate::entry::guard("CollisionDetector.run", || {
            crate::entry::reject_unknown(kwargs, "CollisionDetector", Some("run"))?;
            // A C-contiguous float64 array is read in place, another float64 array copied in C
            // order (`as_slice` would also accept a Fortran-ordered one, in its memory order),
            // anything else converted.
            if let Ok(arr) = r.cast::<PyArray2<f64>>() {
                let ro = arr.readonly();
                let [rows, cols] = [ro.shape()[0], ro.shape()[1]];
                if let (true, Ok(values)) = (ro.is_c_contiguous(), ro.as_slice()) {
                    return self.run_rows(py, values, rows, cols);
                }
                let values: Vec<f64> = ro.as_array().iter().copied().collect();
                return self.run_rows(py, &values, rows, cols);
            }
            let cols = match &self.inner {
                Some(_) => self.buf.len(),
                None => width(r)?,
            };
            let (values, rows) = read_rows(r, "r", cols)?;
            self.run_rows(py, &values, rows, cols)
        })
    }

    #[doc = doc!(CollisionDetector.reset)]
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

    #[doc = doc!(CollisionDetector.active)]
    #[getter]
    fn active(&self) -> bool {
        self.inner.as_ref().is_some_and(|d| d.is_active())
    }
    #[doc = doc!(CollisionDetector.link)]
    #[getter]
    fn link(&self) -> Option<usize> {
        self.inner
            .as_ref()
            .filter(|d| d.is_active())
            .and_then(|d| d.link())
    }
    #[doc = doc!(CollisionDetector.last_link)]
    #[getter]
    fn last_link(&self) -> Option<usize> {
        self.inner.as_ref().and_then(|d| d.link())
    }
    #[doc = doc!(CollisionDetector.onset_link)]
    #[getter]
    fn onset_link(&self) -> Option<usize> {
        self.inner.as_ref().and_then(|d| d.onset_link())
    }
    #[doc = doc!(CollisionDetector.confirmed_link)]
    #[getter]
    fn confirmed_link(&self) -> Option<usize> {
        self.inner.as_ref().and_then(|d| d.confirmed_link())
    }
    #[doc = doc!(CollisionDetector.detection_time)]
    #[getter]
    fn detection_time(&self) -> Option<f64> {
        self.inner.as_ref().and_then(|d| d.detection_time())
    }
    #[doc = doc!(CollisionDetector.detection_step)]
    #[getter]
    fn detection_step(&self) -> Option<u64> {
        self.inner.as_ref().and_then(|d| d.onset_step())
    }
    #[doc = doc!(CollisionDetector.release_time)]
    #[getter]
    fn release_time(&self) -> Option<f64> {
        self.inner.as_ref().and_then(|d| d.release_time())
    }
    #[doc = doc!(CollisionDetector.detections)]
    #[getter]
    fn detections(&self) -> u64 {
        self.inner.as_ref().map_or(0, |d| d.detections())
    }
    #[doc = doc!(CollisionDetector.threshold)]
    #[getter]
    fn threshold(&self) -> Vec<f64> {
        self.inner
            .as_ref()
            .map_or(self.threshold.clone(), |d| d.config().threshold.clone())
    }
    #[doc = doc!(CollisionDetector.release)]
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
    #[doc = doc!(CollisionDetector.dt)]
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }
}
