//! `phri.PlanarArm`: the model and its dynamics terms.

use numpy::{PyArray1, PyArray2};
use phri_core::PlanarArm;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::conv::{mat_out, read_link, read_scalar, read_vec, vec_out};
use crate::errors::IntoPyResult;

#[doc = doc!(PlanarArm)]
#[pyclass(name = "PlanarArm", module = "phri._core", frozen)]
#[derive(Clone)]
pub struct PyPlanarArm {
    pub inner: PlanarArm,
}

/// `arm` with the drives read from the optional Python arguments.
fn with_drives(
    arm: PlanarArm,
    rotor_inertia: Option<&Bound<'_, PyAny>>,
    gear_ratio: Option<&Bound<'_, PyAny>>,
) -> PyResult<PlanarArm> {
    let read = |obj: Option<&Bound<'_, PyAny>>, name: &'static str| -> PyResult<Option<Vec<f64>>> {
        match obj {
            Some(o) if !o.is_none() => Ok(Some(read_vec(o, name)?)),
            _ => Ok(None),
        }
    };
    let (ri, gr) = (
        read(rotor_inertia, "rotor_inertia")?,
        read(gear_ratio, "gear_ratio")?,
    );
    arm.with_drives(ri.as_deref(), gr.as_deref()).py()
}

