//! `PhriProfile`: a robot profile (the TOML file `phri analyze --save-profile` and the Python
//! `phri.io.save_profile` write) read into the model, the joint map, the friction, the torque
//! limits and the calibrated detection settings, and a controller configured from it.
//!
//! The format is the Python reader's (`phri.io.profile`), validated the same way: a known
//! `[profile]` format and version, no unknown table or key, every number finite (a torque
//! limit may be `inf`), lengths, masses, inertias, limits, thresholds and release levels
//! positive, every per-joint list one value per joint, release levels at most their
//! thresholds. Every refusal names the file and the key, e.g.
//! `robot.toml: detection.release: must not exceed the thresholds`.

use std::ffi::{CStr, CString, c_char};

use phri_core::defaults::ControllerOptions;
use phri_core::{JointFriction, PlanarArm, ResidualKind};
use serde::Deserialize;

use crate::abi::{
    Failure, Header, Object, Output, PhriStatus, check_n, create, destroy, get, place, read,
    with_ref,
};
use crate::arm::PhriArm;
use crate::controller::{PhriController, PhriControllerOptions, PhriGeneratorGains};

/// The `[profile]` table's format name and the version this library reads.
const FORMAT: &str = "phri-profile";
const VERSION: i64 = 1;

// ------------------------------------------------------------------------------- the file
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    profile: Option<RawHead>,
    robot: Option<RawRobot>,
    joints: Option<RawJoints>,
    friction: Option<RawFriction>,
    detection: Option<RawDetection>,
}

