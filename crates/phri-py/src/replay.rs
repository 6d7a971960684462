//! `phri.replay_contact`: detection, isolation and the contact estimate over a whole log.

use numpy::PyArray1;
use phri_core::{
    CollisionDetector, ContactEstimator, DetectorConfig, EstimateStatus, EstimatorConfig,
    EstimatorMethod,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arm::PyPlanarArm;
use crate::conv::{mat_out, read_per_joint, read_rows};
use crate::errors::IntoPyResult;

#[doc = doc!(replay_contact)]
#[pyfunction]
#[pyo3(signature = (
    arm, q, r, *, threshold, release = None, norm_threshold = None, norm_release = None,
    contact_threshold = None, threshold_velocity_gain = None, qd = None,
    dt = phri_core::defaults::DT, estimator = "adaptive".to_owned(),
    estimator_gain = phri_core::defaults::ESTIMATOR_GAIN,
    min_force = phri_core::defaults::MIN_FORCE, initial_distance = None, **kwargs
))]
#[pyo3(text_signature = None)]
#[allow(clippy::too_many_arguments)]
pub fn replay_contact<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::conv::args::arm)] arm: PyRef<'_, PyPlanarArm>,
    q: &Bound<'py, PyAny>,
    r: &Bound<'py, PyAny>,
    threshold: &Bound<'py, PyAny>,
    release: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::conv::args::norm_threshold)] norm_threshold: Option<f64>,
    #[pyo3(from_py_with = crate::conv::args::norm_release)] norm_release: Option<f64>,
    contact_threshold: Option<&Bound<'py, PyAny>>,
    threshold_velocity_gain: Option<&Bound<'py, PyAny>>,
    qd: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::conv::args::dt)] dt: f64,
    #[pyo3(from_py_with = crate::conv::args::estimator)] estimator: String,
    #[pyo3(from_py_with = crate::conv::args::estimator_gain)] estimator_gain: f64,
    #[pyo3(from_py_with = crate::conv::args::min_force)] min_force: f64,
    #[pyo3(from_py_with = crate::conv::args::initial_distance)] initial_distance: Option<f64>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    crate::entry::guard("replay_contact", || {
        crate::entry::reject_unknown(kwargs, "replay_contact", None)?;
        let model = arm.inner.clone();
        let n = model.n();
        let joints = |o: Option<&Bound<'py, PyAny>>, name: &'static str| {
            o.filter(|v| !v.is_none())
                .map(|v| read_per_joint(v, name, n))
                .transpose()
        };
        let threshold = read_per_joint(threshold, "threshold", n)?;
        let release = joints(release, "release")?;
        if norm_release.is_some() && norm_threshold.is_none() {
            return Err(crate::errors::arg_error(
                "norm_release",
                "norm_release: given without norm_threshold".to_owned(),
            ));
        }
        let mut cfg = DetectorConfig::try_new(
            n,
            &threshold,
            release.as_deref(),
            norm_threshold.map(|t| (t, norm_release)),
        )
        .py()?;
        if let Some(c) = joints(contact_threshold, "contact_threshold")? {
            cfg = cfg.with_contact_level(&c).py()?;
        }
        if let Some(g) = joints(threshold_velocity_gain, "threshold_velocity_gain")? {
            cfg = cfg.with_velocity_gain(&g).py()?;
        }
        let method = EstimatorMethod::parse(&estimator).map_err(|_| {
            crate::errors::arg_error(
                "estimator",
                format!("estimator: expected \"direct\" or \"adaptive\", got {estimator:?}"),
            )
        })?;
        // The estimator names its gain `gain`; here it is `estimator_gain`.
        phri_core::check_positive_scalar("estimator_gain", estimator_gain).py()?;
        let est_cfg =
            EstimatorConfig::try_new(method, estimator_gain, dt, min_force, initial_distance)
                .map_err(|e| {
                    let text = e.to_string();
                    match e.arg() {
                        Some("gain") => crate::errors::raise::<crate::errors::DomainError>(
                            format!("estimator_gain{}", &text["gain".len()..]),
                            crate::errors::Blame {
                                arg: Some("estimator_gain".to_owned()),
                                index: e.index(),
                                value: e.value(),
                            },
                        ),
                        _ => crate::errors::to_py_err(e),
                    }
                })?;
        let mut det = CollisionDetector::try_new(cfg, dt).py()?;
        let mut est = ContactEstimator::try_new(&model, est_cfg).py()?;
        let (q, steps) = read_rows(q, "q", n)?;
        let (r, r_steps) = read_rows(r, "r", n)?;
        let qd = match qd {
            Some(v) if !v.is_none() => Some(read_rows(v, "qd", n)?),
            _ => None,
        };
        for (name, rows) in [("r", r_steps)]
            .into_iter()
            .chain(qd.as_ref().map(|(_, k)| ("qd", *k)))
        {
            if rows != steps {
                return Err(crate::errors::shape_error(
                    name,
                    format!("{name}: expected {steps} rows (the rows of q), got {rows}"),
                ));
            }
        }
        let rep = py
            .detach(|| {
                phri_core::replay_contact(
                    &model,
                    &mut det,
                    &mut est,
                    &q,
                    &r,
                    qd.as_ref().map(|(v, _)| v.as_slice()),
                )
            })
            .py()?;
        let d = PyDict::new(py);
        d.set_item("active", PyArray1::from_vec(py, rep.active))?;
        d.set_item("contact", PyArray1::from_vec(py, rep.contact))?;
        d.set_item("link", PyArray1::from_vec(py, rep.link))?;
        d.set_item("onset_link", PyArray1::from_vec(py, rep.onset_link))?;
        d.set_item("confirmed_link", PyArray1::from_vec(py, rep.confirmed_link))?;
        d.set_item("est_force", mat_out(py, rep.force, steps, 2)?)?;
        d.set_item("est_normal_force", PyArray1::from_vec(py, rep.normal_force))?;
        d.set_item("est_distance", PyArray1::from_vec(py, rep.distance))?;
        d.set_item("est_point", mat_out(py, rep.point, steps, 2)?)?;
        d.set_item("est_moment", PyArray1::from_vec(py, rep.moment))?;
        d.set_item("est_valid", PyArray1::from_vec(py, rep.valid))?;
        let status: Vec<i64> = rep.status.iter().map(|&c| i64::from(c)).collect();
        d.set_item("est_status", PyArray1::from_vec(py, status))?;
        debug_assert!(
            rep.status
                .iter()
                .all(|&c| (c as usize) < EstimateStatus::ALL.len())
        );
        Ok(d)
    })
}
