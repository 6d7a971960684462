//! The world's substeps, force sensor and log row on a stand-in engine: free rotors at fixed
//! positions (each link body turns about its centre of mass under the torque it is given), and
//! contact pairs the test scripts.

use phri_core::PlanarArm;
use phri_world::{
    Arbiter, BodyId, CONTACT_FIELDS, Encoder, Friction, HAND_FIELDS, Hand, HandMode, HandParams,
    Motor, Physics, Velocity, World, controller_width,
};

const HUMAN: BodyId = 1000;

struct Rotors {
    inertia: Vec<f64>,
    angle: Vec<f64>,
    omega: Vec<f64>,
    torque: Vec<f64>,
    position: Vec<[f64; 2]>,
    /// Torques seen by each step (for the test), per link.
    applied: Vec<Vec<f64>>,
    contacts: Vec<Arbiter>,
    /// The last position and velocity set on a body (the hand's wrist).
    placed: Option<([f64; 2], [f64; 2])>,
}

impl Rotors {
    /// Link bodies placed as the arm's kinematics puts their centres of mass at `q`.
    fn at(arm: &PlanarArm, q: &[f64]) -> Self {
        let n = arm.n();
        let joints = arm.joint_positions(q).unwrap();
        let mut angle = vec![0.0; n];
        let mut theta = 0.0;
        let mut position = Vec::new();
        for k in 0..n {
            theta += q[k];
            angle[k] = theta;
            let c = arm.com()[k];
            position.push([
                joints[k][0] + c * theta.cos(),
                joints[k][1] + c * theta.sin(),
            ]);
        }
        Self {
            inertia: vec![0.5; n],
            angle,
            omega: vec![0.0; n],
            torque: vec![0.0; n],
            position,
            applied: vec![Vec::new(); n],
            contacts: Vec::new(),
            placed: None,
        }
    }
}

impl Physics for Rotors {
    fn link_body(&self, k: usize) -> BodyId {
        k
    }
    fn link_angle(&self, k: usize) -> f64 {
        self.angle[k]
    }
    fn link_angular_velocity(&self, k: usize) -> f64 {
        self.omega[k]
    }
    fn body_position(&self, body: BodyId) -> [f64; 2] {
        if body == HUMAN {
            [7.0, -3.0]
        } else {
            self.position[body]
        }
    }
    fn body_velocity(&self, _body: BodyId) -> [f64; 2] {
        [0.0, 0.0]
    }
    fn set_body_position(&mut self, _body: BodyId, p: [f64; 2]) {
        self.placed = Some((p, self.placed.map_or([0.0; 2], |(_, v)| v)));
    }
    fn set_body_velocity(&mut self, _body: BodyId, v: [f64; 2]) {
        self.placed = Some((self.placed.map_or([0.0; 2], |(p, _)| p), v));
    }
    fn set_link_torque(&mut self, k: usize, torque: f64) {
        self.torque[k] = torque;
    }
    fn step(&mut self, h: f64) {
        for k in 0..self.angle.len() {
            self.applied[k].push(self.torque[k]);
            self.omega[k] += self.torque[k] / self.inertia[k] * h;
            self.torque[k] = 0.0; // like Chipmunk: torques are cleared after a step
        }
    }
    fn arbiters(&mut self, out: &mut Vec<Arbiter>) {
        out.clear();
        out.extend_from_slice(&self.contacts);
    }
}

fn world(q: &[f64], friction: Friction) -> World<Rotors> {
    let arm = PlanarArm::default_robot();
    let physics = Rotors::at(&arm, q);
    let com = arm.com().to_vec();
    World::new(physics, arm, com, 1e-3, 10, friction)
}