#[derive(Deserialize)]
struct RawHead {
    format: Option<toml::Value>,
    version: Option<toml::Value>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    lengths: Option<Vec<f64>>,
    masses: Option<Vec<f64>>,
    com: Option<Vec<f64>>,
    inertias: Option<Vec<f64>>,
    gravity: Option<f64>,
    rotor_inertia: Option<Vec<f64>>,
    gear_ratio: Option<Vec<f64>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawJoints {
    names: Option<Vec<String>>,
    signs: Option<Vec<f64>>,
    offsets: Option<Vec<f64>>,
    torque_limits: Option<Vec<f64>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawFriction {
    viscous: Option<Vec<f64>>,
    coulomb: Option<Vec<f64>>,
    #[serde(rename = "static")]
    static_level: Option<Vec<f64>>,
    stribeck_velocity: Option<Vec<f64>>,
    smoothing_velocity: Option<Vec<f64>>,
}

impl RawFriction {
    fn is_empty(&self) -> bool {
        self.viscous.is_none()
            && self.coulomb.is_none()
            && self.static_level.is_none()
            && self.stribeck_velocity.is_none()
            && self.smoothing_velocity.is_none()
    }
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawDetection {
    observer_gain: Option<f64>,
    velocity: Option<String>,
    torque: Option<String>,
    bias: Option<Vec<f64>>,
    thresholds: Option<Vec<f64>>,
    release: Option<Vec<f64>>,
    // Where the thresholds come from: kept by the Python reader, not needed here.
    #[allow(dead_code)]
    provenance: Option<toml::Table>,
}

// ---------------------------------------------------------------------------- the profile
/// A robot profile read and validated (see the module).
pub(crate) struct Profile {
    arm: PlanarArm,
    names: Vec<CString>,
    signs: Vec<f64>,
    offsets: Vec<f64>,
    torque_limits: Option<Vec<f64>>,
    friction: Option<JointFriction>,
    observer_gain: Option<f64>,
    velocity: CString,
    torque: CString,
    bias: Option<Vec<f64>>,
    thresholds: Option<Vec<f64>>,
    release: Option<Vec<f64>>,
}

/// A refusal naming the file (`src`) and the key.
fn refuse(status: PhriStatus, src: &str, message: impl std::fmt::Display) -> Failure {
    Failure::Profile {
        status,
        message: format!("{src}: {message}"),
    }
}

/// The dotted key (`table.key`) whose text holds byte `offset` of `text`: the last table
/// header and the last `key =` line at or before it (for a parse error's span).
fn key_at(text: &str, offset: usize) -> String {
    let mut table = String::new();
    let mut key = String::new();
    let mut start = 0;
    for line in text.split_inclusive('\n') {
        if start > offset {
            break;
        }
        let t = line.trim();
        if let Some(h) = t.strip_prefix('[') {
            table = h
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim()
                .into();
            key.clear();
        } else if let Some((k, _)) = t.split_once('=') {
            if !t.starts_with('#') {
                key = k.trim().trim_matches('"').into();
            }
        }
        start += line.len();
    }
    match (table.is_empty(), key.is_empty()) {
        (_, true) => table,
        (true, false) => key,
        (false, false) => format!("{table}.{key}"),
    }
}

/// `v` has one value per joint (`n`), each finite (or `inf` when `inf_ok`), and positive when
/// `positive`.
fn check_vector(
    src: &str,
    key: &str,
    v: &[f64],
    n: usize,
    positive: bool,
    inf_ok: bool,
) -> Result<(), Failure> {
    if v.len() != n {
        return Err(refuse(
            PhriStatus::Shape,
            src,
            format_args!("{key}: has {} entries for {n} joints", v.len()),
        ));
    }
    if !v
        .iter()
        .all(|x| x.is_finite() || (inf_ok && *x == f64::INFINITY))
    {
        return Err(refuse(
            PhriStatus::Domain,
            src,
            format_args!("{key}: must be finite, got {v:?}"),
        ));
    }
    if positive && !v.iter().all(|&x| x > 0.0) {
        return Err(refuse(
            PhriStatus::Domain,
            src,
            format_args!("{key}: must be > 0 (N·m), got {v:?}"),
        ));
    }
    Ok(())
}

impl Profile {
    /// Parses and validates the text of the profile file `src`.
    pub(crate) fn parse(text: &str, src: &str) -> Result<Self, Failure> {
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let key = e.span().map(|s| key_at(text, s.start)).unwrap_or_default();
            let line = e
                .span()
                .map(|s| text.bytes().take(s.start).filter(|&b| b == b'\n').count() + 1);
            let at = match (key.is_empty(), line) {
                (false, Some(l)) => format!("{key} (line {l}): "),
                (true, Some(l)) => format!("line {l}: "),
                _ => String::new(),
            };
            refuse(
                PhriStatus::Invalid,
                src,
                format_args!("{at}{}", e.message().trim()),
            )
        })?;
        let head = raw
            .profile
            .ok_or_else(|| refuse(PhriStatus::Invalid, src, "no [profile] table"))?;
        if head.format.as_ref().and_then(toml::Value::as_str) != Some(FORMAT) {
            return Err(refuse(
                PhriStatus::Invalid,
                src,
                format_args!(
                    "profile.format: expected \"{FORMAT}\", got {}",
                    show(head.format.as_ref())
                ),
            ));
        }
        if head.version.as_ref().and_then(toml::Value::as_integer) != Some(VERSION) {
            return Err(refuse(
                PhriStatus::Invalid,
                src,
                format_args!(
                    "profile.version: this phri reads version {VERSION}, got {}",
                    show(head.version.as_ref())
                ),
            ));
        }
        let robot = raw
            .robot
            .ok_or_else(|| refuse(PhriStatus::Invalid, src, "no [robot] table"))?;
        let arm = build_arm(robot).map_err(|e| match e {
            Failure::Core(e) => refuse(status_of(&e), src, format_args!("robot.{e}")),
            other => other,
        })?;
        let n = arm.n();

        let joints = raw.joints.unwrap_or_default();
        let names = joints.names.unwrap_or_default();
        if !names.is_empty() && names.len() != n {
            return Err(refuse(
                PhriStatus::Shape,
                src,
                format_args!("joints.names: has {} entries for {n} joints", names.len()),
            ));
        }
        let names = names
            .into_iter()
            .map(|s| {
                CString::new(s).map_err(|_| {
                    refuse(PhriStatus::Invalid, src, "joints.names: a name holds a NUL")
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let signs = joints.signs.unwrap_or_else(|| vec![1.0; n]);
        check_vector(src, "joints.signs", &signs, n, false, false)?;
        if !signs.iter().all(|&s| s == 1.0 || s == -1.0) {
            return Err(refuse(
                PhriStatus::Domain,
                src,
                "joints.signs: expected +1 or −1 per joint",
            ));
        }
        let offsets = joints.offsets.unwrap_or_else(|| vec![0.0; n]);
        check_vector(src, "joints.offsets", &offsets, n, false, false)?;
        if let Some(v) = &joints.torque_limits {
            check_vector(src, "joints.torque_limits", v, n, true, true)?;
        }

        // An empty `[friction]` table is no friction, as in the Python reader.
        let friction = match raw.friction.filter(|f| !f.is_empty()) {
            None => None,
            Some(f) => Some(build_friction(f, n).map_err(|e| match e {
                Failure::Core(e) => refuse(status_of(&e), src, format_args!("friction.{e}")),
                other => other,
            })?),
        };

        let det = raw.detection.unwrap_or_default();
        for (key, v) in [
            ("detection.bias", &det.bias),
            ("detection.thresholds", &det.thresholds),
            ("detection.release", &det.release),
        ] {
            if let Some(v) = v {
                check_vector(src, key, v, n, key != "detection.bias", false)?;
            }
        }
        match (&det.thresholds, &det.release) {
            (Some(t), Some(r)) => {
                if r.iter().zip(t).any(|(r, t)| r > t) {
                    return Err(refuse(
                        PhriStatus::Invalid,
                        src,
                        "detection.release: must not exceed the thresholds",
                    ));
                }
            }
            (None, None) => {}
            _ => {
                return Err(refuse(
                    PhriStatus::Invalid,
                    src,
                    "detection.thresholds and detection.release go together",
                ));
            }
        }
        if let Some(g) = det.observer_gain {
            if !(g.is_finite() && g > 0.0) {
                return Err(refuse(
                    PhriStatus::Domain,
                    src,
                    "detection.observer_gain: must be > 0 (1/s)",
                ));
            }
        }
        let velocity = det.velocity.unwrap_or_else(|| "zero-phase".into());
        if !["zero-phase", "causal", "logged"].contains(&velocity.as_str()) {
            return Err(refuse(
                PhriStatus::Invalid,
                src,
                format_args!("detection.velocity: unknown estimate {velocity:?}"),
            ));
        }
        let torque = det.torque.unwrap_or_default();
        if !["", "held", "sampled"].contains(&torque.as_str()) {
            return Err(refuse(
                PhriStatus::Invalid,
                src,
                "detection.torque: expected \"held\" or \"sampled\"",
            ));
        }
        Ok(Self {
            arm,
            names,
            signs,
            offsets,
            torque_limits: joints.torque_limits,
            friction,
            observer_gain: det.observer_gain,
            // Checked above against a fixed list of NUL-free words.
            velocity: CString::new(velocity).unwrap_or_default(),
            torque: CString::new(torque).unwrap_or_default(),
            bias: det.bias,
            thresholds: det.thresholds,
            release: det.release,
        })
    }

    /// The controller options of this profile: `given`'s settings, and where it leaves one at
    /// its default, the profile's observer gain, thresholds, release levels and torque limits;
    /// the profile's friction; and the momentum residual (the one the thresholds were
    /// calibrated on) unless `given` chooses a residual.
    fn controller_options(&self, mut given: ControllerOptions) -> ControllerOptions {
        given.residual = given.residual.or(Some(ResidualKind::Momentum));
        if given.observer_gain.is_none() {
            given.observer_gain = self.observer_gain.map(|g| vec![g]);
        }
        if given.threshold.is_none() && given.release.is_none() {
            given.threshold.clone_from(&self.thresholds);
            given.release.clone_from(&self.release);
        }
        if given.torque_limit.is_none() {
            given.torque_limit.clone_from(&self.torque_limits);
        }
        given.friction.clone_from(&self.friction);
        given
    }
}

/// The status of a core refusal (as `Failure::status` maps it).
fn status_of(e: &phri_core::Error) -> PhriStatus {
    Failure::Core(e.clone()).status()
}

/// A value of the `[profile]` table as the message shows it.
fn show(v: Option<&toml::Value>) -> String {
    match v {
        None => "nothing".into(),
        Some(toml::Value::String(s)) => format!("{s:?}"),
        Some(toml::Value::Integer(i)) => i.to_string(),
        Some(toml::Value::Float(x)) => x.to_string(),
        Some(toml::Value::Boolean(b)) => b.to_string(),
        Some(other) => format!("a {}", other.type_str()),
    }
}

/// The arm of a `[robot]` table: phri's default robot when neither lengths nor masses are
/// given; the centres of mass mid-link and uniform-rod inertias when not given.
fn build_arm(r: RawRobot) -> Result<PlanarArm, Failure> {
    let gravity = r.gravity.unwrap_or(0.0);
    let base = match (&r.lengths, &r.masses) {
        (None, None) => PlanarArm::default_robot(),
        (Some(l), Some(m)) => PlanarArm::uniform_rods(l, m, gravity)?,
        (None, Some(_)) | (Some(_), None) => {
            let missing = if r.lengths.is_none() {
                "lengths"
            } else {
                "masses"
            };
            return Err(Failure::Core(phri_core::Error::Invalid {
                arg: missing,
                reason: "required when the other of lengths/masses is given".into(),
            }));
        }
    };
    let com = r.com.as_deref().unwrap_or(base.com());
    let inertias = r.inertias.as_deref().unwrap_or(base.inertias());
    let arm = PlanarArm::try_new(base.lengths(), base.masses(), com, inertias, gravity)?;
    Ok(arm.with_drives(r.rotor_inertia.as_deref(), r.gear_ratio.as_deref())?)
}

/// The friction of a `[friction]` table for `n` joints (viscous and coulomb required; the
/// Stribeck term needs both of its keys).
fn build_friction(f: RawFriction, n: usize) -> Result<JointFriction, Failure> {
    let required = |v: Option<Vec<f64>>, arg: &'static str| {
        v.ok_or(Failure::Core(phri_core::Error::Invalid {
            arg,
            reason: "required".into(),
        }))
    };
    let viscous = required(f.viscous, "viscous")?;
    let coulomb = required(f.coulomb, "coulomb")?;
    let smoothing = f
        .smoothing_velocity
        .unwrap_or_else(|| vec![phri_core::DEFAULT_SMOOTHING_VELOCITY]);
    let friction = JointFriction::try_new(n, &viscous, &coulomb, &smoothing)?;
    match (f.static_level, f.stribeck_velocity) {
        (None, None) => Ok(friction),
        (Some(s), Some(v)) => Ok(friction.with_stribeck(&s, &v)?),
        (s, _) => {
            let arg = if s.is_some() {
                "stribeck_velocity"
            } else {
                "static"
            };
            Err(Failure::Core(phri_core::Error::Invalid {
                arg,
                reason: format!(
                    "required with {} (the Stribeck term needs both)",
                    if s.is_some() {
                        "static"
                    } else {
                        "stribeck_velocity"
                    }
                ),
            }))
        }
    }
}

// ------------------------------------------------------------------------------- the C ABI
/// An opaque robot-profile handle (see `phri_profile_load`).
#[repr(C)]
pub struct PhriProfile {
    header: Header,
    inner: Profile,
}

impl Object for PhriProfile {
    const TAG: u64 = u64::from_le_bytes(*b"phriPRF1");
    const NAME: &'static str = "PhriProfile";
}

/// The per-joint values a profile holds (`phri_profile_values`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriProfileValue {
    /// `joints.signs`: +1 or −1 (−1: the log's joint turns the other way); +1 when not given.
    Signs = 0,
    /// `joints.offsets` (rad), added to the signed log angle; 0 when not given.
    Offsets = 1,
    /// `joints.torque_limits` (N·m, may be infinite).
    TorqueLimits = 2,
    /// `detection.bias` (N·m): the residual's offset at rest.
    Bias = 3,
    /// `detection.thresholds` (N·m).
    Thresholds = 4,
    /// `detection.release` (N·m).
    Release = 5,
    /// `friction.viscous` (N·m·s/rad).
    FrictionViscous = 6,
    /// `friction.coulomb` (N·m).
    FrictionCoulomb = 7,
    /// `friction.static` (N·m; with the Stribeck term only).
    FrictionStatic = 8,
    /// `friction.stribeck_velocity` (rad/s; with the Stribeck term only).
    FrictionStribeckVelocity = 9,
    /// `friction.smoothing_velocity` (rad/s; its default when the file has friction without
    /// it).
    FrictionSmoothingVelocity = 10,
}

/// The texts a profile holds (`phri_profile_text`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhriProfileText {
    /// `detection.velocity`: "zero-phase" (the default), "causal" or "logged".
    Velocity = 0,
    /// `detection.torque`: "held", "sampled", or "" (each log's own).
    Torque = 1,
}

/// Reads and validates the robot profile in the file `path` (a NUL-terminated UTF-8 path) and
/// stores it in `*out`. A refused file (missing, not TOML, an unknown format or version, an
/// unknown key, a value out of range, a per-joint list of the wrong length, release levels
/// above the thresholds) returns its error with a message naming the file and the key, e.g.
/// "robot.toml: joints.torque_limits: has 3 entries for 2 joints". Allocates.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_load(
    path: *const c_char,
    out: *mut *mut PhriProfile,
) -> PhriStatus {
    unsafe {
        create(out, || {
            if path.is_null() {
                return Err(Failure::Null("path"));
            }
            let src = CStr::from_ptr(path)
                .to_str()
                .map_err(|_| refuse(PhriStatus::Invalid, "path", "not valid UTF-8"))?;
            let text = std::fs::read_to_string(src).map_err(|e| {
                let why = match e.kind() {
                    std::io::ErrorKind::NotFound => "no such profile file".to_string(),
                    std::io::ErrorKind::InvalidData => "not UTF-8 text".to_string(),
                    _ => format!("cannot read it: {e}"),
                };
                refuse(PhriStatus::Invalid, src, why)
            })?;
            Ok(PhriProfile {
                header: Header::new::<PhriProfile>(),
                inner: Profile::parse(&text, src)?,
            })
        })
    }
}

/// Destroys the profile in `*profile` and sets `*profile` to NULL (NULL: nothing).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_destroy(profile: *mut *mut PhriProfile) {
    unsafe { destroy(profile) }
}

