//! An exact-model plant: classical RK4 integration of the equations of motion
//! (`docs/dynamics.md`) over one control period, with
//! the commanded torque held constant over the period (zero-order hold) and an optional
//! prescribed external force (base frame, N) at a point on a link. The force's point moves with
//! the link: its joint torque `J(q, link, d)[:2]ᵀ F` is re-evaluated at every RK4 stage.
//!
//! A cheaper [`Integrator::SemiImplicitEuler`] (one dynamics evaluation per period instead of
//! four; first order, symplectic) is available for large sweeps where the plant's own accuracy
//! matters less than speed, and for comparing with other codes that step that way.

use crate::error::{Error, Result, check_finite, check_positive_scalar, try_capacity};
use crate::model::arm::{PlanarArm, SizedModel};
use crate::model::dim::Dim;
use crate::model::dynamics::forward_dynamics;
use crate::model::planar::PlanarModel;
use crate::model::specialise::{each_size, map_size, specialised_enum};
use crate::model::{Model, Vector};

pub(crate) mod closed_loop;

/// A force applied at a fixed distance along a link (frames of `docs/conventions.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PointForce {
    /// 0-based link index.
    pub link: usize,
    /// Distance from joint `link` along the link (m).
    pub distance: f64,
    /// Base-frame force `(Fx, Fy)` (N).
    pub force: [f64; 2],
}

impl PointForce {
    /// Validates a point force against `arm`.
    pub fn try_new(arm: &PlanarArm, link: i64, distance: f64, force: [f64; 2]) -> Result<Self> {
        let link = arm.check_point(link, distance)?;
        check_finite("force", &force)?;
        Ok(Self {
            link,
            distance,
            force,
        })
    }
}

/// How the plant advances one period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Integrator {
    /// Classical fourth-order Runge–Kutta (default): four dynamics evaluations per period.
    #[default]
    Rk4,
    /// `qd ← qd + h qdd(q, qd)`, then `q ← q + h qd`: one evaluation, first order, symplectic.
    SemiImplicitEuler,
}

impl Integrator {
    /// Parses "rk4" or "euler".
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "rk4" => Ok(Self::Rk4),
            "euler" => Ok(Self::SemiImplicitEuler),
            other => Err(Error::Invalid {
                arg: "integrator",
                reason: format!("expected \"rk4\" or \"euler\", got {other:?}"),
            }),
        }
    }
    /// The name `parse` accepts.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rk4 => "rk4",
            Self::SemiImplicitEuler => "euler",
        }
    }
}

/// The plant for one model: state, both workspaces and the stage buffers.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        bound = "M: crate::model::Persist, M::Workspace: crate::model::Persist, Vector<M>: crate::model::Persist, [Vector<M>; 4]: crate::model::Persist"
    )
)]
pub(crate) struct PlantCore<M: Model> {
    model: M,
    dt: f64,
    integrator: Integrator,
    q: Vector<M>,
    qd: Vector<M>,
    time: f64,
    /// The kinematics of the first stage (the start of the period), which later RK4 stages
    /// rotate by their small increment.
    base: M::Workspace,
    /// The kinematics of a later stage.
    ws: M::Workspace,
    // Stage buffers: positions, velocities and their derivatives.
    q_stage: Vector<M>,
    qd_stage: Vector<M>,
    dq_stage: Vector<M>,
    kq: [Vector<M>; 4],
    kv: [Vector<M>; 4],
    tau_total: Vector<M>,
    scratch: Vector<M>,
    /// Joint torque of the external force at the start of the last step (N·m).
    tau_ext: Vector<M>,
}

impl<M: Model> PlantCore<M> {
    pub(crate) fn new(model: M, dt: f64, integrator: Integrator) -> Self {
        let dim = model.dim();
        let z = || dim.vector();
        Self {
            dt,
            integrator,
            q: z(),
            qd: z(),
            time: 0.0,
            base: model.workspace(),
            ws: model.workspace(),
            q_stage: z(),
            qd_stage: z(),
            dq_stage: z(),
            kq: [z(), z(), z(), z()],
            kv: [z(), z(), z(), z()],
            tau_total: z(),
            scratch: z(),
            tau_ext: z(),
            model,
        }
    }

