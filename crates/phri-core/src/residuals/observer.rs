//! The public observers, each the one [`Momentum`] compiled for the arm's size:
//! [`MomentumObserver`] with its own model and scratch, and [`ObserverCore`], which takes the
//! kinematics or terms its caller already computed for the tick.

use super::momentum::{Momentum, ObserverOptions, check_observer_gain};
use crate::error::{Error, Result, check_positive_scalar};
use crate::model::Model;
use crate::model::arm::{PlanarArm, SizedModel};
use crate::model::dim::Dim;
use crate::model::dynamics::{SizedWorkspace, Workspace};
use crate::model::friction::JointFriction;
use crate::model::planar::{PlanarModel, PlanarWorkspace};
use crate::model::signal::TorqueSignal;
use crate::model::specialise::{
    each_size, each_size_triple, map_size, size_mismatch, specialised_enum,
};

type MomentumOf<D> = Momentum<D>;
specialised_enum! {
    #[derive(Debug, Clone)]
    enum SizedMomentum of MomentumOf
}

/// The observer's state and arithmetic, without kinematics of its own: the caller feeds it the
/// kinematics (or the terms) it has already computed for the tick, so sin/cos are evaluated
/// once. A held torque and no friction model: a caller with friction subtracts it from β.
#[derive(Debug, Clone)]
pub struct ObserverCore {
    inner: SizedMomentum,
}

impl ObserverCore {
    /// `gain`: K_I (1/s), one value for every joint or one per joint, > 0; `dt`: period (s), > 0.
    pub fn try_new(arm: &PlanarArm, gain: &[f64], dt: f64) -> Result<Self> {
        Ok(Self {
            inner: map_size!(&arm.model, SizedModel => SizedMomentum, m => {
                Momentum::try_new(m.dim(), gain, dt)?
            }),
        })
    }

    /// The observer gains K_I (1/s).
    pub fn gain(&self) -> &[f64] {
        each_size!(&self.inner, SizedMomentum, o => o.gain())
    }
    /// The period (s).
    pub fn dt(&self) -> f64 {
        each_size!(&self.inner, SizedMomentum, o => o.dt())
    }
    /// The current residual r (N·m).
    pub fn residual(&self) -> &[f64] {
        each_size!(&self.inner, SizedMomentum, o => o.residual())
    }
    /// Whether the observer has been started.
    pub fn is_initialized(&self) -> bool {
        each_size!(&self.inner, SizedMomentum, o => o.is_initialized())
    }

    /// Starts at (q, qd) with the kinematics of q in `ws`: `p_0 = M(q) qd`, integral and r cleared.
    pub fn reset(&mut self, arm: &PlanarArm, ws: &mut Workspace, qd: &[f64]) {
        each_size_triple!(
            (&mut self.inner, &arm.model, &mut ws.inner),
            (SizedMomentum, SizedModel, SizedWorkspace),
            (o, m, w) => o.reset(m, w, qd, None),
            else size_mismatch("observer", arm.n())
        )
    }

    /// One update with the kinematics of the new q in `ws`, the new qd and `tau`, the torque
    /// applied over the period that just ended.
    #[inline]
    pub fn update(&mut self, arm: &PlanarArm, ws: &mut Workspace, qd: &[f64], tau: &[f64]) {
        each_size_triple!(
            (&mut self.inner, &arm.model, &mut ws.inner),
            (SizedMomentum, SizedModel, SizedWorkspace),
            (o, m, w) => { let dt = o.dt(); o.update(m, w, qd, tau, dt) },
            else size_mismatch("observer", arm.n())
        )
    }

    /// One update from terms the caller already computed for the new sample: `p = M(q) qd`
    /// and `beta = C(q, qd)ᵀ qd − g(q)` (minus the friction torque, if any).
    #[inline]
    pub fn update_from_terms(&mut self, p: &[f64], beta: &[f64], tau: &[f64]) {
        // No friction model here, so the velocity is never read.
        each_size!(&mut self.inner, SizedMomentum, o => o.update_from_terms(p, beta, &[], tau))
    }
}

/// A model, its workspace and an observer of the same size.
#[derive(Debug, Clone)]
struct ObserverUnit<D: Dim> {
    model: PlanarModel<D>,
    ws: PlanarWorkspace<D>,
    state: Momentum<D>,
    /// The state kept while an update is tried (restored when it overflows).
    saved: [D::Vector; 4],
}

type ObserverUnitOf<D> = ObserverUnit<D>;
specialised_enum! {
    #[derive(Debug, Clone)]
    enum SizedObserver of ObserverUnitOf
}

/// The momentum observer with its own model and scratch space. Allocation-free after
/// construction.
#[derive(Debug, Clone)]
pub struct MomentumObserver {
    arm: PlanarArm,
    unit: SizedObserver,
}

