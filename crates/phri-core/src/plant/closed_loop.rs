//! The controller in closed loop with the exact plant for N steps, every signal logged.
//!
//! Tick k (t = k·dt): the controller reads the plant's exact state, commands a torque, and the
//! plant integrates one period under that torque and the contact force of period k. This is
//! what benchmarks and property tests hammer, so the loop itself allocates nothing (the log is
//! sized up front) and runs the code compiled for the arm's size, chosen once per call.

use crate::controller::{Controller, ControllerCore, SizedController};
use crate::error::{Error, Result, check_finite, try_capacity};
use crate::estimation::ContactEstimate;
use crate::model::Model;
use crate::model::specialise::{each_size_pair, size_mismatch};
use crate::plant::{Plant, PlantCore, PointForce, SizedPlant};

/// The contact force applied to the plant during the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactInput<'a> {
    /// Free motion.
    None,
    /// A constant force at a point, on for `t_on ≤ t < t_off` (s).
    Window {
        force: PointForce,
        t_on: f64,
        t_off: f64,
    },
    /// A force per period (T×2 row-major, base frame, N) at a fixed point.
    Table {
        link: usize,
        distance: f64,
        forces: &'a [f64],
    },
}

/// Every signal of a closed-loop run, row-major `steps × width` arrays.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClosedLoopLog {
    pub n: usize,
    pub steps: usize,
    /// t (s), steps.
    pub time: Vec<f64>,
    /// q, qd (rad, rad/s) at each tick, steps × n.
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Commanded (saturated) torque of each tick, steps × n.
    pub tau: Vec<f64>,
    /// Momentum and error residuals, steps × n.
    pub r_momentum: Vec<f64>,
    pub r_error: Vec<f64>,
    /// True contact torque `J[:2]ᵀ F` at the start of each period, steps × n.
    pub tau_ext: Vec<f64>,
    /// The reference tracked, steps × n.
    pub q_ref: Vec<f64>,
    /// Collision in progress; isolated link (−1: none).
    pub active: Vec<bool>,
    /// The contact flag (contact level exceeded, or a collision).
    pub contact: Vec<bool>,
    pub link: Vec<i64>,
    /// Estimate: force (steps × 2), normal force, distance, moment, validity.
    pub est_force: Vec<f64>,
    pub est_normal_force: Vec<f64>,
    pub est_distance: Vec<f64>,
    pub est_moment: Vec<f64>,
    pub est_valid: Vec<bool>,
}

impl ClosedLoopLog {
    /// Bytes one recorded tick of an `n`-link run takes in the log.
    pub const fn bytes_per_tick(n: usize) -> usize {
        // time, 7 n-vectors, est_force (2), 3 estimate scalars; link; 3 flags.
        8 * (6 + 7 * n) + 8 + 3
    }

    /// An empty log with room for `steps` ticks, refused (before anything is allocated) above
    /// [`crate::MAX_BUFFER_BYTES`] in all, or when the allocator cannot serve it.
    fn with_capacity(n: usize, steps: usize) -> Result<Self> {
        let per_tick = Self::bytes_per_tick(n);
        match steps.checked_mul(per_tick) {
            Some(total) if total <= crate::error::MAX_BUFFER_BYTES => {}
            total => {
                return Err(Error::TooLarge {
                    arg: "steps",
                    reason: format!(
                        "{steps} recorded ticks need {} bytes of log ({per_tick} per tick), the \
                         limit is {} bytes; record fewer ticks per call, or pass record=False",
                        total.map_or_else(|| "more than 2^64".to_owned(), |t| t.to_string()),
                        crate::error::MAX_BUFFER_BYTES
                    ),
                });
            }
        }
        let v = |w: usize| try_capacity::<f64>("steps", "the log", steps * w);
        Ok(Self {
            n,
            steps: 0,
            time: v(1)?,
            q: v(n)?,
            qd: v(n)?,
            tau: v(n)?,
            r_momentum: v(n)?,
            r_error: v(n)?,
            tau_ext: v(n)?,
            q_ref: v(n)?,
            active: try_capacity("steps", "the log", steps)?,
            contact: try_capacity("steps", "the log", steps)?,
            link: try_capacity("steps", "the log", steps)?,
            est_force: v(2)?,
            est_normal_force: v(1)?,
            est_distance: v(1)?,
            est_moment: v(1)?,
            est_valid: try_capacity("steps", "the log", steps)?,
        })
    }

