//! An exact-model plant: classical RK4 integration of SPEC eq. 1 over one control period, with
//! the commanded torque held constant over the period (zero-order hold) and an optional
//! prescribed external force (base frame, N) at a point on a link. The force's point moves with
//! the link: its joint torque `J(q, link, d)[:2]ᵀ F` is re-evaluated at every RK4 stage.
//!
//! A cheaper [`Integrator::SemiImplicitEuler`] (one dynamics evaluation per period instead of
//! four; first order, symplectic) is available for large sweeps where the plant's own accuracy
//! matters less than speed, and for comparing with other codes that step that way.

use crate::arm::PlanarArm;
use crate::dynamics::Workspace;
use crate::error::{Error, Result, check_finite, check_positive_scalar};
use crate::small::{copy_into, zero};

/// A force applied at a fixed distance along a link (SPEC §1 frames).
#[derive(Debug, Clone, Copy, PartialEq)]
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

/// The exact-model plant. Owns its state and all scratch buffers.
#[derive(Debug, Clone)]
pub struct Plant {
    arm: PlanarArm,
    dt: f64,
    integrator: Integrator,
    q: Vec<f64>,
    qd: Vec<f64>,
    time: f64,
    ws: Workspace,
    // RK4 stage buffers: positions, velocities and their derivatives.
    q_stage: Vec<f64>,
    qd_stage: Vec<f64>,
    kq: [Vec<f64>; 4],
    kv: [Vec<f64>; 4],
    tau_total: Vec<f64>,
    scratch: Vec<f64>,
    // The first stage's absolute-angle cosines and sines, and a later stage's increment.
    base_cos: Vec<f64>,
    base_sin: Vec<f64>,
    dq_stage: Vec<f64>,
    /// Joint torque of the external force at the start of the last step (N·m).
    tau_ext: Vec<f64>,
}

impl Plant {
    /// A plant for `arm` stepping `dt` seconds per call, starting at rest at `q = 0`.
    pub fn try_new(arm: &PlanarArm, dt: f64) -> Result<Self> {
        Self::with_integrator(arm, dt, Integrator::Rk4)
    }

    /// A plant with a chosen integrator.
    pub fn with_integrator(arm: &PlanarArm, dt: f64, integrator: Integrator) -> Result<Self> {
        check_positive_scalar("dt", dt)?;
        let n = arm.n();
        let z = || vec![0.0; n];
        Ok(Self {
            arm: arm.clone(),
            dt,
            integrator,
            q: z(),
            qd: z(),
            time: 0.0,
            ws: Workspace::new(arm),
            q_stage: z(),
            qd_stage: z(),
            kq: [z(), z(), z(), z()],
            kv: [z(), z(), z(), z()],
            tau_total: z(),
            scratch: z(),
            base_cos: z(),
            base_sin: z(),
            dq_stage: z(),
            tau_ext: z(),
        })
    }

    /// The model the plant integrates.
    pub fn arm(&self) -> &PlanarArm {
        &self.arm
    }
    /// Integration period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }
    /// Joint positions (rad).
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    /// Joint velocities (rad/s).
    pub fn qd(&self) -> &[f64] {
        &self.qd
    }
    /// Simulated time since the last `set_state` (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Joint torque the external force produced at the start of the last step (N·m).
    pub fn external_torque(&self) -> &[f64] {
        &self.tau_ext
    }