impl MomentumObserver {
    /// `gain`: K_I (1/s), one value for every joint or one per joint, > 0; `dt`: period (s), > 0.
    /// A held torque, no friction.
    pub fn try_new(arm: &PlanarArm, gain: &[f64], dt: f64) -> Result<Self> {
        Self::try_with_options(arm, gain, dt, ObserverOptions::default())
    }

    /// As [`MomentumObserver::try_new`], with the torque convention and the friction model of
    /// `options` (a friction of another number of joints is refused).
    pub fn try_with_options(
        arm: &PlanarArm,
        gain: &[f64],
        dt: f64,
        options: ObserverOptions,
    ) -> Result<Self> {
        let obs = Self {
            arm: arm.clone(),
            unit: map_size!(&arm.model, SizedModel => SizedObserver, m => ObserverUnit {
                model: m.clone(),
                ws: m.workspace(),
                state: Momentum::try_with(m.dim(), gain, dt, options.clone())?,
                saved: [m.dim().vector(), m.dim().vector(), m.dim().vector(), m.dim().vector()],
            }),
        };
        check_observer_gain("gain", obs.gain(), dt)?;
        Ok(obs)
    }
    /// The observer gains K_I (1/s).
    pub fn gain(&self) -> &[f64] {
        each_size!(&self.unit, SizedObserver, u => u.state.gain())
    }
    /// The period (s) of an update without its own `dt`.
    pub fn dt(&self) -> f64 {
        each_size!(&self.unit, SizedObserver, u => u.state.dt())
    }
    /// What a torque sample means to this observer.
    pub fn torque_signal(&self) -> TorqueSignal {
        each_size!(&self.unit, SizedObserver, u => u.state.torque_signal())
    }
    /// The friction model subtracted from the torque, if any.
    pub fn friction(&self) -> Option<&JointFriction> {
        each_size!(&self.unit, SizedObserver, u => u.state.friction())
    }
    /// The current residual r (N·m).
    pub fn residual(&self) -> &[f64] {
        each_size!(&self.unit, SizedObserver, u => u.state.residual())
    }
    /// Whether `reset` (or a first `update`) has started the observer.
    pub fn is_initialized(&self) -> bool {
        each_size!(&self.unit, SizedObserver, u => u.state.is_initialized())
    }

    /// Starts the observer at state (q, qd): `p_0 = M(q) qd`, integral and r cleared. With a
    /// sampled torque the observer also needs the torque sample there: use
    /// [`MomentumObserver::reset_with_torque`] (refused here, nothing changes).
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        if self.torque_signal() == TorqueSignal::Sampled {
            return Err(Error::Invalid {
                arg: "tau",
                reason: "required: with torque = \"sampled\" the observer starts from the \
                         torque sample at (q, qd)"
                    .into(),
            });
        }
        self.start(q, qd, None)
    }

    /// Starts the observer at state (q, qd) with `tau`, the torque sample there (N·m; read by
    /// a sampled torque, checked and ignored by a held one).
    pub fn reset_with_torque(&mut self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<()> {
        self.arm.check_state("tau", tau)?;
        self.start(q, qd, Some(tau))
    }

    fn start(&mut self, q: &[f64], qd: &[f64], tau: Option<&[f64]>) -> Result<()> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        each_size!(&mut self.unit, SizedObserver, u => {
            u.model.update_kinematics(q, &mut u.ws);
            u.state.try_reset(&u.model, &mut u.ws, q, qd, tau)
        })
    }

    /// One update with the new measurement (q, qd) and `tau` (N·m): with a held torque the
    /// torque applied over the period that just ended, with a sampled one the torque sample at
    /// (q, qd). The period is the observer's `dt`. Returns r (N·m). Validated; on error
    /// (including a finite state so large that the residual overflows) nothing changes. If the
    /// observer was never reset, this call resets it at (q, qd) (and `tau`) and returns r = 0.
    pub fn update(&mut self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<&[f64]> {
        let dt = self.dt();
        self.update_dt(q, qd, tau, dt)
    }

    /// [`MomentumObserver::update`] over a period of `dt` s since the last sample (> 0,
    /// finite): irregular sampling.
    pub fn update_dt(&mut self, q: &[f64], qd: &[f64], tau: &[f64], dt: f64) -> Result<&[f64]> {
        self.arm.check_state("q", q)?;
        self.arm.check_state("qd", qd)?;
        self.arm.check_state("tau", tau)?;
        check_positive_scalar("dt", dt)?;
        // The same bound as at construction, for this period: K_I·dt ≥ 2 would diverge.
        check_observer_gain("dt", self.gain(), dt)?;
        each_size!(&mut self.unit, SizedObserver, u => {
            u.model.update_kinematics(q, &mut u.ws);
            if u.state.is_initialized() {
                u.state.try_update(&u.model, &mut u.ws, q, qd, tau, dt, &mut u.saved)?;
            } else {
                u.state.try_reset(&u.model, &mut u.ws, q, qd, Some(tau))?;
            }
            Ok(u.state.residual())
        })
    }
}
