"""What a Monte Carlo sweep draws from: `SweepSpec`, its validation and its plain-data form."""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from dataclasses import dataclass
from typing import Any

from phri import RECOMMENDED_ESTIMATOR_LAW, RESIDUALS, Controller, PhriError, PlanarArm
from phri.safety.collisions import BODY_PARTS, REACTIONS

__all__ = ["DEFAULT_CONTROLLER", "MAX_FREE_S", "MAX_RUNS", "SweepSpec", "reactions_for"]

#: The most runs one sweep may have (docs/errors.md): 10 million rows are a few GB of results
#: and, at the quick runs' ~5 runs/s per core, weeks of computing.
MAX_RUNS = 10_000_000
#: The longest free run (s): its log (~0.6 MB per simulated second) is held in memory.
MAX_FREE_S = 600.0
#: The controller settings of a sweep's runs unless `SweepSpec.controller` says otherwise: the
#: contact point by the recommended adaptive law, so that the press estimates measure what
#: phri recommends (the law changes only the estimated point, not the residual, the
#: detection or the motion; docs/detection.md).
DEFAULT_CONTROLLER: tuple[tuple[str, Any], ...] = (("estimator_law", RECOMMENDED_ESTIMATOR_LAW),)


@functools.cache
def reactions_for(residual: str) -> tuple[str, ...]:
    """The reactions of `phri.safety.collisions.REACTIONS` a controller with `residual` takes
    (the core decides: "strategy" acts only on the momentum or error residual), in their order;
    every reaction for a residual the core does not know, which `SweepSpec.validate` refuses by
    its own name."""
    if residual not in RESIDUALS:
        return REACTIONS
    arm = PlanarArm.default()
    taken = []
    for r in REACTIONS:
        try:
            Controller(arm, residual=residual, reaction=r)
        except PhriError:
            continue
        taken.append(r)
    return tuple(taken)


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep draws from. Ranges are (low, high), drawn uniformly.

    Attributes:
        n: number of runs (indices 0 … n−1).
        seed: base seed; run i uses SeedSequence((seed, i)).
        kinds: (kind, probability) of "collision", "press", "free".
        reactions: reactions drawn for every run (`phri.safety.collisions.REACTIONS`).
        parts: body parts of the collisions (`phri.safety.collisions.BODY_PARTS`).
        speed_m_s: approach speed of a collision (m/s).
        depth_m: how far a collision's task goes into the part (m): its force level.
        clamp_probability: chance a collision's part is backed by a wall.
        press_force_n: force of a press (N).
        sensors, friction: presets drawn per run (phri.sim names).
        mismatch: relative model mismatch of each simulated link's mass, inertia and centre of
            mass, drawn in [1 − mismatch, 1 + mismatch].
        residual: one of `phri.RESIDUALS` (the controller's residual, calibrated as it runs).
        threshold_factor: the calibration's factor on the peak residual (docs/calibration.md).
        controller: `phri.sim.ControllerConfig` fields set on every run, as (name, value)
            pairs, e.g. the detector options ``contact_threshold`` (N·m, the flag-only level),
            ``threshold_velocity_gain`` (N·m·s/rad), ``bias_window`` (s). The default,
            `DEFAULT_CONTROLLER`, sets the recommended adaptive law; a tuple given replaces it
            (add `DEFAULT_CONTROLLER` to keep it), and ``()`` leaves every setting at the
            scenario's own default (the paper's ratio law).
        quick: shorter runs (for smoke tests and memory checks).
        free_s: duration of a free run (s); None: the default (3 s, 1.5 s quick).
        trajectory: the free runs' motion: "validation" (`phri.sim.TRAJECTORIES`) or
            "varied" (a sum of sinusoids per joint drawn from each run's seed,
            `endurance.varied_reference`).
        assign: how a run's sensors/friction pair is chosen: "random" (drawn) or "cycle"
            (run i takes pair i mod the number of pairs: equal exposure per setting).
    """

    n: int = 1000
    seed: int = 0
    kinds: tuple[tuple[str, float], ...] = (("collision", 0.6), ("press", 0.25), ("free", 0.15))
    reactions: tuple[str, ...] = REACTIONS
    parts: tuple[str, ...] = tuple(BODY_PARTS)
    speed_m_s: tuple[float, float] = (0.1, 0.5)
    depth_m: tuple[float, float] = (0.02, 0.1)
    clamp_probability: float = 0.25
    press_force_n: tuple[float, float] = (5.0, 20.0)
    sensors: tuple[str, ...] = ("ideal", "x4", "paper")
    friction: tuple[str, ...] = ("none", "lugre")
    mismatch: float = 0.05
    residual: str = "momentum"
    threshold_factor: float = 1.25
    controller: tuple[tuple[str, Any], ...] = DEFAULT_CONTROLLER
    quick: bool = False
    free_s: float | None = None
    trajectory: str = "validation"
    assign: str = "random"

    def validate(self) -> SweepSpec:
        """Checks every field; raises `phri.PhriError` naming the first bad one. Returns self."""
        if not isinstance(self.n, int) or isinstance(self.n, bool) or not 1 <= self.n <= MAX_RUNS:
            raise PhriError(f"n: must be an integer in [1, {MAX_RUNS}], got {self.n!r}", arg="n")
        if (
            not isinstance(self.seed, int)
            or isinstance(self.seed, bool)
            or not (0 <= self.seed < 2**63)
        ):
            raise PhriError(
                f"seed: must be an integer in [0, 2**63), got {self.seed!r}", arg="seed"
            )
        names = [k for k, _ in self.kinds]
        for k, p in self.kinds:
            if k not in ("collision", "press", "free"):
                raise PhriError(
                    f"kinds: unknown kind {k!r}; expected collision, press or free", arg="kinds"
                )
            if not (math.isfinite(p) and p >= 0.0):
                raise PhriError(f"kinds: probability of {k} must be ≥ 0, got {p}", arg="kinds")
        if len(set(names)) != len(names) or sum(p for _, p in self.kinds) <= 0.0:
            raise PhriError(
                f"kinds: need distinct kinds with a positive total, got {self.kinds}", arg="kinds"
            )
        for r in self.reactions:
            if r not in REACTIONS:
                raise PhriError(
                    f"reactions: unknown reaction {r!r}; expected {list(REACTIONS)}",
                    arg="reactions",
                )
        refused = [r for r in self.reactions if r not in reactions_for(self.residual)]
        if refused:
            raise PhriError(
                f"reactions: {refused} cannot act on the {self.residual!r} residual "
                f"(`phri.Controller` refuses the pair); leave them out: "
                f"reactions_for({self.residual!r}) = {list(reactions_for(self.residual))}",
                arg="reactions",
                value=refused,
            )
        for p in self.parts:
            if p not in BODY_PARTS:
                raise PhriError(
                    f"parts: unknown body part {p!r}; expected {list(BODY_PARTS)}", arg="parts"
                )
        if not self.reactions or not self.parts or not self.sensors or not self.friction:
            raise PhriError("reactions, parts, sensors, friction: each needs at least one entry")
        for name in ("speed_m_s", "depth_m", "press_force_n"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
                raise PhriError(f"{name}: need 0 < low ≤ high, got {(lo, hi)}")
        if not 0.0 <= self.clamp_probability <= 1.0:
            raise PhriError(
                f"clamp_probability: must be in [0, 1], got {self.clamp_probability}",
                arg="clamp_probability",
            )
        from phri.sim import FRICTION_PRESETS, SENSOR_PRESETS, ControllerConfig

        for name, chosen, registry in (
            ("sensors", self.sensors, SENSOR_PRESETS),
            ("friction", self.friction, FRICTION_PRESETS),
        ):
            for v in chosen:
                if v not in registry:
                    raise PhriError(
                        f"{name}: unknown preset {v!r}; expected one of {list(registry)}"
                    )
        if not (math.isfinite(self.mismatch) and 0.0 <= self.mismatch < 0.5):
            raise PhriError(f"mismatch: must be in [0, 0.5), got {self.mismatch}", arg="mismatch")
        if self.residual not in RESIDUALS:
            raise PhriError(
                f"residual: must be one of {list(RESIDUALS)}, got {self.residual!r}",
                arg="residual",
                value=self.residual,
            )
        if not (math.isfinite(self.threshold_factor) and self.threshold_factor > 0.0):
            raise PhriError(
                f"threshold_factor: must be > 0, got {self.threshold_factor}",
                arg="threshold_factor",
            )
        if self.free_s is not None and not (
            isinstance(self.free_s, (int, float))
            and not isinstance(self.free_s, bool)
            and math.isfinite(self.free_s)
            and 0.0 < self.free_s <= MAX_FREE_S
        ):
            raise PhriError(
                f"free_s: must be in (0, {MAX_FREE_S:g}] s, got {self.free_s!r}", arg="free_s"
            )
        if self.trajectory not in ("validation", "varied"):
            raise PhriError(
                f"trajectory: must be 'validation' or 'varied', got {self.trajectory!r}",
                arg="trajectory",
            )
        if self.assign not in ("random", "cycle"):
            raise PhriError(
                f"assign: must be 'random' or 'cycle', got {self.assign!r}", arg="assign"
            )
        names = [f.name for f in dataclasses.fields(ControllerConfig)]
        for pair in self.controller:
            if len(pair) != 2 or not isinstance(pair[0], str):
                raise PhriError(
                    f"controller: expected (name, value) pairs, got {pair!r}", arg="controller"
                )
            if pair[0] not in names:
                raise PhriError(
                    f"controller: unknown setting {pair[0]!r}; expected one of {names}",
                    arg="controller",
                )
        return self

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (tuples as lists)."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SweepSpec:
        """The spec of `to_dict` (lists back to tuples); unknown keys raise PhriError."""
        if not isinstance(data, dict):
            raise PhriError(f"sweep settings: expected an object, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        extra = sorted(set(data) - names)
        if extra:
            raise PhriError(f"sweep settings: unknown field(s) {extra}")

        def tup(v: Any) -> Any:
            return tuple(tup(x) for x in v) if isinstance(v, list) else v

        try:
            return cls(**{k: tup(v) for k, v in data.items()}).validate()
        except (TypeError, ValueError, RecursionError) as exc:
            if isinstance(exc, PhriError):
                raise
            raise PhriError(f"sweep settings: a field has the wrong type ({exc})") from None