impl PyPlanarArm {
    fn vec1(&self, obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<Vec<f64>> {
        let v = read_vec(obj, name)?;
        self.inner.check_state(name, &v).py()?;
        Ok(v)
    }
}

#[pymethods]
impl PyPlanarArm {
    /// lengths (m), masses (kg), com (m from the joint along the link), inertias (kg·m² about
    /// the centre of mass), each of length n; gravity (m/s², along −y; 0 = horizontal plane);
    /// rotor_inertia (kg·m², ≥ 0) and gear_ratio (signed, non-zero) of the joints' motors,
    /// each of length n or None (`docs/dynamics.md#the-drives`).
    #[new]
    #[pyo3(signature = (lengths, masses, com, inertias, gravity = None, rotor_inertia = None, gear_ratio = None, **kwargs))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        lengths: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        com: &Bound<'_, PyAny>,
        inertias: &Bound<'_, PyAny>,
        gravity: Option<&Bound<'_, PyAny>>,
        rotor_inertia: Option<&Bound<'_, PyAny>>,
        gear_ratio: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("PlanarArm", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", None)?;
            let inner = PlanarArm::try_new(
                &read_vec(lengths, "lengths")?,
                &read_vec(masses, "masses")?,
                &read_vec(com, "com")?,
                &read_vec(inertias, "inertias")?,
                gravity
                    .map(|g| read_scalar(g, "gravity"))
                    .transpose()?
                    .unwrap_or(0.0),
            )
            .py()?;
            let inner = with_drives(inner, rotor_inertia, gear_ratio)?;
            Ok(Self { inner })
        })
    }

    #[doc = doc!(PlanarArm.with_drives)]
    #[pyo3(signature = (rotor_inertia = None, gear_ratio = None, **kwargs))]
    fn with_drives(
        &self,
        rotor_inertia: Option<&Bound<'_, PyAny>>,
        gear_ratio: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("PlanarArm.with_drives", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("with_drives"))?;
            let inner = with_drives(self.inner.clone(), rotor_inertia, gear_ratio)?;
            Ok(Self { inner })
        })
    }

    #[doc = doc!(PlanarArm.rotor_inertia)]
    #[getter]
    fn rotor_inertia<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.rotor_inertia().map(|v| vec_out(py, v))
    }
    #[doc = doc!(PlanarArm.gear_ratio)]
    #[getter]
    fn gear_ratio<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.gear_ratio().map(|v| vec_out(py, v))
    }

    #[doc = doc!(PlanarArm.default)]
    #[staticmethod]
    #[pyo3(signature = (**kwargs))]
    fn default(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        crate::entry::guard("PlanarArm.default", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("default"))?;
            Ok(Self {
                inner: PlanarArm::default_robot(),
            })
        })
    }

    #[doc = doc!(PlanarArm.uniform_rods)]
    #[staticmethod]
    #[pyo3(signature = (lengths, masses, gravity = None, **kwargs))]
    fn uniform_rods(
        lengths: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        gravity: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        crate::entry::guard("PlanarArm.uniform_rods", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("uniform_rods"))?;
            let inner = PlanarArm::uniform_rods(
                &read_vec(lengths, "lengths")?,
                &read_vec(masses, "masses")?,
                gravity
                    .map(|g| read_scalar(g, "gravity"))
                    .transpose()?
                    .unwrap_or(0.0),
            )
            .py()?;
            Ok(Self { inner })
        })
    }

    #[doc = doc!(PlanarArm.n)]
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    #[doc = doc!(PlanarArm.lengths)]
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.lengths())
    }
    #[doc = doc!(PlanarArm.masses)]
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.masses())
    }
    #[doc = doc!(PlanarArm.com)]
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.com())
    }
    #[doc = doc!(PlanarArm.inertias)]
    #[getter]
    fn inertias<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.inertias())
    }
    #[doc = doc!(PlanarArm.gravity)]
    #[getter]
    fn gravity(&self) -> f64 {
        self.inner.gravity()
    }

    #[doc = doc!(PlanarArm.mass_matrix)]
    #[pyo3(signature = (q, **kwargs))]
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::entry::guard("PlanarArm.mass_matrix", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("mass_matrix"))?;
            let q = self.vec1(q, "q")?;
            let n = self.inner.n();
            mat_out(py, self.inner.mass_matrix(&q).py()?, n, n)
        })
    }

    #[doc = doc!(PlanarArm.coriolis_matrix)]
    #[pyo3(signature = (q, qd, **kwargs))]
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::entry::guard("PlanarArm.coriolis_matrix", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("coriolis_matrix"))?;
            let (q, qd) = (self.vec1(q, "q")?, self.vec1(qd, "qd")?);
            let n = self.inner.n();
            mat_out(py, self.inner.coriolis_matrix(&q, &qd).py()?, n, n)
        })
    }

    #[doc = doc!(PlanarArm.gravity_torque)]
    #[pyo3(signature = (q, **kwargs))]
    fn gravity_torque<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::entry::guard("PlanarArm.gravity_torque", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("gravity_torque"))?;
            let q = self.vec1(q, "q")?;
            Ok(vec_out(py, &self.inner.gravity_torque(&q).py()?))
        })
    }

    #[doc = doc!(PlanarArm.inverse_dynamics)]
    #[pyo3(signature = (q, qd, qdd, **kwargs))]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::entry::guard("PlanarArm.inverse_dynamics", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("inverse_dynamics"))?;
            let (q, qd, qdd) = (
                self.vec1(q, "q")?,
                self.vec1(qd, "qd")?,
                self.vec1(qdd, "qdd")?,
            );
            Ok(vec_out(
                py,
                &self.inner.inverse_dynamics(&q, &qd, &qdd).py()?,
            ))
        })
    }

    #[doc = doc!(PlanarArm.forward_dynamics)]
    #[pyo3(signature = (q, qd, tau, **kwargs))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::entry::guard("PlanarArm.forward_dynamics", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("forward_dynamics"))?;
            let (q, qd, tau) = (
                self.vec1(q, "q")?,
                self.vec1(qd, "qd")?,
                self.vec1(tau, "tau")?,
            );
            Ok(vec_out(
                py,
                &self.inner.forward_dynamics(&q, &qd, &tau).py()?,
            ))
        })
    }

    #[doc = doc!(PlanarArm.joint_positions)]
    #[pyo3(signature = (q, **kwargs))]
    fn joint_positions<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::entry::guard("PlanarArm.joint_positions", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("joint_positions"))?;
            let q = self.vec1(q, "q")?;
            let pts = self.inner.joint_positions(&q).py()?;
            let rows = pts.len();
            mat_out(py, pts.into_iter().flatten().collect(), rows, 2)
        })
    }

    #[doc = doc!(PlanarArm.point_jacobian)]
    #[pyo3(signature = (q, link, distance, **kwargs))]
    fn point_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: &Bound<'py, PyAny>,
        distance: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        crate::entry::guard("PlanarArm.point_jacobian", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("point_jacobian"))?;
            let q = self.vec1(q, "q")?;
            let (link, d) = (
                read_link(link, "link", self.inner.n())?,
                read_scalar(distance, "distance")?,
            );
            mat_out(
                py,
                self.inner.point_jacobian(&q, link, d).py()?,
                3,
                self.inner.n(),
            )
        })
    }

    #[doc = doc!(PlanarArm.contact_torque)]
    #[pyo3(signature = (q, link, distance, force, **kwargs))]
    fn contact_torque<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: &Bound<'py, PyAny>,
        distance: &Bound<'py, PyAny>,
        force: &Bound<'py, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::entry::guard("PlanarArm.contact_torque", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("contact_torque"))?;
            let q = self.vec1(q, "q")?;
            let (link, d) = (
                read_link(link, "link", self.inner.n())?,
                read_scalar(distance, "distance")?,
            );
            let mut f = [0.0; 2];
            crate::conv::read_vec_into(force, "force", &mut f)?;
            Ok(vec_out(
                py,
                &self.inner.contact_torque(&q, link, d, f).py()?,
            ))
        })
    }

    #[doc = doc!(PlanarArm.kinetic_energy)]
    #[pyo3(signature = (q, qd, **kwargs))]
    fn kinetic_energy(
        &self,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<f64> {
        crate::entry::guard("PlanarArm.kinetic_energy", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("kinetic_energy"))?;
            let (q, qd) = (self.vec1(q, "q")?, self.vec1(qd, "qd")?);
            self.inner.kinetic_energy(&q, &qd).py()
        })
    }

    #[doc = doc!(PlanarArm.potential_energy)]
    #[pyo3(signature = (q, **kwargs))]
    fn potential_energy(
        &self,
        q: &Bound<'_, PyAny>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<f64> {
        crate::entry::guard("PlanarArm.potential_energy", || {
            crate::entry::reject_unknown(kwargs, "PlanarArm", Some("potential_energy"))?;
            let q = self.vec1(q, "q")?;
            self.inner.potential_energy(&q).py()
        })
    }

    fn __repr__(&self) -> String {
        let drives = match self.inner.drives() {
            Some(d) => format!(
                ", rotor_inertia={:?}, gear_ratio={:?}",
                d.rotor_inertia, d.gear_ratio
            ),
            None => String::new(),
        };
        format!(
            "PlanarArm(lengths={:?}, masses={:?}, com={:?}, inertias={:?}, gravity={:?}{drives})",
            self.inner.lengths(),
            self.inner.masses(),
            self.inner.com(),
            self.inner.inertias(),
            self.inner.gravity()
        )
    }

    /// Equal parameters (False for anything that is not a PlanarArm).
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyPlanarArm>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    #[doc = doc!(PlanarArm.__reduce__)]
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let a = &slf.get().inner;
        let args = (
            a.lengths().to_vec(),
            a.masses().to_vec(),
            a.com().to_vec(),
            a.inertias().to_vec(),
            a.gravity(),
            a.rotor_inertia().map(<[f64]>::to_vec),
            a.gear_ratio().map(<[f64]>::to_vec),
        )
            .into_pyobject(py)?
            .into_any();
        Ok((slf.get_type().into_any(), args))
    }

    #[doc = doc!(PlanarArm.__copy__)]
    fn __copy__(slf: &Bound<'_, Self>) -> Py<Self> {
        slf.clone().unbind()
    }

    #[doc = doc!(PlanarArm.__deepcopy__)]
    fn __deepcopy__(slf: &Bound<'_, Self>, memo: &Bound<'_, PyAny>) -> Py<Self> {
        let _ = memo;
        slf.clone().unbind()
    }
}
