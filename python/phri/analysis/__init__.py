"""Analysis of recorded robot logs (docs/real-data.md): `analyze` replays the momentum
observer over a `phri.io.RobotLog`, optionally identifies the model and the friction first,
calibrates the thresholds on a contact-free window with the package's rule, and runs the
detection, isolation and contact estimate over the log (`run.py`); `calibration.py` chooses
the window and counts the false alarms. The report layer (`phri.report.analysis`) draws from
the `AnalysisResult`.

This subpackage imports `phri.sim` (the calibration rule) and so pymunk; `import phri` alone
does not import it.
"""

from .calibration import (
    CONTACT_MARGIN,
    FREE_FRACTION,
    LogCalibration,
    calibrate_window,
    choose_window,
    contact_free,
    contact_suspects,
)
from .gain import GUIDE_DURATION, GUIDE_GAINS, GainGuidance, gain_guidance
from .run import DEFAULT_GAIN, VELOCITIES, AnalysisResult, Detection, ResidualRun, analyze
from .velocity import causal_velocity, joint_velocity

__all__ = [
    "CONTACT_MARGIN",
    "DEFAULT_GAIN",
    "FREE_FRACTION",
    "GUIDE_DURATION",
    "GUIDE_GAINS",
    "VELOCITIES",
    "AnalysisResult",
    "Detection",
    "GainGuidance",
    "LogCalibration",
    "ResidualRun",
    "analyze",
    "calibrate_window",
    "causal_velocity",
    "choose_window",
    "contact_free",
    "contact_suspects",
    "gain_guidance",
    "joint_velocity",
]
