"""Monte Carlo evaluation: N randomized, seeded scenarios in parallel, one table row per run.

Each run index i draws its scenario from its own generator (`numpy.random.SeedSequence`
(spec.seed, i)), so a row depends only on (spec, i): rows are identical whichever process,
machine or order runs them. Three kinds of runs (`SweepSpec.kinds`):

- ``collision``: a `phri.safety.collisions.CollisionCase` — body part (hand, lower arm, chest,
  head), link, point, approach speed, how far the task goes into the part (the force level of a
  collision), free or clamped, reaction;
- ``press``: a hand pressing the second link with a force, no reaction (the paper's
  Experiment 1), for the force and contact-point estimation errors;
- ``free``: free motion without a person, for false alarms.

Every run also draws the sensors ("ideal", "x4", "paper": encoder quantization, jitter),
joint friction ("none", "lugre") and the model mismatch (mass, inertia and centre of mass of each
simulated link within ±`mismatch` of the model). The detection thresholds of a run are
calibrated for its sensors and friction (`calibrate`, computed once per sweep and stored beside
the results; the rule is in the documentation's calibration page).

Modules: `spec` (what is drawn), `sampling` (one run's draw), `calibration` (the thresholds),
`runs` (one run simulated into a row), `store` (the CSV table and its settings file),
`execution` (`run_sweep` on local processes or a Dask cluster, with resume) and `summary`
(`summarize`: distributions and rates). Text and figures of a summary are in `phri.report`.
"""

from .calibration import CALIBRATION_HOLDS, calibrate
from .execution import SweepResult, run_sweep
from .runs import run_index
from .sampling import sample
from .spec import SweepSpec
from .store import ROW_FIELDS, read_rows, stored_spec
from .summary import summarize

__all__ = [
    "CALIBRATION_HOLDS",
    "ROW_FIELDS",
    "SweepResult",
    "SweepSpec",
    "calibrate",
    "read_rows",
    "run_index",
    "run_sweep",
    "sample",
    "stored_spec",
    "summarize",
]
