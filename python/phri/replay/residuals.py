"""The residuals of a logged run of the simulated world, read or replayed from its sensors.

`ResidualSpec` names one estimate of tau_ext, of any generator the core replays ("error",
"momentum", "dob", "super_twisting"); `replay_residuals` reads the controller's own from the
log (its residuals are logged every tick) or replays another over the logged sensors
(`phri.replay_observer`, `phri.replay_residual`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import phri
from phri import PhriError
from phri.io import Log
from phri.sim import Scenario
from phri.sim.validation import GENERATOR_GAINS, KIND_GAINS

__all__ = [
    "PAPER_GAIN",
    "RESIDUAL_KINDS",
    "ResidualSpec",
    "controller_friction",
    "controller_gains",
    "replay_residuals",
    "residual_specs",
]

#: The paper's observer gain K_I (1/s), its τ = 0.005 s read as the observer time constant:
#: the controller's default (`phri.Controller(arm).settings["observer_gain"]`).
PAPER_GAIN = float(phri.Controller(phri.PlanarArm.default()).settings["observer_gain"][0])
#: Every residual generator a log's residual can come from (`phri.RESIDUALS`): the controller's
#: error and momentum residuals (logged; a momentum observer at another gain is replayed) and
#: the disturbance and super-twisting observers (replayed at the run's controller's gains).
RESIDUAL_KINDS = phri.RESIDUALS

_LABELS = {
    "error": "error-based (K_P)",
    "momentum": "momentum (the controller's K_I)",
    "dob": "disturbance observer",
    "super_twisting": "super-twisting observer",
}


@dataclass(frozen=True)
class ResidualSpec:
    """One estimate of tau_ext.

    Attributes:
        key: identifier in results and metrics ("error", "momentum200", "momentum50", ...).
        kind: one of `RESIDUAL_KINDS`: "error" (M K_P (q − q_ref), paper eq. 7), "momentum"
            (paper eqs. 3–5), "dob" or "super_twisting" (docs/residuals.md).
        gain: the observer gain K_I (1/s) of a replayed momentum observer; None for every
            other kind and for the controller's own momentum residual (as logged).
    """

    key: str
    kind: str
    gain: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in RESIDUAL_KINDS:
            raise PhriError(
                f"residual {self.key!r}: unknown kind {self.kind!r}; expected one of "
                f"{list(RESIDUAL_KINDS)}",
                field="kind",
                value=self.kind,
            )
        if self.gain is not None and self.kind != "momentum":
            raise PhriError(
                f"residual {self.key!r}: a gain is a momentum observer's K_I, not a setting of "
                f"{self.kind!r}",
                field="gain",
                value=self.gain,
            )

    @property
    def label(self) -> str:
        """Legend text, e.g. "momentum K_I=200"."""
        if self.gain is not None:
            return f"momentum K_I={self.gain:g}"
        return _LABELS[self.kind]


def _logged_scenario(log: Log) -> Scenario | None:
    data = log.meta.get("scenario")
    return Scenario.from_dict(data) if isinstance(data, dict) else None


def controller_friction(log: Log) -> phri.JointFriction | None:
    """The joint friction the controller's model of a simulated run knew
    (``controller.friction`` of the scenario in ``log.meta``), or None (none, or not a
    simulation log)."""
    sc = _logged_scenario(log)
    f = None if sc is None else sc.controller.friction
    return None if f is None else f.build(sc.robot.n)


def controller_gains(log: Log) -> dict[str, Any]:
    """The residual generators' gains the controller of a simulated run was given
    (`GENERATOR_GAINS` of ``controller`` in its scenario, those set), or {} (the core's
    defaults, or not a simulation log)."""
    sc = _logged_scenario(log)
    if sc is None:
        return {}
    given = {k: getattr(sc.controller, k) for k in GENERATOR_GAINS}
    return {k: v for k, v in given.items() if v is not None}


def replay_residuals(
    arm: phri.PlanarArm,
    log: Log,
    specs: Sequence[ResidualSpec],
    *,
    friction: phri.JointFriction | str | None = "controller",
    gains: Mapping[str, Any] | str | None = "controller",
) -> dict[str, np.ndarray]:
    """Every residual of `specs` for a logged run, (T, n) in N·m, keyed by `ResidualSpec.key`.

    "error": the controller's own error residual (`log.r_error`, computed in Rust each tick from
    the measured q and the tracked reference). "momentum" with a gain: `phri.replay_observer`
    over the measured q, qd and the applied torque (tau[k] acts from tick k to k + 1), dt from
    the log; without a gain: the controller's own (`log.r_momentum`). "dob" and
    "super_twisting": `phri.replay_residual` over the same signals, at the gains `gains`
    (default "controller": those the run's controller was given, `controller_gains`, the
    core's defaults for the rest; None: the core's defaults; a mapping of `GENERATOR_GAINS`).
    The replays subtract the joint friction `friction` from the torque (default "controller":
    the friction the run's controller knew, `controller_friction`, as its own observer does;
    None: none). `arm` is the model the replays use (the run's ``robot``, not its ``plant``).
    """
    dt = float(log.meta["dt"])
    if isinstance(friction, str):
        if friction != "controller":
            raise PhriError(
                f"friction: expected 'controller', None or a JointFriction, got {friction!r}",
                arg="friction",
            )
        # Parsing the run's scenario is the costly part: only when a spec is replayed.
        logged = all(s.kind == "error" or (s.kind == "momentum" and s.gain is None) for s in specs)
        friction = None if logged else controller_friction(log)
    generators = any(s.kind in KIND_GAINS for s in specs)
    if isinstance(gains, str):
        if gains != "controller":
            raise PhriError(
                f"gains: expected 'controller', None or a mapping of {list(GENERATOR_GAINS)}, "
                f"got {gains!r}",
                arg="gains",
            )
        gains = controller_gains(log) if generators else {}
    gains = dict(gains or {})
    unknown = sorted(set(gains) - set(GENERATOR_GAINS))
    if unknown:
        raise PhriError(
            f"gains: unknown {unknown}; expected some of {list(GENERATOR_GAINS)}", arg="gains"
        )
    out: dict[str, np.ndarray] = {}
    for s in specs:
        if s.kind == "error":
            out[s.key] = np.asarray(log.r_error, dtype=np.float64)
        elif s.kind == "momentum" and s.gain is None:
            out[s.key] = np.asarray(log.r_momentum, dtype=np.float64)
        elif s.kind == "momentum":
            out[s.key] = np.asarray(
                phri.replay_observer(
                    arm, log.q_meas, log.qd_meas, log.tau_applied, s.gain, dt, friction=friction
                )
            )
        else:
            out[s.key] = np.asarray(
                phri.replay_residual(
                    arm,
                    s.kind,
                    log.q_meas,
                    log.qd_meas,
                    log.tau_applied,
                    dt,
                    friction=friction,
                    **{k: v for k, v in gains.items() if k in KIND_GAINS[s.kind]},
                )
            )
    return out


def residual_specs(
    observer_gains: tuple[float, ...] = (PAPER_GAIN, 50.0),
) -> tuple[ResidualSpec, ...]:
    """The error-based residual and one momentum observer per gain K_I (1/s), in that order."""
    specs = [ResidualSpec("error", "error")]
    for g in observer_gains:
        g = float(g)
        if not g > 0.0:
            raise PhriError(f"observer_gains: every K_I must be > 0, got {g}", arg="observer_gains")
        specs.append(ResidualSpec(f"momentum{g:g}", "momentum", g))
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise PhriError(f"observer_gains: repeated gain in {observer_gains}", arg="observer_gains")
    return tuple(specs)
