//! One control period of the simulated world, in one call: the hand's script (when the scene
//! has a hand), the encoder and the velocity estimate from the true state, the controller's step, the motors, the physics substeps with
//! joint friction re-applied before each and the force sensor read after each, the true state
//! and the contact at the end of the period, and the log row.

use phri_core::{Controller, PlanarArm, Result, Workspace};

use crate::contact::{CONTACT_FIELDS, ForceSensor};
use crate::friction::Friction;
use crate::hand::{HAND_FIELDS, Hand};
use crate::physics::{BodyId, Physics};
use crate::sensors::{Encoder, Motor, Velocity};

/// Width of the controller's part of a log row for `n` joints (see [`controller_row`]).
pub const fn controller_width(n: usize) -> usize {
    4 * n + 14
}

/// Everything a loop records from the controller after a step, laid out as the binding's
/// `Controller.state_layout` names it: r_momentum (n), r_error (n, the error-based estimate as
/// reported), r_reaction (n, the estimate the reaction acts on: the reaction filter's τ̄, or
/// the residual in use — the solved one under the error-based strategy), active, link (−1:
/// none), confirmed_link (the detector's confirmed link, −1: none yet), reference (n), contact, est_link (−1), est_force (2), est_normal_force,
/// est_distance, est_point (2), est_moment, est_valid, est_status (the estimate status' code).
pub fn controller_row(c: &Controller, out: &mut [f64]) {
    let n = c.arm().n();
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    let link = |l: Option<usize>| l.map_or(-1.0, |v| v as f64);
    let e = c.estimate();
    out[..n].copy_from_slice(c.momentum_residual());
    out[n..2 * n].copy_from_slice(c.error_residual());
    out[2 * n..3 * n].copy_from_slice(c.reaction_estimate().unwrap_or(c.residual()));
    let m = n; // the offsets below are those of the layout without r_reaction, shifted by n
    out[2 * n + m] = flag(c.is_active());
    out[2 * n + m + 1] = link(c.link());
    out[2 * n + m + 2] = link(c.detector().confirmed_link());
    out[2 * n + m + 3..3 * n + m + 3].copy_from_slice(c.reference());
    out[3 * n + m + 3..3 * n + m + 14].copy_from_slice(&[
        flag(c.is_contact()),
        link(e.link),
        e.force[0],
        e.force[1],
        e.normal_force,
        e.distance,
        e.point[0],
        e.point[1],
        e.moment,
        flag(e.is_valid()),
        f64::from(e.status.code()),
    ]);
}

/// The simulated world around a rigid-body engine: friction, sensors, motors, force sensor.
pub struct World<P: Physics> {
    /// The rigid-body engine.
    pub physics: P,
    /// Joint friction, applied before every substep.
    pub friction: Friction,
    /// The ground-truth force sensor.
    pub sensor: ForceSensor,
    encoder: Encoder,
    velocity: Velocity,
    motor: Motor,
    arm: PlanarArm,
    ws: Workspace,
    dt: f64,
    substeps: usize,
    tracked: Vec<(BodyId, [f64; 2])>,
    hand: Option<Hand>,
    tick: usize,
    // The true state at the start of the period, the sensors' readings, the torques.
    q: Vec<f64>,
    qd: Vec<f64>,
    qm: Vec<f64>,
    qdm: Vec<f64>,
    tau_cmd: Vec<f64>,
    tau_app: Vec<f64>,
    tau_f: Vec<f64>,
    w: Vec<f64>,
    qd_sub: Vec<f64>,
    f_sub: Vec<f64>,
}

impl<P: Physics> World<P> {
    /// A world of `physics` for an arm with the kinematics of `arm` (the nominal model: lengths
    /// set the contact torques) and world centres of mass `com` (m); `dt` the control period
    /// (s), `substeps` physics steps per period (≥ 1). Ideal sensors and no motor limit until
    /// [`World::set_sensors`].
    pub fn new(
        physics: P,
        arm: PlanarArm,
        com: Vec<f64>,
        dt: f64,
        substeps: usize,
        friction: Friction,
    ) -> Self {
        let n = arm.n();
        let links = (0..n).map(|k| physics.link_body(k)).collect();
        let zeros = vec![0.0; n];
        Self {
            sensor: ForceSensor::new(links, com, dt),
            physics,
            friction,
            encoder: Encoder {
                quantum: 0.0,
                jitter: Vec::new(),
            },
            velocity: Velocity::True,
            motor: Motor {
                limits: vec![f64::INFINITY; n],
                noise: Vec::new(),
            },
            ws: Workspace::new(&arm),
            arm,
            dt,
            substeps: substeps.max(1),
            tracked: Vec::new(),
            hand: None,
            tick: 0,
            q: zeros.clone(),
            qd: zeros.clone(),
            qm: zeros.clone(),
            qdm: zeros.clone(),
            tau_cmd: zeros.clone(),
            tau_app: zeros.clone(),
            tau_f: zeros.clone(),
            w: zeros.clone(),
            qd_sub: zeros.clone(),
            f_sub: zeros,
        }
    }

