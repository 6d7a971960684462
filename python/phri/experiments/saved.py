"""Results rebuilt from a saved log: `analyse_log` reads which experiment wrote a log and
analyses it again (the residuals replayed, detection and estimation re-run, the metrics)."""

from __future__ import annotations

from phri.io import Log

from .exp1 import Experiment1Result, analyse_experiment_1
from .exp2 import Experiment2Result, analyse_experiment_2

__all__ = ["analyse_log"]


def analyse_log(log: Log) -> Experiment1Result | Experiment2Result | None:
    """The result of the experiment that wrote `log` (`phri reproduce`, `phri experiment`), or
    None for any other `phri.sim` log."""
    meta = log.meta.get("phri_experiment")
    number = meta.get("experiment") if isinstance(meta, dict) else None
    if number == 1:
        return analyse_experiment_1(log)
    if number == 2:
        return analyse_experiment_2(log)
    return None
