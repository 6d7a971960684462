//! What a torque sample means: the one convention shared by the observer
//! (`residuals/momentum.rs`, `docs/residuals.md`) and the identification (`identify/`).

use crate::error::{Error, Result};

/// What a logged torque sample means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TorqueSignal {
    /// `tau[k]` was applied from `t[k]` to `t[k+1]` (a commanded torque in a digital loop; the
    /// convention of phri's own loop, plant, simulation log and the observer by default).
    #[default]
    Held,
    /// `tau[k]` is the value at `t[k]` of a continuous signal (a measured torque).
    Sampled,
}

impl TorqueSignal {
    /// `"held"` or `"sampled"`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "held" => Ok(Self::Held),
            "sampled" => Ok(Self::Sampled),
            other => Err(Error::Invalid {
                arg: "torque",
                reason: format!("expected \"held\" or \"sampled\", got {other:?}"),
            }),
        }
    }
    /// The name accepted by [`TorqueSignal::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Held => "held",
            Self::Sampled => "sampled",
        }
    }
}
