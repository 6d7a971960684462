"""Robustness of the reproduction: the same Experiment 1 press where the world breaks the
estimators' assumptions (docs/contact-estimation.md, docs/calibration.md).

Cases (`CASES`): a model mismatch — the simulated arm's masses, inertias and centres of mass all
scaled by 1 + m for m = 0, ±5, ±10, ±20 % while the controller keeps the nominal model — and a hand
with surface friction sliding along the link during the hold (a moving contact; the tangential
force reaches `friction` × the normal force while it slides, which the k = 1 estimator's
normal-force premise does not know). Each case runs in the paper-like setup with the thresholds
calibrated on the nominal model (the calibration never sees the mismatch), and is measured per
residual: detection delay, false alarms per hour of free motion on the validation trajectory,
force error (the base-frame vector where the estimator estimates it, k ≥ 2; the normal component
where it estimates only that, k = 1) and point error (both adaptive laws). A 3-link arm with the
press on its last link (`THREE_LINKS`; k = 2: the general least squares of eq. 17 estimates the
full force vector, tangential part included) runs the sliding-hand cases too, with thresholds
calibrated for it the same way (`calibrate_three_links`). The "mismatch, identified" cases
(`IDENTIFIED_FAMILY`) are the mismatched worlds handled as a user would
(`identified_controller`): the model and the joint friction identified on the mismatched arm,
put in the controller (the scenario's ``robot``; the true arm its ``plant``), the thresholds
recalibrated there; `model_error` runs the mismatch cases without and with it (`phri
robustness`). Every run is kept as a log
(`RobustnessResult.logs`) from which `analyse_robustness_case` recomputes its rows.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from phri import PhriError, sim
from phri.calibration import (
    CALIBRATION_SEED_OFFSET,
    STARTUP,
    THRESHOLD_FACTOR,
    Calibration,
    calibrate_on,
    calibrate_thresholds,
)
from phri.replay import detect, replay_residuals

from .exp1 import CONVERGENCE_DELAY, analyse_experiment_1, experiment_1_scenario
from .setups import residual_specs
from .windows import press_windows

__all__ = [
    "BREAK_FORCE_RMSE_PCT",
    "BREAK_POINT_CM",
    "CASES",
    "IDENTIFIED_FAMILY",
    "IDENTIFY_LIMITS",
    "PRESS_SIGNALS",
    "RESIDUALS",
    "THREE_LINKS",
    "VALIDATION_SIGNALS",
    "IdentifiedController",
    "RobustnessCase",
    "RobustnessResult",
    "analyse_robustness_case",
    "calibrate_three_links",
    "combine_robustness",
    "false_alarms_per_hour",
    "force_errors",
    "identified_controller",
    "model_error",
    "robustness",
    "robustness_groups",
    "true_robot",
]

#: The 3-link arm of the robustness cases: the default arm's two links and a third of 0.3 m,
#: 1.5 kg (uniform rods past the default's); it holds `THREE_LINK_POSE` and the hand presses
#: its last link at `THREE_LINK_DISTANCE` (m).
THREE_LINKS = sim.RobotConfig(lengths=(0.5, 0.4, 0.3), masses=(8.0, 3.0, 1.5))
THREE_LINK_POSE = (0.0, 0.6, 0.6)
THREE_LINK_DISTANCE = 0.20
#: Its calibration and validation trajectories (rad, rad/s) and calibration holds (rad).
_THREE_LINK_TRAJECTORIES = {
    "calibration": sim.TrajectoryConfig(
        kind="sinusoid",
        offset=(0.0, 1.2, 0.5),
        amplitude=(0.8, 0.7, 0.6),
        omega=(math.pi, 1.6 * math.pi, 1.3 * math.pi),
        phase=(0.0, 0.0, 0.0),
    ),
    "validation": sim.TrajectoryConfig(
        kind="sinusoid",
        offset=(0.0, 1.2, 0.5),
        amplitude=(0.8, 0.7, 0.6),
        omega=(0.95 * math.pi, 1.35 * math.pi, 1.15 * math.pi),
        phase=(0.3, 1.1, 2.0),
    ),
}
_THREE_LINK_HOLDS = ((0.3, 0.9, 0.4), (-0.4, 1.4, -0.5), (0.7, 0.35, 1.0))

#: A method "breaks" in a case when it raises a false alarm in free motion, never detects the
#: press, its force error over the steady hold (``force_error_pct``, see `robustness`) exceeds
#: this (% of the peak measured |F|) ...
BREAK_FORCE_RMSE_PCT = 15.0
#: ... or its adaptive point (normalised law) is further than this from the sensor's at some tick
#: from 1 s after the touch to the end of the hold (cm; claim 3's paper-like limit).
BREAK_POINT_CM = 5.0


@dataclass(frozen=True)
class RobustnessCase:
    """One perturbed world: `family` ("mismatch" or "hand friction"), the value swept
    (`value`: the mismatch m, or the hand's friction coefficient), a label, the world's mismatch
    factor (1 + m on mass, inertia and centre of mass) and the hand's friction and slide (m)."""

    name: str
    family: str
    value: float
    label: str
    mismatch: float = 1.0
    hand_friction: float = 0.0
    slide: float = 0.0
    links: int = 2
    slug: str = ""
    identified: bool = False

    @property
    def validation_slug(self) -> str:
        """The stem of this case's validation log: the free motion depends only on the arm,
        the mismatch and the controller's model (no hand), so cases that share them share one
        validation run."""
        stem = f"validation_{self.links}links_mismatch{round(100.0 * (self.mismatch - 1.0)):+d}"
        return stem + ("_identified" if self.identified else "")


def _cases() -> tuple[RobustnessCase, ...]:
    out = [
        RobustnessCase(
            f"mismatch {m:+.0%}",
            "mismatch",
            m,
            f"{m:+.0%}",
            mismatch=1.0 + m,
            slug=f"press_mismatch{round(100.0 * m):+d}",
        )
        for m in (-0.20, -0.10, -0.05, 0.0, 0.05, 0.10, 0.20)
    ]
    out += [
        RobustnessCase(
            f"mismatch {m:+.0%}, identified",
            IDENTIFIED_FAMILY,
            m,
            f"{m:+.0%}, identified",
            mismatch=1.0 + m,
            slug=f"press_mismatch{round(100.0 * m):+d}_identified",
            identified=True,
        )
        for m in (-0.20, -0.10, 0.0, 0.10, 0.20)
    ]
    out += [
        RobustnessCase(
            f"hand friction {mu:g}, sliding 6 cm",
            "hand friction",
            mu,
            f"μ = {mu:g}, sliding",
            hand_friction=mu,
            slide=-0.06,
            slug=f"press_hand_mu{mu:g}",
        )
        for mu in (0.0, 0.25, 0.5)
    ]
    out += [
        RobustnessCase(
            f"3-link arm, last link, hand friction {mu:g}, sliding 6 cm",
            "3-link arm",
            mu,
            f"3 links, μ = {mu:g}, sliding",
            hand_friction=mu,
            slide=-0.06,
            links=3,
            slug=f"press_3links_mu{mu:g}",
        )
        for mu in (0.0, 0.5)
    ]
    return tuple(out)


#: The residual keys `robustness` measures by default.
RESIDUALS = ("error", "momentum200", "momentum50")

#: The family of the cases whose controller runs a model identified on the mismatched arm
#: (`identified_controller`), recalibrated: the user's remedy for a model error.
IDENTIFIED_FAMILY = "mismatch, identified"

#: The cases of `robustness()`, in report order.
CASES = _cases()

#: The exciting trajectory of the identification run (`phri.fourier_trajectory`,
#: docs/identification.md): joint limits (rad, rad/s, rad/s²), one period of 0.1 Hz.
IDENTIFY_LIMITS = {
    "position_limits": ((-1.5, 0.3), (1.5, 2.6)),
    "velocity_limits": (2.5, 3.5),
    "acceleration_limits": (15.0, 25.0),
}
#: Offset of the identification run's noise seed from the experiments' seed (its own noise).
IDENTIFY_SEED_OFFSET = 7


def true_robot(robot: sim.RobotConfig, mismatch: float | Sequence[float]) -> sim.RobotConfig:
    """The arm `robot` with every link's mass, inertia and centre-of-mass distance scaled by
    `mismatch` (one factor, or one per link), as the world scales them (`phri.sim.World`)."""
    arm = robot.build()
    world = sim.World(arm, mismatch=sim.ModelMismatch(mismatch, mismatch, mismatch))
    return sim.RobotConfig(
        lengths=tuple(float(v) for v in arm.lengths),
        masses=tuple(world.masses),
        com=tuple(world.com),
        inertias=tuple(world.inertias),
        gravity=float(arm.gravity),
    )


@dataclass
class IdentifiedController:
    """The result of `identified_controller`: the true arm (`plant`), the model identified on
    it (`robot`, with its joint friction `friction`), the `phri.Identification`, the
    identification run's log and the thresholds recalibrated with the identified model on the
    true arm (`calibration`)."""

    plant: sim.RobotConfig
    robot: sim.RobotConfig
    friction: sim.ControllerFriction
    identification: Any
    log: sim.Log
    calibration: Calibration

    def scenario(self, scenario: sim.Scenario) -> sim.Scenario:
        """`scenario` on the true arm with the identified model in its controller: ``robot``
        the identified model, ``plant`` the true arm (no further mismatch factors), the
        identified friction in the controller."""
        return scenario.replace(
            robot=self.robot,
            plant=self.plant,
            world=replace(
                scenario.world, mismatch_mass=1.0, mismatch_inertia=1.0, mismatch_com=1.0
            ),
            controller=replace(scenario.controller, friction=self.friction),
        ).validate()

    def metrics(self) -> dict[str, Any]:
        """JSON-ready: the identified and true base parameters, friction, fit quality, and the
        recalibrated thresholds."""
        import phri

        ident = self.identification
        return {
            "identified": dict(ident.base_parameters),
            "true": dict(phri.base_parameters(self.plant.build())),
            "viscous": [float(v) for v in ident.friction.viscous],
            "coulomb": [float(v) for v in ident.friction.coulomb],
            "condition_number": float(ident.condition_number),
            "residual_rms": [float(v) for v in ident.residual_rms],
            "warnings": list(ident.warnings),
            "thresholds": {k: v.tolist() for k, v in self.calibration.thresholds.items()},
        }


@functools.lru_cache(maxsize=4)
def _identification_trajectory(seed: int) -> Any:
    """The exciting trajectory of `identified_controller` for the nominal arm (the same for
    every case of one seed, so computed once per process)."""
    import phri

    nominal = sim.RobotConfig().build()
    return phri.fourier_trajectory(nominal, **IDENTIFY_LIMITS, seed=seed)  # type: ignore[arg-type]


def identified_controller(
    calibration: Calibration, plant: sim.RobotConfig, *, seed: int = 0
) -> IdentifiedController:
    """The identify → calibrate → detect workflow on an arm whose true dynamics (`plant`) the
    nominal model does not know, as a user runs it on a real robot:

    1. **identify**: the nominal controller (detection off) follows an exciting trajectory
       (`phri.fourier_trajectory` within `IDENTIFY_LIMITS`, 10 s) on the true arm, with the
       sensors and joint friction of `calibration`'s setup, and `phri.identify` fits the base
       parameters and the joint friction to the measured q, qd and the applied torque;
    2. **calibrate**: the thresholds of every residual of `calibration` recalibrated as it was
       (`phri.calibration.calibrate_thresholds`: the same factor, runs, holds, skip and noise seed),
       with the identified model and friction in the controller and the true arm simulated;
    3. **detect**: `IdentifiedController.scenario` puts the identified model in any scenario.
    """
    import phri

    st = calibration.setup
    nominal = sim.RobotConfig().build()
    tr = _identification_trajectory(seed)
    ticks = len(tr.t)
    run = sim.free_motion(
        ticks * tr.dt,
        sensors=st.sensors,
        friction=st.friction,
        residual="error",
        seed=seed + IDENTIFY_SEED_OFFSET,
        threshold=1e9,
    ).replace(
        name=f"identification {st.name}",
        plant=plant,
        initial_q=tuple(float(v) for v in tr.q[0]),
        initial_qd=(0.0,) * len(tr.q[0]),
    )
    log = sim.Simulation(run.validate()).run(progress=False, reference=(tr.q, tr.qd, tr.qdd))
    ident = phri.identify(
        nominal, log.time, log.q_meas, log.qd_meas, log.tau_applied, torque="held"
    )
    arm = ident.arm
    robot = sim.RobotConfig(
        lengths=tuple(float(v) for v in arm.lengths),
        masses=tuple(float(v) for v in arm.masses),
        com=tuple(float(v) for v in arm.com),
        inertias=tuple(float(v) for v in arm.inertias),
        gravity=float(arm.gravity),
    )
    friction = sim.ControllerFriction.from_joint_friction(ident.friction)
    model = IdentifiedController(plant, robot, friction, ident, log, calibration)
    free = model.scenario(
        sim.free_motion(
            calibration.duration_s,
            sensors=st.sensors,
            friction=st.friction,
            residual="error",
            trajectory="calibration",
            seed=calibration.seed,
            threshold=1e9,
        ).replace(name=f"calibration identified {st.name}")
    )
    cal = calibrate_thresholds(
        free,
        factor=THRESHOLD_FACTOR,
        residuals=residual_specs(calibration.observer_gains),
        hold_poses=[list(p) for p in calibration.hold_poses],
        hold_duration=calibration.hold_duration_s,
        skip=STARTUP,
    )
    moving, *holds = cal.peaks
    model.calibration = Calibration(
        st,
        calibration.duration_s,
        calibration.observer_gains,
        cal.thresholds,
        cal.log,
        {
            k: np.max([h[k] for h in holds], axis=0) >= moving[k]
            if holds
            else np.zeros_like(moving[k], dtype=bool)
            for k in moving
        },
        calibration.seed,
        calibration.hold_poses,
        calibration.hold_duration_s,
    )
    return model


@dataclass
class RobustnessResult:
    """The robustness runs: `rows` (one per case and residual, JSON-ready; see `robustness`),
    `breaks` (per family and residual, the first case in which the method breaks, or None), the
    validation duration (s), the setup, and `logs`: every run by file stem (a case's
    ``press_log``, e.g. "press_mismatch-5", and ``validation_log``, shared by the cases of one
    arm and mismatch), from which `analyse_robustness_case` recomputes its rows."""

    setup: str
    validation_s: float
    rows: list[dict[str, Any]] = field(default_factory=list)
    breaks: dict[str, dict[str, str | None]] = field(default_factory=dict)
    logs: dict[str, sim.Log] = field(default_factory=dict)
    identifications: dict[str, dict[str, Any]] = field(default_factory=dict)

    def metrics(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "setup": self.setup,
            "validation_s": self.validation_s,
            "break_force_rmse_pct": BREAK_FORCE_RMSE_PCT,
            "break_point_cm": BREAK_POINT_CM,
            "rows": self.rows,
            "breaks": self.breaks,
            "identifications": self.identifications,
        }


def _with_case(sc: sim.Scenario, case: RobustnessCase) -> sim.Scenario:
    world = replace(
        sc.world,
        mismatch_mass=case.mismatch,
        mismatch_inertia=case.mismatch,
        mismatch_com=case.mismatch,
    )
    out = sc.replace(world=world, name=f"{sc.name} {case.name}")
    if sc.hand is not None and (case.hand_friction or case.slide):
        out = out.replace(
            hand=replace(sc.hand, friction=case.hand_friction, slide_distance=case.slide)
        )
    return out.validate()


def _free_motion(
    setup_sensors: Any, setup_friction: Any, duration: float, trajectory: str, seed: int, links: int
) -> sim.Scenario:
    sc = sim.free_motion(
        duration,
        sensors=setup_sensors,
        friction=setup_friction,
        residual="error",
        trajectory=trajectory,
        seed=seed,
        threshold=1e9,
    )
    if links == 3:
        sc = _three_link_sensors(
            sc.replace(robot=THREE_LINKS, trajectory=_THREE_LINK_TRAJECTORIES[trajectory])
        )
    return sc


def _three_link_sensors(sc: sim.Scenario) -> sim.Scenario:
    """`sc` (a default-arm scenario) with every per-joint setting of two joints — gains, motor
    limits, joint friction — extended to the third joint with the second joint's value (the
    paper's pattern: joint 0, then every further joint)."""

    def extend(section: Any) -> Any:
        changes = {
            f.name: (*v, v[-1])
            for f in dataclasses.fields(section)
            if isinstance(v := getattr(section, f.name), tuple) and len(v) == 2
        }
        return replace(section, **changes) if changes else section

    return sc.replace(
        sensors=extend(sc.sensors), controller=extend(sc.controller), friction=extend(sc.friction)
    )


def calibrate_three_links(
    calibration: Calibration, *, duration: float, hold_duration: float, seed: int = 0
) -> Calibration:
    """Thresholds for `THREE_LINKS` in the setup of `calibration`, calibrated as
    `phri.calibration.calibrate` does for the default arm
    (`phri.calibration.calibrate_thresholds`, the same factor, skip and noise seed, on 3-joint
    calibration trajectory and holds)."""
    st = calibration.setup
    free = _free_motion(
        st.sensors, st.friction, duration, "calibration", seed + CALIBRATION_SEED_OFFSET, 3
    ).replace(name=f"calibration 3 links {st.name}")
    return calibrate_on(
        st,
        free,
        duration=duration,
        hold_duration=hold_duration,
        observer_gains=calibration.observer_gains,
        seed=seed,
        hold_poses=_THREE_LINK_HOLDS,
    )


def _three_link_press(calibration: Calibration, seed: int) -> sim.Scenario:
    """The Experiment 1 press (15 N, no reaction) on the last link of `THREE_LINKS`."""
    st = calibration.setup
    arm = THREE_LINKS.build()
    thr = calibration.thresholds["error"]
    sc = sim.held_contact(
        force=15.0,
        sensors=st.sensors,
        friction=st.friction,
        residual="error",
        hold_time=2.5,
        seed=seed,
    )
    assert sc.hand is not None
    hand = replace(sc.hand, link=2, distance=THREE_LINK_DISTANCE)
    times = hand.script_times(arm, THREE_LINK_POSE)
    sc = _three_link_sensors(sc)
    return sc.replace(
        name=f"experiment1 3 links {st.name}",
        hand=hand,
        robot=THREE_LINKS,
        trajectory=sim.TrajectoryConfig(kind="hold", position=THREE_LINK_POSE),
        duration=round(times["done"] + 1.5, 3),
        controller=replace(
            sc.controller,
            threshold=tuple(thr.tolist()),
            release=tuple((0.5 * thr).tolist()),
            estimator_gain=10.0,
            min_force=0.5,
        ),
    ).validate()


#: The signals a validation log keeps: what the replayed residuals and their detection read
#: (the measured q and qd, the applied torque and the controller's error residual) and the
#: tracked reference (an error residual recomputed from the model needs it), float64 and
#: undecimated. The rest of a free-motion run (the time, k·``meta["dt"]``; ground truth; the
#: idle estimator and force sensor) is left out to keep the file small.
VALIDATION_SIGNALS = ("q_meas", "qd_meas", "tau_applied", "q_ref", "r_error")
#: The signals a press log keeps: the above, the time, the true joint angles (the link normal of
#: the force comparison), the hand's phase (the windows) and the force sensor (link, distance,
#: base-frame point and force, normal force, J_cᵀF). The controller's own estimate, the
#: commanded torque and the other ground truth are left out.
PRESS_SIGNALS = (
    "time",
    "hand_phase",
    "q_true",
    *VALIDATION_SIGNALS,
    "contact_link",
    "contact_distance",
    "contact_point",
    "contact_force",
    "contact_normal_force",
    "contact_tau",
)


def _arm_parameters(robot: sim.RobotConfig, mismatch: float) -> dict[str, dict[str, list[float]]]:
    """The controller's nominal arm and the simulated (true) one of a mismatch factor."""
    arm = robot.build()
    world = sim.World(arm, mismatch=sim.ModelMismatch(mismatch, mismatch, mismatch))
    nominal = {
        "lengths": list(arm.lengths),
        "masses": list(arm.masses),
        "inertias": list(arm.inertias),
        "com": list(arm.com),
    }
    true = {
        "lengths": list(arm.lengths),
        "masses": list(world.masses),
        "inertias": list(world.inertias),
        "com": list(world.com),
    }
    return {"nominal_arm": nominal, "true_arm": true}


#: The windows the press metrics use (s): the steady hold starts ``settle_s`` after the hand
#: reaches its hold force, "end of hold" is its last ``end_s``, the point's max error is taken
#: from ``point_from_touch_s`` after the first touch to the end of the hold.
_WINDOWS = {
    "settle_s": inspect.signature(press_windows).parameters["settle"].default,
    "end_s": inspect.signature(press_windows).parameters["final"].default,
    "point_from_touch_s": CONVERGENCE_DELAY,
}


def _case_meta(case: RobustnessCase, setup: str) -> dict[str, Any]:
    return {
        "case": dataclasses.asdict(case),
        "setup": setup,
        "mismatch": {"mass": case.mismatch, "inertia": case.mismatch, "com": case.mismatch},
    }


def _validation_log(
    calibration: Calibration,
    case: RobustnessCase,
    duration: float,
    seed: int,
    residuals: Sequence[str],
    model: IdentifiedController | None = None,
) -> sim.Log:
    """The free motion of `case`'s world on the validation trajectory, as a log that carries
    what `false_alarms_per_hour` needs (`VALIDATION_SIGNALS` and ``meta["phri_robustness"]``);
    with `model`, its identified controller on the true arm."""
    st = calibration.setup
    sc = _free_motion(st.sensors, st.friction, duration, "validation", seed, case.links).replace(
        name=f"robustness validation {st.name}"
    )
    sc = model.scenario(sc) if model is not None else _with_case(sc, case)
    log = sim.run(sc, progress=False)
    keys = [s.key for s in residual_specs(calibration.observer_gains) if s.key in residuals]
    meta = {
        **_case_meta(case, st.name),
        "role": "validation",
        "duration_s": float(duration),
        "startup_s": STARTUP,
        "observer_gains": list(calibration.observer_gains),
        "residuals": keys,
        "thresholds": {k: calibration.thresholds[k].tolist() for k in keys},
        "release": {k: calibration.release(k).tolist() for k in keys},
        **_arm_parameters(sim.RobotConfig() if model else sc.robot, case.mismatch),
        **({"model_arm": _robot_dict(model.robot)} if model else {}),
    }
    return sim.Log({k: log[k] for k in VALIDATION_SIGNALS}, {**log.meta, "phri_robustness": meta})


def _robot_dict(robot: sim.RobotConfig) -> dict[str, list[float]]:
    lengths, masses, com, inertias = robot.parameters()
    return {
        "lengths": list(lengths),
        "masses": list(masses),
        "inertias": list(inertias),
        "com": list(com),
    }


def false_alarms_per_hour(validation: sim.Log) -> dict[str, float]:
    """Per residual key: detections over a validation log's free motion after its first
    ``startup_s`` (0.5 s), per hour of the counted time. The residuals are replayed from the log
    (`phri.replay.replay_residuals`) and detected with the thresholds and release levels of
    ``meta["phri_robustness"]``."""
    vm = validation.meta["phri_robustness"]
    arm = sim.Scenario.from_dict(validation.meta["scenario"]).robot.build()
    gains = tuple(float(g) for g in vm["observer_gains"])
    specs = tuple(s for s in residual_specs(gains) if s.key in vm["residuals"])
    res = replay_residuals(arm, validation, specs)
    dt = float(validation.meta["dt"])
    skip = round(float(vm["startup_s"]) / dt)
    hours = (float(vm["duration_s"]) - float(vm["startup_s"])) / 3600.0
    return {
        k: detect(
            r,
            np.asarray(vm["thresholds"][k], dtype=np.float64),
            np.asarray(vm["release"][k], dtype=np.float64),
        ).count(skip)
        / hours
        for k, r in res.items()
    }


def force_errors(log: sim.Log, force: np.ndarray, window: slice) -> dict[str, float]:
    """The contact force estimate `force` ((T, 2), base frame, N) against the force sensor's
    over `window`, each in % of the peak measured |F| over the window:

    * ``force_vector_error_pct``: RMS of |F̂ − F| (the full vector);
    * ``force_normal_error_pct``: RMS of (F̂ − F)·y_k, y_k the pressed link's normal (from the
      true joint angles): the part a normal-force estimator (k = 1) estimates;
    * ``force_magnitude_rmse_pct``: RMS of |F̂| − |F|.
    """
    link = int(log.meta["hand"]["link"])
    arm = sim.Scenario.from_dict(log.meta["scenario"]).robot.build()
    _, angles = sim.geometry.link_frames(arm, np.asarray(log.q_true, dtype=np.float64)[window])
    y = np.stack([-np.sin(angles[:, link]), np.cos(angles[:, link])], axis=1)
    f = np.asarray(log.contact_force, dtype=np.float64)[window]
    e = np.asarray(force, dtype=np.float64)[window] - f
    peak = float(np.max(np.hypot(f[:, 0], f[:, 1])))

    def pct(x: np.ndarray) -> float:
        return float(100.0 * np.sqrt(np.mean(x**2)) / peak)

    mag = np.hypot(*np.asarray(force, dtype=np.float64)[window].T) - np.hypot(f[:, 0], f[:, 1])
    return {
        "force_vector_error_pct": pct(np.hypot(e[:, 0], e[:, 1])),
        "force_normal_error_pct": pct(np.einsum("ij,ij->i", e, y)),
        "force_magnitude_rmse_pct": pct(mag),
    }


def analyse_robustness_case(
    press: sim.Log, validation: sim.Log, *, false_alarms: dict[str, float] | None = None
) -> list[dict[str, Any]]:
    """The rows of one robustness case (one per residual; see `robustness`), recomputed from its
    two logs alone: the press (an Experiment 1 log, `analyse_experiment_1`, plus
    ``meta["phri_robustness"]``) and the free motion of the same world (`false_alarms_per_hour`;
    `false_alarms`, when given, is its result for `validation`, computed before for another
    case of that run)."""
    pm = press.meta["phri_robustness"]
    case = pm["case"]
    res = analyse_experiment_1(press, estimates=("adaptive", "normalised"))
    false = false_alarms_per_hour(validation) if false_alarms is None else false_alarms
    hold = res.windows.hold
    f = np.asarray(press.contact_force, dtype=np.float64)[hold]
    fn = np.asarray(press.contact_normal_force, dtype=np.float64)[hold]
    ft = np.sqrt(np.maximum(np.einsum("ij,ij->i", f, f) - fn**2, 0.0))
    tangential = float(np.max(ft / np.maximum(np.abs(fn), 1e-9)))
    compared = pm["force_compared"]
    rows = []
    for key in pm["residuals"]:
        m = res.metrics["residuals"][key]
        delay = m["detection_delay_ms"]
        detected = delay is not None
        errors = force_errors(press, res.estimates[key]["adaptive"].force, hold)
        row: dict[str, Any] = {
            "case": case["name"],
            "family": case["family"],
            "value": case["value"],
            "label": case["label"],
            "residual": key,
            "press_log": case["slug"],
            "validation_log": pm["validation_log"],
            "detection_delay_ms": delay,
            "false_alarms_per_hour": false[key],
            "force_compared": compared,
            "force_error_pct": (errors[f"force_{compared}_error_pct"] if detected else None),
            **{k: (v if detected else None) for k, v in errors.items()},
            "point_max_cm": m["point_normalised_max_offset_cm"] if detected else None,
            "point_end_cm": m["point_normalised_end_offset_cm"] if detected else None,
            "point_paper_law_max_cm": m["point_adaptive_max_offset_cm"] if detected else None,
            "tangential_ratio": tangential,
        }
        reasons = []
        if not detected:
            reasons.append("never detected")
        else:
            if not row["force_error_pct"] <= BREAK_FORCE_RMSE_PCT:
                reasons.append(f"force error {row['force_error_pct']:.1f} % ({compared})")
            if not row["point_max_cm"] <= BREAK_POINT_CM:
                reasons.append(f"point error {row['point_max_cm']:.1f} cm")
        if false[key] > 0.0:
            reasons.append(f"{false[key]:.0f} false alarms/h")
        row["reasons"] = reasons
        row["breaks"] = bool(reasons)
        rows.append(row)
    return rows


def robustness(
    calibration: Calibration,
    *,
    cases: Sequence[RobustnessCase] = CASES,
    residuals: Sequence[str] = RESIDUALS,
    validation_s: float = 60.0,
    seed: int = 0,
) -> RobustnessResult:
    """Runs every case (`CASES`) with the thresholds of `calibration` (calibrated on the nominal
    model) and measures, per residual key of `residuals` (`analyse_robustness_case`, from the
    logs kept in `RobustnessResult.logs`):

    * ``detection_delay_ms``: first detection after the first touch (None: never detected).
    * ``false_alarms_per_hour``: detections over `validation_s` (s) of free motion on the
      validation trajectory (noise seed `seed` + 1) in the perturbed world, after its first 0.5 s.
    * ``force_error_pct``: the adaptive estimate of the force (the same for both laws)
      against the force sensor's over the steady hold (0.5 s after the hand reaches its hold
      force to the end of the hold), RMS in % of the peak measured |F| there: of the
      base-frame vector F̂ − F when the pressed link has k ≥ 2 (the estimator estimates the
      full vector), of its component along the link normal y_k when k = 1 (the estimator
      estimates the normal force only); ``force_compared`` says which ("vector" or "normal").
      `force_errors` gives all three (vector, normal, |F̂| − |F|) for every case.
    * ``point_max_cm``, ``point_end_cm``: the normalised-law adaptive point against the force
      sensor's point, max |error| from 1 s after the touch to the end of the hold and the signed
      mean error over its last 100 ms (cm); ``point_paper_law_max_cm`` the same max for the
      paper's ratio law.
    * ``tangential_ratio``: max |F_t| / |F_n| of the measured force over the hold (the share the
      normal-force premise leaves out).
    * ``breaks``: whether the method breaks in this case (`BREAK_FORCE_RMSE_PCT` on
      ``force_error_pct``, `BREAK_POINT_CM`, any false alarm, or no detection), ``reasons``
      which of them.

    `breaks` of the result holds, per family and residual, the case of smallest |value| in which
    the method breaks, with the reasons (None: it holds in every case).
    """
    out = RobustnessResult(calibration.setup.name, float(validation_s))
    gains = calibration.observer_gains
    keys = [s.key for s in residual_specs(gains) if s.key in residuals]
    three: Calibration | None = None
    false: dict[str, dict[str, float]] = {}  # per validation log, its false alarms
    for case in cases:
        cal = calibration
        model: IdentifiedController | None = None
        if case.identified:
            model = identified_controller(
                calibration, true_robot(sim.RobotConfig(), case.mismatch), seed=seed
            )
            cal = model.calibration
            sc = model.scenario(
                experiment_1_scenario(
                    calibration.setup, threshold=cal.thresholds["error"].tolist(), seed=seed
                ).replace(name=f"experiment1 {calibration.setup.name} {case.name}")
            )
            out.identifications[case.slug] = model.metrics()
        elif case.links == 3:
            if three is None:
                three = calibrate_three_links(
                    calibration,
                    duration=calibration.duration_s,
                    hold_duration=calibration.hold_duration_s,
                    seed=seed,
                )
            cal = three
            sc = _with_case(_three_link_press(cal, seed), case)
        else:
            sc = _with_case(
                experiment_1_scenario(
                    calibration.setup, threshold=calibration.thresholds["error"].tolist(), seed=seed
                ),
                case,
            )
        if case.validation_slug not in out.logs:
            out.logs[case.validation_slug] = _validation_log(
                cal, case, validation_s, seed + 1, residuals, model
            )
        log = sim.run(sc, progress=False)
        assert sc.hand is not None
        meta = {
            "experiment": 1,
            "setup": calibration.setup.name,
            "force": 15.0,
            "distance": sc.hand.distance,
            "observer_gains": list(gains),
            "residuals": keys,
            "thresholds": {k: v.tolist() for k, v in cal.thresholds.items()},
            "estimator_gain": 10.0,
            "min_force": 0.5,
        }
        robust = {
            **_case_meta(case, calibration.setup.name),
            "role": "press",
            "residuals": keys,
            "validation_log": case.validation_slug,
            "force_compared": "vector" if sc.hand.link >= 2 else "normal",
            "windows": _WINDOWS,
            "estimates": {
                "force": "adaptive, ratio law (the force is the same for both laws)",
                "point": "adaptive, normalised law",
                "point_paper_law": "adaptive, ratio law",
            },
            "break": {"force_error_pct": BREAK_FORCE_RMSE_PCT, "point_cm": BREAK_POINT_CM},
            **_arm_parameters(sim.RobotConfig() if model else sc.robot, case.mismatch),
            **({"model_arm": _robot_dict(model.robot)} if model else {}),
        }
        press = sim.Log(
            {k: log[k] for k in PRESS_SIGNALS},
            {**log.meta, "phri_experiment": meta, "phri_robustness": robust},
        )
        out.logs[case.slug] = press
        validation = out.logs[case.validation_slug]
        if case.validation_slug not in false:
            false[case.validation_slug] = false_alarms_per_hour(validation)
        out.rows += analyse_robustness_case(
            press, validation, false_alarms=false[case.validation_slug]
        )
    _set_breaks(out, cases, residuals)
    return out


def _set_breaks(
    out: RobustnessResult, cases: Sequence[RobustnessCase], residuals: Sequence[str]
) -> None:
    for family in dict.fromkeys(c.family for c in cases):
        out.breaks[family] = {}
        for key in residuals:
            rows = [r for r in out.rows if r["family"] == family and r["residual"] == key]
            rows.sort(key=lambda r: (abs(r["value"]), r["value"]))
            first = next((r for r in rows if r["breaks"]), None)
            out.breaks[family][key] = (
                None if first is None else f"{first['label']} ({', '.join(first['reasons'])})"
            )


def robustness_groups(
    cases: Sequence[RobustnessCase] = CASES,
) -> list[tuple[RobustnessCase, ...]]:
    """`cases` split into groups that share no run, so that `robustness` may run each group on
    its own (e.g. in parallel) and `combine_robustness` join them: every identified case (each
    identifies and calibrates its own model, the costliest), the 3-link cases (one calibration
    of that arm) and the rest (the cases of one validation run stay together), in that order.
    Empty groups are left out."""
    identified = [(c,) for c in cases if c.identified]
    three = tuple(c for c in cases if not c.identified and c.links == 3)
    rest = tuple(c for c in cases if not c.identified and c.links != 3)
    return [g for g in (*identified, three, rest) if g]


def combine_robustness(
    parts: Sequence[RobustnessResult],
    *,
    cases: Sequence[RobustnessCase] = CASES,
    residuals: Sequence[str] = RESIDUALS,
) -> RobustnessResult:
    """The result `robustness` gives for `cases` from its results for groups of them
    (`robustness_groups`; every part with the same calibration, residuals, validation run length
    and seed): the rows, logs and identifications in the order of `cases`, the breaks over all
    rows."""
    if not parts:
        raise PhriError("combine_robustness: no parts", arg="parts")
    out = RobustnessResult(parts[0].setup, parts[0].validation_s)
    logs: dict[str, sim.Log] = {}
    idents: dict[str, dict[str, Any]] = {}
    for part in parts:
        if (part.setup, part.validation_s) != (out.setup, out.validation_s):
            raise PhriError("combine_robustness: the parts are of different runs", arg="parts")
        logs.update(part.logs)
        idents.update(part.identifications)
    order = {c.name: i for i, c in enumerate(cases)}
    rows = [r for part in parts for r in part.rows]
    out.rows = sorted(rows, key=lambda r: order[r["case"]])
    for case in cases:
        for stem in (case.validation_slug, case.slug):
            if stem in logs and stem not in out.logs:
                out.logs[stem] = logs[stem]
        if case.slug in idents:
            out.identifications[case.slug] = idents[case.slug]
    _set_breaks(out, cases, residuals)
    return out


def model_error(
    setup: str = "paper",
    *,
    quick: bool = False,
    validation_s: float | None = None,
    seed: int = 0,
) -> RobustnessResult:
    """The model-error cases of `robustness` alone, without and with identification: the
    setup's thresholds calibrated on the nominal model (`phri.calibration.calibrate`, 60 s of
    free motion and 5 s holds by default, 10 s and 2 s when `quick`), then every "mismatch"
    case with the nominal model and every `IDENTIFIED_FAMILY` case (`identified_controller`),
    the validation free motion `validation_s` long (default `robustness`'s, 10 s when
    `quick`)."""
    from phri.calibration import calibrate

    from .setups import REPORT_GAINS
    from .setups import setup as get_setup

    short = {"duration": 10.0, "hold_duration": 2.0} if quick else {}
    calibration = calibrate(get_setup(setup), observer_gains=REPORT_GAINS, seed=seed, **short)
    cases = [c for c in CASES if c.family in ("mismatch", IDENTIFIED_FAMILY)]
    if validation_s is None and quick:
        validation_s = short["duration"]
    extra = {} if validation_s is None else {"validation_s": validation_s}
    return robustness(calibration, cases=cases, seed=seed, **extra)
