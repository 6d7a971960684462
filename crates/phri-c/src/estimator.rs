//! `PhriEstimator`: the contact force and point estimator on its own, fed a residual and the
//! colliding link.

use phri_core::defaults::ControllerOptions;
use phri_core::{ContactEstimator, EstimatorConfig, EstimatorMethod};

use crate::abi::{
    Header, Object, PhriStatus, check_n, create, destroy, get, input, place, read, with_mut,
    with_ref,
};
use crate::arm::PhriArm;
use crate::types::{PhriEstimate, PhriScalar, decode};

/// The estimator's settings; every field left zero takes phri's default (those of the
/// controller's estimator).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PhriEstimatorOptions {
    /// A `PhriEstimatorMethod`.
    pub method: i32,
    /// Adaptive contact-point gain k_a (1/s).
    pub gain: PhriScalar,
    /// Period (s).
    pub dt: PhriScalar,
    /// Below this contact force (N) the point is held.
    pub min_force: PhriScalar,
    /// Starting guess of the adaptive point (m along the link); default mid-link.
    pub initial_distance: PhriScalar,
}

impl PhriEstimatorOptions {
    const DEFAULT: Self = Self {
        method: 0,
        gain: PhriScalar::NONE,
        dt: PhriScalar::NONE,
        min_force: PhriScalar::NONE,
        initial_distance: PhriScalar::NONE,
    };
}

/// An opaque contact-estimator handle (see `phri_estimator_new`).
#[repr(C)]
pub struct PhriEstimator {
    header: Header,
    n: usize,
    inner: ContactEstimator,
}

impl Object for PhriEstimator {
    const TAG: u64 = u64::from_le_bytes(*b"phriEST1");
    const NAME: &'static str = "PhriEstimator";
}

/// Every estimator setting at its default (all fields zero).
#[unsafe(no_mangle)]
pub extern "C" fn phri_estimator_options_default() -> PhriEstimatorOptions {
    PhriEstimatorOptions::DEFAULT
}

/// Creates a contact estimator for `arm` (copied) with `options` (NULL: every default), and
/// stores it in `*out`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_estimator_new(
    arm: *const PhriArm,
    options: *const PhriEstimatorOptions,
    out: *mut *mut PhriEstimator,
) -> PhriStatus {
    unsafe {
        create(out, || {
            let arm = &get(arm)?.inner;
            let o = if options.is_null() {
                PhriEstimatorOptions::DEFAULT
            } else {
                read(options, "options")?
            };
            let method = decode(
                "method",
                o.method,
                &[EstimatorMethod::Adaptive, EstimatorMethod::Direct],
                "PHRI_ESTIMATOR_METHOD_DEFAULT (0), PHRI_ESTIMATOR_METHOD_ADAPTIVE (1) or \
                 PHRI_ESTIMATOR_METHOD_DIRECT (2)",
            )?;
            // The defaults are the controller's estimator settings, resolved by the core.
            let base = ControllerOptions::default().resolve(arm)?.estimator;
            let cfg = EstimatorConfig::try_new(
                method.unwrap_or(base.method),
                o.gain.get().unwrap_or(base.gain),
                o.dt.get().unwrap_or(base.dt),
                o.min_force.get().unwrap_or(base.min_force),
                o.initial_distance.get().or(base.initial_distance),
            )?;
            Ok(PhriEstimator {
                header: Header::new::<PhriEstimator>(),
                n: arm.n(),
                inner: ContactEstimator::try_new(arm, cfg)?,
            })
        })
    }
}

/// Destroys the estimator in `*estimator` and sets `*estimator` to NULL (NULL: nothing).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_estimator_destroy(estimator: *mut *mut PhriEstimator) {
    unsafe { destroy(estimator) }
}

/// The number of links (the length of every state array).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_estimator_n(
    estimator: *const PhriEstimator,
    n: *mut usize,
) -> PhriStatus {
    unsafe {
        with_ref(estimator, |x| {
            *crate::abi::place(n, "n")? = x.n;
            Ok(())
        })
    }
}

/// Forgets the contact: the next update starts the adaptive point afresh.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_estimator_reset(estimator: *mut PhriEstimator) -> PhriStatus {
    unsafe {
        with_mut(estimator, |e| {
            e.inner.reset();
            Ok(())
        })
    }
}

/// One update from the state q (rad) and a residual r (N·m), each of `n` values, and the
/// colliding link (−1: no contact); writes the estimate to `out`. Its numbers are always
/// finite: a residual finite but so far outside the model's range that the estimate would
/// overflow gives the status `PHRI_ESTIMATE_STATUS_NON_FINITE` (zeros, not valid) and the
/// adaptive point is forgotten. Allocation-free.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_estimator_update(
    estimator: *mut PhriEstimator,
    q: *const f64,
    r: *const f64,
    n: usize,
    link: i64,
    out: *mut PhriEstimate,
) -> PhriStatus {
    unsafe {
        with_mut(estimator, |e| {
            check_n("n", n, e.n)?;
            let (q, r) = (input(q, n, "q")?, input(r, n, "r")?);
            let out = place(out, "out")?;
            let link = (link != -1).then_some(link);
            let est = e.inner.update(q, r, link)?;
            *out = PhriEstimate::from(&est);
            Ok(())
        })
    }
}
