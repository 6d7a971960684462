//! The plain C types: setting encodings, enums, and the structs results are written into.
//!
//! Enum-valued fields and arguments are `int32_t` in C (an out-of-range integer from C is then
//! refused with `PHRI_STATUS_INVALID`, never undefined behaviour); the enums below name their
//! values. In every settings enum 0 is "use the default", so a zero-initialized settings struct
//! asks for every default.

use phri_core::{ContactEstimate, EstimateStatus};

use crate::abi::Failure;

/// A per-joint setting. `len` 0: the default (`values` is not read); 1: the same value on every
/// joint; n: one value per joint. `values` must hold `len` doubles and is read only during the
/// call it is passed to.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PhriPerJoint {
    pub values: *const f64,
    pub len: usize,
}

impl PhriPerJoint {
    pub(crate) const NONE: Self = Self {
        values: std::ptr::null(),
        len: 0,
    };

    /// The values given (`None` for the default). A length other than 1 or `n` is refused
    /// before anything is read.
    ///
    /// # Safety
    /// With `len` > 0, `values` points to `len` readable doubles.
    pub(crate) unsafe fn read(
        self,
        arg: &'static str,
        n: usize,
    ) -> Result<Option<Vec<f64>>, Failure> {
        if self.len == 0 {
            return Ok(None);
        }
        if self.len != 1 && self.len != n {
            return Err(Failure::Core(phri_core::Error::PerJointLength {
                arg,
                n,
                got: self.len,
            }));
        }
        Ok(Some(
            unsafe { crate::abi::input(self.values, self.len, arg)? }.to_vec(),
        ))
    }
}

/// A scalar setting. `given` 0: the default (`value` is not read); otherwise `value` is used.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct PhriScalar {
    pub given: u8,
    pub value: f64,
}

impl PhriScalar {
    pub(crate) const NONE: Self = Self {
        given: 0,
        value: 0.0,
    };

    pub(crate) fn get(self) -> Option<f64> {
        (self.given != 0).then_some(self.value)
    }
}

/// Which residual drives detection, estimation and the reaction.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriResidual {
    /// The default: the error-based residual.
    Default = 0,
    /// `M K_P (q − q_d)` (valid under computed torque).
    Error = 1,
    /// The momentum observer (valid under any controller).
    Momentum = 2,
    /// The disturbance observer on the filtered momentum dynamics (valid under any controller;
    /// gain `bandwidth` of `PhriGeneratorGains`).
    Dob = 3,
    /// The super-twisting momentum observer (valid under any controller; gains `k1`, `k2`,
    /// `t1`, `t2` of `PhriGeneratorGains`).
    SuperTwisting = 4,
}

/// What the controller does while a collision is detected.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriReaction {
    /// The default: no reaction.
    Default = 0,
    /// Keep tracking the reference.
    None = 1,
    /// Hold the position at detection (latched until `phri_controller_resume` or a reset).
    Stop = 2,
    /// The paper's reaction strategy (gain `kc`).
    Strategy = 3,
    /// Joint impedance around the reference (`stiffness`, `damping`).
    Impedance = 4,
    /// Torque reflex (`reflex_gain`, `reflex_duration`), then a latched hold.
    Reflex = 5,
}

/// Direct or adaptive contact-point estimation.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriEstimatorMethod {
    /// The default: adaptive.
    Default = 0,
    Adaptive = 1,
    Direct = 2,
}

/// A setting that is on or off.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriSwitch {
    /// The default (off for every switch so far).
    Default = 0,
    Off = 1,
    On = 2,
}

/// How the exact plant advances one period.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriIntegrator {
    /// The default: classical fourth-order Runge–Kutta.
    Default = 0,
    Rk4 = 1,
    /// Semi-implicit Euler: one dynamics evaluation per period, first order.
    Euler = 2,
}

/// The per-joint signals of the controller's last step (`phri_controller_signal`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriSignal {
    /// The momentum residual (N·m).
    MomentumResidual = 0,
    /// The error-based residual (N·m); its exact solved form while the error-residual reaction
    /// strategy is engaged.
    ErrorResidual = 1,
    /// The residual in use, bias removed (N·m).
    Residual = 2,
    /// The commanded, saturated torque (N·m).
    Torque = 3,
    /// The position reference tracked (rad): q_d, or the reaction's reference.
    Reference = 4,
    /// The nominal reference q_d (rad).
    Desired = 5,
    /// The bias subtracted from the residual in use (N·m).
    Bias = 6,
}

