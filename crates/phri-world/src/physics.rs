//! What the world needs from a rigid-body engine: the link bodies' poses and velocities, body
//! torques, a step, and the contacts of the step; for the hand script, a body's position and
//! velocity, read and set.

/// A body of the engine, by an identity the engine gives it (for Chipmunk: its address).
pub type BodyId = usize;

/// One contact pair ("arbiter") as the engine caches it after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Arbiter {
    /// The two bodies; the impulse acts on `a`, the normal points from `a` to `b`.
    pub a: BodyId,
    /// See `a`.
    pub b: BodyId,
    /// Contact points of the pair now (0: cached but no longer touching, 1 or 2).
    pub count: i32,
    /// Total impulse of the step on `a` (N·s).
    pub impulse: [f64; 2],
    /// Contact normal, from `a` to `b`.
    pub normal: [f64; 2],
    /// Contact points on `a` and on `b` of the first and the second point (m): a1, b1, a2, b2.
    pub points: [[f64; 2]; 4],
}

/// The rigid-body engine the world drives: one body per link, joints between them, whatever
/// else the scene holds (the human). Bodies are placed at the link's centre of mass; angles are
/// absolute (θ_k = q_0 + … + q_k).
pub trait Physics {
    /// The body of link `k`.
    fn link_body(&self, k: usize) -> BodyId;
    /// Absolute angle (rad) of link `k`'s body.
    fn link_angle(&self, k: usize) -> f64;
    /// Absolute angular velocity (rad/s) of link `k`'s body.
    fn link_angular_velocity(&self, k: usize) -> f64;
    /// Position (m, base frame) of a body's origin (a link's centre of mass).
    fn body_position(&self, body: BodyId) -> [f64; 2];
    /// Velocity (m/s) of a body's origin.
    fn body_velocity(&self, body: BodyId) -> [f64; 2];
    /// Places a body's origin at `p` (m): the hand script's kinematic wrist.
    fn set_body_position(&mut self, body: BodyId, p: [f64; 2]);
    /// Sets a body's velocity (m/s): the hand script's kinematic wrist.
    fn set_body_velocity(&mut self, body: BodyId, v: [f64; 2]);
    /// Sets the torque (N·m) on link `k`'s body for the next step (engines clear it after).
    fn set_link_torque(&mut self, k: usize, torque: f64);
    /// Advances the scene by `h` seconds.
    fn step(&mut self, h: f64);
    /// Every cached contact pair into `out` (cleared first).
    fn arbiters(&mut self, out: &mut Vec<Arbiter>);
}