    pub(crate) fn dt(&self) -> f64 {
        self.dt
    }
    pub(crate) fn time(&self) -> f64 {
        self.time
    }
    #[inline(always)]
    pub(crate) fn q(&self) -> &[f64] {
        self.q.as_ref()
    }
    #[inline(always)]
    pub(crate) fn qd(&self) -> &[f64] {
        self.qd.as_ref()
    }
    #[inline(always)]
    pub(crate) fn external_torque(&self) -> &[f64] {
        self.tau_ext.as_ref()
    }

    fn set_state(&mut self, q: &[f64], qd: &[f64]) {
        self.q.as_mut().copy_from_slice(q);
        self.qd.as_mut().copy_from_slice(qd);
        self.time = 0.0;
        self.tau_ext.as_mut().fill(0.0);
    }

    /// One period with torque `tau` (length n, finite) and an optional force (link < n).
    /// Refuses a non-finite result, leaving the state as it was.
    #[inline]
    pub(crate) fn step_unchecked(&mut self, tau: &[f64], force: Option<&PointForce>) -> Result<()> {
        self.step_from(tau, force, None)
    }

    /// [`PlantCore::step_unchecked`] given, in `start`, the kinematics of the current state
    /// (which the controller of a closed loop has just evaluated): the step then reads them
    /// where they are, as the first stage's and the base the later RK4 stages rotate, instead
    /// of evaluating or copying them. The products use `start`'s scratch; its kinematics are
    /// left as they were.
    #[inline]
    pub(crate) fn step_from(
        &mut self,
        tau: &[f64],
        force: Option<&PointForce>,
        start: Option<&mut M::Workspace>,
    ) -> Result<()> {
        if self.is_euler() {
            self.step_with::<true>(tau, force, start)
        } else {
            self.step_with::<false>(tau, force, start)
        }
    }

    /// Whether the plant steps by semi-implicit Euler (else RK4).
    #[inline(always)]
    pub(crate) fn is_euler(&self) -> bool {
        self.integrator == Integrator::SemiImplicitEuler
    }

    /// [`PlantCore::step_from`] compiled for one integrator (`EULER`: semi-implicit Euler, else
    /// RK4; it must be the plant's), for a caller that chooses it once for many steps (the
    /// closed loop): its loop then holds one integrator's code.
    #[inline(always)]
    pub(crate) fn step_with<const EULER: bool>(
        &mut self,
        tau: &[f64],
        force: Option<&PointForce>,
        mut start: Option<&mut M::Workspace>,
    ) -> Result<()> {
        debug_assert_eq!(EULER, self.is_euler());
        let n = self.model.dim().n();
        let h = self.dt;
        if EULER {
            self.derivative_body(tau, force, 0, start, true)?;
            let kv0 = &self.kv[0].as_ref()[..n];
            let (q, qd) = (&mut self.q, &mut self.qd);
            // The next state in local vectors (registers, for a fixed size), written over the
            // state only once it is known to be finite.
            let ok = self.model.dim().with_scratch(
                (&mut self.q_stage, &mut self.qd_stage),
                #[inline(always)]
                |q_next, qd_next| {
                    let (q, qd) = (&mut q.as_mut()[..n], &mut qd.as_mut()[..n]);
                    let (q_next, qd_next) = (&mut q_next[..n], &mut qd_next[..n]);
                    let mut probe = 0.0;
                    for i in 0..n {
                        let v = qd[i] + h * kv0[i];
                        let x = q[i] + h * v;
                        probe += not_finite_probe(v) + not_finite_probe(x);
                        qd_next[i] = v;
                        q_next[i] = x;
                    }
                    let ok = probe == 0.0;
                    if ok {
                        q.copy_from_slice(q_next);
                        qd.copy_from_slice(qd_next);
                    }
                    ok
                },
            );
            if !ok {
                return Err(non_finite_state(tau, force));
            }
            self.time += h;
            return Ok(());
        }
        // Stage s evaluates the derivative at (q + a_s h kq_{s-1}, qd + a_s h kv_{s-1}).
        const A: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
        for s in 0..4 {
            {
                let (q, qd) = (&self.q.as_ref()[..n], &self.qd.as_ref()[..n]);
                let dq_stage = &mut self.dq_stage.as_mut()[..n];
                let q_stage = &mut self.q_stage.as_mut()[..n];
                let qd_stage = &mut self.qd_stage.as_mut()[..n];
                for i in 0..n {
                    let (dq, dv) = if s == 0 {
                        (0.0, 0.0)
                    } else {
                        (self.kq[s - 1].as_ref()[i], self.kv[s - 1].as_ref()[i])
                    };
                    dq_stage[i] = A[s] * h * dq;
                    q_stage[i] = q[i] + dq_stage[i];
                    qd_stage[i] = qd[i] + A[s] * h * dv;
                }
            }
            self.derivative(tau, force, s, start.as_deref_mut())?;
        }
        // h/6 once (a multiplication in the update instead of a division, on the path from
        // the last stage to the next tick).
        let h_sixth = h / 6.0;
        let [kq0, kq1, kq2, kq3] = &self.kq;
        let [kv0, kv1, kv2, kv3] = &self.kv;
        let (kq0, kq1, kq2, kq3) = (
            &kq0.as_ref()[..n],
            &kq1.as_ref()[..n],
            &kq2.as_ref()[..n],
            &kq3.as_ref()[..n],
        );
        let (kv0, kv1, kv2, kv3) = (
            &kv0.as_ref()[..n],
            &kv1.as_ref()[..n],
            &kv2.as_ref()[..n],
            &kv3.as_ref()[..n],
        );
        let (q, qd) = (&mut self.q, &mut self.qd);
        // As the Euler step: the next state in local vectors, written over the state once it
        // is known to be finite.
        let next_ok = self.model.dim().with_scratch(
            (&mut self.q_stage, &mut self.qd_stage),
            #[inline(always)]
            |q_next, qd_next| {
                let (q, qd) = (&mut q.as_mut()[..n], &mut qd.as_mut()[..n]);
                let (q_next, qd_next) = (&mut q_next[..n], &mut qd_next[..n]);
                let mut probe = 0.0;
                for i in 0..n {
                    let dq = kq0[i] + 2.0 * kq1[i] + 2.0 * kq2[i] + kq3[i];
                    let dv = kv0[i] + 2.0 * kv1[i] + 2.0 * kv2[i] + kv3[i];
                    let (qn, vn) = (q[i] + h_sixth * dq, qd[i] + h_sixth * dv);
                    probe += not_finite_probe(qn) + not_finite_probe(vn);
                    q_next[i] = qn;
                    qd_next[i] = vn;
                }
                let ok = probe == 0.0;
                if ok {
                    q.copy_from_slice(q_next);
                    qd.copy_from_slice(qd_next);
                }
                ok
            },
        );
        if !next_ok {
            return Err(non_finite_state(tau, force));
        }
        self.time += h;
        Ok(())
    }

