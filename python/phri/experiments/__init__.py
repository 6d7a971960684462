"""The paper's experiments in the simulated world (docs/simulation.md), as functions returning
results.

No plotting here (figures and the report: `phri.report`). Importing this module
imports the simulated world (pymunk).
"""

from phri.sim import replay_residuals

from .analysis import (
    Calibration,
    ContactTrack,
    Detection,
    PressWindows,
    Validation,
    calibrate,
    detect,
    estimate_contact,
    press_windows,
    validate,
)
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

__all__ = [
    "CASES",
    "FIGURES",
    "MATCHED_GAIN",
    "PAPER_GAIN",
    "REPORT_GAINS",
    "SETUPS",
    "Calibration",
    "Check",
    "Claim",
    "ContactTrack",
    "Detection",
    "Experiment1Result",
    "Experiment2Result",
    "PressWindows",
    "Reproduction",
    "ResidualSpec",
    "RobustnessCase",
    "RobustnessResult",
    "Setup",
    "Validation",
    "analyse_experiment_1",
    "analyse_experiment_2",
    "analyse_log",
    "analyse_robustness_case",
    "calibrate",
    "detect",
    "estimate_contact",
    "evaluate_claims",
    "experiment_1",
    "experiment_1_scenario",
    "experiment_2",
    "experiment_2_scenario",
    "press_windows",
    "reaction_estimate",
    "reaction_gain",
    "replay_residuals",
    "reproduce",
    "residual_specs",
    "robustness",
    "sensitivity_rows",
    "sensor_quality_table",
    "setup",
    "stage_count",
    "validate",
]
