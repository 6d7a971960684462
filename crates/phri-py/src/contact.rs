//! `phri.ContactEstimator` and `phri.ContactEstimate`.

use numpy::{PyArray1, PyArrayMethods};
use phri_core::{AdaptiveLaw, ContactEstimate, ContactEstimator, EstimatorConfig, EstimatorMethod};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arm::PyPlanarArm;
use crate::conv::{mat_out, read_link, read_rows, read_vec_into, vec_out};
use crate::errors::IntoPyResult;

#[doc = doc!(ContactEstimate)]
#[pyclass(name = "ContactEstimate", module = "phri._core", frozen)]
#[derive(Clone)]
pub struct PyContactEstimate {
    pub inner: ContactEstimate,
}

#[pymethods]
impl PyContactEstimate {
    #[doc = doc!(ContactEstimate.link)]
    #[getter]
    fn link(&self) -> Option<usize> {
        self.inner.link
    }
    #[doc = doc!(ContactEstimate.force)]
    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.force)
    }
    #[doc = doc!(ContactEstimate.normal_force)]
    #[getter]
    fn normal_force(&self) -> f64 {
        self.inner.normal_force
    }
    #[doc = doc!(ContactEstimate.distance)]
    #[getter]
    fn distance(&self) -> f64 {
        self.inner.distance
    }
    #[doc = doc!(ContactEstimate.point)]
    #[getter]
    fn point<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, &self.inner.point)
    }
    #[doc = doc!(ContactEstimate.moment)]
    #[getter]
    fn moment(&self) -> f64 {
        self.inner.moment
    }
    #[doc = doc!(ContactEstimate.valid)]
    #[getter]
    fn valid(&self) -> bool {
        self.inner.is_valid()
    }
    #[doc = doc!(ContactEstimate.reason)]
    #[getter]
    fn reason(&self) -> &'static str {
        self.inner.status.reason()
    }
    #[doc = doc!(ContactEstimate.status)]
    #[getter]
    fn status(&self) -> &'static str {
        use phri_core::EstimateStatus as S;
        match self.inner.status {
            S::Ok => "ok",
            S::Clamped => "clamped",
            S::NoContact => "no_contact",
            S::TorqueOnly => "torque_only",
            S::Singular => "singular",
            S::Tangential => "tangential",
            S::BelowMinForce => "below_min_force",
            S::NonFinite => "non_finite",
        }
    }
    fn __repr__(&self) -> String {
        let e = &self.inner;
        format!(
            "ContactEstimate(link={:?}, force={:?}, normal_force={:.4}, distance={:.4}, moment={:.4}, valid={}, reason={:?})",
            e.link,
            e.force,
            e.normal_force,
            e.distance,
            e.moment,
            e.is_valid(),
            e.status.reason()
        )
    }
}

#[doc = doc!(ContactEstimator)]
#[pyclass(name = "ContactEstimator", module = "phri._core")]
pub struct PyContactEstimator {
    inner: ContactEstimator,
    q: Vec<f64>,
    r: Vec<f64>,
}

