"""The 1 kHz loop: sensors → `phri.Controller.step` → motors → physics, every signal logged.

Each control period i (t = i·dt):
  1. the reference for t when it comes from Python; the hand script (with a hand) sets the
     wrist for the period;
  2. encoder and velocity estimate from the true state at t;
  3. `tau_cmd = ctl.step(q_meas, qd_meas)` (the whole cycle);
  4. the motors deliver `tau_applied` (saturation, optional noise);
  5. the physics runs its substeps with joint friction re-applied before each; the force sensor
     closes the period;
  6. one row of the log is written.

The hand script and steps 2–6 are one Rust call (`phri._core._SimWorld.run`, the crate
`phri-world`; `phri.sim.Hand` hands its script to the world once), and with a
`phri.Controller` and no reference from a Python callable the Rust loop runs a thousand ticks
per call, with or without a hand. A controller of another type is called from Python between
`sense` (which steps the hand script first) and `act`. The speed is measured by
``python benches/world_bench.py``.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np
import pymunk

import phri
from phri import PhriError, _core
from phri.io import Log

from . import chipmunk
from .config import FrictionConfig, Scenario, SensorConfig, TrajectoryConfig
from .force_sensor import ForceSensor
from .friction import FrictionModel, LuGre, NoFriction, ViscousCoulomb
from .human import BodyObstacle, Hand, HumanScene
from .sensors import (
    Encoder,
    LowPassDifference,
    Motor,
    SensorSet,
    TrackingLoop,
    TrueVelocity,
)
from .world import ModelMismatch, World

__all__ = ["Simulation", "build_friction", "build_sensors", "reuse_runs", "run"]

Reference = Callable[[float], tuple[Sequence[float], Sequence[float], Sequence[float]]]


# ================================================================================ builders
def build_friction(cfg: FrictionConfig, n: int, inertia: Sequence[float]) -> FrictionModel:
    """The friction model of `cfg` for `n` joints; `inertia` (kg·m²) sizes the LuGre bristle
    damping (diag M at the starting pose)."""
    if cfg.model == "none":
        return NoFriction(n)
    if cfg.model == "viscous_coulomb":
        return ViscousCoulomb(
            n, viscous=cfg.viscous, coulomb=cfg.coulomb, smoothing_velocity=cfg.smoothing_velocity
        )
    return LuGre(
        n,
        viscous=cfg.viscous,
        coulomb=cfg.coulomb,
        static_ratio=cfg.static_ratio,
        stribeck_velocity=cfg.stribeck_velocity,
        stiffness=cfg.stiffness,
        bristle_deflection=cfg.bristle_deflection,
        damping=cfg.damping,
        damping_ratio=cfg.damping_ratio,
        inertia=list(inertia),
    )


def build_sensors(cfg: SensorConfig, n: int, dt: float, seed: int) -> SensorSet:
    """The sensor set of `cfg`; the encoder jitter and torque noise get independent generators
    spawned from `seed`."""
    enc_seed, motor_seed = np.random.SeedSequence(seed).spawn(2)
    motor = Motor(
        n,
        limits=cfg.torque_limit,
        noise_std=cfg.torque_noise,
        rng=np.random.default_rng(motor_seed),
    )
    if cfg.ideal:
        return SensorSet(Encoder(n, decoding=0), TrueVelocity(n, dt), motor)
    encoder = Encoder(
        n,
        ppr=cfg.encoder_ppr,
        decoding=cfg.decoding,
        jitter_counts=cfg.jitter_counts,
        rng=np.random.default_rng(enc_seed),
    )
    if cfg.velocity == "tracking":
        velocity = TrackingLoop(n, dt, bandwidth_hz=cfg.velocity_hz, damping=cfg.velocity_damping)
    elif cfg.velocity == "lowpass":
        velocity = LowPassDifference(n, dt, cutoff_hz=cfg.velocity_hz)
    else:
        velocity = TrueVelocity(n, dt)
    return SensorSet(encoder, velocity, motor)


# ====================================================================== controller read-out
#: Names and widths of `controller_state` (n = joints).
def _controller_layout(n: int) -> list[tuple[str, int, Any]]:
    return [
        ("r_momentum", n, np.float64),
        ("r_error", n, np.float64),
        ("r_reaction", n, np.float64),
        ("detected", 1, bool),
        ("detected_link", 1, np.int64),
        ("confirmed_link", 1, np.int64),
        ("q_ref", n, np.float64),
        ("contact", 1, bool),
        ("est_link", 1, np.int64),
        ("est_force", 2, np.float64),
        ("est_normal_force", 1, np.float64),
        ("est_distance", 1, np.float64),
        ("est_point", 2, np.float64),
        ("est_moment", 1, np.float64),
        ("est_valid", 1, bool),
        ("est_reason", 1, np.int64),
    ]


def controller_state(ctl: Any, reasons: dict[str, int]) -> list[float]:
    """Everything the loop records from the controller after a step, as one flat list
    (layout `_controller_layout`).

    With `_ControllerPort` this is the ONE place that knows the controller's attribute names:
    momentum_residual, error_residual, reaction_estimate (or residual: the estimate the
    reaction acts on; the error residual where neither exists), active, link, confirmed_link
    (None where the controller has none), reference,
    estimate(.link .force .normal_force .distance .point .moment .valid .reason). Reason strings
    are coded through `reasons` (grown here).
    """
    est = ctl.estimate
    link = ctl.link
    confirmed = getattr(ctl, "confirmed_link", None)
    reacting = getattr(ctl, "reaction_estimate", None)
    if reacting is None:
        reacting = getattr(ctl, "residual", ctl.error_residual)
    out = [
        *ctl.momentum_residual.tolist(),
        *ctl.error_residual.tolist(),
        *np.asarray(reacting, dtype=np.float64).tolist(),
        1.0 if ctl.active else 0.0,
        -1.0 if link is None else float(link),
        -1.0 if confirmed is None else float(confirmed),
        *ctl.reference.tolist(),
        1.0 if getattr(ctl, "contact", ctl.active) else 0.0,
    ]
    if est is None:
        out += [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        return out
    reason = est.reason or ""
    code = reasons.get(reason)
    if code is None:
        code = reasons[reason] = len(reasons)
    e_link = est.link
    force, point = est.force, est.point
    out += [
        -1.0 if e_link is None else float(e_link),
        float(force[0]),
        float(force[1]),
        float(est.normal_force),
        float(est.distance),
        float(point[0]),
        float(point[1]),
        float(est.moment),
        1.0 if est.valid else 0.0,
        float(code),
    ]
    return out


class _ControllerPort:
    """How the loop calls the controller: the fastest entry points phri.Controller offers
    (`step_scalars` with plain floats, `set_sinusoid`), with the plain numpy interface
    (`step(q, qd)`, `set_reference`) as the fallback for any other controller object."""

    def __init__(self, ctl: Any) -> None:
        self.ctl = ctl
        scalars = getattr(ctl, "step_scalars", None)
        if scalars is not None:

            def step(q: list[float], qd: list[float]) -> list[float]:
                return list(scalars(*q, *qd))
        else:

            def step(q: list[float], qd: list[float]) -> list[float]:
                return ctl.step(np.array(q), np.array(qd)).tolist()

        self.step = step

    def reset(self, q: Sequence[float], qd: Sequence[float]) -> None:
        """Starts the controller at the measured state."""
        self.ctl.reset(np.array(q, dtype=np.float64), np.array(qd, dtype=np.float64))

    def set_reference(self, q_d: Any, qd_d: Any, qdd_d: Any) -> None:
        """A fixed reference for the coming step (rad, rad/s, rad/s²)."""
        self.ctl.set_reference(
            np.asarray(q_d, dtype=np.float64),
            np.asarray(qd_d, dtype=np.float64),
            np.asarray(qdd_d, dtype=np.float64),
        )

    def set_sinusoid(self, traj: TrajectoryConfig, n: int) -> bool:
        """Hands a sinusoidal trajectory to the controller; False if it cannot take one."""
        native = getattr(self.ctl, "set_sinusoid", None)
        if native is None:
            return False
        zeros = (0.0,) * n
        omega = np.asarray(traj.omega or zeros, dtype=np.float64)
        native(
            np.asarray(traj.offset or zeros, dtype=np.float64),
            np.asarray(traj.amplitude or zeros, dtype=np.float64),
            omega / (2.0 * math.pi),
            np.asarray(traj.phase or zeros, dtype=np.float64),
        )
        return True

    def state(self, reasons: dict[str, int]) -> list[float]:
        """The controller's state after the step (see `controller_state`)."""
        return self._state(reasons)

    def _state(self, reasons: dict[str, int]) -> list[float]:
        row_of = getattr(self.ctl, "state_row", None)
        if row_of is None:
            self._state = lambda reasons: controller_state(self.ctl, reasons)
            return self._state(reasons)
        # phri.Controller: the whole state in one call (each getter costs ~0.1 µs), laid out
        # as `_controller_layout` but for the reason, a fixed status code mapped here.
        texts = type(self.ctl).estimate_reasons()

        def fast(reasons: dict[str, int]) -> list[float]:
            row = row_of()
            text = texts[int(row[-1])]
            code = reasons.get(text)
            if code is None:
                code = reasons[text] = len(reasons)
            return [*row[:-1], float(code)]

        self._state = fast
        return fast(reasons)