/// The number of joints.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_n(profile: *const PhriProfile, n: *mut usize) -> PhriStatus {
    unsafe {
        with_ref(profile, |p| {
            *place(n, "n")? = p.inner.arm.n();
            Ok(())
        })
    }
}

/// Creates in `*out` the profile's arm (its model with its drives); the caller destroys it
/// with `phri_arm_destroy`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_arm(
    profile: *const PhriProfile,
    out: *mut *mut PhriArm,
) -> PhriStatus {
    unsafe {
        create(out, || {
            let p = get(profile)?;
            Ok(PhriArm::new(p.inner.arm.clone()))
        })
    }
}

/// Copies the per-joint values `which` (a `PhriProfileValue`) into `out` (`n` values, the
/// profile's joints) and sets `*given` to 1; when the profile does not hold them (no torque
/// limits, not calibrated, no friction) sets `*given` to 0 and writes nothing to `out`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_values(
    profile: *const PhriProfile,
    which: i32,
    out: *mut f64,
    n: usize,
    given: *mut i32,
) -> PhriStatus {
    unsafe {
        with_ref(profile, |p| {
            let p = &p.inner;
            check_n("n", n, p.arm.n())?;
            let f = p.friction.as_ref();
            let values: Option<&[f64]> = match which {
                w if w == PhriProfileValue::Signs as i32 => Some(&p.signs),
                w if w == PhriProfileValue::Offsets as i32 => Some(&p.offsets),
                w if w == PhriProfileValue::TorqueLimits as i32 => p.torque_limits.as_deref(),
                w if w == PhriProfileValue::Bias as i32 => p.bias.as_deref(),
                w if w == PhriProfileValue::Thresholds as i32 => p.thresholds.as_deref(),
                w if w == PhriProfileValue::Release as i32 => p.release.as_deref(),
                w if w == PhriProfileValue::FrictionViscous as i32 => f.map(|f| f.viscous()),
                w if w == PhriProfileValue::FrictionCoulomb as i32 => f.map(|f| f.coulomb()),
                w if w == PhriProfileValue::FrictionStatic as i32 => {
                    f.and_then(|f| f.static_level())
                }
                w if w == PhriProfileValue::FrictionStribeckVelocity as i32 => {
                    f.and_then(|f| f.stribeck_velocity())
                }
                w if w == PhriProfileValue::FrictionSmoothingVelocity as i32 => {
                    f.map(|f| f.smoothing_velocity())
                }
                got => {
                    return Err(Failure::BadEnum {
                        arg: "which",
                        expected: "a PhriProfileValue from PHRI_PROFILE_VALUE_SIGNS (0) to \
                                   PHRI_PROFILE_VALUE_FRICTION_SMOOTHING_VELOCITY (10)",
                        got: i64::from(got),
                    });
                }
            };
            let given = place(given, "given")?;
            let out = Output::new(out, n, "out")?;
            match values {
                Some(v) => {
                    out.write(v);
                    *given = 1;
                }
                None => *given = 0,
            }
            Ok(())
        })
    }
}

