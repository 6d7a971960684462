"""Simulating collision cases: `run_case` (one case) and `compare_reactions` (one case with
every reaction)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

import phri
from phri import PhriError
from phri.safety.limits import LimitTable, default_limits

from .build import BuiltCase, build_case
from .cases import BODY_PARTS, REACTIONS, CollisionCase
from .metrics import _hold_force, collision_metrics

if TYPE_CHECKING:  # phri.sim imports pymunk: only when a run is made
    from phri.sim import Log

__all__ = ["CaseResult", "compare_reactions", "run_case"]


class _ContactRecorder:
    """A `phri.Controller` stand-in for phri.sim's loop that also records the controller's
    `contact` flag (the lower, flag-only level) every tick; the sim log does not carry it.
    Everything else is forwarded to the controller."""

    @staticmethod
    def estimate_reasons() -> list[str]:
        """`phri.Controller.estimate_reasons` (the loop reads it from the class)."""
        return list(phri.Controller.estimate_reasons())

    def __init__(self, ctl: Any) -> None:
        self._ctl = ctl
        self.contact: list[bool] = []
        inner = ctl.step_scalars
        record = self.contact.append

        def step_scalars(*values: float) -> tuple[float, ...]:
            out = inner(*values)
            record(bool(ctl.contact))
            return out

        self.step_scalars = step_scalars

    def __getattr__(self, name: str) -> Any:
        return getattr(self._ctl, name)


def _controller(built: BuiltCase) -> Any:
    """The phri.Controller of the case when it needs settings ControllerConfig lacks, else None
    (phri.sim builds it)."""
    case = built.case
    if not case.detector:
        return None
    s = built.scenario
    arm = s.robot.build()
    try:
        ctl = phri.Controller(arm, dt=s.dt, **s.controller.kwargs(), **dict(case.detector))
    except TypeError as exc:
        names = ", ".join(k for k, _ in case.detector)
        raise PhriError(
            f"detector: this build of phri.Controller does not take {names} ({exc})"
        ) from exc
    return _ContactRecorder(ctl) if "contact_threshold" in dict(case.detector) else ctl


@dataclass
class CaseResult:
    """One simulated case: the case, its metrics (`collision_metrics`) and, if kept, the log."""

    case: CollisionCase
    metrics: dict[str, Any]
    log: Log | None = None
    built: BuiltCase | None = field(default=None, repr=False)


def run_case(
    case: CollisionCase, *, limits: LimitTable | None = None, keep_log: bool = False
) -> CaseResult:
    """Simulates `case` and measures it (`collision_metrics`); `keep_log` keeps the phri.sim
    `Log` in the result (otherwise it is dropped: memory stays flat over many runs)."""
    from phri.sim import Simulation

    limits = limits or default_limits()
    built = build_case(case, limits=limits)
    ctl = _controller(built)
    sim_run = Simulation(built.scenario, controller=ctl)
    log = sim_run.run(progress=False, reference=built.reference)
    metrics = collision_metrics(
        log,
        region=BODY_PARTS[case.part].region,
        clamped=case.clamped,
        limits=limits,
        centre=built.centre,
        radius_m=built.radius_m,
    )
    metrics["stiffness_n_per_m"] = built.stiffness_n_per_m
    metrics["t_contact_ref_s"] = built.t_contact_s
    metrics["hold_force_n"] = _hold_force(log, built.t_retreat_s)
    flags = None
    if "contact" in log:  # a phri.sim that logs the flag itself
        flags = np.asarray(log["contact"], dtype=bool)
    elif isinstance(ctl, _ContactRecorder):
        flags = np.asarray(ctl.contact, dtype=bool)
    if flags is not None and case.detector:
        k0 = metrics.get("_k0", -1)
        onset = np.flatnonzero(flags[k0:]) if k0 >= 0 else np.array([], dtype=int)
        metrics["contact_flag_delay_ms"] = (
            round(float(onset[0]) * 1e3 * log.meta["dt"], 9) if onset.size else math.nan
        )
    metrics.pop("_k0", None)
    return CaseResult(case, metrics, log if keep_log else None, built)


def compare_reactions(
    case: CollisionCase,
    reactions: Iterable[str] = REACTIONS,
    *,
    limits: LimitTable | None = None,
    keep_logs: bool = False,
) -> list[CaseResult]:
    """Runs `case` once per reaction (same seed, same world) and returns the results in order."""
    return [run_case(case.with_reaction(r), limits=limits, keep_log=keep_logs) for r in reactions]