    /// Sets the state and resets the clock. Validated; the state is unchanged on error.
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        copy_into(&mut self.q, q);
        copy_into(&mut self.qd, qd);
        self.time = 0.0;
        zero(&mut self.tau_ext);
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
        let n = self.arm.n();
        let h = self.dt;
        if self.integrator == Integrator::SemiImplicitEuler {
            copy_into(&mut self.q_stage, &self.q);
            copy_into(&mut self.qd_stage, &self.qd);
            self.derivative(tau, force, 0)?;
            let mut ok = true;
            for i in 0..n {
                let v = self.qd[i] + h * self.kv[0][i];
                let x = self.q[i] + h * v;
                ok &= v.is_finite() && x.is_finite();
                self.qd_stage[i] = v;
                self.q_stage[i] = x;
            }
            if !ok {
                return Err(non_finite_state());
            }
            std::mem::swap(&mut self.q, &mut self.q_stage);
            std::mem::swap(&mut self.qd, &mut self.qd_stage);
            self.time += h;
            return Ok(());
        }
        // Stage s evaluates the derivative at (q + a_s h kq_{s-1}, qd + a_s h kv_{s-1}).
        const A: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
        for s in 0..4 {
            for i in 0..n {
                let (dq, dv) = if s == 0 {
                    (0.0, 0.0)
                } else {
                    (self.kq[s - 1][i], self.kv[s - 1][i])
                };
                self.dq_stage[i] = A[s] * h * dq;
                self.q_stage[i] = self.q[i] + self.dq_stage[i];
                self.qd_stage[i] = self.qd[i] + A[s] * h * dv;
            }
            self.derivative(tau, force, s)?;
        }
        let mut next_ok = true;
        for i in 0..n {
            let dq =
                (self.kq[0][i] + 2.0 * self.kq[1][i] + 2.0 * self.kq[2][i] + self.kq[3][i]) / 6.0;
            let dv =
                (self.kv[0][i] + 2.0 * self.kv[1][i] + 2.0 * self.kv[2][i] + self.kv[3][i]) / 6.0;
            let (qn, vn) = (self.q[i] + h * dq, self.qd[i] + h * dv);
            next_ok &= qn.is_finite() && vn.is_finite();
            self.q_stage[i] = qn;
            self.qd_stage[i] = vn;
        }
        if !next_ok {
            return Err(non_finite_state());
        }
        std::mem::swap(&mut self.q, &mut self.q_stage);
        std::mem::swap(&mut self.qd, &mut self.qd_stage);
        self.time += h;
        Ok(())
    }

    /// Stage derivative at (q_stage, qd_stage) into kq[s], kv[s].
    fn derivative(&mut self, tau: &[f64], force: Option<&PointForce>, s: usize) -> Result<()> {
        let n = self.arm.n();
        // An intermediate RK stage can overflow before the final state does; say why (the
        // input), rather than letting the mass matrix of an infinite state report singular.
        if !(self.q_stage.iter().all(|v| v.is_finite())
            && self.qd_stage.iter().all(|v| v.is_finite()))
        {
            return Err(non_finite_state());
        }
        copy_into(&mut self.tau_total, tau);
        // Once per stage: the contact force and the dynamics share the kinematics. Later RK4
        // stages rotate the first stage's angles by their small increment (no trigonometry).
        if s == 0 || self.integrator == Integrator::SemiImplicitEuler {
            self.arm.update_kinematics(&self.q_stage, &mut self.ws);
            copy_into(&mut self.base_cos, &self.ws.cos);
            copy_into(&mut self.base_sin, &self.ws.sin);
        } else {
            self.arm.update_kinematics_from(
                &self.q,
                &self.base_cos,
                &self.base_sin,
                &self.dq_stage,
                &mut self.ws,
            );
        }
        if let Some(f) = force {
            let p = self.arm.point_from_kinematics(&self.ws, f.link, f.distance);
            if s == 0 {
                zero(&mut self.tau_ext);
                self.arm
                    .add_point_force_torque(&self.ws, f.link, p, f.force, &mut self.tau_ext);
            }
            self.arm
                .add_point_force_torque(&self.ws, f.link, p, f.force, &mut self.tau_total);
        } else if s == 0 {
            zero(&mut self.tau_ext);
        }
        copy_into(&mut self.kq[s][..n], &self.qd_stage);
        self.arm.forward_dynamics_with_kinematics(
            &self.q_stage,
            &self.qd_stage,
            &self.tau_total,
            &mut self.ws,
            &mut self.scratch,
            &mut self.kv[s],
        )
    }

    /// Runs a whole torque sequence: `tau` is T×n row-major (torque over period k), `forces`
    /// optionally T×2 row-major (base-frame force over period k, at `link`/`distance`).
    /// Returns `(q, qd)` as (T+1)×n row-major logs, row 0 the initial state.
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
        check_finite("tau", tau)?;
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
                check_finite("forces", f)?;
                Some((f, k, d))
            }
            None => None,
        };
        let mut q_log = Vec::with_capacity((steps + 1) * n);
        let mut qd_log = Vec::with_capacity((steps + 1) * n);
        q_log.extend_from_slice(&self.q);
        qd_log.extend_from_slice(&self.qd);
        for k in 0..steps {
            let pf = point.map(|(f, link, distance)| PointForce {
                link,
                distance,
                force: [f[2 * k], f[2 * k + 1]],
            });
            self.step_unchecked(&tau[k * n..(k + 1) * n], pf.as_ref())?;
            q_log.extend_from_slice(&self.q);
            qd_log.extend_from_slice(&self.qd);
        }
        Ok((q_log, qd_log))
    }
}

fn non_finite_state() -> Error {
    Error::Invalid {
        arg: "tau",
        reason: "the plant state became non-finite (torque or force too large for dt)".into(),
    }
}
