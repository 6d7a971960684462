//! `phri.PlanarArm`: the model and its dynamics terms.

use numpy::{PyArray1, PyArray2};
use phri_core::PlanarArm;
use pyo3::prelude::*;

use crate::conv::{mat_out, read_link, read_scalar, read_vec, vec_out};
use crate::errors::IntoPyResult;

/// A planar serial arm of n revolute joints (`docs/dynamics.md`). SI units; link indices are 0-based.
#[pyclass(name = "PlanarArm", module = "phri._core", frozen)]
#[derive(Clone)]
pub struct PyPlanarArm {
    pub inner: PlanarArm,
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
    /// the centre of mass), each of length n; gravity (m/s², along −y; 0 = horizontal plane).
    #[new]
    #[pyo3(signature = (lengths, masses, com, inertias, gravity = None))]
    fn new(
        lengths: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        com: &Bound<'_, PyAny>,
        inertias: &Bound<'_, PyAny>,
        gravity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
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
        Ok(Self { inner })
    }

    /// The paper's robot (`docs/simulation.md`): uniform rods l = (0.5, 0.4) m, m = (8, 3) kg, horizontal plane.
    #[staticmethod]
    fn default() -> Self {
        Self {
            inner: PlanarArm::default_robot(),
        }
    }

    /// Uniform rods: com = l/2, I = m l²/12.
    #[staticmethod]
    #[pyo3(signature = (lengths, masses, gravity = None))]
    fn uniform_rods(
        lengths: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        gravity: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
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
    }

    /// Number of links (= joints).
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    /// Link lengths (m).
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.lengths())
    }
    /// Link masses (kg).
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.masses())
    }
    /// Centre-of-mass distance along each link from its joint (m).
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.com())
    }
    /// Inertia of each link about its centre of mass (kg·m²).
    #[getter]
    fn inertias<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec_out(py, self.inner.inertias())
    }
    /// Gravity along −y of the base frame (m/s²).
    #[getter]
    fn gravity(&self) -> f64 {
        self.inner.gravity()
    }

    /// M(q), shape (n, n), kg·m².
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.vec1(q, "q")?;
        let n = self.inner.n();
        mat_out(py, self.inner.mass_matrix(&q).py()?, n, n)
    }

    /// C(q, qd) in the Christoffel form (Ṁ = C + Cᵀ), shape (n, n), kg·m²/s.
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, qd) = (self.vec1(q, "q")?, self.vec1(qd, "qd")?);
        let n = self.inner.n();
        mat_out(py, self.inner.coriolis_matrix(&q, &qd).py()?, n, n)
    }

    /// g(q) = ∂U/∂q, shape (n,), N·m.
    fn gravity_torque<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.vec1(q, "q")?;
        Ok(vec_out(py, &self.inner.gravity_torque(&q).py()?))
    }

    /// tau = M qdd + C qd + g, shape (n,), N·m.
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, qd, qdd) = (
            self.vec1(q, "q")?,
            self.vec1(qd, "qd")?,
            self.vec1(qdd, "qdd")?,
        );
        Ok(vec_out(
            py,
            &self.inner.inverse_dynamics(&q, &qd, &qdd).py()?,
        ))
    }

    /// qdd = M⁻¹ (tau − C qd − g), shape (n,), rad/s².
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, qd, tau) = (
            self.vec1(q, "q")?,
            self.vec1(qd, "qd")?,
            self.vec1(tau, "tau")?,
        );
        Ok(vec_out(
            py,
            &self.inner.forward_dynamics(&q, &qd, &tau).py()?,
        ))
    }

    /// Positions of the base, each joint and the tip, shape (n + 1, 2), m.
    fn joint_positions<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.vec1(q, "q")?;
        let pts = self.inner.joint_positions(&q).py()?;
        let rows = pts.len();
        mat_out(py, pts.into_iter().flatten().collect(), rows, 2)
    }

    /// Jacobian of the point at `distance` (m) on `link`, shape (3, n), rows (vx, vy, omega_z).
    fn point_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: &Bound<'py, PyAny>,
        distance: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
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
    }

    /// Joint torques J[:2]ᵀ F (N·m) of a base-frame force F (N) at `distance` (m) on `link`.
    fn contact_torque<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: &Bound<'py, PyAny>,
        distance: &Bound<'py, PyAny>,
        force: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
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
    }

    /// Kinetic energy ½ qdᵀ M qd (J).
    fn kinetic_energy(&self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (q, qd) = (self.vec1(q, "q")?, self.vec1(qd, "qd")?);
        self.inner.kinetic_energy(&q, &qd).py()
    }

    /// Potential energy Σ m_k g0 y_com,k (J).
    fn potential_energy(&self, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        let q = self.vec1(q, "q")?;
        self.inner.potential_energy(&q).py()
    }

    fn __repr__(&self) -> String {
        format!(
            "PlanarArm(lengths={:?}, masses={:?}, com={:?}, inertias={:?}, gravity={:?})",
            self.inner.lengths(),
            self.inner.masses(),
            self.inner.com(),
            self.inner.inertias(),
            self.inner.gravity()
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyPlanarArm>()
            .map(|o| o.get().inner == self.inner)
            .unwrap_or(false)
    }

    /// Pickling (so arms travel to worker processes): rebuilt from its parameters.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let py = slf.py();
        let a = &slf.get().inner;
        let args = (
            a.lengths().to_vec(),
            a.masses().to_vec(),
            a.com().to_vec(),
            a.inertias().to_vec(),
            a.gravity(),
        )
            .into_pyobject(py)?
            .into_any();
        Ok((slf.get_type().into_any(), args))
    }
}
