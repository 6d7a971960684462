//! The ground-truth force sensor: contacts between human parts and links from the engine's
//! arbiters, summed over the substeps of a control period, with the contact point, the part
//! touched and the joint torque J_cᵀF through the core's kinematics.
//!
//! The impulse on the link (−J of the human part) is summed over the substeps and divided by
//! the period: F = −Σ J / dt. The wrench is accumulated at the joint of the touched link,
//! (F, μ_k) with μ_k = Σ (p − o_k) × J / dt, so J_cᵀF = J(q, k, 0)ᵀ (F, μ_k) is exact for any
//! point, off the link's axis and with several contacts.

use phri_core::{PlanarArm, Workspace};

use crate::physics::{Arbiter, BodyId, Physics};

/// Values per link of the period's accumulator: Σ J (2), Σ moment about the joint, Σ J·n,
/// Σ |J|, Σ |J|·along, Σ |J|·across, contacts, Σ along, Σ across.
const ACC: usize = 10;

/// Width of [`ForceSensor::collect`]'s output before the n torques.
pub const CONTACT_FIELDS: usize = 10;

/// The accumulator of the force sensor over one control period.
#[derive(Clone, Debug)]
pub struct ForceSensor {
    dt: f64,
    /// Link bodies, in link order.
    links: Vec<BodyId>,
    /// World centre-of-mass distances c_k (m) of the links.
    com: Vec<f64>,
    /// (body, part index) of every human part.
    parts: Vec<(BodyId, i64)>,
    /// Touched links in the order first touched, with their accumulators.
    acc: Vec<(usize, [f64; ACC])>,
    /// Impulse magnitude per part, in the order first touched.
    part_weight: Vec<(i64, f64)>,
    pairs: u64,
    last_count: i32,
    arbiters: Vec<Arbiter>,
    scratch: Vec<f64>,
}

impl ForceSensor {
    /// A sensor for the links `links` (bodies) with world centres of mass `com` (m), period `dt`.
    pub fn new(links: Vec<BodyId>, com: Vec<f64>, dt: f64) -> Self {
        let n = links.len();
        Self {
            dt,
            links,
            com,
            parts: Vec::new(),
            acc: Vec::with_capacity(n),
            part_weight: Vec::new(),
            pairs: 0,
            last_count: 0,
            arbiters: Vec::with_capacity(8),
            scratch: vec![0.0; n],
        }
    }

    /// Registers a human part's body with its index (in the world's list of parts).
    pub fn register(&mut self, body: BodyId, part: i64) {
        match self.parts.iter_mut().find(|(b, _)| *b == body) {
            Some(entry) => entry.1 = part,
            None => self.parts.push((body, part)),
        }
    }

    /// True once a human part can touch the arm (otherwise nothing is read).
    pub fn is_active(&self) -> bool {
        !self.parts.is_empty()
    }

    /// The contact count of the first cached pair at the last read (0 without any).
    pub fn last_contact_count(&self) -> i32 {
        self.last_count
    }

    fn link_of(&self, body: BodyId) -> Option<usize> {
        self.links.iter().position(|&b| b == body)
    }

    fn part_of(&self, body: BodyId) -> i64 {
        self.parts
            .iter()
            .find(|(b, _)| *b == body)
            .map_or(-1, |&(_, p)| p)
    }

    /// Reads the engine's arbiters after a substep and accumulates every touching pair.
    pub fn read<P: Physics>(&mut self, physics: &mut P) {
        let mut arbiters = std::mem::take(&mut self.arbiters);
        physics.arbiters(&mut arbiters);
        self.last_count = arbiters.first().map_or(0, |a| a.count);
        for arb in &arbiters {
            if arb.count == 0 {
                continue; // a cached pair that no longer touches
            }
            let (k, sign, part) = match self.link_of(arb.b) {
                // The impulse acts on body a (the human part): −J on the link.
                Some(k) => (k, -1.0, self.part_of(arb.a)),
                None => match self.link_of(arb.a) {
                    Some(k) => (k, 1.0, self.part_of(arb.b)),
                    None => continue,
                },
            };
            self.add(physics, arb, k, sign, part);
        }
        self.arbiters = arbiters;
    }

