//! `PhriPlant`: the exact-model plant (RK4 or semi-implicit Euler over one period, torque held
//! over the period, an optional force at a point of a link), for testing a control loop
//! against the model the controller assumes.

use phri_core::{Integrator, Plant, PointForce};

use crate::abi::{
    Header, Object, Output, PhriStatus, check_n, create, destroy, get, input, place, with_mut,
    with_ref,
};
use crate::arm::PhriArm;
use crate::types::{PhriPointForce, decode};

/// An opaque plant handle (see `phri_plant_new`).
#[repr(C)]
pub struct PhriPlant {
    header: Header,
    n: usize,
    inner: Plant,
}

impl Object for PhriPlant {
    const TAG: u64 = u64::from_le_bytes(*b"phriPLT1");
    const NAME: &'static str = "PhriPlant";
}

/// Creates a plant for `arm` (copied) stepping `dt` seconds per call with `integrator` (a
/// `PhriIntegrator`), at rest at q = 0, and stores it in `*out`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_plant_new(
    arm: *const PhriArm,
    dt: f64,
    integrator: i32,
    out: *mut *mut PhriPlant,
) -> PhriStatus {
    unsafe {
        create(out, || {
            let arm = &get(arm)?.inner;
            let integrator = decode(
                "integrator",
                integrator,
                &[Integrator::Rk4, Integrator::SemiImplicitEuler],
                "PHRI_INTEGRATOR_DEFAULT (0), PHRI_INTEGRATOR_RK4 (1) or PHRI_INTEGRATOR_EULER (2)",
            )?
            .unwrap_or_default();
            Ok(PhriPlant {
                header: Header::new::<PhriPlant>(),
                n: arm.n(),
                inner: Plant::with_integrator(arm, dt, integrator)?,
            })
        })
    }
}

/// Destroys the plant in `*plant` and sets `*plant` to NULL (NULL: nothing).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_plant_destroy(plant: *mut *mut PhriPlant) {
    unsafe { destroy(plant) }
}

/// The number of links (the length of every state array).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_plant_n(plant: *const PhriPlant, n: *mut usize) -> PhriStatus {
    unsafe {
        with_ref(plant, |x| {
            *crate::abi::place(n, "n")? = x.n;
            Ok(())
        })
    }
}

/// Sets the state q (rad), qd (rad/s), each of `n` values, and resets the plant's clock.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_plant_set_state(
    plant: *mut PhriPlant,
    q: *const f64,
    qd: *const f64,
    n: usize,
) -> PhriStatus {
    unsafe {
        with_mut(plant, |p| {
            check_n("n", n, p.n)?;
            let (q, qd) = (input(q, n, "q")?, input(qd, n, "qd")?);
            Ok(p.inner.set_state(q, qd)?)
        })
    }
}

/// Advances one period with the torque `tau` (N·m, `n` values, held over the period) and,
/// when `force` is not NULL, that force at its point (its joint torque is re-evaluated at
/// every integration stage, as the point moves with the link). On error the state is
/// unchanged. Allocation-free.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_plant_step(
    plant: *mut PhriPlant,
    tau: *const f64,
    n: usize,
    force: *const PhriPointForce,
) -> PhriStatus {
    unsafe {
        with_mut(plant, |p| {
            check_n("n", n, p.n)?;
            let tau = input(tau, n, "tau")?;
            let force = if force.is_null() {
                None
            } else {
                let f = crate::abi::read(force, "force")?;
                Some(PointForce::try_new(
                    p.inner.arm(),
                    f.link,
                    f.distance,
                    f.force,
                )?)
            };
            Ok(p.inner.step(tau, force.as_ref())?)
        })
    }
}

/// The state: q (rad) and qd (rad/s), each `n` values; either pointer may be NULL.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_plant_state(
    plant: *const PhriPlant,
    q: *mut f64,
    qd: *mut f64,
    n: usize,
) -> PhriStatus {
    unsafe {
        with_ref(plant, |p| {
            check_n("n", n, p.n)?;
            let q = crate::abi::optional_output(q, n, "q")?;
            let qd = crate::abi::optional_output(qd, n, "qd")?;
            if let Some(o) = q {
                o.write(p.inner.q());
            }
            if let Some(o) = qd {
                o.write(p.inner.qd());
            }
            Ok(())
        })
    }
}

/// The joint torque (N·m, `n` values) the external force produced at the start of the last
/// step: the true contact torque J(q)ᵀF.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_plant_external_torque(
    plant: *const PhriPlant,
    out: *mut f64,
    n: usize,
) -> PhriStatus {
    unsafe {
        with_ref(plant, |p| {
            check_n("n", n, p.n)?;
            Output::new(out, n, "out")?.write_finite(p.inner.external_torque(), "out")
        })
    }
}

/// Simulated time since the last `phri_plant_set_state` (s).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_plant_time(plant: *const PhriPlant, t: *mut f64) -> PhriStatus {
    unsafe {
        with_ref(plant, |p| {
            *place(t, "t")? = p.inner.time();
            Ok(())
        })
    }
}
