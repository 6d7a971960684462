//! `phri.Plant`: the exact-model RK4 plant.

use numpy::{PyArray1, PyArray2};
use phri_core::{Integrator, Plant, PointForce};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arm::PyPlanarArm;
use crate::conv::{mat_out, read_link, read_rows, read_scalar, read_vec_into, vec_out};
use crate::entry::{borrow, borrow_mut};
use crate::errors::IntoPyResult;

#[doc = doc!(Plant)]
#[pyclass(name = "Plant", module = "phri._core")]
pub struct PyPlant {
    inner: Plant,
    tau: Vec<f64>,
}

fn point_force(
    plant: &Plant,
    force: Option<&Bound<'_, PyAny>>,
    link: Option<&Bound<'_, PyAny>>,
    distance: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<PointForce>> {
    match (force, link, distance) {
        (None, None, None) => Ok(None),
        (Some(f), Some(l), Some(d)) => {
            let mut fv = [0.0; 2];
            read_vec_into(f, "force", &mut fv)?;
            Ok(Some(
                PointForce::try_new(
                    plant.arm(),
                    read_link(l, "link", plant.arm().n())?,
                    read_scalar(d, "distance")?,
                    fv,
                )
                .py()?,
            ))
        }
        _ => Err(crate::errors::arg_error(
            "force",
            "force: give force, link and distance together (or none of them)".to_owned(),
        )),
    }
}

impl PyPlant {
    pub fn inner(&self) -> &Plant {
        &self.inner
    }
    pub fn inner_mut(&mut self) -> &mut Plant {
        &mut self.inner
    }
}

/// `(q, qd)` logs returned by `Plant.run`.
type StateLogs<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

#[pymethods]
impl PyPlant {
    #[new]
    #[pyo3(signature = (arm, dt = phri_core::defaults::DT, integrator = "rk4".to_owned(), **kwargs))]
    #[pyo3(text_signature = None)]
    fn new(
        #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
        #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
        #[pyo3(from_py_with = crate::conv::args::integrator)] integrator: String,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("Plant", || {
            crate::entry::reject_unknown(kwargs, "Plant", None)?;
            let integrator = Integrator::parse(&integrator).py()?;
            let inner = Plant::with_integrator(&arm.inner, dt, integrator).py()?;
            let n = arm.inner.n();
            Ok(Self {
                inner,
                tau: vec![0.0; n],
            })
        })
    }

    #[doc = doc!(Plant.set_state)]
    #[pyo3(signature = (q, qd, **kwargs))]
    fn set_state(
        slf: &Bound<'_, Self>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        crate::entry::guard("Plant.set_state", || {
            crate::entry::reject_unknown(kwargs, "Plant", Some("set_state"))?;
            let mut this = borrow_mut(slf, "Plant")?;
            let this = &mut *this;
            let n = this.inner.arm().n();
            let (mut qv, mut qdv) = (vec![0.0; n], vec![0.0; n]);
            read_vec_into(q, "q", &mut qv)?;
            read_vec_into(qd, "qd", &mut qdv)?;
            this.inner.set_state(&qv, &qdv).py()
        })
    }

    #[doc = doc!(Plant.step)]
    #[pyo3(signature = (tau, force = None, link = None, distance = None, **kwargs))]
    fn step(
        slf: &Bound<'_, Self>,
        tau: &Bound<'_, PyAny>,
        force: Option<&Bound<'_, PyAny>>,
        link: Option<&Bound<'_, PyAny>>,
        distance: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        crate::entry::guard("Plant.step", || {
            crate::entry::reject_unknown(kwargs, "Plant", Some("step"))?;
            let mut this = borrow_mut(slf, "Plant")?;
            let this = &mut *this;
            let pf = point_force(&this.inner, force, link, distance)?;
            read_vec_into(tau, "tau", &mut this.tau)?;
            let tau = this.tau.clone();
            this.inner.step(&tau, pf.as_ref()).py()
        })
    }

    #[doc = doc!(Plant.run)]
    #[pyo3(signature = (tau, forces = None, link = None, distance = None, **kwargs))]
    fn run<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
        tau: &Bound<'py, PyAny>,
        forces: Option<&Bound<'py, PyAny>>,
        link: Option<&Bound<'py, PyAny>>,
        distance: Option<&Bound<'py, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<StateLogs<'py>> {
        crate::entry::guard("Plant.run", || {
            crate::entry::reject_unknown(kwargs, "Plant", Some("run"))?;
            let mut this = borrow_mut(slf, "Plant")?;
            let this = &mut *this;
            let n = this.inner.arm().n();
            let (tau, steps) = read_rows(tau, "tau", n)?;
            let f = match (forces, link, distance) {
                (None, None, None) => None,
                (Some(f), Some(l), Some(d)) => {
                    let (fv, rows) = read_rows(f, "forces", 2)?;
                    if rows != steps {
                        return Err(crate::errors::shape_error(
                            "forces",
                            format!(
                                "forces: expected {steps} rows (one per torque row), got {rows}"
                            ),
                        ));
                    }
                    Some((
                        fv,
                        read_link(l, "link", this.inner.arm().n())?,
                        read_scalar(d, "distance")?,
                    ))
                }
                _ => {
                    return Err(crate::errors::arg_error(
                        "forces",
                        "forces: give forces, link and distance together (or none of them)"
                            .to_owned(),
                    ));
                }
            };
            let (q, qd) = py
                .detach(|| {
                    this.inner
                        .run(&tau, f.as_ref().map(|(fv, l, d)| (fv.as_slice(), *l, *d)))
                })
                .py()?;
            Ok((
                mat_out(py, q, steps + 1, n)?,
                mat_out(py, qd, steps + 1, n)?,
            ))
        })
    }

    #[doc = doc!(Plant.q)]
    #[getter]
    fn q<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = borrow(slf, "Plant")?;
        Ok(vec_out(py, this.inner.q()))
    }
    #[doc = doc!(Plant.qd)]
    #[getter]
    fn qd<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = borrow(slf, "Plant")?;
        Ok(vec_out(py, this.inner.qd()))
    }
    #[doc = doc!(Plant.time)]
    #[getter]
    fn time(slf: &Bound<'_, Self>) -> PyResult<f64> {
        let this = borrow(slf, "Plant")?;
        Ok(this.inner.time())
    }
    #[doc = doc!(Plant.integrator)]
    #[getter]
    fn integrator(slf: &Bound<'_, Self>) -> PyResult<&'static str> {
        let this = borrow(slf, "Plant")?;
        Ok(this.inner.integrator().name())
    }
    #[doc = doc!(Plant.dt)]
    #[getter]
    fn dt(slf: &Bound<'_, Self>) -> PyResult<f64> {
        let this = borrow(slf, "Plant")?;
        Ok(this.inner.dt())
    }
    #[doc = doc!(Plant.external_torque)]
    #[getter]
    fn external_torque<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = borrow(slf, "Plant")?;
        Ok(vec_out(py, this.inner.external_torque()))
    }

    #[doc = doc!(Plant.__reduce__)]
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, pyo3::types::PyBytes>,))> {
        let blob = {
            let this = borrow(slf, "Plant")?;
            crate::state::encode(crate::state::Kind::Plant, &this.inner).py()?
        };
        let from_state = slf.get_type().getattr("_from_state")?;
        Ok((from_state, (pyo3::types::PyBytes::new(slf.py(), &blob),)))
    }

    #[doc = doc!(Plant._from_state)]
    #[classmethod]
    fn _from_state(_cls: &Bound<'_, pyo3::types::PyType>, state: &[u8]) -> PyResult<Self> {
        let inner: Plant = crate::state::decode(crate::state::Kind::Plant, state).py()?;
        let n = inner.arm().n();
        Ok(Self {
            inner,
            tau: vec![0.0; n],
        })
    }

    #[doc = doc!(Plant.__copy__)]
    fn __copy__(slf: &Bound<'_, Self>) -> PyResult<Self> {
        let this = borrow(slf, "Plant")?;
        Ok(Self {
            inner: this.inner.clone(),
            tau: this.tau.clone(),
        })
    }

    #[doc = doc!(Plant.__deepcopy__)]
    fn __deepcopy__(slf: &Bound<'_, Self>, memo: &Bound<'_, PyAny>) -> PyResult<Self> {
        let _ = memo;
        Self::__copy__(slf)
    }
}
