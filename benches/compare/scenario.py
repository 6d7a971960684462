"""The benchmark's seeded inputs: the arm, the controller settings and a recorded closed loop.

A scenario is an arm, the controller settings of the cycle (momentum residual, no reaction,
adaptive estimator) and a recorded run of ``phri.simulate`` (the controller in closed loop with
the exact RK4 plant) under a seeded noisy push switched on at 0.1 s and off at 0.6 s on the last
link. The recorded states are what every per-call implementation replays; the recorded
torques, residuals and estimates are what they must reproduce.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import phri

DT = 1e-3
SEED = 20260612


@dataclass(frozen=True)
class CycleParams:
    """Everything a reference cycle needs (SI units, per-joint tuples)."""

    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    com: tuple[float, ...]
    inertias: tuple[float, ...]
    gravity: float
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    observer_gain: tuple[float, ...]
    threshold: tuple[float, ...]
    torque_limit: tuple[float, ...] | None
    q_d: tuple[float, ...]
    dt: float = DT
    estimator_gain: float = 10.0
    min_force: float = 0.5

    @property
    def n(self) -> int:
        return len(self.lengths)

    def arm(self) -> phri.PlanarArm:
        return phri.PlanarArm(
            list(self.lengths),
            list(self.masses),
            list(self.com),
            list(self.inertias),
            gravity=self.gravity,
        )

    def controller(self) -> phri.Controller:
        """phri's controller at these settings, tracking the fixed reference q_d."""
        ctl = phri.Controller(
            self.arm(),
            dt=self.dt,
            kp=list(self.kp),
            kd=list(self.kd),
            residual="momentum",
            observer_gain=list(self.observer_gain),
            threshold=list(self.threshold),
            # The references release at the threshold at once (no hysteresis, no delay).
            release=list(self.threshold),
            release_delay=0.0,
            reaction="none",
            torque_limit=None if self.torque_limit is None else list(self.torque_limit),
            estimator="adaptive",
            estimator_gain=self.estimator_gain,
            min_force=self.min_force,
        )
        ctl.set_reference(list(self.q_d))
        return ctl


@dataclass
class Scenario:
    """Settings, the push and the recorded run (arrays of shape (T, n) unless noted)."""

    params: CycleParams
    link: int
    distance: float
    forces: np.ndarray  # (T, 2) base-frame push per tick (N)
    log: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return int(self.forces.shape[0])

    def plant(self, integrator: str | None = None) -> phri.Plant:
        """The exact plant at the initial state (at rest at q_d); `integrator` None is phri's
        default (RK4)."""
        if integrator is None:
            plant = phri.Plant(self.params.arm(), self.params.dt)
        else:
            plant = phri.Plant(self.params.arm(), self.params.dt, integrator=integrator)
        plant.set_state(list(self.params.q_d), [0.0] * self.params.n)
        return plant

    def simulate(self, steps: int | None = None, *, record: bool = True) -> dict[str, np.ndarray]:
        """phri's batch closed loop over the scenario (the push table repeated if longer)."""
        steps = self.steps if steps is None else steps
        reps = -(-steps // self.steps)
        forces = np.ascontiguousarray(np.tile(self.forces, (reps, 1))[:steps])
        return phri.simulate(
            self.params.controller(),
            self.plant(),
            steps,
            forces=forces,
            link=self.link,
            distance=self.distance,
            record=record,
        )

    def states(self) -> tuple[np.ndarray, np.ndarray]:
        """The recorded (q, qd) the controller saw at each tick."""
        return self.log["q"], self.log["qd"]


def _push(params: CycleParams, link: int, steps: int, rng: np.random.Generator) -> np.ndarray:
    """A 10 N push normal to `link` at the reference pose, on for 0.1 s ≤ t < 0.6 s, with
    seeded Gaussian noise (0.3 N per component) and a slow seeded wobble of its direction."""
    t = np.arange(steps) * params.dt
    theta = float(np.sum(params.q_d[: link + 1]))
    wobble = 0.2 * np.sin(2 * np.pi * rng.uniform(1.0, 3.0) * t + rng.uniform(0, 2 * np.pi))
    ang = theta + wobble
    on = (t >= 0.1) & (t < 0.6)
    f = np.stack([10.0 * np.sin(ang), -10.0 * np.cos(ang)], axis=1)
    f += rng.normal(0.0, 0.3, size=f.shape)
    return np.where(on[:, None], f, 0.0)


def make_scenario(n: int, steps: int = 1000, seed: int = SEED) -> Scenario:
    """n = 2: the paper's robot at its experiment pose (0, 0.6) with the paper's gains and torque
    limits, the push at 0.3 m on link 1. n > 2: a seeded arm of uniform rods under gravity
    (lengths 0.1–0.5 m, masses 0.5–8 kg), a curled pose, no torque limits, the push at 60 % of
    the last link. Threshold 0.2 N·m on every joint."""
    rng = np.random.default_rng(seed + n)
    if n == 2:
        arm = phri.PlanarArm.default()
        q_d: tuple[float, ...] = (0.0, 0.6)
        limit: tuple[float, ...] | None = (250.0, 40.0)
        distance = 0.3
    else:
        lengths = rng.uniform(0.1, 0.5, n)
        masses = rng.uniform(0.5, 8.0, n)
        arm = phri.PlanarArm.uniform_rods(lengths, masses, gravity=9.81)
        q_d = tuple(float(x) for x in rng.uniform(0.2, 0.8, n))
        limit = None
        distance = 0.6 * float(arm.lengths[-1])
    params = CycleParams(
        lengths=tuple(float(x) for x in arm.lengths),
        masses=tuple(float(x) for x in arm.masses),
        com=tuple(float(x) for x in arm.com),
        inertias=tuple(float(x) for x in arm.inertias),
        gravity=float(arm.gravity),
        kp=(500.0,) + (100.0,) * (n - 1),
        kd=(50.0,) + (10.0,) * (n - 1),
        observer_gain=(200.0,) * n,
        threshold=(0.2,) * n,
        torque_limit=limit,
        q_d=q_d,
    )
    link = n - 1
    sc = Scenario(
        params=params, link=link, distance=distance, forces=_push(params, link, steps, rng)
    )
    sc.log = sc.simulate()
    return sc


# Columns every implementation reports per tick, in this order (see `reference_rows`).
COLUMNS = ("tau", "r_momentum", "r_error", "est_force", "est_distance", "est_moment")


def reference_rows(log: dict[str, np.ndarray]) -> np.ndarray:
    """phri's recorded outputs as one (T, 3n + 4) array in the order of COLUMNS."""
    return np.column_stack(
        [
            log["tau"],
            log["r_momentum"],
            log["r_error"],
            log["est_force"],
            log["est_distance"],
            log["est_moment"],
        ]
    )