    fn push_estimate(&mut self, e: &ContactEstimate) {
        self.est_force.extend_from_slice(&e.force);
        self.est_normal_force.push(e.normal_force);
        self.est_distance.push(e.distance);
        self.est_moment.push(e.moment);
        self.est_valid.push(e.is_valid());
    }
}

/// How often (ticks) [`run_closed_loop_interruptible`] asks its caller whether to stop.
pub const INTERRUPT_CHECK_TICKS: usize = 4096;

/// Runs `steps` ticks. With `reset`, the controller first starts over at the plant's state.
/// The controller's and the plant's periods must be equal. With `record = false` only the
/// final state is kept (for benchmarks of the bare loop). A run that fails (bad input, a log
/// too large, a plant state that overflows) changes neither the controller nor the plant.
pub fn run_closed_loop(
    ctl: &mut Controller,
    plant: &mut Plant,
    steps: usize,
    contact: ContactInput<'_>,
    reset: bool,
    record: bool,
) -> Result<ClosedLoopLog> {
    run_closed_loop_interruptible(ctl, plant, steps, contact, reset, record, &mut || false)
}

/// [`run_closed_loop`] that calls `stop` every [`INTERRUPT_CHECK_TICKS`] ticks and, when it
/// returns true, ends with [`Error::Interrupted`]: the controller and the plant are then at the
/// last completed tick (the log is dropped). Any other error leaves both as they were before
/// the call.
pub fn run_closed_loop_interruptible(
    ctl: &mut Controller,
    plant: &mut Plant,
    steps: usize,
    contact: ContactInput<'_>,
    reset: bool,
    record: bool,
    stop: &mut dyn FnMut() -> bool,
) -> Result<ClosedLoopLog> {
    let dt = ctl.config().dt;
    if (plant.dt() - dt).abs() > 1e-12 * dt {
        return Err(Error::Invalid {
            arg: "plant",
            reason: format!(
                "plant dt = {:?} must equal the controller's dt = {:?}",
                plant.dt(),
                dt
            ),
        });
    }
    if ctl.arm().n() != plant.arm().n() {
        return Err(Error::Invalid {
            arg: "plant",
            reason: format!(
                "plant has {} links, the controller {}",
                plant.arm().n(),
                ctl.arm().n()
            ),
        });
    }
    match contact {
        ContactInput::None => {}
        ContactInput::Window { force, t_on, t_off } => {
            PointForce::try_new(plant.arm(), force.link as i64, force.distance, force.force)?;
            check_finite("t_on", &[t_on])?;
            if t_off.is_nan() {
                return Err(Error::NotFinite {
                    arg: crate::error::Arg::new("t_off"),
                    value: t_off,
                });
            }
        }
        ContactInput::Table {
            link,
            distance,
            forces,
        } => {
            plant.arm().check_point(link as i64, distance)?;
            if forces.len() != 2 * steps {
                return Err(Error::Length {
                    arg: "forces",
                    expected: 2 * steps,
                    got: forces.len(),
                });
            }
            crate::error::check_finite_rows("forces", forces, 2)?;
        }
    }
    let n = ctl.arm().n();
    let mut log = ClosedLoopLog::with_capacity(n, if record { steps } else { 0 })?;
    // What a failed run restores (taken once per call: the loop itself allocates nothing).
    let saved = (ctl.core.clone(), plant.core.clone());
    if reset {
        let (q, qd) = (plant.q().to_vec(), plant.qd().to_vec());
        ctl.reset(&q, &qd)?;
    }
    // The plant's first RK stage reuses the kinematics the controller has just computed at
    // the same q only when both describe the same links: the joint origins depend on the
    // lengths, and a controller with a mismatched model (a robustness study) must not move
    // the plant's contact point.
    let share_kinematics = ctl.arm().lengths() == plant.arm().lengths();
    let outcome = each_size_pair!(
        (&mut ctl.core, &mut plant.core),
        (SizedController, SizedPlant),
        (c, p) => match (record, p.is_euler()) {
            (true, true) => run_loop::<_, true, true>(c, p, steps, contact, &mut log, stop, share_kinematics),
            (true, false) => run_loop::<_, true, false>(c, p, steps, contact, &mut log, stop, share_kinematics),
            (false, true) => run_loop::<_, false, true>(c, p, steps, contact, &mut log, stop, share_kinematics),
            (false, false) => run_loop::<_, false, false>(c, p, steps, contact, &mut log, stop, share_kinematics),
        },
        else size_mismatch("plant", n)
    );
    match outcome {
        Ok(()) => Ok(log),
        Err(e @ Error::Interrupted { .. }) => Err(e),
        Err(e) => {
            (ctl.core, plant.core) = saved;
            Err(e)
        }
    }
}

