//! phri-core: the math of phri, in pure Rust.
//!
//! Planar-arm dynamics (SPEC §2), an exact-model plant, and (in later modules) the 1 kHz path:
//! residuals, detection, control and contact estimation. Knows nothing of Python; the binding
//! crate `phri-py` wraps this surface.
//!
//! Conventions (SPEC §1): SI units, 0-based link and joint indices, base frame with gravity
//! along −y, row-major matrices in flat slices.

mod arm;
mod dynamics;
mod error;
mod kinematics;
mod plant;

pub use arm::PlanarArm;
pub use dynamics::{Workspace, closed_form2};
pub use error::{
    Arg, Error, Result, check_finite, check_len, check_link, check_non_negative, check_positive,
    check_positive_scalar, check_vec, expand_per_joint,
};
pub use plant::{Plant, PointForce};