#[test]
fn each_link_gets_its_joint_torque_minus_the_next_joints_net_of_friction() {
    let friction = Friction::ViscousCoulomb {
        viscous: vec![0.0, 0.0],
        coulomb: vec![0.3, 0.1],
        smoothing_velocity: 1e-9, // a sign function: ±F_c once moving
    };
    let mut w = world(&[0.0, 0.6], friction);
    w.physics.omega = vec![1.0, 3.0]; // joint velocities 1 and 2 rad/s
    let mut f = [0.0; 2];
    w.step(&[2.0, 0.5], &mut f);
    assert!(
        (f[0] - 0.3).abs() < 1e-15 && (f[1] - 0.1).abs() < 1e-15,
        "{f:?}"
    );
    // Link 1: τ1 − F1; link 0: (τ0 − F0) − (τ1 − F1), in every substep.
    assert!(
        w.physics.applied[1]
            .iter()
            .all(|&t| (t - 0.4).abs() < 1e-15)
    );
    assert!(
        w.physics.applied[0]
            .iter()
            .all(|&t| (t - 1.3).abs() < 1e-15)
    );
    assert_eq!(w.physics.applied[0].len(), 10);
    let (mut q, mut qd) = ([0.0; 2], [0.0; 2]);
    w.read_state(&mut q, &mut qd);
    assert!((q[1] - 0.6).abs() < 1e-15 && qd[0] > 1.0);
}

#[test]
fn the_contact_force_and_torque_are_those_of_the_impulse_on_the_link() {
    let q = [0.3, 0.6];
    let arm = PlanarArm::default_robot();
    let mut w = world(&q, Friction::None);
    w.sensor.register(HUMAN, 0);
    // A point 0.25 m along link 1 and 0.02 m off its axis; 1e-4 N·s per substep on the human.
    let theta = q[0] + q[1];
    let (s, c) = theta.sin_cos();
    let elbow = arm.joint_positions(&q).unwrap()[1];
    let p = [
        elbow[0] + 0.25 * c - 0.02 * s,
        elbow[1] + 0.25 * s + 0.02 * c,
    ];
    let push = [0.3e-4, -1e-4]; // on the human; the link gets the opposite
    w.physics.contacts = vec![Arbiter {
        a: HUMAN,
        b: 1,
        count: 1,
        impulse: push,
        normal: [-s, c], // from a (the human) to b (the link)
        points: [p, p, [0.0; 2], [0.0; 2]],
    }];
    let mut f = [0.0; 2];
    w.step(&[0.0, 0.0], &mut f);
    let mut out = vec![0.0; CONTACT_FIELDS + 2];
    let (mut qn, mut qdn) = ([0.0; 2], [0.0; 2]);
    w.read_state(&mut qn, &mut qdn);
    w.collect(&qn, &mut out);
    let force = [-push[0] * 10.0 / 1e-3, -push[1] * 10.0 / 1e-3]; // 10 substeps over 1 ms
    assert_eq!(out[0], 1.0); // link
    assert!((out[1] - 0.25).abs() < 1e-12 && (out[2] - 0.02).abs() < 1e-12);
    assert!((out[3] - p[0]).abs() < 1e-12 && (out[4] - p[1]).abs() < 1e-12);
    assert!((out[5] - force[0]).abs() < 1e-9 && (out[6] - force[1]).abs() < 1e-9);
    // The normal force: F on the link along the normal from the human to the link.
    let f_n = -force[0] * s + force[1] * c;
    assert!((out[7] - f_n).abs() < 1e-9);
    assert_eq!((out[8], out[9]), (0.0, 10.0)); // part 0, ten pairs
    // J_cᵀF of the point, independently: (p − o_i) × F for each joint i.
    let origins = arm.joint_positions(&qn).unwrap();
    for i in 0..2 {
        let r = [p[0] - origins[i][0], p[1] - origins[i][1]];
        let tau = r[0] * force[1] - r[1] * force[0];
        assert!((out[CONTACT_FIELDS + i] - tau).abs() < 1e-9, "joint {i}");
    }
    // The period is closed: nothing until the next contact.
    w.physics.contacts.clear();
    w.step(&[0.0, 0.0], &mut f);
    w.collect(&qn, &mut out);
    assert_eq!(out[0], -1.0);
    assert!(out[1..8].iter().all(|&v| v == 0.0) && out[CONTACT_FIELDS..].iter().all(|&v| v == 0.0));
}