    fn add<P: Physics>(&mut self, physics: &P, arb: &Arbiter, k: usize, sign: f64, part: i64) {
        let (jx, jy) = (sign * arb.impulse[0], sign * arb.impulse[1]);
        let (nx, ny) = (-sign * arb.normal[0], -sign * arb.normal[1]); // human → link
        let p = &arb.points;
        // Mean of the contact points' midpoints (one or two points per pair).
        let (px, py) = if arb.count == 1 {
            ((p[0][0] + p[1][0]) * 0.5, (p[0][1] + p[1][1]) * 0.5)
        } else {
            (
                ((p[0][0] + p[1][0]) + (p[2][0] + p[3][0])) * 0.25,
                ((p[0][1] + p[1][1]) + (p[2][1] + p[3][1])) * 0.25,
            )
        };
        let pos = physics.body_position(self.links[k]);
        let (s, c) = physics.link_angle(k).sin_cos();
        let ck = self.com[k];
        // The point relative to joint k (the body sits at the centre of mass).
        let (rx, ry) = (px - (pos[0] - ck * c), py - (pos[1] - ck * s));
        let w = jx.hypot(jy);
        let (along, across) = (rx * c + ry * s, -rx * s + ry * c);
        let acc = match self.acc.iter().position(|(l, _)| *l == k) {
            Some(i) => &mut self.acc[i].1,
            None => {
                self.acc.push((k, [0.0; ACC]));
                &mut self.acc.last_mut().expect("just pushed").1
            }
        };
        acc[0] += jx;
        acc[1] += jy;
        acc[2] += rx * jy - ry * jx; // moment of the impulse about joint k
        acc[3] += jx * nx + jy * ny;
        acc[4] += w;
        acc[5] += w * along;
        acc[6] += w * across;
        acc[7] += 1.0;
        acc[8] += along;
        acc[9] += across;
        match self.part_weight.iter_mut().find(|(q, _)| *q == part) {
            Some(entry) => entry.1 += w,
            None => self.part_weight.push((part, w)),
        }
        self.pairs += 1;
    }

    /// Ends the period: writes [link, distance, lateral, point x, y, force x, y, normal force,
    /// part, pairs] and the n torques J_cᵀF (N·m) at the true joint positions `q` (rad) of the
    /// end of the period into `out` (10 + n values). Link and part are −1 and every value 0
    /// when nothing touched. With several touched links the geometric fields describe the one
    /// with the largest impulse and the torques sum all of them.
    pub fn collect<P: Physics>(
        &mut self,
        physics: &P,
        arm: &PlanarArm,
        ws: &mut Workspace,
        q: &[f64],
        out: &mut [f64],
    ) {
        let n = self.links.len();
        let (head, tau) = out.split_at_mut(CONTACT_FIELDS);
        tau.fill(0.0);
        if self.acc.is_empty() {
            head.copy_from_slice(&[-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0]);
            return;
        }
        let inv_dt = 1.0 / self.dt;
        arm.update_kinematics(q, ws);
        let mut best = 0;
        let mut best_mag = -1.0;
        for (i, (k, acc)) in self.acc.iter().enumerate() {
            let (k, force) = (*k, [acc[0] * inv_dt, acc[1] * inv_dt]);
            let moment = acc[2] * inv_dt;
            let joint = arm.point_from_kinematics(ws, k, 0.0);
            let cross = &mut self.scratch[..n];
            cross.fill(0.0);
            arm.add_point_force_torque(ws, k, joint, force, cross);
            for (t, x) in tau[..=k].iter_mut().zip(cross.iter()) {
                *t += moment + x;
            }
            let mag = acc[0].hypot(acc[1]);
            if mag > best_mag {
                (best, best_mag) = (i, mag);
            }
        }
        let (k, acc) = self.acc[best];
        let (dist, lat) = if acc[4] > 0.0 {
            (acc[5] / acc[4], acc[6] / acc[4])
        } else {
            // Touching without impulse: the plain mean of the points.
            (acc[8] / acc[7], acc[9] / acc[7])
        };
        // The point in the base frame from the link's pose at the end of the period.
        let pos = physics.body_position(self.links[k]);
        let (s, c) = physics.link_angle(k).sin_cos();
        let (bx, by) = (pos[0] - self.com[k] * c, pos[1] - self.com[k] * s);
        // The part with the largest impulse (the first of equals).
        let mut part = self.part_weight[0];
        for &(p, w) in &self.part_weight[1..] {
            if w > part.1 {
                part = (p, w);
            }
        }
        head.copy_from_slice(&[
            k as f64,
            dist,
            lat,
            bx + dist * c - lat * s,
            by + dist * s + lat * c,
            acc[0] * inv_dt,
            acc[1] * inv_dt,
            acc[3] * inv_dt,
            part.0 as f64,
            self.pairs as f64,
        ]);
        self.acc.clear();
        self.part_weight.clear();
        self.pairs = 0;
    }
}
