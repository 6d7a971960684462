//! `PhriObserver`: the momentum observer on its own, for a loop that runs its own controller.

use phri_core::MomentumObserver;

use crate::abi::{
    Header, Object, Output, PhriStatus, check_n, create, destroy, get, optional_output, with_mut,
    with_ref,
};
use crate::arm::PhriArm;
use crate::types::PhriPerJoint;

/// An opaque momentum-observer handle (see `phri_observer_new`).
#[repr(C)]
pub struct PhriObserver {
    header: Header,
    n: usize,
    inner: MomentumObserver,
}

impl Object for PhriObserver {
    const TAG: u64 = u64::from_le_bytes(*b"phriOBS1");
    const NAME: &'static str = "PhriObserver";
}

/// Creates a momentum observer for `arm` (copied) with gain K_I (1/s; one value or one per
/// joint; the default when `gain.len` is 0) and period `dt` (s), and stores it in `*out`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_observer_new(
    arm: *const PhriArm,
    gain: PhriPerJoint,
    dt: f64,
    out: *mut *mut PhriObserver,
) -> PhriStatus {
    unsafe {
        create(out, || {
            let arm = &get(arm)?.inner;
            let gain = match gain.read("gain", arm.n())? {
                Some(g) => g,
                // The default is the controller's: resolved by the core for this arm.
                None => {
                    phri_core::defaults::ControllerOptions::default()
                        .resolve(arm)?
                        .observer_gain
                }
            };
            Ok(PhriObserver {
                header: Header::new::<PhriObserver>(),
                n: arm.n(),
                inner: MomentumObserver::try_new(arm, &gain, dt)?,
            })
        })
    }
}

/// Destroys the observer in `*observer` and sets `*observer` to NULL (NULL: nothing).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_observer_destroy(observer: *mut *mut PhriObserver) {
    unsafe { destroy(observer) }
}

/// The number of links (the length of every state array).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_observer_n(
    observer: *const PhriObserver,
    n: *mut usize,
) -> PhriStatus {
    unsafe {
        with_ref(observer, |x| {
            *crate::abi::place(n, "n")? = x.n;
            Ok(())
        })
    }
}

/// Starts the observer at the state q (rad), qd (rad/s), each of `n` values: r = 0.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_observer_reset(
    observer: *mut PhriObserver,
    q: *const f64,
    qd: *const f64,
    n: usize,
) -> PhriStatus {
    unsafe {
        with_mut(observer, |o| {
            check_n("n", n, o.n)?;
            let (q, qd) = (
                crate::abi::input(q, n, "q")?,
                crate::abi::input(qd, n, "qd")?,
            );
            o.inner.reset(q, qd)?;
            Ok(())
        })
    }
}

/// One update with the new measurement q (rad), qd (rad/s) and `tau` (N·m), the torque
/// applied over the period that just ended, each of `n` values; writes the residual r (N·m,
/// `n` values) to `r` unless it is NULL. An observer never reset is started at this state
/// (r = 0). A state finite but so far outside the model's range that the residual would
/// overflow (say |qd| = 1e200) returns `PHRI_STATUS_DOMAIN` and changes nothing (the core
/// refuses it). Allocation-free.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_observer_update(
    observer: *mut PhriObserver,
    q: *const f64,
    qd: *const f64,
    tau: *const f64,
    n: usize,
    r: *mut f64,
) -> PhriStatus {
    unsafe {
        with_mut(observer, |o| {
            check_n("n", n, o.n)?;
            let q = crate::abi::input(q, n, "q")?;
            let qd = crate::abi::input(qd, n, "qd")?;
            let tau = crate::abi::input(tau, n, "tau")?;
            let out = optional_output(r, n, "r")?;
            let res = o.inner.update(q, qd, tau)?;
            if let Some(out) = out {
                out.write(res);
            }
            Ok(())
        })
    }
}

/// The current residual r (N·m, `n` values).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_observer_residual(
    observer: *const PhriObserver,
    r: *mut f64,
    n: usize,
) -> PhriStatus {
    unsafe {
        with_ref(observer, |o| {
            check_n("n", n, o.n)?;
            Output::new(r, n, "r")?.write(o.inner.residual());
            Ok(())
        })
    }
}