/// The calibrated observer gain K_I (1/s) into `*gain` with `*given` 1, or `*given` 0 (and
/// `*gain` untouched) when the profile has none.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_observer_gain(
    profile: *const PhriProfile,
    gain: *mut f64,
    given: *mut i32,
) -> PhriStatus {
    unsafe {
        with_ref(profile, |p| {
            let given = place(given, "given")?;
            let gain = place(gain, "gain")?;
            match p.inner.observer_gain {
                Some(g) => {
                    *gain = g;
                    *given = 1;
                }
                None => *given = 0,
            }
            Ok(())
        })
    }
}

/// The text `which` (a `PhriProfileText`) into `*out` (NUL-terminated, owned by the profile:
/// valid until it is destroyed).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_text(
    profile: *const PhriProfile,
    which: i32,
    out: *mut *const c_char,
) -> PhriStatus {
    unsafe {
        with_ref(profile, |p| {
            let text = match which {
                w if w == PhriProfileText::Velocity as i32 => &p.inner.velocity,
                w if w == PhriProfileText::Torque as i32 => &p.inner.torque,
                got => {
                    return Err(Failure::BadEnum {
                        arg: "which",
                        expected: "PHRI_PROFILE_TEXT_VELOCITY (0) or PHRI_PROFILE_TEXT_TORQUE (1)",
                        got: i64::from(got),
                    });
                }
            };
            *place(out, "out")? = text.as_ptr();
            Ok(())
        })
    }
}

