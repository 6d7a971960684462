"""Analysis of recorded robot logs (docs/real-data.md): `analyze` replays the momentum
observer over a `phri.io.RobotLog`, optionally identifies the model and the friction first,
calibrates the thresholds on a contact-free window with the package's rule
(`phri.calibration.window`: the window, its bias, the false alarms), and runs the detection,
isolation and contact estimate over the log (`run.py`). The report layer
(`phri.report.analysis`) draws from the `AnalysisResult`.

This subpackage imports `phri.calibration` and so `phri.sim` and pymunk; `import phri` alone
does not import it.
"""

from .gain import GUIDE_DURATION, GUIDE_GAINS, GainGuidance, gain_guidance
from .run import DEFAULT_GAIN, VELOCITIES, AnalysisResult, Detection, ResidualRun, analyze
from .velocity import causal_velocity, joint_velocity

__all__ = [
    "DEFAULT_GAIN",
    "GUIDE_DURATION",
    "GUIDE_GAINS",
    "VELOCITIES",
    "AnalysisResult",
    "Detection",
    "GainGuidance",
    "ResidualRun",
    "analyze",
    "causal_velocity",
    "gain_guidance",
    "joint_velocity",
]
