//! The per-tick glue of phri's simulated world, around a rigid-body engine ([`Physics`];
//! pymunk's Chipmunk in [`chipmunk`]): joint friction ([`friction`]), the encoder, velocity
//! estimate and motors ([`sensors`]), the ground-truth force sensor ([`contact`]), the hand's
//! script ([`hand`]) and one control period in one call ([`engine`]). The kinematics are the core's.
//!
//! The Python package builds the scene with pymunk and hands its bodies here; the controller
//! is `phri_core::Controller`.

pub mod chipmunk;
pub mod contact;
pub mod engine;
pub mod friction;
pub mod hand;
pub mod physics;
pub mod sensors;

pub use contact::{CONTACT_FIELDS, ForceSensor};
pub use engine::{World, controller_row, controller_width};
pub use friction::{Friction, LuGre};
pub use hand::{HAND_FIELDS, Hand, HandMode, HandParams, HandState, Phase};
pub use physics::{Arbiter, BodyId, Physics};
pub use sensors::{Encoder, Motor, Velocity};
