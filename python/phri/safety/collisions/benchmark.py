"""The collision benchmark: every body part × approach speed × free and clamped × every reaction,
judged as a safety engineer judges a reaction.

`collision_benchmark` runs the grid (the free cases are `hand_collision` with the part and speed
changed, the clamped ones `clamping`), and `benchmark_summary` condenses it. Each row is one
run: the case, the metrics of `collision_metrics`, and

- ``contacts``: separate contacts with the part (a yielding reaction should make one);
- ``worse_than_none``: after the first 20 ms of contact the peak force exceeds that of "none"
  in the same case (by more than 1 N);
- ``benchmark_pass``: after the first 20 ms the force stays at or below the larger of the
  transient limit and the first impact, and from 0.5 s after the first contact at or below the
  quasi-static limit; for a clamped part the quasi-static limit is the transient one
  (ISO/TS 15066: a part that cannot recoil);
- the passive first impact, which no reaction can change (it is over in 10–20 ms, before a
  controller acts): ``robot_mass_kg`` (the arm's effective mass at the contact point along the
  approach at the contact pose, 1 / (uᵀ J M⁻¹ Jᵀ u)), ``permissible_speed_m_s`` (the largest
  approach speed whose free impact stays within the transient limit by the ISO/TS 15066 Annex A
  energy model, `phri.safety.RegionLimits.permissible_speed`), ``impact_energy_j`` (½ μ v² at
  the measured impact speed, μ the reduced mass of arm and body region), ``energy_limit_j``
  (F_transient² / 2k, the energy the region may take), and ``first_impact_ok`` (the measured
  first impact within the transient limit).

Runs are deterministic (each case's seed); the grid takes ~1 s per case with six reactions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

import phri
from phri.safety.limits import LimitTable, default_limits
from phri.safety.stability import robot_mass

from .build import build_case
from .cases import BODY_PARTS, REACTIONS, clamping, hand_collision
from .run import run_case

__all__ = [
    "BENCHMARK_SPEEDS_M_S",
    "RECOMMENDED_REACTION",
    "YIELDING_REACTIONS",
    "benchmark_summary",
    "collision_benchmark",
    "first_impact_limits",
]

#: Approach speeds of the grid (m/s).
BENCHMARK_SPEEDS_M_S = (0.1, 0.25, 0.5, 1.0)
#: The reaction phri recommends (the core's choice).
RECOMMENDED_REACTION: str = phri._core.RECOMMENDED_REACTION
#: Reactions that let the arm give way to the part rather than hold it: each should make one
#: contact with a clamped part.
YIELDING_REACTIONS = ("impedance", "strategy", "reflex", "brake")
#: The margin (N) by which a reaction's force must exceed "none"'s to count as worse.
WORSE_MARGIN_N = 1.0


def _first_impact(row: dict[str, Any], limits: LimitTable, region: str) -> dict[str, Any]:
    lim = limits[region]
    m_r = row["robot_mass_kg"]
    out: dict[str, Any] = {"permissible_speed_m_s": math.nan, "energy_limit_j": math.nan}
    out["impact_energy_j"] = math.nan
    transient = lim.transient_force_n or lim.quasi_static_force_n
    if lim.effective_mass_kg is not None and lim.stiffness_n_per_m is not None:
        out["permissible_speed_m_s"] = lim.permissible_speed(m_r)
        mu = 1.0 / (1.0 / m_r + 1.0 / lim.effective_mass_kg)
        v = row.get("impact_speed_m_s", math.nan)
        out["impact_energy_j"] = 0.5 * mu * v * v if math.isfinite(v) else math.nan
        out["energy_limit_j"] = transient**2 / (2.0 * lim.stiffness_n_per_m)
    out["first_impact_ok"] = bool(row["first_impact_n"] <= transient)
    return out


def _verdict(row: dict[str, Any], none_after: float) -> dict[str, Any]:
    allowed = max(row["iso_transient_limit_n"], row["first_impact_n"])
    passed = (
        row["contact"]
        and row["peak_force_after_n"] <= allowed
        and row["peak_force_late_n"] <= row["iso_quasi_static_limit_n"]
    )
    return {
        "worse_than_none": bool(row["peak_force_after_n"] > none_after + WORSE_MARGIN_N),
        "benchmark_pass": bool(passed),
    }


def collision_benchmark(
    *,
    parts: Iterable[str] = tuple(BODY_PARTS),
    speeds: Iterable[float] = BENCHMARK_SPEEDS_M_S,
    clamped: Iterable[bool] = (False, True),
    reactions: Iterable[str] = REACTIONS,
    residual: str = "momentum",
    sensors: str = "ideal",
    threshold_nm: Sequence[float] | None = None,
    limits: LimitTable | None = None,
    progress: Callable[[int], Any] | None = None,
) -> list[dict[str, Any]]:
    """Runs the benchmark grid (see the module doc) and returns one row per run.

    Args:
        parts: keys of `BODY_PARTS`; speeds: approach speeds (m/s); clamped: which of free
            (False) and clamped (True) to run; reactions: the reactions compared ("none" is run
            in any case, as the reference of ``worse_than_none``).
        residual: the controller's residual.
        sensors: the phri.sim sensor preset.
        threshold_nm: detection thresholds (N·m per joint); None: the cases' own with ideal
            sensors, else calibrated for the sensors as a sweep calibrates them
            (`phri.calibration.sweep_thresholds`: the larger of 1.25 × the peak residual of
            free motion and holds and the level their noise crosses 0.005 times an hour).
        limits: the limit table (default: ISO/TS 15066).
        progress: called with 1 after every run (e.g. a tqdm bar's ``update``).

    Raises `phri.PhriError` naming a bad part, reaction or speed before anything runs.
    """
    limits = limits or default_limits()
    reactions = tuple(reactions)
    parts, speeds, clamped = tuple(parts), tuple(speeds), tuple(clamped)
    extra: dict[str, Any] = {"residual": residual, "sensors": sensors}
    if threshold_nm is not None:
        extra["threshold_nm"] = tuple(float(t) for t in threshold_nm)
    elif sensors != "ideal":
        from phri.calibration import sweep_thresholds as calibrate
        from phri.safety.sweep import SweepSpec

        spec = SweepSpec(sensors=(sensors,), friction=("none",), residual=residual)
        extra["threshold_nm"] = tuple(calibrate(spec)[f"{sensors}/none"])
    compared = ("none", *(r for r in reactions if r != "none"))
    cases = []
    for part in parts:
        for speed in speeds:
            for clamp in clamped:
                base = clamping if clamp else hand_collision
                case = base(part=part, speed_m_s=float(speed), **extra)
                build_case(case.with_reaction(compared[0]), limits=limits)  # refuses a bad case
                cases.append(case)
    for r in compared:
        if r not in REACTIONS:
            raise phri.PhriError(
                f"reactions: unknown reaction {r!r}; expected one of {REACTIONS}", arg="reactions"
            )
    arm = phri.PlanarArm.default()
    rows: list[dict[str, Any]] = []
    for case in cases:
        region = BODY_PARTS[case.part].region
        per: dict[str, dict[str, Any]] = {}
        for r in compared:
            res = run_case(case.with_reaction(r), limits=limits)
            row = {"part": case.part, "speed_m_s": case.speed_m_s, "reaction": r}
            row["clamped_case"] = case.clamped
            row.update(res.metrics)
            row["robot_mass_kg"] = robot_mass(
                arm, (0.0, case.elbow_rad), case.link, case.distance_m
            )
            row.update(_first_impact(row, limits, region))
            per[r] = row
            if progress is not None:
                progress(1)
        none_after = per["none"]["peak_force_after_n"]
        for r in compared:
            if r in reactions:
                per[r].update(_verdict(per[r], none_after))
                rows.append(per[r])
    return rows


def _benchmark_rows(rows: object, fields: tuple[str, ...]) -> Sequence[dict[str, Any]]:
    """`rows` when it is a sequence of `collision_benchmark` rows holding `fields`; else a
    `phri.PhriError` naming the first row and field that is not."""
    if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence):
        raise phri.PhriError(
            f"rows: expected the rows of collision_benchmark, got {type(rows).__name__}",
            arg="rows",
        )
    for i, row in enumerate(rows):
        if not isinstance(row, dict):
            raise phri.PhriError(
                f"rows[{i}]: expected a row of collision_benchmark (a dict), got "
                f"{type(row).__name__}",
                arg="rows",
                index=i,
            )
        missing = [f for f in fields if f not in row]
        if missing:
            raise phri.PhriError(
                f"rows[{i}]: not a row of collision_benchmark, no {missing[0]!r}",
                arg="rows",
                index=i,
                field=missing[0],
            )
    return rows


def first_impact_limits(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per body part and free/clamped case (one pose each): the arm's effective mass there, the
    approach speed up to which a free impact stays within the transient limit by the ISO/TS
    15066 energy model (computed), and the highest grid speed whose measured first impact (the
    passive part, with no reaction: "none") stayed within it (measured; None: not even the
    slowest). The two need not agree: the computed limit is the standard's two-body model (the
    region's effective mass behind its spring, a free impact), the measured one the simulated
    part (a light surface on the region's spring in series with its support, or clamped)."""
    rows = _benchmark_rows(
        rows,
        (
            "reaction",
            "part",
            "clamped_case",
            "robot_mass_kg",
            "permissible_speed_m_s",
            "first_impact_ok",
            "contact",
            "speed_m_s",
        ),
    )
    out: dict[str, Any] = {}
    for w in rows:
        if w["reaction"] != "none":
            continue
        key = f"{w['part']}_{'clamped' if w['clamped_case'] else 'free'}"
        e = out.setdefault(
            key,
            {
                "robot_mass_kg": w["robot_mass_kg"],
                "permissible_speed_m_s": w["permissible_speed_m_s"],
                "measured_ok_up_to_m_s": None,
            },
        )
        if w["first_impact_ok"] and w["contact"]:
            best = e["measured_ok_up_to_m_s"]
            e["measured_ok_up_to_m_s"] = max(w["speed_m_s"], best or 0.0)
    return out


def benchmark_summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per reaction and per free/clamped: cases, the pass rate over the cases where the arm met
    the part, the cases where it did not (a false alarm stopped it before: ``no_contact``),
    cases worse than "none", the most contacts with one part, and the median peak force after
    the first 20 ms (N)."""
    rows = _benchmark_rows(
        rows,
        (
            "reaction",
            "clamped_case",
            "contact",
            "benchmark_pass",
            "worse_than_none",
            "contacts",
            "peak_force_after_n",
        ),
    )
    out: dict[str, Any] = {}
    for r in dict.fromkeys(row["reaction"] for row in rows):
        for clamp in (False, True):
            sel = [x for x in rows if x["reaction"] == r and x["clamped_case"] == clamp]
            if not sel:
                continue
            key = f"{r}_{'clamped' if clamp else 'free'}"
            met = [x for x in sel if x["contact"]]
            out[key] = {
                "cases": len(sel),
                "no_contact": len(sel) - len(met),
                "pass_rate": sum(x["benchmark_pass"] for x in met) / len(met) if met else 0.0,
                "worse_than_none": sum(x["worse_than_none"] for x in sel),
                "max_contacts": max(x["contacts"] for x in sel),
                "median_peak_after_n": float(np.median([x["peak_force_after_n"] for x in sel])),
            }
    return out
