//! `phri.Plant`: the exact-model RK4 plant.

use numpy::{PyArray1, PyArray2};
use phri_core::{Integrator, Plant, PointForce};
use pyo3::prelude::*;

use crate::arm::PyPlanarArm;
use crate::conv::{mat_out, read_link, read_rows, read_scalar, read_vec_into, vec_out};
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
    #[pyo3(signature = (arm, dt = phri_core::defaults::DT, integrator = "rk4".to_owned()))]
    fn new(
        #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
        #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
        #[pyo3(from_py_with = crate::conv::args::integrator)] integrator: String,
    ) -> PyResult<Self> {
        let integrator = Integrator::parse(&integrator).py()?;
        let inner = Plant::with_integrator(&arm.inner, dt, integrator).py()?;
        let n = arm.inner.n();
        Ok(Self {
            inner,
            tau: vec![0.0; n],
        })
    }

    /// Sets the state (rad, rad/s) and resets the clock.
    fn set_state(&mut self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.inner.arm().n();
        let (mut qv, mut qdv) = (vec![0.0; n], vec![0.0; n]);
        read_vec_into(q, "q", &mut qv)?;
        read_vec_into(qd, "qd", &mut qdv)?;
        self.inner.set_state(&qv, &qdv).py()
    }

    /// Advances one period with torque `tau` (N·m) and optionally a base-frame `force` (N) at
    /// `distance` (m) on `link`.
    #[pyo3(signature = (tau, force = None, link = None, distance = None))]
    fn step(
        &mut self,
        tau: &Bound<'_, PyAny>,
        force: Option<&Bound<'_, PyAny>>,
        link: Option<&Bound<'_, PyAny>>,
        distance: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let pf = point_force(&self.inner, force, link, distance)?;
        read_vec_into(tau, "tau", &mut self.tau)?;
        let tau = self.tau.clone();
        self.inner.step(&tau, pf.as_ref()).py()
    }

    /// Runs a torque sequence `tau` (T, n) (torque over each period), optionally with base-frame
    /// `forces` (T, 2) at `distance` on `link`. Returns `(q, qd)`, each (T + 1, n), row 0 = start.
    #[pyo3(signature = (tau, forces = None, link = None, distance = None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        tau: &Bound<'py, PyAny>,
        forces: Option<&Bound<'py, PyAny>>,
        link: Option<&Bound<'py, PyAny>>,
        distance: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<StateLogs<'py>> {
        let n = self.inner.arm().n();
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
                    read_link(l, "link", self.inner.arm().n())?,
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
                self.inner
                    .run(&tau, f.as_ref().map(|(fv, l, d)| (fv.as_slice(), *l, *d)))
            })
            .py()?;
        Ok((
            mat_out(py, q, steps + 1, n)?,
            mat_out(py, qd, steps + 1, n)?,
        ))
    }

    /// Joint positions (rad).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.q())
    }
    /// Joint velocities (rad/s).
    #[getter]
    fn qd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.qd())
    }
    /// Time since the last set_state (s).
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }
    /// "rk4" (default) or "euler" (semi-implicit, one evaluation per period).
    #[getter]
    fn integrator(&self) -> &'static str {
        self.inner.integrator().name()
    }
    /// Integration period (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    /// Joint torque of the external force at the start of the last step (N·m).
    #[getter]
    fn external_torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.external_torque())
    }
}