    /// Stage derivative at (q_stage, qd_stage) into `kq[s]`, `kv[s]`; `start`: the kinematics of
    /// the first stage when the caller has them. One out-of-line copy for the four RK4 stages
    /// (measured: inlined four times, the RK4 step is ~10 % slower).
    #[inline(never)]
    fn derivative(
        &mut self,
        tau: &[f64],
        force: Option<&PointForce>,
        s: usize,
        start: Option<&mut M::Workspace>,
    ) -> Result<()> {
        self.derivative_body(tau, force, s, start, false)
    }

    /// [`PlantCore::derivative`], inlined into the Euler step (its only evaluation);
    /// `at_state`: evaluate at (q, qd) itself rather than at the stage buffers.
    #[inline(always)]
    fn derivative_body(
        &mut self,
        tau: &[f64],
        force: Option<&PointForce>,
        s: usize,
        start: Option<&mut M::Workspace>,
        at_state: bool,
    ) -> Result<()> {
        let n = self.model.dim().n();
        let Self {
            model,
            q,
            qd,
            base,
            ws,
            q_stage,
            qd_stage,
            dq_stage,
            kq,
            kv,
            tau_total,
            scratch,
            tau_ext,
            ..
        } = self;
        let (q_stage, qd_stage) = if at_state {
            (q.as_ref(), qd.as_ref())
        } else {
            (q_stage.as_ref(), qd_stage.as_ref())
        };
        // Once per stage: the contact force and the dynamics share the kinematics. Later RK4
        // stages rotate the first stage's angles by their small increment (no trigonometry).
        // The first stage is at the state itself (q + 0·h·k: the same angles to the bit), whose
        // kinematics are the caller's when it has them.
        let base = match start {
            Some(kinematics) => kinematics,
            None => {
                if s == 0 {
                    model.update_kinematics(q_stage, base);
                }
                base
            }
        };
        let ws = if s == 0 {
            base
        } else {
            model.update_kinematics_near(q.as_ref(), base, dq_stage.as_ref(), ws);
            ws
        };
        if !at_state {
            kq[s].as_mut().copy_from_slice(qd_stage);
        }
        let kv = kv[s].as_mut();
        let result = model.dim().with_scratch(
            (tau_total, scratch),
            #[inline(always)]
            |tau_total, scratch| {
                tau_total.copy_from_slice(&tau[..n]);
                if let Some(f) = force {
                    let p = model.point_on_link(ws, f.link, f.distance);
                    if s == 0 {
                        // The contact torque at the start of the period, reported and applied
                        // (built in the local scratch, which the dynamics reuse after).
                        scratch.fill(0.0);
                        model.add_point_force_torque(ws, f.link, p, f.force, scratch);
                        tau_ext.as_mut().copy_from_slice(scratch);
                        for (t, e) in tau_total.iter_mut().zip(&*scratch) {
                            *t += e;
                        }
                    } else {
                        model.add_point_force_torque(ws, f.link, p, f.force, tau_total);
                    }
                } else if s == 0 {
                    tau_ext.as_mut().fill(0.0);
                }
                forward_dynamics(&*model, q_stage, qd_stage, tau_total, ws, scratch, kv)
            },
        );
        // An intermediate RK stage can overflow before the final state does (the state itself
        // is always finite). Such a stage either makes the mass matrix of its infinite angles
        // look singular, refused here as the overflow it is, or gives a non-finite derivative
        // that the final state's check refuses: no test of the stage on the path of a normal
        // step.
        if result.is_err()
            && !(q_stage.iter().all(|v| v.is_finite()) && qd_stage.iter().all(|v| v.is_finite()))
        {
            return Err(non_finite_state(tau, force));
        }
        result
    }
}

