//! `phri.Plant`: the exact-model RK4 plant.

use numpy::{PyArray1, PyArray2};
use phri_core::{Integrator, Plant, PointForce};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arm::PyPlanarArm;
use crate::conv::{mat_out, read_link, read_rows, read_scalar, read_vec_into, vec_out};
use crate::entry::{borrow, borrow_mut};
use crate::errors::{IntoPyResult, PhriError};

/// The exact model integrated by RK4 at a fixed period `dt` (s), torque held over each period,
/// with an optional external force (base frame, N) at a distance (m) along a link.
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
        _ => Err(PhriError::new_err(
            "force: give force, link and distance together (or none of them)",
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

    /// Sets the state (rad, rad/s) and resets the clock.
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

    /// Advances one period with torque `tau` (N·m) and optionally a base-frame `force` (N) at
    /// `distance` (m) on `link`.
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

    /// Runs a torque sequence `tau` (T, n) (torque over each period), optionally with base-frame
    /// `forces` (T, 2) at `distance` on `link`. Returns `(q, qd)`, each (T + 1, n), row 0 = start.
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
                        return Err(crate::errors::ShapeError::new_err(format!(
                            "forces: expected {steps} rows (one per torque row), got {rows}"
                        )));
                    }
                    Some((
                        fv,
                        read_link(l, "link", this.inner.arm().n())?,
                        read_scalar(d, "distance")?,
                    ))
                }
                _ => {
                    return Err(PhriError::new_err(
                        "forces: give forces, link and distance together (or none of them)",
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

    /// Joint positions (rad).
    #[getter]
    fn q<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = borrow(slf, "Plant")?;
        Ok(vec_out(py, this.inner.q()))
    }
    /// Joint velocities (rad/s).
    #[getter]
    fn qd<'py>(slf: &Bound<'_, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = borrow(slf, "Plant")?;
        Ok(vec_out(py, this.inner.qd()))
    }
    /// Time since the last set_state (s).
    #[getter]
    fn time(slf: &Bound<'_, Self>) -> PyResult<f64> {
        let this = borrow(slf, "Plant")?;
        Ok(this.inner.time())
    }
    /// "rk4" (default) or "euler" (semi-implicit, one evaluation per period).
    #[getter]
    fn integrator(slf: &Bound<'_, Self>) -> PyResult<&'static str> {
        let this = borrow(slf, "Plant")?;
        Ok(this.inner.integrator().name())
    }
    /// Integration period (s).
    #[getter]
    fn dt(slf: &Bound<'_, Self>) -> PyResult<f64> {
        let this = borrow(slf, "Plant")?;
        Ok(this.inner.dt())
    }
    /// Joint torque of the external force at the start of the last step (N·m).
    #[getter]
    fn external_torque<'py>(
        slf: &Bound<'_, Self>,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let this = borrow(slf, "Plant")?;
        Ok(vec_out(py, this.inner.external_torque()))
    }

    /// Pickling: the whole plant (model, state, clock, external force, integrator scratch) as
    /// a snapshot, restored bit for bit: the copy continues exactly as the original would.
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

    /// The plant of a snapshot written by `__reduce__` (a `PhriError` naming `state` for
    /// anything else).
    #[classmethod]
    fn _from_state(_cls: &Bound<'_, pyo3::types::PyType>, state: &[u8]) -> PyResult<Self> {
        let inner: Plant = crate::state::decode(crate::state::Kind::Plant, state).py()?;
        let n = inner.arm().n();
        Ok(Self {
            inner,
            tau: vec![0.0; n],
        })
    }

    /// An independent copy of the whole plant (nothing is shared).
    fn __copy__(slf: &Bound<'_, Self>) -> PyResult<Self> {
        let this = borrow(slf, "Plant")?;
        Ok(Self {
            inner: this.inner.clone(),
            tau: this.tau.clone(),
        })
    }

    /// An independent copy of the whole plant (the same as `__copy__`: it holds no Python
    /// objects).
    fn __deepcopy__(slf: &Bound<'_, Self>, memo: &Bound<'_, PyAny>) -> PyResult<Self> {
        let _ = memo;
        Self::__copy__(slf)
    }
}