    /// Number of joints.
    pub fn n(&self) -> usize {
        self.q.len()
    }

    /// The sensors and motors of the coming run (their random sequences prepared).
    pub fn set_sensors(&mut self, encoder: Encoder, velocity: Velocity, motor: Motor) {
        self.encoder = encoder;
        self.velocity = velocity;
        self.motor = motor;
    }

    /// Logs the position of `body` minus `offset` (m) at the end of every period (2 values).
    pub fn track(&mut self, body: BodyId, offset: [f64; 2]) {
        self.tracked.push((body, offset));
    }

    /// The hand script stepped at the start of every tick ([`World::sense`]); None: no hand.
    pub fn set_hand(&mut self, hand: Option<Hand>) {
        self.hand = hand;
    }

    /// The hand script, if the scene has one.
    pub fn hand(&self) -> Option<&Hand> {
        self.hand.as_ref()
    }

    /// The hand script, if the scene has one, to change its settings.
    pub fn hand_mut(&mut self) -> Option<&mut Hand> {
        self.hand.as_mut()
    }

    /// Advances the hand script (if any) to `t` (s) for a period of `dt` (s), outside a tick
    /// (a loop of its own; [`World::sense`] does it within one).
    pub fn update_hand(&mut self, t: f64, dt: f64) {
        if let Some(hand) = &mut self.hand {
            hand.update(&mut self.physics, t, dt);
        }
    }

    /// Width of a log row: q, qd, q_meas, qd_meas, tau_cmd, tau_applied, tau_friction (n each),
    /// the controller's state ([`controller_width`]), the contact (10 + n), the tracked bodies,
    /// the hand's spring force and phase ([`HAND_FIELDS`], with a hand).
    pub fn row_width(&self) -> usize {
        let n = self.n();
        let hand = if self.hand.is_some() { HAND_FIELDS } else { 0 };
        7 * n + controller_width(n) + CONTACT_FIELDS + n + 2 * self.tracked.len() + hand
    }

    /// The true joint positions (rad) and velocities (rad/s) now: q_k = θ_k − θ_{k−1}.
    pub fn read_state(&self, q: &mut [f64], qd: &mut [f64]) {
        let (mut pa, mut pw) = (0.0, 0.0);
        for k in 0..q.len() {
            let (a, w) = (
                self.physics.link_angle(k),
                self.physics.link_angular_velocity(k),
            );
            q[k] = a - pa;
            qd[k] = w - pw;
            (pa, pw) = (a, w);
        }
    }

    /// Advances the physics by one control period with the joint torques `tau` (N·m, held).
    /// Before every substep: friction from the true joint velocities, then the body torques
    /// tau_k − tau_{k+1} net of friction (joint k+1's torque reacts on link k); after every
    /// substep the force sensor reads the contacts (once a human part is registered). Writes
    /// the mean friction torque of each joint over the period (N·m) into `friction_out`.
    pub fn step(&mut self, tau: &[f64], friction_out: &mut [f64]) {
        let n = self.n();
        let h = self.dt / self.substeps as f64;
        let read = self.sensor.is_active();
        friction_out.fill(0.0);
        for _ in 0..self.substeps {
            for k in 0..n {
                self.w[k] = self.physics.link_angular_velocity(k);
            }
            self.qd_sub[0] = self.w[0];
            for k in 1..n {
                self.qd_sub[k] = self.w[k] - self.w[k - 1];
            }
            self.friction.torques(&self.qd_sub, h, &mut self.f_sub);
            let mut net_next = 0.0;
            for k in (0..n).rev() {
                let f = self.f_sub[k];
                let net = tau[k] - f;
                self.physics.set_link_torque(k, net - net_next);
                net_next = net;
                friction_out[k] += f;
            }
            self.physics.step(h);
            if read {
                self.sensor.read(&mut self.physics);
            }
        }
        let inv = 1.0 / self.substeps as f64;
        for f in friction_out.iter_mut() {
            *f *= inv;
        }
    }

    /// Ends the force sensor's period (see [`ForceSensor::collect`]) at positions `q` (rad).
    pub fn collect(&mut self, q: &[f64], out: &mut [f64]) {
        self.sensor
            .collect(&self.physics, &self.arm, &mut self.ws, q, out);
    }