/// Why a contact estimate is (not) valid: the `status` of a `PhriEstimate`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriEstimateStatus {
    /// Force and point estimated.
    Ok = 0,
    /// Estimated, with the point clamped to the link.
    Clamped = 1,
    /// No colliding link.
    NoContact = 2,
    /// Link 0: only the joint torque is observable.
    TorqueOnly = 3,
    /// The configuration makes the force or its point unobservable.
    Singular = 4,
    /// The force is along the link: the point is held.
    Tangential = 5,
    /// The force is below `min_force`: the point is held.
    BelowMinForce = 6,
    /// An intermediate of the update was not finite (an input far outside the model's
    /// range): nothing is estimated, every number is zero.
    NonFinite = 7,
}

impl PhriEstimateStatus {
    /// The C value of a core status (the core's stable code).
    pub(crate) fn code(s: EstimateStatus) -> i32 {
        i32::from(s.code())
    }
}

/// One step's contact estimate. Every number is finite; force and point are usable when
/// `valid` is 1.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhriEstimate {
    /// The link the estimate is for (−1: none).
    pub link: i64,
    /// Contact force, base frame (N).
    pub force: [f64; 2],
    /// Force component along the link's normal (N).
    pub normal_force: f64,
    /// Contact point: distance along the link from its joint (m).
    pub distance: f64,
    /// That point in the base frame (m).
    pub point: [f64; 2],
    /// Moment of the contact wrench about the point the estimate was computed at (N·m).
    pub moment: f64,
    /// 1 when force and point are usable, else 0.
    pub valid: i32,
    /// A `PhriEstimateStatus`.
    pub status: i32,
}

impl From<&ContactEstimate> for PhriEstimate {
    fn from(e: &ContactEstimate) -> Self {
        Self {
            link: e.link.map_or(-1, |l| l as i64),
            force: e.force,
            normal_force: e.normal_force,
            distance: e.distance,
            point: e.point,
            moment: e.moment,
            valid: i32::from(e.is_valid()),
            status: PhriEstimateStatus::code(e.status),
        }
    }
}

/// The controller's detection state and clock after its last step.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhriDetection {
    /// 1 while a collision is in progress.
    pub active: i32,
    /// The isolated link of the current collision (−1: none).
    pub link: i64,
    /// 1 while some residual is above its contact level (or a collision is in progress).
    pub contact: i32,
    /// 1 while a stop (or a reflex's hold) is latched.
    pub latched: i32,
    /// 1 while a bias capture is in progress (detection is off meanwhile).
    pub capturing_bias: i32,
    /// Collisions detected since the last reset.
    pub detections: u64,
    /// 1 when `detection_time` holds the time of the current or last detection.
    pub has_detection_time: i32,
    /// Controller time of the current or last detection (s; 0 when `has_detection_time` is 0).
    pub detection_time: f64,
    /// Time of the last step on the controller's clock (s): step k is at k·dt.
    pub time: f64,
    /// Steps since the last reset.
    pub steps: u64,
}

/// A force applied by the exact plant at a point of a link.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhriPointForce {
    /// 0-based link index.
    pub link: i64,
    /// Distance from joint `link` along the link (m), in [0, l_link].
    pub distance: f64,
    /// Base-frame force (Fx, Fy) (N).
    pub force: [f64; 2],
}

/// Reads an enum-valued `int32_t` (0 = default → `None`).
pub(crate) fn decode<E: Copy>(
    arg: &'static str,
    value: i32,
    values: &[E],
    expected: &'static str,
) -> Result<Option<E>, Failure> {
    match value {
        0 => Ok(None),
        v if v > 0 && (v as usize) <= values.len() => Ok(Some(values[v as usize - 1])),
        got => Err(Failure::BadEnum {
            arg,
            expected,
            got: i64::from(got),
        }),
    }
}
