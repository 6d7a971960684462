//! The hand's script: a kinematic wrist that moves along an approach line and pulls a hand
//! body through a spring–damper (the scene, bodies and spring, is built by the Python package;
//! this module moves the wrist and measures the spring).
//!
//! Phases ([`Phase`]): wait until `t_start`; press: the wrist advances at `approach_speed` to
//! its goal (depth mode: the touch coordinate plus `depth`, less the rest length; force mode:
//! the spring compressed by `force / stiffness` with the hand touching at the line's origin);
//! hold for `hold_time` from reaching the goal, with (force mode) the servo
//! ẋ_w = force_gain · (force − F_spring) clipped to [−release_speed, approach_speed], and the
//! line sliding by `slide_distance` along the link at `slide_speed`; release: the wrist returns
//! to its start at `release_speed`; done.
//!
//! Every operation is the one the Python script performed before it moved here, in the same
//! order, so runs are bit-identical to it: `min`/`max` keep Python's choice of operand on ties
//! ([`py_min`], [`py_max`]) and the spring's length is CPython's `math.hypot` ([`hypot`]), not
//! the C library's `hypot` (the two differ by one ulp on 0.05–0.6 % of random pairs).

use phri_core::{Arg, Error, Result};

use crate::physics::{BodyId, Physics};

/// Values the hand adds to a log row: the spring force (N) and the phase index.
pub const HAND_FIELDS: usize = 2;

/// The hand script's phases, in order; the log stores the index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Phase {
    /// Before `t_start`.
    Wait = 0,
    /// The wrist advancing to its goal.
    Press = 1,
    /// At the goal for `hold_time` (servo and slide).
    Hold = 2,
    /// The wrist returning to its start.
    Release = 3,
    /// Back at the start.
    Done = 4,
}

/// What the wrist's goal of the press is set by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HandMode {
    /// `depth` (m) of wrist travel past the first touch.
    Depth,
    /// The spring pushing `force` (N) with the hand at the line's origin; servoed while held.
    Force,
}

/// The script's settings and its approach line (SI units; the line coordinates along
/// `approach` from `origin`, slid along `tangent`).
#[derive(Clone, Debug, PartialEq)]
pub struct HandParams {
    pub mode: HandMode,
    /// Target force (N, force mode).
    pub force: f64,
    /// Target depth past the first touch (m, depth mode).
    pub depth: f64,
    /// Line coordinate of the hand's centre at the first touch (m).
    pub x_touch: f64,
    /// Line coordinate of the wrist at the start (m).
    pub wrist_start: f64,
    pub t_start: f64,
    pub approach_speed: f64,
    pub hold_time: f64,
    pub slide_distance: f64,
    pub slide_speed: f64,
    pub release_speed: f64,
    /// Force servo gain (m/s per N).
    pub force_gain: f64,
    /// Spring stiffness (N/m), damping (N·s/m) and rest length (m).
    pub stiffness: f64,
    pub damping: f64,
    pub rest_length: f64,
    /// The line: its origin (m), the approach direction and the link's direction (unit).
    pub origin: [f64; 2],
    pub approach: [f64; 2],
    pub tangent: [f64; 2],
}

impl HandParams {
    fn check(&self) -> Result<()> {
        let scalars = [
            ("force", self.force),
            ("depth", self.depth),
            ("x_touch", self.x_touch),
            ("wrist_start", self.wrist_start),
            ("t_start", self.t_start),
            ("approach_speed", self.approach_speed),
            ("hold_time", self.hold_time),
            ("slide_distance", self.slide_distance),
            ("slide_speed", self.slide_speed),
            ("release_speed", self.release_speed),
            ("force_gain", self.force_gain),
            ("stiffness", self.stiffness),
            ("damping", self.damping),
            ("rest_length", self.rest_length),
        ];
        let vectors = [
            ("origin", self.origin),
            ("approach", self.approach),
            ("tangent", self.tangent),
        ];
        for (name, value) in scalars {
            if !value.is_finite() {
                return Err(Error::NotFinite {
                    arg: Arg::new(name),
                    value,
                });
            }
        }
        for (name, v) in vectors {
            for (i, &value) in v.iter().enumerate() {
                if !value.is_finite() {
                    return Err(Error::NotFinite {
                        arg: Arg::at(name, i),
                        value,
                    });
                }
            }
        }
        if self.stiffness <= 0.0 {
            return Err(Error::NotPositive {
                arg: Arg::new("stiffness"),
                value: self.stiffness,
            });
        }
        Ok(())
    }
}

/// The script's state (see [`Hand::state`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandState {
    pub phase: Phase,
    /// The spring force at the last update (N).
    pub spring_force: f64,
    /// The wrist's line coordinate and the line's slide for the coming period (m).
    pub wrist: f64,
    pub slide: f64,
    /// When the present phase began (s).
    pub phase_start: f64,
}