    /// Starts a run at tick 0 from the engine's present state: reads the true state, starts
    /// the velocity estimator on the first encoder reading. Returns (q, qd, q_meas) for the
    /// controller's reset (measured position, true velocity).
    pub fn start(&mut self) -> Result<(&[f64], &[f64], &[f64])> {
        self.tick = 0;
        let (mut q, mut qd) = (std::mem::take(&mut self.q), std::mem::take(&mut self.qd));
        self.read_state(&mut q, &mut qd);
        (self.q, self.qd) = (q, qd);
        self.encoder.measure(0, &self.q, &mut self.qm)?;
        self.velocity.reset(&self.qm, &self.qd);
        Ok((&self.q, &self.qd, &self.qm))
    }

    /// The tick's start: the hand script (if any) sets the wrist for the period at
    /// t = tick · dt; then the sensor readings: the encoder and the velocity estimate (rad,
    /// rad/s).
    pub fn sense(&mut self) -> Result<(&[f64], &[f64])> {
        if let Some(hand) = &mut self.hand {
            hand.update(&mut self.physics, self.tick as f64 * self.dt, self.dt);
        }
        self.encoder.measure(self.tick, &self.q, &mut self.qm)?;
        self.velocity.update(&self.qm, &self.qd, &mut self.qdm);
        Ok((&self.qm, &self.qdm))
    }

    /// The rest of the tick after the controller commanded `tau_cmd` (N·m): the motors, the
    /// physics, the end-of-period state and contact; writes the log row into `row`
    /// ([`World::row_width`] values) with `controller` filling the controller's part.
    pub fn act(
        &mut self,
        tau_cmd: &[f64],
        controller: impl FnOnce(&mut [f64]),
        row: &mut [f64],
    ) -> Result<()> {
        self.tau_cmd.copy_from_slice(tau_cmd);
        self.finish(controller, row)
    }

    /// [`World::act`] with the commanded torque already in `self.tau_cmd`.
    fn finish(&mut self, controller: impl FnOnce(&mut [f64]), row: &mut [f64]) -> Result<()> {
        let n = self.n();
        self.motor
            .apply(self.tick, &self.tau_cmd, &mut self.tau_app)?;
        let mut tau_f = std::mem::take(&mut self.tau_f);
        let tau_app = std::mem::take(&mut self.tau_app);
        self.step(&tau_app, &mut tau_f);
        (self.tau_f, self.tau_app) = (tau_f, tau_app);
        let (head, rest) = row.split_at_mut(7 * n);
        for (i, v) in [
            &self.q,
            &self.qd,
            &self.qm,
            &self.qdm,
            &self.tau_cmd,
            &self.tau_app,
            &self.tau_f,
        ]
        .into_iter()
        .enumerate()
        {
            head[i * n..(i + 1) * n].copy_from_slice(v);
        }
        let (ctl, rest) = rest.split_at_mut(controller_width(n));
        controller(ctl);
        // The state at the end of the period: the next tick's, and the contact's pose.
        let (mut q, mut qd) = (std::mem::take(&mut self.q), std::mem::take(&mut self.qd));
        self.read_state(&mut q, &mut qd);
        (self.q, self.qd) = (q, qd);
        let (contact, tracked) = rest.split_at_mut(CONTACT_FIELDS + n);
        let q = std::mem::take(&mut self.q);
        self.collect(&q, contact);
        self.q = q;
        let (tracked, hand) = tracked.split_at_mut(2 * self.tracked.len());
        for (slot, &(body, offset)) in tracked.chunks_exact_mut(2).zip(&self.tracked) {
            let p = self.physics.body_position(body);
            slot[0] = p[0] - offset[0];
            slot[1] = p[1] - offset[1];
        }
        if let Some(h) = &self.hand {
            h.row(&mut hand[..HAND_FIELDS]);
        }
        self.tick += 1;
        Ok(())
    }

    /// One whole tick with the controller in Rust: [`World::sense`], `controller.step`,
    /// [`World::act`]. On an error (a non-finite measured state: the physics diverged) the
    /// row is not written.
    pub fn tick(&mut self, controller: &mut Controller, row: &mut [f64]) -> Result<()> {
        self.sense()?;
        let tau = controller.step(&self.qm, &self.qdm)?;
        self.tau_cmd.copy_from_slice(tau);
        self.finish(|out| controller_row(controller, out), row)
    }

    /// The index of the coming tick.
    pub fn tick_index(&self) -> usize {
        self.tick
    }

    /// True while the true state is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(&self.qd).all(|v| v.is_finite())
    }
}
