"""phri.replay: phri's Rust code re-run over logged runs, one function per job.

* `replay_residuals` (`residuals`): the residuals of a simulated run's `Log`, by
  `ResidualSpec` (every generator the core replays: "error", "momentum", "dob",
  "super_twisting"), read from the log or replayed over its sensors; `residual_specs`: the
  error residual and momentum observers at given gains (the experiments' set);
* `detect` (`detection`): `phri.CollisionDetector` over a (T, n) residual; `count_detections`:
  the detections a simulated run's controller made;
* `estimate_contact` (`contact`): `phri.ContactEstimator` over a log.

Everything here reads only what the controller could see (measured q and qd, the torque the
motors applied). Replaying is faithful when the residual being replayed does not act on the
run: with no reaction the control law does not depend on any residual, so one world run serves
every residual. The core's whole-log replays (`phri.replay_observer`, `phri.replay_residual`,
`phri.replay_contact`) take arrays; recorded robot logs are replayed by `phri.analysis`.

This subpackage imports `phri.sim` (a simulated run's scenario) and so pymunk.
"""

from .contact import ContactTrack, estimate_contact
from .detection import RELEASE_FRACTION, Detection, count_detections, detect
from .residuals import (
    PAPER_GAIN,
    RESIDUAL_KINDS,
    ResidualSpec,
    controller_friction,
    controller_gains,
    replay_residuals,
    residual_specs,
)

__all__ = [
    "PAPER_GAIN",
    "RELEASE_FRACTION",
    "RESIDUAL_KINDS",
    "ContactTrack",
    "Detection",
    "ResidualSpec",
    "controller_friction",
    "controller_gains",
    "count_detections",
    "detect",
    "estimate_contact",
    "replay_residuals",
    "residual_specs",
]