/// The error of a tick after which the plant's state is no longer finite, naming what was
/// applied over that period: the force row, the force, or the controller's torque.
fn diverged(k: usize, contact: &ContactInput<'_>, force_on: bool, dt: f64) -> Error {
    let tail = format!(
        "the plant state became non-finite over this period (too large for dt = {dt:?} s); \
         the controller and the plant are left as they were before the call"
    );
    match contact {
        ContactInput::Table { .. } => Error::Row {
            arg: "forces",
            row: k,
            reason: tail,
        },
        ContactInput::Window { .. } if force_on => Error::Diverged {
            arg: "force",
            reason: format!("at tick {k} {tail}"),
        },
        _ => Error::Diverged {
            arg: "tau",
            reason: format!("the controller's torque at tick {k}: {tail}"),
        },
    }
}

/// The loop itself, for one model, recording every tick or none (`RECORD`) and for the plant's
/// integrator (`EULER`), both chosen once per call: no allocation per tick (the log is sized up
/// front). `stop` is asked between runs of [`INTERRUPT_CHECK_TICKS`] ticks, which themselves
/// test nothing but the plant's refusal.
fn run_loop<M: Model, const RECORD: bool, const EULER: bool>(
    ctl: &mut ControllerCore<M>,
    plant: &mut PlantCore<M>,
    steps: usize,
    contact: ContactInput<'_>,
    log: &mut ClosedLoopLog,
    stop: &mut dyn FnMut() -> bool,
    share_kinematics: bool,
) -> Result<()> {
    let dt = plant.dt();
    let t0 = plant.time();
    let mut start = 0;
    while start < steps {
        if start > 0 && stop() {
            return Err(Error::Interrupted { completed: start });
        }
        let end = steps.min(start + INTERRUPT_CHECK_TICKS);
        for k in start..end {
            tick::<M, RECORD, EULER>(ctl, plant, k, t0, dt, &contact, log, share_kinematics)?;
        }
        start = end;
    }
    Ok(())
}

/// Tick `k` of [`run_loop`].
#[inline(always)]
fn tick<M: Model, const RECORD: bool, const EULER: bool>(
    ctl: &mut ControllerCore<M>,
    plant: &mut PlantCore<M>,
    k: usize,
    t0: f64,
    dt: f64,
    contact: &ContactInput<'_>,
    log: &mut ClosedLoopLog,
    share_kinematics: bool,
) -> Result<()> {
    // The tick's time, formed where it is read (a window, the log).
    let t = || t0 + k as f64 * dt;
    // The controller reads the plant's state in place; the plant then integrates the
    // controller's torque (no copies between them).
    ctl.step(plant.q(), plant.qd());
    let force = match *contact {
        ContactInput::None => None,
        ContactInput::Window { force, t_on, t_off } => {
            let t = t();
            (t >= t_on && t < t_off).then_some(force)
        }
        ContactInput::Table {
            link,
            distance,
            forces,
        } => Some(PointForce {
            link,
            distance,
            force: [forces[2 * k], forces[2 * k + 1]],
        }),
    };
    if RECORD {
        // The state the controller saw and what it did (the log of a run that fails below
        // is dropped with the error).
        log.time.push(t());
        log.q.extend_from_slice(plant.q());
        log.qd.extend_from_slice(plant.qd());
        log.tau.extend_from_slice(ctl.torque());
        log.r_momentum.extend_from_slice(ctl.momentum_residual());
        log.r_error.extend_from_slice(ctl.error_residual());
        log.q_ref.extend_from_slice(ctl.tracked());
        let detector = &ctl.gate.detector;
        log.active.push(detector.is_active());
        log.contact.push(detector.is_contact());
        let link = if detector.is_active() {
            detector.link()
        } else {
            None
        };
        log.link.push(link.map_or(-1, |l| l as i64));
        log.push_estimate(ctl.estimate());
        log.steps += 1;
    }
    // The plant's first stage is at the state the controller has just seen (its
    // kinematics read in place when the two arms have the same links).
    let (tau, kinematics) = ctl.torque_and_kinematics();
    plant
        .step_with::<EULER>(tau, force.as_ref(), share_kinematics.then_some(kinematics))
        .map_err(|e| match e {
            Error::Overflow {
                what: crate::plant::STEP_OVERFLOW,
                ..
            } => diverged(k, contact, force.is_some(), dt),
            other => other,
        })?;
    if RECORD {
        log.tau_ext.extend_from_slice(plant.external_torque());
    }
    Ok(())
}