# ================================================================================ simulation
class Simulation:
    """One scenario wired up: the arm model, the pymunk world, friction, sensors, human, force
    sensor and the Rust controller. `run()` executes it once and returns the `Log`.

    Args:
        scenario: what to simulate (validated here).
        controller: use this controller instead of building `phri.Controller` from the
            scenario (must offer the same interface; the package itself always uses phri's).
    """

    def __init__(self, scenario: Scenario, *, controller: Any = None) -> None:
        scenario.validate()
        self.scenario = scenario
        s = scenario
        self.arm = s.robot.build()
        n = self.n = int(self.arm.n)
        self.dt = s.dt
        self.ticks = s.ticks
        q0 = np.asarray(s.initial_q if s.initial_q is not None else self._q_d[0], np.float64)
        qd0 = np.asarray(s.initial_qd if s.initial_qd is not None else self._qd_d[0], np.float64)
        self.q0, self.qd0 = q0, qd0
        # The world simulates the true arm (`Scenario.plant`); the controller has the model.
        true_arm = s.true_arm()
        inertia = np.diag(np.asarray(true_arm.mass_matrix(q0))).tolist()
        w = s.world
        self.world = World(
            true_arm,
            dt=s.dt,
            substeps=w.substeps,
            iterations=w.iterations,
            link_width=w.link_width,
            collision_slop=w.collision_slop,
            mismatch=ModelMismatch(w.mismatch_mass, w.mismatch_inertia, w.mismatch_com),
            friction=build_friction(s.friction, n, inertia),
        )
        self.force_sensor = ForceSensor(self.world)
        self.human = HumanScene(
            self._build_hand(),
            [
                BodyObstacle(
                    self.world,
                    self.force_sensor,
                    name=o.name,
                    region=o.region,
                    position=o.position,
                    shape=o.shape,
                    radius=o.radius,
                    size=o.size,
                    angle=o.angle,
                    mass=o.mass,
                    stiffness=o.stiffness,
                    damping=o.damping,
                    mount=o.mount,
                    friction=o.friction,
                )
                for o in s.obstacles
            ],
        )
        self._track_human()
        if not self.world.human_parts:  # nothing to touch: no link shapes in the broadphase
            self.world.set_link_contacts(False)
        self.sensors = build_sensors(s.sensors, n, s.dt, s.seed)
        self.controller = (
            controller
            if controller is not None
            else phri.Controller(self.arm, dt=s.dt, **s.controller.kwargs(n))
        )
        #: Wall-time split of the last `run(profile=True)` (s), else None.
        self.timing: dict[str, float] | None = None

    @functools.cached_property
    def _trajectory(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The scenario's reference (q_d, qd_d, qdd_d), each (ticks, n), sampled at first use
        (a run given a reference of its own never needs it)."""
        return self.scenario.trajectory.sample(np.arange(self.ticks) * self.dt, self.n)

    @property
    def _q_d(self) -> np.ndarray:
        return self._trajectory[0]

    @property
    def _qd_d(self) -> np.ndarray:
        return self._trajectory[1]

    @property
    def _qdd_d(self) -> np.ndarray:
        return self._trajectory[2]

    def _build_hand(self) -> Hand | None:
        h = self.scenario.hand
        if h is None:
            return None
        pose = h.line_pose(self.arm, self._q_d[0], self.scenario.controller.kp)
        self.hand_pose = pose
        return Hand(
            self.world,
            self.force_sensor,
            link=h.link,
            distance=h.distance,
            pose=pose,
            start_pose=self.q0.tolist(),
            side=h.side,
            mode=h.mode,
            force=h.force,
            depth=h.depth,
            gap=h.gap,
            t_start=h.t_start,
            approach_speed=h.approach_speed,
            hold_time=h.hold_time,
            slide_distance=h.slide_distance,
            slide_speed=h.slide_speed,
            release_speed=h.release_speed,
            force_gain=h.force_gain,
            mass=h.mass,
            radius=h.radius,
            friction=h.friction,
            stiffness=h.stiffness,
            damping=h.damping,
            rest_length=h.rest_length,
            groove=h.groove,
            name=h.name,
            region=h.region,
        )

    # ------------------------------------------------------------------------ layout
    def _layout(self) -> list[tuple[str, int, Any]]:
        n = self.n
        cols: list[tuple[str, int, Any]] = [
            ("q_true", n, np.float64),
            ("qd_true", n, np.float64),
            ("q_meas", n, np.float64),
            ("qd_meas", n, np.float64),
            ("tau_cmd", n, np.float64),
            ("tau_applied", n, np.float64),
            ("tau_friction", n, np.float64),
        ]
        cols += _controller_layout(n)
        cols += [
            ("contact_link", 1, np.int64),
            ("contact_distance", 1, np.float64),
            ("contact_lateral", 1, np.float64),
            ("contact_point", 2, np.float64),
            ("contact_force", 2, np.float64),
            ("contact_normal_force", 1, np.float64),
            ("contact_part", 1, np.int64),
            ("contact_pairs", 1, np.int64),
            ("contact_tau", n, np.float64),
        ]
        # The world tracks the bodies' positions and logs the hand script's values after them.
        if self.human.hand is not None:
            cols += [("hand_wrist", 2, np.float64), ("hand_position", 2, np.float64)]
        if self.human.obstacles:
            cols += [("obstacle_displacement", 2 * len(self.human.obstacles), np.float64)]
        if self.human.hand is not None:
            cols += [("hand_spring_force", 1, np.float64), ("hand_phase", 1, np.int64)]
        return cols

    def _track_human(self) -> None:
        """Has the world log the hand's wrist and centre and each obstacle's displacement."""
        engine = self.world.engine
        hand = self.human.hand
        if hand is not None:
            for body in (hand.wrist_body, hand.hand_body):
                engine.track(chipmunk.address(chipmunk.body_handle(body)), 0.0, 0.0)
        for ob in self.human.obstacles:
            x, y = ob.rest_position  # a fixed part stays there: 0 displacement
            engine.track(chipmunk.address(chipmunk.body_handle(ob.body)), x, y)

    # --------------------------------------------------------------------------- run
    def run(
        self,
        *,
        progress: bool | None = None,
        reference: Reference | tuple | None = None,
        profile: bool = False,
    ) -> Log:
        """Runs the scenario from t = 0 once and returns the log.

        Args:
            progress: show a tqdm bar (on stderr); None = for runs longer than 5 s simulated,
                and only once the run has taken 2 s of wall time.
            reference: override the scenario's trajectory: a callable t (s) → (q_d, qd_d, qdd_d)
                or a tuple of three (ticks, n) arrays.
            profile: measure the wall-time split into `self.timing` (s): "world" (inside the
                Rust tick: the hand script, sensors, controller, motors, physics, force sensor,
                log row) and "python" (the rest: a Python reference or controller).
        """
        n, dt, ticks = self.n, self.dt, self.ticks
        world, ctl, sensors = self.world, self.controller, self.sensors
        ref_fn: Reference | None = None
        if reference is None:
            q_d, qd_d, qdd_d = self._trajectory
        elif callable(reference):
            ref_fn = reference
            q_d = qd_d = qdd_d = np.empty((0, n))  # not read: the callable gives every row
        else:
            try:
                q_d, qd_d, qdd_d = (np.ascontiguousarray(a, dtype=np.float64) for a in reference)
            except (TypeError, ValueError):
                raise PhriError(
                    f"reference: expected a callable or three arrays (q_d, qd_d, qdd_d) of "
                    f"shape ({ticks}, {n}), got {type(reference).__name__}",
                    arg="reference",
                ) from None
            if not (q_d.shape == qd_d.shape == qdd_d.shape == (ticks, n)):
                raise PhriError(
                    f"reference: arrays must have shape ({ticks}, {n})", arg="reference"
                )
        constant = ref_fn is None and self.scenario.trajectory.kind == "hold" and reference is None

        layout = self._layout()
        q_d_log = np.empty((ticks, n)) if ref_fn is not None else q_d
        reasons: dict[str, int] = {}

        world.set_state(self.q0, self.qd0)
        sensors.prepare(ticks)
        engine = world.engine
        # The log in blocks of columns, one per signal (the float signals together): the
        # signals are then views of the world's stores, with no copy of the rows.
        blocks = [(w, np.dtype(dtype) == np.float64) for _, w, dtype in layout]
        _, qd, qm0 = engine.start(
            ticks, sensors.encoder.native, sensors.velocity.native, sensors.motor.native, 0, blocks
        )
        port = _ControllerPort(ctl)
        port.reset(qm0, qd)
        per_tick_ref = ref_fn is None and not constant
        if constant:
            port.set_reference(q_d[0], qd_d[0], qdd_d[0])
        elif reference is None and self.scenario.trajectory.kind == "sinusoid":
            # The controller samples the sinusoid on its own clock: no per-tick reference call.
            per_tick_ref = not port.set_sinusoid(self.scenario.trajectory, n)
        native = isinstance(ctl, _core.Controller)
        engine.set_reference(None, None, None)
        if native:
            reasons = {text: code for code, text in enumerate(_core.Controller.estimate_reasons())}
            if per_tick_ref:  # the world sets the reference arrays' rows itself
                engine.set_reference(
                    *(np.ascontiguousarray(a, dtype=np.float64) for a in (q_d, qd_d, qdd_d))
                )
                per_tick_ref = False
        per_tick = not native or ref_fn is not None or per_tick_ref

        run_ticks, sense, act = engine.run, engine.sense, engine.act
        step_ctl, read_ctl, set_ref = port.step, port.state, port.set_reference
        perf = time.perf_counter
        t_engine = 0.0
        t_begin = perf()

        show = (self.scenario.duration > 5.0) if progress is None else progress
        bar = None
        if show:
            from tqdm import tqdm

            # Automatic bars appear only once the run has taken 2 s of wall time.
            bar = tqdm(
                total=ticks,
                unit="tick",
                unit_scale=True,
                leave=False,
                desc=self.scenario.name,
                delay=2.0 if progress is None else 0.0,
            )
        chunk = 1000
        for start in range(0, ticks, chunk):
            stop = min(start + chunk, ticks)
            if not per_tick:
                t0 = perf()
                run_ticks(ctl, stop)
                t_engine += perf() - t0
            else:
                for i in range(start, stop):
                    t = i * dt
                    if ref_fn is not None:
                        try:
                            r0, r1, r2 = ref_fn(t)
                            q_d_log[i] = r0
                        except (TypeError, ValueError) as exc:
                            raise PhriError(
                                f"reference: the callable must return (q_d, qd_d, qdd_d), "
                                f"{n} numbers each; at t = {t:g} s: {exc}",
                                arg="reference",
                            ) from exc
                        set_ref(r0, r1, r2)
                    elif per_tick_ref:
                        set_ref(q_d[i], qd_d[i], qdd_d[i])
                    if native:
                        if profile:
                            t0 = perf()
                            run_ticks(ctl, i + 1)
                            t_engine += perf() - t0
                        else:
                            run_ticks(ctl, i + 1)
                    else:
                        qm, qdm = sense()
                        act(step_ctl(qm, qdm), read_ctl(reasons))
                    if not engine.finite:
                        break
            if not engine.finite:
                raise PhriError(
                    f"simulation: the physics diverged before t = "
                    f"{min(engine.tick + 1, ticks) * dt:.3f} s (non-finite state)",
                    arg="simulation",
                )
            if bar is not None:
                bar.update(stop - start)
        if bar is not None:
            bar.close()
        total = perf() - t_begin
        self.timing = (
            {
                "total": total,
                "world": t_engine,
                "python": total - t_engine,
                "ticks": float(ticks),
                "real_time_factor": ticks * dt / total,
            }
            if profile
            else None
        )
        return self._make_log(*engine.log_blocks(), layout, q_d_log, reasons)

    def _make_log(
        self,
        floats: np.ndarray,
        others: np.ndarray,
        layout: list,
        q_d: np.ndarray,
        reasons: dict[str, int],
    ) -> Log:
        """The `Log` of the world's two stores (`_SimWorld.log_blocks`, in `layout`'s blocks):
        each float signal a view of `floats`, each other one cast from its block of `others`."""
        signals: dict[str, np.ndarray] = {
            "time": np.arange(self.ticks) * self.dt,
            "q_d": np.array(q_d, dtype=np.float64),
        }
        ticks = self.ticks
        at_float = at_other = 0
        for name, w, dtype in layout:
            if np.dtype(dtype) == np.float64:
                dst = floats[at_float : at_float + ticks * w].reshape(ticks, w)
                at_float += ticks * w
            else:
                dst = others[at_other : at_other + ticks * w].reshape(ticks, w).astype(dtype)
                at_other += ticks * w
            if w == 1:
                signals[name] = dst[:, 0]
            elif name == "obstacle_displacement":
                signals[name] = dst.reshape(ticks, -1, 2)
            else:
                signals[name] = dst
        return Log(signals, self._meta(reasons))

    def _meta(self, reasons: dict[str, int]) -> dict:
        s = self.scenario
        return {
            "scenario": s.to_dict(),
            "n": self.n,
            "dt": self.dt,
            "residual": getattr(self.controller, "residual_kind", s.controller.residual),
            "detector": controller_levels(self.controller),
            "parts": [{"name": p.name, "region": p.region} for p in self.world.human_parts],
            "est_reasons": [k for k, _ in sorted(reasons.items(), key=lambda kv: kv[1])],
            "hand_phases": ["wait", "press", "hold", "release", "done"],
            "hand": self.human.hand.describe() if self.human.hand is not None else None,
            "friction": self.world.friction.describe(),
            "sensors": self.sensors.describe(),
            "world": {
                "substeps": self.world.substeps,
                "masses": list(self.world.masses),
                "inertias": list(self.world.inertias),
                "com": list(self.world.com),
            },
            "versions": {
                "phri": getattr(phri, "__version__", None),
                "pymunk": pymunk.version,
                "numpy": np.__version__,
            },
        }


def controller_levels(controller: Any) -> dict[str, Any] | None:
    """What the online detector of `controller` judged with: its residual, the observer gain
    K_I (1/s) and the per-joint detection and release levels (N·m); None for a controller that
    is not a `phri.Controller` (a user's own)."""
    if not isinstance(controller, phri.Controller):
        return None
    settings = controller.settings
    return {
        "residual": controller.residual_kind,
        "observer_gain": [float(x) for x in settings["observer_gain"]],
        "threshold": [float(x) for x in settings["threshold"]],
        "release": [float(x) for x in settings["release"]],
        "release_delay": float(settings["release_delay"]),
    }


#: The runs kept by `reuse_runs` while its block is active, by scenario (without its name).
_reused: dict[str, Log] | None = None


@contextlib.contextmanager
def reuse_runs() -> Iterator[None]:
    """Within the block, `run` simulates each scenario once: a scenario equal to one run
    before in the block but for its ``name`` gets a copy of that run's log, with its own
    scenario in ``meta["scenario"]``. A run is deterministic (every random sequence is seeded
    from the scenario, and the name seeds nothing), so the copy is the log a new run would
    give. For jobs whose stages repeat a run (`phri.experiments.reproduce`: the robustness
    cases' nominal press is Experiment 1's). Runs with a controller of their own are never
    reused. A block inside another shares the outer one's runs."""
    global _reused
    if _reused is not None:
        yield
        return
    _reused = {}
    try:
        yield
    finally:
        _reused = None


def _run_key(scenario: Scenario) -> str:
    return json.dumps(scenario.replace(name="").to_dict(), sort_keys=True, allow_nan=True)


def run(scenario: Scenario, *, progress: bool | None = None, controller: Any = None) -> Log:
    """Builds a `Simulation` for `scenario`, runs it once and returns the `Log` (or, inside
    `reuse_runs`, a copy of the log of an earlier run of the same scenario)."""
    cache = _reused if controller is None else None
    key = _run_key(scenario.validate()) if cache is not None else ""
    if cache is not None and key in cache:
        old = cache[key]
        signals = {k: v.copy() for k, v in old.signals.items()}
        return Log(signals, {**old.meta, "scenario": scenario.to_dict()})
    log = Simulation(scenario, controller=controller).run(progress=progress)
    if cache is not None:
        cache[key] = log
    return log