/// The hand script on the wrist and hand bodies of a scene.
#[derive(Clone, Debug)]
pub struct Hand {
    p: HandParams,
    wrist_body: BodyId,
    hand_body: BodyId,
    /// The press's goal for the wrist (m).
    goal: f64,
    state: HandState,
}

impl Hand {
    /// The script of `params` on the kinematic `wrist` body and the `hand` body, tied by the
    /// spring the parameters describe; the wrist starts at `params.wrist_start`. Refuses a
    /// non-finite parameter or a stiffness ≤ 0, naming it.
    pub fn try_new(params: HandParams, wrist: BodyId, hand: BodyId) -> Result<Self> {
        params.check()?;
        let goal = match params.mode {
            HandMode::Depth => params.x_touch + params.depth - params.rest_length,
            // The spring compressed by force / k with the hand touching at the origin (x = 0).
            HandMode::Force => params.force / params.stiffness - params.rest_length,
        };
        let state = HandState {
            phase: Phase::Wait,
            spring_force: 0.0,
            wrist: params.wrist_start,
            slide: 0.0,
            phase_start: 0.0,
        };
        Ok(Self {
            p: params,
            wrist_body: wrist,
            hand_body: hand,
            goal,
            state,
        })
    }

    /// New settings for the script on the same bodies, its state kept (a setting changed
    /// between updates). Refuses what [`Hand::try_new`] refuses, leaving the old settings.
    pub fn set_params(&mut self, params: HandParams) -> Result<()> {
        let new = Self::try_new(params, self.wrist_body, self.hand_body)?;
        (self.p, self.goal) = (new.p, new.goal);
        Ok(())
    }

    /// The settings.
    pub fn params(&self) -> &HandParams {
        &self.p
    }

    /// The state after the last [`Hand::update`].
    pub fn state(&self) -> HandState {
        self.state
    }

    /// The wrist and hand bodies.
    pub fn bodies(&self) -> (BodyId, BodyId) {
        (self.wrist_body, self.hand_body)
    }

    /// The spring–damper force pushing the hand towards the link now (N):
    /// k (L0 − ℓ) − c ℓ̇, ℓ the wrist–hand distance.
    pub fn spring_force<P: Physics>(&self, physics: &P) -> f64 {
        let wp = physics.body_position(self.wrist_body);
        let hp = physics.body_position(self.hand_body);
        let wv = physics.body_velocity(self.wrist_body);
        let hv = physics.body_velocity(self.hand_body);
        let (dx, dy) = (hp[0] - wp[0], hp[1] - wp[1]);
        let length = hypot(dx, dy);
        let rate = if length > 0.0 {
            (dx * (hv[0] - wv[0]) + dy * (hv[1] - wv[1])) / length
        } else {
            0.0
        };
        self.p.stiffness * (self.p.rest_length - length) - self.p.damping * rate
    }

    /// Advances the script to time `t` (s) and sets the wrist's position and velocity for the
    /// coming period of `dt` (s). Called once per control tick, before the physics.
    pub fn update<P: Physics>(&mut self, physics: &mut P, t: f64, dt: f64) {
        let f_s = self.spring_force(physics);
        let p = &self.p;
        let s = &mut self.state;
        s.spring_force = f_s;
        let mut phase = s.phase;
        let mut v = 0.0; // wrist speed along the line (m/s)
        let mut v_slide = 0.0;
        if phase == Phase::Wait && t >= p.t_start {
            (phase, s.phase_start) = (Phase::Press, t);
        }
        if phase == Phase::Press {
            let goal = self.goal;
            v = py_min(
                p.approach_speed,
                py_max(-p.release_speed, (goal - s.wrist) / dt),
            );
            if (goal - s.wrist).abs() <= 1e-12 + 1e-9 * goal.abs() {
                (phase, s.phase_start, v) = (Phase::Hold, t, 0.0);
            }
        } else if phase == Phase::Hold {
            if p.mode == HandMode::Force {
                let servo = p.force_gain * (p.force - f_s);
                v = py_min(p.approach_speed, py_max(-p.release_speed, servo));
            }
            let remaining = p.slide_distance - s.slide;
            if remaining != 0.0 {
                v_slide = py_min(p.slide_speed, remaining.abs() / dt).copysign(remaining);
            }
            if t - s.phase_start >= p.hold_time {
                (phase, s.phase_start, v, v_slide) = (Phase::Release, t, 0.0, 0.0);
            }
        }
        if phase == Phase::Release {
            v = py_max(-p.release_speed, (p.wrist_start - s.wrist) / dt);
            if s.wrist <= p.wrist_start + 1e-12 {
                (phase, v) = (Phase::Done, 0.0);
            }
        }
        s.phase = phase;
        let ([px, py], [ux, uy], [tx, ty]) = (p.origin, p.approach, p.tangent);
        let (x, slide) = (s.wrist, s.slide);
        let position = [px + x * ux + slide * tx, py + x * uy + slide * ty];
        let velocity = [v * ux + v_slide * tx, v * uy + v_slide * ty];
        physics.set_body_position(self.wrist_body, position);
        physics.set_body_velocity(self.wrist_body, velocity);
        s.wrist += v * dt;
        s.slide += v_slide * dt;
    }

