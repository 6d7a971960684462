"""Simulating collision cases: `run_case` (one case) and `compare_reactions` (one case with
every reaction)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from phri.safety.limits import LimitTable, default_limits

from .build import BuiltCase, build_case
from .cases import BODY_PARTS, REACTIONS, CollisionCase
from .metrics import _hold_force, collision_metrics

if TYPE_CHECKING:  # phri.sim imports pymunk: only when a run is made
    from phri.sim import Log

__all__ = ["CaseResult", "compare_reactions", "run_case"]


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
    log = Simulation(built.scenario).run(progress=False, reference=built.reference)
    metrics = collision_metrics(
        log,
        region=BODY_PARTS[case.part].region,
        clamped=case.clamped,
        limits=limits,
        centre=built.centre_m,
        radius_m=built.radius_m,
        scenario=built.scenario,
    )
    metrics["stiffness_n_per_m"] = built.stiffness_n_per_m
    metrics["t_contact_ref_s"] = built.t_contact_s
    metrics["hold_force_n"] = _hold_force(log, built.t_retreat_s)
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