type PlantOf<D> = PlantCore<PlanarModel<D>>;
specialised_enum! {
    #[derive(Debug, Clone)]
    #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
    pub(crate) enum SizedPlant of PlantOf
}

/// The exact-model plant. Owns its state and all scratch buffers.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Plant {
    arm: PlanarArm,
    pub(crate) core: SizedPlant,
}

impl Plant {
    /// A plant for `arm` stepping `dt` seconds per call, starting at rest at `q = 0`.
    pub fn try_new(arm: &PlanarArm, dt: f64) -> Result<Self> {
        Self::with_integrator(arm, dt, Integrator::Rk4)
    }

    /// A plant with a chosen integrator.
    pub fn with_integrator(arm: &PlanarArm, dt: f64, integrator: Integrator) -> Result<Self> {
        check_positive_scalar("dt", dt)?;
        Ok(Self {
            arm: arm.clone(),
            core: map_size!(&arm.model, SizedModel => SizedPlant, m => {
                PlantCore::new(m.clone(), dt, integrator)
            }),
        })
    }

    /// The model the plant integrates.
    pub fn arm(&self) -> &PlanarArm {
        &self.arm
    }
    /// Integration period (s).
    pub fn dt(&self) -> f64 {
        each_size!(&self.core, SizedPlant, p => p.dt)
    }
    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        each_size!(&self.core, SizedPlant, p => p.integrator)
    }
    /// Joint positions (rad).
    pub fn q(&self) -> &[f64] {
        each_size!(&self.core, SizedPlant, p => p.q())
    }
    /// Joint velocities (rad/s).
    pub fn qd(&self) -> &[f64] {
        each_size!(&self.core, SizedPlant, p => p.qd())
    }
    /// Simulated time since the last `set_state` (s).
    pub fn time(&self) -> f64 {
        each_size!(&self.core, SizedPlant, p => p.time)
    }
    /// Joint torque the external force produced at the start of the last step (N·m).
    pub fn external_torque(&self) -> &[f64] {
        each_size!(&self.core, SizedPlant, p => p.external_torque())
    }

    /// Sets the state and resets the clock. Validated; the state is unchanged on error.
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        each_size!(&mut self.core, SizedPlant, p => p.set_state(q, qd));
        Ok(())
    }

    /// Advances one period with torque `tau` (N·m, held over the period) and an optional
    /// external force. Validated; on error (bad input, or a state that is no longer finite) the
    /// state is left as it was.
    pub fn step(&mut self, tau: &[f64], force: Option<&PointForce>) -> Result<()> {
        self.arm.check_state("tau", tau)?;
        if let Some(f) = force {
            if f.link >= self.arm.n() {
                return Err(Error::LinkOutOfRange {
                    arg: "link",
                    got: f.link as i64,
                    max: self.arm.n() - 1,
                });
            }
        }
        self.step_unchecked(tau, force)
    }

    /// Like [`Plant::step`] without validating `tau` (the closed-loop batch, whose torques
    /// come from the controller, calls this). Still refuses a non-finite result.
    pub fn step_unchecked(&mut self, tau: &[f64], force: Option<&PointForce>) -> Result<()> {
        each_size!(&mut self.core, SizedPlant, p => p.step_unchecked(tau, force))
    }

    /// Runs a whole torque sequence: `tau` is T×n row-major (torque over period k), `forces`
    /// optionally T×2 row-major (base-frame force over period k, at `link`/`distance`).
    /// Returns `(q, qd)` as (T+1)×n row-major logs, row 0 the initial state. Everything is
    /// validated first; a row whose period makes the state overflow is refused by its index,
    /// and a refused call leaves the plant as it was.
    pub fn run(
        &mut self,
        tau: &[f64],
        forces: Option<(&[f64], i64, f64)>,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let n = self.arm.n();
        if tau.len() % n != 0 {
            return Err(Error::Invalid {
                arg: "tau",
                reason: format!("expected a T×{n} array, got {} values", tau.len()),
            });
        }
        let steps = tau.len() / n;
        crate::error::check_finite_rows("tau", tau, n)?;
        let point = match forces {
            Some((f, link, d)) => {
                let k = self.arm.check_point(link, d)?;
                if f.len() != 2 * steps {
                    return Err(Error::Length {
                        arg: "forces",
                        expected: 2 * steps,
                        got: f.len(),
                    });
                }
                crate::error::check_finite_rows("forces", f, 2)?;
                Some((f, k, d))
            }
            None => None,
        };
        let rows = (steps + 1).checked_mul(n).ok_or_else(|| Error::TooLarge {
            arg: "tau",
            reason: format!("{steps} rows: the state logs would overflow"),
        })?;
        let mut q_log = try_capacity::<f64>("tau", "the q log", rows)?;
        let mut qd_log = try_capacity::<f64>("tau", "the qd log", rows)?;
        let saved = self.core.clone();
        let outcome = each_size!(&mut self.core, SizedPlant, p => {
            q_log.extend_from_slice(p.q());
            qd_log.extend_from_slice(p.qd());
            let mut result = Ok(());
            for k in 0..steps {
                let pf = point.map(|(f, link, distance)| PointForce {
                    link,
                    distance,
                    force: [f[2 * k], f[2 * k + 1]],
                });
                let row = &tau[k * n..(k + 1) * n];
                if p.step_unchecked(row, pf.as_ref()).is_err() {
                    // The larger of the two over this period is the one to blame.
                    let peak = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                    let by_force = pf.is_some_and(|f| peak(&f.force) > peak(row));
                    result = Err(Error::Row {
                        arg: if by_force { "forces" } else { "tau" },
                        row: k,
                        reason: format!(
                            "the plant state became non-finite over this period (torque or \
                             force too large for dt = {:?} s); the plant is left as it was",
                            p.dt()
                        ),
                    });
                    break;
                }
                q_log.extend_from_slice(p.q());
                qd_log.extend_from_slice(p.qd());
            }
            result
        });
        if let Err(e) = outcome {
            self.core = saved;
            return Err(e);
        }
        Ok((q_log, qd_log))
    }
}

/// `x − x`: 0 for a finite `x`, NaN for an infinite or NaN one. Summed over the next state,
/// 0 exactly when all of it is finite (a NaN stays NaN through the sum): one comparison for
/// the state instead of a test per value.
#[inline(always)]
#[allow(clippy::eq_op)] // `x − x` is the point: it is not 0 for an infinite or NaN `x`
fn not_finite_probe(x: f64) -> f64 {
    x - x
}

/// A step whose state became non-finite: an overflow blamed on the larger of the torque and
/// the force (no allocation: a refused call in a real-time loop costs no more than a good one).
#[cold]
fn non_finite_state(tau: &[f64], force: Option<&PointForce>) -> Error {
    let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let t = largest(tau);
    let f = force.map_or(0.0, |p| largest(&p.force));
    let (arg, magnitude) = if f > t { ("force", f) } else { ("tau", t) };
    Error::Overflow {
        arg,
        what: STEP_OVERFLOW,
        magnitude,
    }
}

/// What a step whose state became non-finite reports as overflowing (the closed loop
/// recognises its plant's refusal by it).
pub(crate) const STEP_OVERFLOW: &str = "the plant state over one step";