    /// The values the hand adds to a log row ([`HAND_FIELDS`]): the spring force at the last
    /// update (N) and the phase index.
    pub fn row(&self, out: &mut [f64]) {
        out[0] = self.state.spring_force;
        out[1] = f64::from(self.state.phase as u8);
    }
}

/// Python's `min(a, b)`: `b` only if `b < a`.
#[inline]
fn py_min(a: f64, b: f64) -> f64 {
    if b < a { b } else { a }
}

/// Python's `max(a, b)`: `b` only if `b > a`.
#[inline]
fn py_max(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

/// √(x² + y²) as CPython's `math.hypot` computes it (3.10 and later, `vector_norm`): a
/// power-of-two scaling, exact squares, a compensated sum and one differential correction
/// of the square root; faithfully and almost always correctly rounded.
pub fn hypot(x: f64, y: f64) -> f64 {
    let (x, y) = (x.abs(), y.abs());
    // The largest as CPython finds it: a NaN never is (an infinity beside it wins).
    let mut max = 0.0;
    for v in [x, y] {
        if v > max {
            max = v;
        }
    }
    if max.is_infinite() {
        return max;
    }
    if x.is_nan() || y.is_nan() {
        return f64::NAN;
    }
    norm2([x, y], max)
}

/// `vector_norm` of two finite non-negative values whose largest is `max`.
fn norm2(v: [f64; 2], max: f64) -> f64 {
    if max == 0.0 {
        return max;
    }
    let max_e = frexp_exponent(max);
    if max_e < -1023 {
        // 2^-max_e would overflow: subnormals to normals first.
        let m = f64::MIN_POSITIVE;
        return m * norm2([v[0] / m, v[1] / m], max / m);
    }
    let scale = pow2(-max_e);
    let (mut csum, mut frac1, mut frac2) = (1.0_f64, 0.0_f64, 0.0_f64);
    for x in v {
        let x = x * scale; // lossless
        let (hi, lo) = two_product(x, x);
        let (s, e) = fast_two_sum(csum, hi);
        csum = s;
        frac1 += lo;
        frac2 += e;
    }
    let mut h = (csum - 1.0 + (frac1 + frac2)).sqrt();
    let (hi, lo) = two_product(-h, h);
    let (s, e) = fast_two_sum(csum, hi);
    csum = s;
    frac1 += lo;
    frac2 += e;
    let x = csum - 1.0 + (frac1 + frac2);
    h += x / (2.0 * h);
    h / scale
}

/// x·y as a rounded product and its exact error.
#[inline]
fn two_product(x: f64, y: f64) -> (f64, f64) {
    let z = x * y;
    (z, x.mul_add(y, -z))
}

/// a + b as a rounded sum and its exact error, for |a| ≥ |b|.
#[inline]
fn fast_two_sum(a: f64, b: f64) -> (f64, f64) {
    let x = a + b;
    (x, (a - x) + b)
}

/// The exponent `frexp` gives a finite x > 0: x = m · 2^e with 0.5 ≤ m < 1.
fn frexp_exponent(x: f64) -> i32 {
    let biased = ((x.to_bits() >> 52) & 0x7ff) as i32;
    if biased == 0 {
        // Subnormal: scale into the normal range first (exact).
        return frexp_exponent(x * pow2(54)) - 54;
    }
    biased - 1022
}

/// 2^e exactly, for −1074 ≤ e ≤ 1023.
fn pow2(e: i32) -> f64 {
    if e >= -1022 {
        f64::from_bits(((e + 1023) as u64) << 52)
    } else {
        f64::from_bits(1_u64 << (e + 1074))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hypot_is_exact_on_pythagorean_triples_and_handles_the_edges() {
        assert_eq!(hypot(3.0, 4.0), 5.0);
        assert_eq!(hypot(-5.0, 12.0), 13.0);
        assert_eq!(hypot(0.0, -0.0), 0.0);
        assert_eq!(hypot(f64::NAN, f64::INFINITY), f64::INFINITY);
        assert!(hypot(f64::NAN, 1.0).is_nan());
        assert_eq!(hypot(1e308, 1e308), 1.414_213_562_373_095_1e308);
        let tiny = f64::from_bits(3); // subnormal
        assert_eq!(hypot(tiny, 0.0), tiny);
        assert_eq!(hypot(3e-320, 4e-320), 5e-320_f64);
    }

    #[test]
    fn pow2_and_frexp_agree_with_the_bits() {
        for e in [-1074, -1060, -1023, -1022, -1, 0, 1, 1023] {
            let x = pow2(e);
            if e >= -1022 {
                assert_eq!(x, 2f64.powi(e));
            }
            assert_eq!(frexp_exponent(x), e + 1);
        }
        assert_eq!(pow2(-1074), f64::from_bits(1));
        assert_eq!(frexp_exponent(0.75), 0);
    }
}