#[test]
fn a_tick_writes_the_row_the_loop_names() {
    let mut w = world(&[0.0, 0.6], Friction::None);
    w.track(HUMAN, [6.0, -1.0]);
    let quantum = 2.0 * std::f64::consts::PI / 76_800.0;
    w.set_sensors(
        Encoder {
            quantum,
            jitter: Vec::new(),
        },
        Velocity::True,
        Motor {
            limits: vec![1.0, 1.0],
            noise: Vec::new(),
        },
    );
    w.start().unwrap();
    let width = w.row_width();
    assert_eq!(width, 7 * 2 + controller_width(2) + CONTACT_FIELDS + 2 + 2);
    let mut row = vec![f64::NAN; width];
    let (qm, _) = w.sense().unwrap();
    assert_eq!(qm[1], (0.6 * (1.0 / quantum) + 0.5).floor() * quantum);
    w.act(&[3.0, -0.2], |c| c.fill(7.0), &mut row).unwrap();
    assert_eq!(&row[8..10], &[3.0, -0.2]); // tau_cmd
    assert_eq!(&row[10..12], &[1.0, -0.2]); // tau_applied, saturated
    assert_eq!(&row[12..14], &[0.0, 0.0]); // tau_friction
    assert!(row[14..14 + controller_width(2)].iter().all(|&v| v == 7.0));
    let contact = 14 + controller_width(2);
    assert_eq!(row[contact], -1.0);
    assert_eq!(&row[width - 2..], &[1.0, -2.0]); // the tracked body minus its offset
    assert_eq!(w.tick_index(), 1);
    assert!(w.is_finite());
}

#[test]
fn the_hand_script_runs_at_the_start_of_a_tick_and_ends_the_row() {
    let mut w = world(&[0.0, 0.6], Friction::None);
    w.track(HUMAN, [0.0, 0.0]);
    let params = HandParams {
        mode: HandMode::Force,
        force: 10.0,
        depth: 0.0,
        x_touch: 0.0,
        wrist_start: -0.25,
        t_start: 0.0,
        approach_speed: 0.2,
        hold_time: 1.0,
        slide_distance: 0.0,
        slide_speed: 0.0,
        release_speed: 0.2,
        force_gain: 0.01,
        stiffness: 2000.0,
        damping: 10.0,
        rest_length: 0.1,
        origin: [0.5, 0.2],
        approach: [0.0, -1.0],
        tangent: [1.0, 0.0],
    };
    let bad = HandParams {
        damping: f64::NAN,
        ..params.clone()
    };
    assert_eq!(
        Hand::try_new(bad, HUMAN, HUMAN).unwrap_err().to_string(),
        "damping: must be finite, got NaN"
    );
    let without = w.row_width();
    // Wrist and hand on the stand-in's one human body: the spring at zero length, at rest.
    w.set_hand(Some(Hand::try_new(params, HUMAN, HUMAN).unwrap()));
    assert_eq!(w.row_width(), without + HAND_FIELDS);
    w.start().unwrap();
    let mut row = vec![f64::NAN; w.row_width()];
    w.sense().unwrap();
    // First press tick: the wrist at its start on the line, moving at the approach speed.
    let (p, v) = w.physics.placed.unwrap();
    assert_eq!(p, [0.5, 0.2 + 0.25]);
    assert_eq!(v, [0.0, -0.2]);
    w.act(&[0.0, 0.0], |c| c.fill(0.0), &mut row).unwrap();
    let n = row.len();
    assert_eq!(&row[n - 4..n - 2], &[7.0, -3.0]); // the tracked body
    assert_eq!(&row[n - 2..], &[2000.0 * 0.1, 1.0]); // k (L0 − 0), phase "press"
    let s = w.hand().unwrap().state();
    assert_eq!(s.wrist, -0.25 + 0.2 * 1e-3);
}
