"""phri.calibration: the detection thresholds, one module per job (docs/calibration.md).

* `rule`: the peak rule, `THRESHOLD_FACTOR` × the largest |residual| without contact per joint
  (`peak_thresholds`), and the rate rule, the level the residual's noise crosses
  `FALSE_ALARM_RATE` times an hour (`rate_levels`), which the sweep's calibration adds;
* `simulated`: the rule over simulated runs without contact — free motion, static holds, model
  mismatch scales (`calibrate_thresholds`, `ThresholdCalibration`);
* `window`: the rule on a contact-free window of a log, its bias and the false alarms on the
  rest (`choose_window`, `calibrate_window`, `contact_free`, `contact_suspects`), for recorded
  robot logs (`phri.analysis`);
* `experiment`: an experiment setup's thresholds and their validation on an unseen run
  (`calibrate`, `validate`), for the paper's experiments (`phri.experiments`);
* `sweep`: a Monte Carlo sweep's thresholds per sensors/friction pair (`sweep_thresholds`),
  for `phri.safety.sweep`.

The residuals calibrated are read or replayed by `phri.replay`. `simulated`, `experiment` and
the sweep's runs import `phri.sim` (and so pymunk) when first used; the rule, the log window and
`import phri` do not.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .rule import THRESHOLD_FACTOR, peak_thresholds
from .window import (
    CONTACT_MARGIN,
    FREE_FRACTION,
    LogCalibration,
    calibrate_window,
    choose_window,
    contact_free,
    contact_suspects,
)

if TYPE_CHECKING:
    from .experiment import (
        CALIBRATION_POSES,
        CALIBRATION_SEED_OFFSET,
        STARTUP,
        Calibration,
        Validation,
        calibrate,
        validate,
    )
    from .simulated import MismatchScale, ThresholdCalibration, calibrate_thresholds
    from .sweep import CALIBRATION_HOLDS, setting_key, sweep_thresholds

#: The names of the modules that run the simulated world, loaded on first use: the rule and
#: the log window work without pymunk, and `phri.safety.sweep` reads `sweep` without it.
_LAZY = {
    **dict.fromkeys(
        (
            "CALIBRATION_POSES",
            "CALIBRATION_SEED_OFFSET",
            "STARTUP",
            "Calibration",
            "Validation",
            "calibrate",
            "calibrate_on",
            "validate",
        ),
        "experiment",
    ),
    **dict.fromkeys(("MismatchScale", "ThresholdCalibration", "calibrate_thresholds"), "simulated"),
    **dict.fromkeys(("CALIBRATION_HOLDS", "setting_key", "sweep_thresholds"), "sweep"),
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)


__all__ = [
    "CALIBRATION_HOLDS",
    "CALIBRATION_POSES",
    "CALIBRATION_SEED_OFFSET",
    "CONTACT_MARGIN",
    "FREE_FRACTION",
    "STARTUP",
    "THRESHOLD_FACTOR",
    "Calibration",
    "LogCalibration",
    "MismatchScale",
    "ThresholdCalibration",
    "Validation",
    "calibrate",
    "calibrate_on",
    "calibrate_thresholds",
    "calibrate_window",
    "choose_window",
    "contact_free",
    "contact_suspects",
    "peak_thresholds",
    "setting_key",
    "sweep_thresholds",
    "validate",
]
