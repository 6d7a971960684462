"""`reproduce()`: both experiments of the paper in the clean and paper-like setups, the sensitivity
runs and the claims table, as one results object (written to disk by `phri.report`).

Runs (full / quick): per setup one calibration (60 s / 10 s free motion plus a 5 s / 2 s static
hold); a validation free-motion run (60 s / 10 s) for clean and paper-like; Experiment 1 (15 N,
2.5 s hold) in clean, paper-like and the sensitivity setups (ideal, ×1, low-pass); Experiment 2
(10 N, 8 s hold) with the error-based and the momentum (K_I = 200) reaction in clean and
paper-like; the robustness cases (`phri.experiments.robustness`: model mismatch, a sliding hand
with surface friction) in clean and paper-like, each with a validation run as long as the
setup's. The calibration trajectory repeats every 10 s, so the quick calibration already
covers all of it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from phri._parallel import JobPool
from phri.calibration import Calibration, Validation, calibrate, validate
from phri.io import jsonable
from phri.sim.loop import reuse_runs

from .claims import Claim, evaluate_claims
from .exp1 import Experiment1Result, experiment_1
from .exp2 import Experiment2Result, experiment_2
from .robustness import (
    RobustnessCase,
    RobustnessResult,
    combine_robustness,
    robustness,
    robustness_groups,
)
from .setups import REPORT_GAINS, SETUPS, setup

__all__ = [
    "MAIN_SETUPS",
    "SENSITIVITY_SETUPS",
    "Reproduction",
    "reproduce",
    "sensitivity_rows",
]

#: The two setups the claims are judged in (clean and paper-like).
MAIN_SETUPS = ("clean", "paper")
#: The rows of the sensitivity table, in order.
SENSITIVITY_SETUPS = ("ideal", "clean", "x1", "lpf50", "paper")


@dataclass
class Reproduction:
    """Everything `reproduce()` computed.

    Attributes:
        quick: whether the shortened runs were used.
        calibrations, validations: per setup name.
        experiment1: per setup name.
        experiment2: per "setup/residual" ("clean/error", "clean/momentum", ...).
        sensitivity: rows of the sensitivity table (see `sensitivity_rows`).
        robustness: per main setup, the robustness runs (`phri.experiments.robustness`).
        claims: the claims table (`phri.experiments.claims`).
        timing: wall time per stage and in total (s).
    """

    quick: bool
    calibrations: dict[str, Calibration]
    validations: dict[str, Validation]
    experiment1: dict[str, Experiment1Result]
    experiment2: dict[str, Experiment2Result]
    sensitivity: list[dict[str, Any]] = field(default_factory=list)
    robustness: dict[str, RobustnessResult] = field(default_factory=dict)
    claims: list[Claim] = field(default_factory=list)
    timing: dict[str, float] = field(default_factory=dict)

    def metrics(self) -> dict[str, Any]:
        """Every number of the run as a JSON-ready dict (inf and NaN as None)."""
        out = {
            "quick": self.quick,
            "thresholds_nm": {
                k: {r: v.tolist() for r, v in c.thresholds.items()}
                for k, c in self.calibrations.items()
            },
            "calibration": {
                k: {
                    "seed": c.seed,
                    "duration_s": c.duration_s,
                    "trajectory": "calibration",
                    "hold_poses_rad": [list(p) for p in c.hold_poses],
                    "hold_duration_s": c.hold_duration_s,
                }
                for k, c in self.calibrations.items()
            },
            "validation": {
                k: {
                    "duration_s": v.duration_s,
                    "false_detections": v.false_detections,
                    "peak_over_threshold": {r: x.tolist() for r, x in v.peak_ratio.items()},
                }
                for k, v in self.validations.items()
            },
            "experiment1": {k: r.metrics for k, r in self.experiment1.items()},
            "experiment2": {k: r.metrics for k, r in self.experiment2.items()},
            "sensitivity": self.sensitivity,
            "robustness": {k: r.metrics() for k, r in self.robustness.items()},
            "claims": [c.to_dict() for c in self.claims],
            "timing_s": self.timing,
        }
        return jsonable(out)


def sensitivity_rows(results: dict[str, Experiment1Result]) -> list[dict[str, Any]]:
    """One row per (setup, residual) of the claims 1–4 figures of Experiment 1: hold std per
    joint (N·m), hold-std ratio error/this, correlation with the error residual, force RMSE
    (% of peak), adaptive point offset at the end and max from 1 s (cm), moment at the adaptive
    point (% of |F|·l) and the detection delay (ms); ``detected`` is False when the residual
    never crossed its threshold (no force or point estimate then)."""
    rows = []
    for name in SENSITIVITY_SETUPS:
        res = results.get(name)
        if res is None:
            continue
        for key, m in res.metrics["residuals"].items():
            rows.append(
                {
                    "setup": name,
                    "setup_label": res.setup.short or res.setup.label,
                    "residual": key,
                    "residual_label": m["label"],
                    "hold_std_nm": m["hold_std_nm"],
                    "std_ratio_error": m.get("std_ratio_error"),
                    "corr_with_error": m.get("corr_with_error"),
                    "force_rmse_pct": m["force_rmse_pct"],
                    "point_end_offset_cm": m["point_adaptive_end_offset_cm"],
                    "point_max_offset_cm": m["point_adaptive_max_offset_cm"],
                    "moment_end_pct": m["moment_adaptive_end_pct"],
                    "detection_delay_ms": m["detection_delay_ms"],
                    "detected": m["detection_delay_ms"] is not None,
                }
            )
    return rows


def reproduce(
    *,
    quick: bool = False,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    workers: int = 1,
    pool: JobPool | None = None,
) -> Reproduction:
    """Runs everything the report needs (see the module docstring) and evaluates the claims.

    `progress(stage)` is called as each stage finishes (e.g. to advance a progress bar); there
    are `stage_count(quick)` stages. The stages of one phase are independent (each seeded on its
    own), so they may run on `workers` processes (`phri reproduce` uses both cores); the results
    are the same for any number of workers, and 1 runs everything in this process. Experiment
    1, the validation and the robustness cases of a main setup that share their runs run in one
    process, which simulates those runs once (`_main_setup`); its other robustness cases run as
    separate stages (`robustness_groups`), joined by `combine_robustness`. `pool`, when given,
    runs the stages instead of a pool of `workers` started here (e.g. one that goes on to draw
    the report: `phri.report.write_report`). A script passing ``workers > 1`` must guard its
    top level with ``if __name__ == "__main__":``."""
    cal_s, hold_s, val_s = (10.0, 2.0, 10.0) if quick else (60.0, 5.0, 60.0)
    sens = SENSITIVITY_SETUPS
    t0 = time.perf_counter()
    timing: dict[str, float] = {}
    with JobPool.given_or_new(pool, workers, preload=("phri.experiments",)) as jobs:
        # This process runs calibrations too while the workers start (`JobPool.run`'s share).
        calibrations: dict[str, Calibration] = jobs.run(
            {
                f"calibration {name}": partial(
                    calibrate,
                    setup(name),
                    duration=cal_s,
                    hold_duration=hold_s,
                    observer_gains=REPORT_GAINS,
                    seed=seed,
                )
                for name in sens
            },
            timing=timing,
            progress=progress,
            share=True,
        )
        calibrations = {name: calibrations[f"calibration {name}"] for name in sens}
        # The stages read the thresholds and settings of a calibration, not its log: each is
        # sent the calibration without it (a 60 s log is 23 MB to pickle for every stage).
        sent = {name: cal.without_log() for name, cal in calibrations.items()}
        # The longest stages first, so the last to finish is a short one: each main setup's
        # Experiment 1, validation and robustness cases that share their runs, then the other
        # groups of robustness cases (`robustness_groups`), Experiment 2, the other setups.
        groups = robustness_groups()
        tasks: dict[str, Callable[[], Any]] = {}
        main = {f"main setup {name}": name for name in MAIN_SETUPS}
        parts = {
            name: [f"robustness {name} part {i}" for i in range(len(groups))]
            for name in main.values()
        }
        for task, name in main.items():
            tasks[task] = partial(
                _main_setup, name, sent[name], groups[-1], validation_s=val_s, seed=seed
            )
        for i, group in enumerate(groups[:-1]):
            for name in MAIN_SETUPS:
                tasks[parts[name][i]] = partial(
                    robustness, sent[name], cases=group, validation_s=val_s, seed=seed
                )
        for name in MAIN_SETUPS:
            for residual in ("error", "momentum"):
                tasks[f"experiment 2 {name} {residual}"] = partial(
                    experiment_2, name, residual=residual, calibration=sent[name], seed=seed
                )
        for name in sens:
            if name not in MAIN_SETUPS:
                tasks[f"experiment 1 {name}"] = partial(
                    experiment_1,
                    name,
                    calibration=sent[name],
                    observer_gains=REPORT_GAINS,
                    seed=seed,
                )
        # A main setup's robustness stage finishes with the last of its parts.
        part_of = {p: name for name, ps in parts.items() for p in ps[:-1]}
        robust_of = {**part_of, **{f"robustness {name}": name for name in MAIN_SETUPS}}
        waiting = {name: len(ps) for name, ps in parts.items()}

        def finished(stage: str) -> None:
            if progress is None:
                return
            for sub in _main_stages(main[stage]) if stage in main else [stage]:
                name = robust_of.get(sub)
                if name is not None:
                    waiting[name] -= 1
                    if waiting[name]:
                        continue
                    sub = f"robustness {name}"
                progress(sub)

        phase: dict[str, float] = {}
        # Two workers on two cores keep busy to the end here (the stages longest first), so
        # this process runs none of them: a third would only share the cores.
        done = jobs.run(tasks, timing=phase, progress=finished)
    for stage in tasks:
        if stage in main:
            results, times = done.pop(stage)
            name = main[stage]
            results[parts[name][-1]] = results.pop(f"robustness {name}")
            done.update(results)
            timing.update(times)
        elif stage in part_of:
            timing[f"robustness {part_of[stage]}"] += phase[stage]
        else:
            timing[stage] = phase[stage]
    validations = {name: done[f"validation {name}"] for name in MAIN_SETUPS}
    exp1 = {name: done[f"experiment 1 {name}"] for name in sens}
    exp2 = {
        f"{name}/{residual}": done[f"experiment 2 {name} {residual}"]
        for name in MAIN_SETUPS
        for residual in ("error", "momentum")
    }
    robust = {name: combine_robustness([done[p] for p in parts[name]]) for name in MAIN_SETUPS}
    rep = Reproduction(quick, calibrations, validations, exp1, exp2, robustness=robust)
    rep.sensitivity = sensitivity_rows(exp1)
    rep.claims = evaluate_claims(rep)
    timing["total"] = time.perf_counter() - t0
    rep.timing = timing
    return rep


def _main_stages(name: str) -> list[str]:
    return [f"experiment 1 {name}", f"validation {name}", f"robustness {name}"]


def _main_setup(
    name: str,
    calibration: Calibration,
    cases: Sequence[RobustnessCase],
    *,
    validation_s: float,
    seed: int,
) -> tuple[dict[str, Any], dict[str, float]]:
    """Experiment 1, the validation run and the robustness `cases` of main setup `name`, in one
    process and in that order, with `phri.sim.loop.reuse_runs`: the robustness cases' nominal
    press and free motion are the first two's runs (the same scenarios), simulated once.
    Returns the results and the wall time (s) by stage name (`_main_stages`)."""
    jobs = dict(
        zip(
            _main_stages(name),
            (
                partial(
                    experiment_1,
                    name,
                    calibration=calibration,
                    observer_gains=REPORT_GAINS,
                    seed=seed,
                ),
                partial(validate, calibration, duration=validation_s, seed=seed + 1),
                partial(robustness, calibration, cases=cases, validation_s=validation_s, seed=seed),
            ),
            strict=True,
        )
    )
    results: dict[str, Any] = {}
    times: dict[str, float] = {}
    with reuse_runs():
        for stage, job in jobs.items():
            t = time.perf_counter()
            results[stage] = job()
            times[stage] = time.perf_counter() - t
    return results, times


def stage_count(quick: bool = False) -> int:
    """How many times `reproduce` calls its `progress` callback."""
    del quick
    return len(SENSITIVITY_SETUPS) * 2 + len(MAIN_SETUPS) * 4


assert set(SENSITIVITY_SETUPS) <= set(SETUPS)