/// The name of joint `joint` (0-based) into `*out` ("" when the profile names no joints;
/// owned by the profile: valid until it is destroyed).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_joint_name(
    profile: *const PhriProfile,
    joint: usize,
    out: *mut *const c_char,
) -> PhriStatus {
    unsafe {
        with_ref(profile, |p| {
            let n = p.inner.arm.n();
            if joint >= n {
                return Err(Failure::Core(phri_core::Error::Invalid {
                    arg: "joint",
                    reason: format!("{joint} is not a joint of this {n}-joint profile"),
                }));
            }
            let name = p
                .inner
                .names
                .get(joint)
                .map_or(c"".as_ptr(), |s| s.as_ptr());
            *place(out, "out")? = name;
            Ok(())
        })
    }
}

/// Creates in `*out` a controller for the profile's arm configured from it: `options` (NULL:
/// every default) as `phri_controller_new` takes them, where a setting it leaves at its
/// default takes the profile's (the observer gain, the thresholds with their release levels,
/// the torque limits), the profile's joint friction (subtracted by the observer), and the
/// momentum residual unless `options` chooses a residual (the thresholds of a profile are the
/// momentum observer's). The controller works in the model's joint angles: apply the
/// profile's signs and offsets (`phri_profile_values`) to the measured angles. The profile
/// may be destroyed afterwards. Allocates; call it before the control loop.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_controller_new(
    profile: *const PhriProfile,
    options: *const PhriControllerOptions,
    out: *mut *mut PhriController,
) -> PhriStatus {
    // Every generator gain at its default: the same options, the same checks.
    unsafe { phri_profile_controller_new_with_gains(profile, options, std::ptr::null(), out) }
}

/// Like `phri_profile_controller_new`, with the residual generators' gains `gains` (NULL:
/// every default) as `phri_controller_new_with_gains` takes them. A profile's thresholds are
/// the momentum observer's: with `PHRI_RESIDUAL_DOB` or `PHRI_RESIDUAL_SUPER_TWISTING`, give
/// thresholds calibrated on that generator in `options`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn phri_profile_controller_new_with_gains(
    profile: *const PhriProfile,
    options: *const PhriControllerOptions,
    gains: *const PhriGeneratorGains,
    out: *mut *mut PhriController,
) -> PhriStatus {
    unsafe {
        create(out, || {
            let p = &get(profile)?.inner;
            let opts = if options.is_null() {
                phri_controller_options_default_value()
            } else {
                read(options, "options")?
            };
            let gains = if gains.is_null() {
                crate::controller::phri_generator_gains_default()
            } else {
                read(gains, "gains")?
            };
            let n = p.arm.n();
            let given = gains.apply(n, opts.to_core(n)?)?;
            PhriController::build(&p.arm, p.controller_options(given))
        })
    }
}

fn phri_controller_options_default_value() -> PhriControllerOptions {
    crate::controller::phri_controller_options_default()
}
