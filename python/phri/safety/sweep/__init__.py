"""Monte Carlo evaluation: N randomized, seeded scenarios in parallel, one table row per run.

Each run index i draws its scenario from its own generator (`numpy.random.SeedSequence`
(spec.seed, i)), so a row depends only on (spec, i): rows are identical whichever process,
machine or order runs them. Three kinds of runs (`SweepSpec.kinds`):

- ``collision``: a `phri.safety.collisions.CollisionCase` — body part (hand, lower arm, chest,
  head), link, point, approach speed, how far the task goes into the part (the force level of a
  collision), free or clamped, reaction;
- ``press``: a hand pressing the second link with a force, no reaction (the paper's
  Experiment 1), for the force and contact-point estimation errors;
- ``free``: free motion without a person, for false alarms (the validation trajectory, or a
  varied one per run; the endurance preset, `endurance_spec`, runs only these, hours per
  sensors/friction setting, and reports the false alarms per hour with an exact Poisson bound).

Every run also draws the sensors ("ideal", "x4", "paper": encoder quantization, jitter),
joint friction ("none", "lugre") and the model mismatch (mass, inertia and centre of mass of each
simulated link within ±`mismatch` of the model). The detection thresholds of a run are
calibrated for its sensors and friction (`phri.calibration.sweep_thresholds`, computed once per
sweep and stored beside the results; the rule is in the documentation's calibration page).

Modules: `spec` (what is drawn), `sampling` (one run's draw), `runs` (one run simulated into a row),
`store` (the SQLite database: one table of runs keyed by index, the spec and thresholds beside it,
one transaction per run, one writer, an integrity check on open), `execution` (`run_sweep` on local
processes or a Dask cluster, with resume), `flat` (`export`: CSV and Parquet files), `summary`
(`summarize`: distributions and rates) and `endurance` (the free-motion endurance preset).
Text and figures of a summary are in `phri.report`.
"""

from .endurance import endurance_spec, poisson_upper_bound, varied_reference
from .execution import SweepResult, check_controller, run_sweep
from .flat import export
from .runs import run_index
from .sampling import sample
from .spec import DEFAULT_CONTROLLER, MAX_RUNS, SweepSpec, reactions_for
from .store import (
    ROW_FIELDS,
    Store,
    count_rows,
    migrate,
    read_rows,
    stored_spec,
    stored_thresholds,
)
from .summary import summarize

__all__ = [
    "DEFAULT_CONTROLLER",
    "MAX_RUNS",
    "ROW_FIELDS",
    "Store",
    "SweepResult",
    "SweepSpec",
    "check_controller",
    "count_rows",
    "endurance_spec",
    "export",
    "migrate",
    "poisson_upper_bound",
    "reactions_for",
    "read_rows",
    "run_index",
    "run_sweep",
    "sample",
    "stored_spec",
    "stored_thresholds",
    "summarize",
    "varied_reference",
]
