"""The paper's experiments in the simulated world (docs/simulation.md), as functions returning
results.

No plotting here (figures and the report: `phri.report`). The thresholds are calibrated by
`phri.calibration` (`calibrate`, `validate`), the residuals, detection and contact estimate
replayed over the logs by `phri.replay`. Importing this module imports the simulated world
(pymunk).
"""

from .claims import FIGURES, Check, Claim, evaluate_claims
from .exp1 import Experiment1Result, analyse_experiment_1, experiment_1, experiment_1_scenario
from .exp2 import (
    Experiment2Result,
    analyse_experiment_2,
    experiment_2,
    experiment_2_scenario,
    reaction_estimate,
    reaction_gain,
)
from .reproduce import Reproduction, reproduce, sensitivity_rows, stage_count
from .robustness import (
    CASES,
    RobustnessCase,
    RobustnessResult,
    analyse_robustness_case,
    robustness,
)
from .saved import analyse_log
from .sensor_quality import sensor_quality_table
from .setups import (
    MATCHED_GAIN,
    PAPER_GAIN,
    REPORT_GAINS,
    SETUPS,
    ResidualSpec,
    Setup,
    residual_specs,
    setup,
)
from .windows import PressWindows, press_windows

__all__ = [
    "CASES",
    "FIGURES",
    "MATCHED_GAIN",
    "PAPER_GAIN",
    "REPORT_GAINS",
    "SETUPS",
    "Check",
    "Claim",
    "Experiment1Result",
    "Experiment2Result",
    "PressWindows",
    "Reproduction",
    "ResidualSpec",
    "RobustnessCase",
    "RobustnessResult",
    "Setup",
    "analyse_experiment_1",
    "analyse_experiment_2",
    "analyse_log",
    "analyse_robustness_case",
    "evaluate_claims",
    "experiment_1",
    "experiment_1_scenario",
    "experiment_2",
    "experiment_2_scenario",
    "press_windows",
    "reaction_estimate",
    "reaction_gain",
    "reproduce",
    "residual_specs",
    "robustness",
    "sensitivity_rows",
    "sensor_quality_table",
    "setup",
    "stage_count",
]