#[pymethods]
impl PyContactEstimator {
    #[new]
    #[pyo3(signature = (arm, method = "adaptive".to_owned(), gain = phri_core::defaults::ESTIMATOR_GAIN, dt = phri_core::defaults::DT, min_force = phri_core::defaults::MIN_FORCE, initial_distance = None, law = "ratio".to_owned(), **kwargs))]
    #[pyo3(text_signature = None)]
    fn new(
        #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
        #[pyo3(from_py_with = crate::conv::args::method)] method: String,
        #[pyo3(from_py_with = crate::conv::args::gain)] gain: f64,
        #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
        #[pyo3(from_py_with = crate::conv::args::min_force)] min_force: f64,
        #[pyo3(from_py_with = crate::conv::args::initial_distance)] initial_distance: Option<f64>,
        #[pyo3(from_py_with = crate::conv::args::law)] law: String,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("ContactEstimator", || {
            crate::entry::reject_unknown(kwargs, "ContactEstimator", None)?;
            let cfg = EstimatorConfig::try_new(
                EstimatorMethod::parse(&method).py()?,
                gain,
                dt,
                min_force,
                initial_distance,
            )
            .py()?
            .with_law(AdaptiveLaw::parse(&law).py()?);
            let n = arm.inner.n();
            Ok(Self {
                inner: ContactEstimator::try_new(&arm.inner, cfg).py()?,
                q: vec![0.0; n],
                r: vec![0.0; n],
            })
        })
    }

    #[doc = doc!(ContactEstimator.update)]
    #[pyo3(signature = (q, r, link, **kwargs))]
    fn update(
        &mut self,
        q: &Bound<'_, PyAny>,
        r: &Bound<'_, PyAny>,
        link: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyContactEstimate> {
        crate::entry::guard("ContactEstimator.update", || {
            crate::entry::reject_unknown(kwargs, "ContactEstimator", Some("update"))?;
            read_vec_into(q, "q", &mut self.q)?;
            read_vec_into(r, "r", &mut self.r)?;
            let link = link
                .map(|l| read_link(l, "link", self.inner.arm().n()))
                .transpose()?;
            let inner = self.inner.update(&self.q, &self.r, link).py()?;
            Ok(PyContactEstimate { inner })
        })
    }

    #[doc = doc!(ContactEstimator.run)]
    #[pyo3(signature = (q, r, link, **kwargs))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        r: &Bound<'py, PyAny>,
        link: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        crate::entry::guard("ContactEstimator.run", || {
            crate::entry::reject_unknown(kwargs, "ContactEstimator", Some("run"))?;
            let n = self.inner.arm().n();
            let (q, steps) = read_rows(q, "q", n)?;
            let (r, _) = read_rows(r, "r", n)?;
            let link = read_link_log(link, "link")?;
            let inner = &mut self.inner;
            let rep = py
                .detach(|| phri_core::replay_estimate(inner, &q, &r, &link))
                .py()?;
            let d = PyDict::new(py);
            d.set_item("force", mat_out(py, rep.force, steps, 2)?)?;
            d.set_item("normal_force", PyArray1::from_vec(py, rep.normal_force))?;
            d.set_item("distance", PyArray1::from_vec(py, rep.distance))?;
            d.set_item("point", mat_out(py, rep.point, steps, 2)?)?;
            d.set_item("moment", PyArray1::from_vec(py, rep.moment))?;
            d.set_item("valid", PyArray1::from_vec(py, rep.valid))?;
            Ok(d)
        })
    }

    #[doc = doc!(ContactEstimator.reset)]
    #[pyo3(signature = (**kwargs))]
    fn reset(&mut self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        crate::entry::guard("ContactEstimator.reset", || {
            crate::entry::reject_unknown(kwargs, "ContactEstimator", Some("reset"))?;
            self.inner.reset();
            Ok(())
        })
    }

    #[doc = doc!(ContactEstimator.estimate)]
    #[getter]
    fn estimate(&self) -> PyContactEstimate {
        PyContactEstimate {
            inner: *self.inner.estimate(),
        }
    }
    #[doc = doc!(ContactEstimator.method)]
    #[getter]
    fn method(&self) -> &'static str {
        match self.inner.config().method {
            EstimatorMethod::Adaptive => "adaptive",
            EstimatorMethod::Direct => "direct",
        }
    }
}

/// Reads a (T,) log of link indices (−1: none): an integer array of any integer dtype or a
/// list of ints (an empty one too). Floats and bools are refused: a link is an index.
fn read_link_log(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<Vec<i64>> {
    let np = PyModule::import(obj.py(), "numpy")?;
    let arr = np.getattr("asarray")?.call1((obj,)).map_err(|_| {
        crate::errors::type_error(
            name,
            format!("{name}: expected a (T,) array of link indices"),
        )
    })?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    let size: usize = arr.getattr("size")?.extract()?;
    if !(kind == "i" || kind == "u" || size == 0) {
        return Err(crate::errors::type_error(
            name,
            format!("{name}: expected integer link indices, got dtype kind {kind:?}"),
        ));
    }
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    if shape.len() != 1 {
        return Err(crate::errors::shape_error(
            name,
            format!("{name}: expected an array of shape (T,), got shape {shape:?}"),
        ));
    }
    // uint64 values beyond i64 would wrap in the cast: they are no link of any arm.
    if kind == "u" && size > 0 {
        let top: u64 = arr.call_method0("max")?.extract()?;
        if top > i64::MAX as u64 {
            return Err(crate::errors::domain_error(
                name,
                format!("{name}: expected -1 or a link index, got {top}"),
            ));
        }
    }
    let a = arr.call_method1("astype", (np.getattr("int64")?,))?;
    let a = a
        .cast::<PyArray1<i64>>()
        .map_err(|_| crate::errors::type_error(name, format!("{name}: expected integers")))?;
    Ok(a.readonly().as_array().iter().copied().collect())
}
