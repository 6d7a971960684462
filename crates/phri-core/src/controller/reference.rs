//! The nominal reference `q_d` and its derivatives: given by the caller, or generated on the
//! controller's own clock.

use super::config::Trajectory;
use crate::model::dim::Dim;

/// A position, velocity and acceleration per joint (rad, rad/s, rad/s²).
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(bound = "D::Vector: crate::model::Persist"))]
pub(crate) struct Setpoint<D: Dim> {
    pub(crate) q: D::Vector,
    pub(crate) qd: D::Vector,
    pub(crate) qdd: D::Vector,
}

impl<D: Dim> Setpoint<D> {
    pub(crate) fn zeros(dim: D) -> Self {
        Self {
            q: dim.vector(),
            qd: dim.vector(),
            qdd: dim.vector(),
        }
    }

    /// `self ← other`.
    #[inline(always)]
    pub(crate) fn copy_from(&mut self, other: &Self) {
        self.q.as_mut().copy_from_slice(other.q.as_ref());
        self.qd.as_mut().copy_from_slice(other.qd.as_ref());
        self.qdd.as_mut().copy_from_slice(other.qdd.as_ref());
    }

    /// Standing still at `q`.
    #[inline(always)]
    pub(crate) fn hold_at(&mut self, q: &[f64]) {
        self.q.as_mut().copy_from_slice(q);
        self.qd.as_mut().fill(0.0);
        self.qdd.as_mut().fill(0.0);
    }
}

/// The nominal reference stage: owns the trajectory and the sampled `q_d`.
#[derive(Debug, Clone)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound = "D: crate::model::Persist, Setpoint<D>: crate::model::Persist")
)]
pub(crate) struct Reference<D: Dim> {
    dim: D,
    trajectory: Trajectory,
    pub(crate) nominal: Setpoint<D>,
}

impl<D: Dim> Reference<D> {
    /// `q_d = 0`, fixed.
    pub(crate) fn new(dim: D) -> Self {
        Self {
            dim,
            trajectory: Trajectory::Fixed,
            nominal: Setpoint::zeros(dim),
        }
    }

    /// A fixed reference (checked by the caller); `None` derivatives are zero.
    pub(crate) fn set_fixed(&mut self, q_d: &[f64], qd_d: Option<&[f64]>, qdd_d: Option<&[f64]>) {
        let s = &mut self.nominal;
        s.q.as_mut().copy_from_slice(q_d);
        match qd_d {
            Some(v) => s.qd.as_mut().copy_from_slice(v),
            None => s.qd.as_mut().fill(0.0),
        }
        match qdd_d {
            Some(v) => s.qdd.as_mut().copy_from_slice(v),
            None => s.qdd.as_mut().fill(0.0),
        }
        self.trajectory = Trajectory::Fixed;
    }

    /// A generated reference (its vectors checked by the caller).
    pub(crate) fn set_trajectory(&mut self, trajectory: Trajectory) {
        self.trajectory = trajectory;
    }

    /// Samples the trajectory at step `steps` of period `dt` (a fixed reference stays).
    #[inline]
    pub(crate) fn sample(&mut self, steps: u64, dt: f64) {
        if let Trajectory::Sinusoid {
            offset,
            amplitude,
            frequency,
            phase,
        } = &self.trajectory
        {
            let n = self.dim.n();
            let t = steps as f64 * dt;
            let s = &mut self.nominal;
            let (q, qd, qdd) = (
                &mut s.q.as_mut()[..n],
                &mut s.qd.as_mut()[..n],
                &mut s.qdd.as_mut()[..n],
            );
            for i in 0..n {
                let w = 2.0 * std::f64::consts::PI * frequency[i];
                let (sn, c) = (w * t + phase[i]).sin_cos();
                q[i] = offset[i] + amplitude[i] * sn;
                qd[i] = amplitude[i] * w * c;
                qdd[i] = -amplitude[i] * w * w * sn;
            }
        }
    }
}
