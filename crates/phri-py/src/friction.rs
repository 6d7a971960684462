//! `phri.JointFriction`: per-joint viscous + Coulomb (+ Stribeck) friction, smoothed through
//! zero velocity.

use numpy::PyArray1;
use phri_core::JointFriction;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::conv::{mat_out, read_rows, read_vec, type_name, vec_out};
use crate::errors::IntoPyResult;

#[doc = doc!(JointFriction)]
#[pyclass(name = "JointFriction", module = "phri._core", frozen)]
#[derive(Clone)]
pub struct PyJointFriction {
    pub inner: JointFriction,
}

/// The number of joints of per-joint parameters given as one value or n values.
fn joints_of(n: Option<usize>, params: &[(&'static str, &[f64])]) -> PyResult<usize> {
    if let Some(n) = n {
        return Ok(n);
    }
    // The first per-joint parameter sets n; a later one of another length is then the error.
    if let Some((_, v)) = params.iter().find(|(_, v)| v.len() > 1) {
        return Ok(v.len());
    }
    Err(crate::errors::arg_error(
        "n",
        "n: every parameter is a single value; give n, the number of joints".to_owned(),
    ))
}

#[pymethods]
impl PyJointFriction {
    #[new]
    #[pyo3(signature = (
        *, viscous, coulomb, r#static = None, stribeck_velocity = None,
        smoothing_velocity = None, n = None, **kwargs))]
    fn new(
        viscous: &Bound<'_, PyAny>,
        coulomb: &Bound<'_, PyAny>,
        r#static: Option<&Bound<'_, PyAny>>,
        stribeck_velocity: Option<&Bound<'_, PyAny>>,
        smoothing_velocity: Option<&Bound<'_, PyAny>>,
        n: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("JointFriction", || {
            crate::entry::reject_unknown(kwargs, "JointFriction", None)?;
            let viscous = read_vec(viscous, "viscous")?;
            let coulomb = read_vec(coulomb, "coulomb")?;
            let smoothing = match smoothing_velocity {
                Some(v) => read_vec(v, "smoothing_velocity")?,
                None => vec![phri_core::DEFAULT_SMOOTHING_VELOCITY],
            };
            let fs = r#static.map(|v| read_vec(v, "static")).transpose()?;
            let vst = stribeck_velocity
                .map(|v| read_vec(v, "stribeck_velocity"))
                .transpose()?;
            let n = n.map(|v| crate::conv::read_count(v, "n")).transpose()?;
            let mut params = vec![
                ("viscous", viscous.as_slice()),
                ("coulomb", coulomb.as_slice()),
                ("smoothing_velocity", smoothing.as_slice()),
            ];
            if let Some(fs) = &fs {
                params.push(("static", fs));
            }
            if let Some(v) = &vst {
                params.push(("stribeck_velocity", v));
            }
            let n = joints_of(n, &params)?;
            let mut inner = JointFriction::try_new(n, &viscous, &coulomb, &smoothing).py()?;
            match (fs, vst) {
                (Some(fs), Some(vst)) => inner = inner.with_stribeck(&fs, &vst).py()?,
                (None, None) => {}
                (Some(_), None) => {
                    return Err(crate::errors::arg_error(
                        "stribeck_velocity",
                        "stribeck_velocity: required with static (the Stribeck term needs both)"
                            .to_owned(),
                    ));
                }
                (None, Some(_)) => {
                    return Err(crate::errors::arg_error(
                        "static",
                        "static: required with stribeck_velocity (the Stribeck term needs both)"
                            .to_owned(),
                    ));
                }
            }
            Ok(Self { inner })
        })
    }

    /// The smoothing velocity v_s (rad/s) used when none is given.
    #[classattr]
    const DEFAULT_SMOOTHING_VELOCITY: f64 = phri_core::DEFAULT_SMOOTHING_VELOCITY;

    #[doc = doc!(JointFriction.none)]
    #[staticmethod]
    #[pyo3(signature = (n, **kwargs))]
    fn none(n: &Bound<'_, PyAny>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        crate::entry::guard("JointFriction.none", || {
            crate::entry::reject_unknown(kwargs, "JointFriction", Some("none"))?;
            let n = crate::conv::read_count(n, "n")?;
            Ok(Self {
                inner: JointFriction::none(n).py()?,
            })
        })
    }

    #[doc = doc!(JointFriction.n)]
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    #[doc = doc!(JointFriction.viscous)]
    #[getter]
    fn viscous<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.viscous())
    }
    #[doc = doc!(JointFriction.coulomb)]
    #[getter]
    fn coulomb<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.coulomb())
    }
    #[doc = doc!(JointFriction.static)]
    #[getter(r#static)]
    fn static_level<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.static_level().map(|v| vec_out(py, v))
    }
    #[doc = doc!(JointFriction.stribeck_velocity)]
    #[getter]
    fn stribeck_velocity<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.stribeck_velocity().map(|v| vec_out(py, v))
    }
    #[doc = doc!(JointFriction.smoothing_velocity)]
    #[getter]
    fn smoothing_velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.smoothing_velocity())
    }

    #[doc = doc!(JointFriction.torque)]
    #[pyo3(signature = (qd, **kwargs))]
    fn torque<'py>(
        &self,
        py: Python<'py>,
        qd: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        crate::entry::guard("JointFriction.torque", || {
            crate::entry::reject_unknown(kwargs, "JointFriction", Some("torque"))?;
            let n = self.inner.n();
            let ndim: usize = PyModule::import(py, "numpy")?
                .getattr("ndim")?
                .call1((qd,))
                .and_then(|v| v.extract())
                .map_err(|_| {
                    crate::errors::type_error(
                        "qd",
                        format!("qd: expected an array of numbers, got {}", type_name(qd)),
                    )
                })?;
            match ndim {
                2 => {
                    let (v, rows) = read_rows(qd, "qd", n)?;
                    let out = self.inner.torque_rows(&v).py()?;
                    Ok(mat_out(py, out, rows, n)?.into_any())
                }
                0 | 1 => {
                    let v = read_vec(qd, "qd")?;
                    Ok(vec_out(py, &self.inner.torque(&v).py()?).into_any())
                }
                d => Err(crate::errors::shape_error(
                    "qd",
                    format!("qd: expected shape ({n},) or (T, {n}), got a {d}-D array"),
                )),
            }
        })
    }

    fn __repr__(&self) -> String {
        let f = &self.inner;
        let mut s = format!(
            "JointFriction(viscous={:?}, coulomb={:?}",
            f.viscous(),
            f.coulomb()
        );
        if let (Some(fs), Some(v)) = (f.static_level(), f.stribeck_velocity()) {
            s += &format!(", static={fs:?}, stribeck_velocity={v:?}");
        }
        s + &format!(", smoothing_velocity={:?})", f.smoothing_velocity())
    }

    /// Equal parameters.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyJointFriction>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    #[doc = doc!(JointFriction.__reduce__)]
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, ())> {
        let py = slf.py();
        let f = &slf.get().inner;
        let kw = PyDict::new(py);
        kw.set_item("viscous", f.viscous().to_vec())?;
        kw.set_item("coulomb", f.coulomb().to_vec())?;
        kw.set_item("static", f.static_level().map(|v| v.to_vec()))?;
        kw.set_item(
            "stribeck_velocity",
            f.stribeck_velocity().map(|v| v.to_vec()),
        )?;
        kw.set_item("smoothing_velocity", f.smoothing_velocity().to_vec())?;
        kw.set_item("n", f.n())?;
        let partial = PyModule::import(py, "functools")?
            .getattr("partial")?
            .call((slf.get_type(),), Some(&kw))?;
        Ok((partial, ()))
    }

    #[doc = doc!(JointFriction.__copy__)]
    fn __copy__(slf: &Bound<'_, Self>) -> Py<Self> {
        slf.clone().unbind()
    }

    #[doc = doc!(JointFriction.__deepcopy__)]
    fn __deepcopy__(slf: &Bound<'_, Self>, memo: &Bound<'_, PyAny>) -> Py<Self> {
        let _ = memo;
        slf.clone().unbind()
    }
}
