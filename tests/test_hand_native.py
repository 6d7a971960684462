"""The hand's script runs in the world's Rust tick (`phri-world`'s `Hand`). Here it is checked
against the script as plain Python (`PythonScript`, written from the documented script: the
oracle, test-only), tick by tick and bit for bit, in both modes, on its own and inside
`Simulation.run`; its state after a run; bad settings."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import phri
import pytest
from phri import _core, sim
from phri.sim import chipmunk

DT = 1e-3


class PythonScript:
    """The hand script in Python on a `sim.Hand`'s bodies: reads the bodies, computes what the
    wrist gets for the coming period, and keeps its own state (it writes nothing)."""

    def __init__(self, hand: sim.Hand) -> None:
        self.h = hand
        self.xw, self.slide, self.phase, self.t_phase, self.force_now = hand._xw0, 0.0, 0, 0.0, 0.0
        self.position = self.velocity = (math.nan, math.nan)

    def spring_force(self) -> float:
        h = self.h
        w_ptr, h_ptr = h._handles
        wp, hp = chipmunk.position(w_ptr), chipmunk.position(h_ptr)
        wv, hv = chipmunk.velocity(w_ptr), chipmunk.velocity(h_ptr)
        dx, dy = hp.x - wp.x, hp.y - wp.y
        length = math.hypot(dx, dy)
        rate = (dx * (hv.x - wv.x) + dy * (hv.y - wv.y)) / length if length > 0.0 else 0.0
        return h.stiffness * (h.rest_length - length) - h.damping * rate

    def update(self, t: float, dt: float) -> None:
        h = self.h
        f_s = self.force_now = self.spring_force()
        phase, v, v_slide = self.phase, 0.0, 0.0
        if phase == 0 and t >= h.t_start:
            phase, self.t_phase = 1, t
        if phase == 1:
            if h.mode == "depth":
                goal = h._x_touch + h.depth - h.rest_length
            else:
                goal = h.force / h.stiffness - h.rest_length
            v = min(h.approach_speed, max(-h.release_speed, (goal - self.xw) / dt))
            if abs(goal - self.xw) <= 1e-12 + 1e-9 * abs(goal):
                phase, self.t_phase, v = 2, t, 0.0
        elif phase == 2:
            if h.mode == "force":
                servo = h.force_gain * (h.force - f_s)
                v = min(h.approach_speed, max(-h.release_speed, servo))
            remaining = h.slide_distance - self.slide
            if remaining != 0.0:
                v_slide = math.copysign(min(h.slide_speed, abs(remaining) / dt), remaining)
            if t - self.t_phase >= h.hold_time:
                phase, self.t_phase, v, v_slide = 3, t, 0.0, 0.0
        if phase == 3:
            v = max(-h.release_speed, (h._xw0 - self.xw) / dt)
            if self.xw <= h._xw0 + 1e-12:
                phase, v = 4, 0.0
        self.phase = phase
        (px, py), (ux, uy), (tx, ty) = h._p0, h._u, h._t
        x, s = self.xw, self.slide
        self.position = (px + x * ux + s * tx, py + x * uy + s * ty)
        self.velocity = (v * ux + v_slide * tx, v * uy + v_slide * ty)
        self.xw += v * dt
        self.slide += v_slide * dt

    def state(self) -> tuple[int, float, float, float, float]:
        """As `_SimWorld.hand_state`."""
        return self.phase, self.force_now, self.xw, self.slide, self.t_phase


def _scenario(mode: str) -> sim.Scenario:
    """A 10 N press (force mode) or a 12 mm press (depth mode) that slides 2 cm while held and
    is released well before the end: every phase."""
    sc = sim.held_contact(force=10.0, sensors="paper", friction="lugre", duration=4.0)
    hand = replace(sc.hand, mode=mode, depth=0.012, hold_time=0.8, slide_distance=0.02)
    return replace(sc, hand=hand)


@pytest.mark.parametrize("mode", ["force", "depth"])
def test_the_rust_script_is_the_python_script_tick_by_tick(mode):
    """Outside a tick (`Hand.update`, a loop of the caller's own): the same wrist position
    and velocity, spring force, phase and line state as the Python script at every tick."""
    arm = phri.PlanarArm.default()
    world = sim.World(arm)
    q_hold = np.array([0.0, 0.6])
    hand = sim.Hand(
        world,
        sim.ForceSensor(world),
        link=1,
        distance=0.3,
        pose=q_hold,
        mode=mode,
        force=8.0,
        depth=0.01,
        t_start=0.05,
        hold_time=0.4,
        approach_speed=0.2,
        slide_distance=-0.01,
        gap=0.01,
    )
    oracle = PythonScript(hand)
    world.set_state(q_hold, [0.0, 0.0])
    seen = set()
    for i in range(1200):
        t = i * DT
        oracle.update(t, DT)
        hand.update(t, DT)
        wrist = hand._handles[0]
        p, v = chipmunk.position(wrist), chipmunk.velocity(wrist)
        assert (p.x, p.y) == oracle.position and (v.x, v.y) == oracle.velocity, i
        assert world.engine.hand_state() == oracle.state(), i
        assert hand.script_state == (oracle.force_now, float(oracle.phase))
        seen.add(hand.phase)
        q, qd = world.state()
        world.step((3000.0 * (q_hold - q) - 60.0 * np.array(qd)).tolist())
    assert seen == set(range(len(sim.PHASES)))
    assert hand.spring_force() == oracle.spring_force()


@pytest.mark.parametrize("mode", ["force", "depth"])
def test_simulation_run_steps_the_script_in_its_rust_tick(mode):
    """In `Simulation.run` the world steps the script at the start of every tick: at every
    tick (read through a Python reference callable, which runs before the tick) its state is
    the Python script's on the same bodies; the logs of that run and of the run in thousand-
    tick chunks are identical; after the run the hand's state is the script's final one."""
    sc = _scenario(mode)
    fast = sim.Simulation(sc)
    a = fast.run(progress=False)

    s = sim.Simulation(sc)
    oracle = PythonScript(s.human.hand)
    ticks_seen = []

    def reference(t):
        i = round(t / DT)
        if i > 0:
            assert s.world.engine.hand_state() == oracle.state(), i
        oracle.update(t, DT)  # the physics is where the coming tick's script reads it
        ticks_seen.append(i)
        return s._q_d[i], s._qd_d[i], s._qdd_d[i]

    b = s.run(progress=False, reference=reference)
    assert ticks_seen == list(range(s.ticks))
    assert s.world.engine.hand_state() == oracle.state()
    assert set(np.unique(a.hand_phase)) == set(range(len(sim.PHASES)))
    assert a == b and a.hand_spring_force.tobytes() == b.hand_spring_force.tobytes()
    hand = fast.human.hand
    assert hand.phase == sim.PHASES.index("done") == int(a.hand_phase[-1])
    assert hand.script_state == (a.hand_spring_force[-1], float(a.hand_phase[-1]))
    st = hand.state()
    np.testing.assert_array_equal(st[:4], [*a.hand_wrist[-1], *a.hand_position[-1]])
    assert st[4:] == list(hand.script_state)
    # The force the loop logs is the spring's at the start of the tick, 10 N while held.
    held = a.hand_phase == sim.PHASES.index("hold")
    if mode == "force":
        assert np.median(a.hand_spring_force[held]) == pytest.approx(10.0, rel=0.05)
    assert hand.describe()["mode"] == mode


def test_a_setting_changed_after_construction_reaches_the_script():
    arm = phri.PlanarArm.default()
    world = sim.World(arm)
    hand = sim.Hand(world, None, link=1, distance=0.3, pose=[0.0, 0.6], t_start=0.0)
    world.set_state([0.0, 0.6], [0.0, 0.0])
    hand.update(0.0, DT)
    assert hand.phase == sim.PHASES.index("press")
    hand.t_start = 10.0  # the phase reached stays; a later wait would use the new start
    hand.hold_time = 0.0
    hand.update(DT, DT)
    before = world.engine.hand_state()
    with pytest.raises(phri.PhriError, match="hold_time: must be finite"):
        hand.hold_time = math.nan
    assert hand.hold_time == 0.0 and world.engine.hand_state() == before


@pytest.mark.parametrize(
    "field", ["force", "depth", "gap", "t_start", "hold_time", "stiffness", "rest_length"]
)
@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_settings_are_refused_before_the_world_gets_them(field, value):
    arm = phri.PlanarArm.default()
    world = sim.World(arm)
    with pytest.raises(phri.PhriError, match=f"^{field}: must be finite") as err:
        sim.Hand(world, None, pose=[0.0, 0.6], **{field: value})
    assert err.value.arg == field
    with pytest.raises(phri.PhriError, match="the world has no hand"):
        world.engine.hand_state()
    assert world.human_parts == []


def test_the_world_refuses_bad_scripts_and_a_second_hand():
    arm = phri.PlanarArm.default()
    world = sim.World(arm)
    hand = sim.Hand(world, None, pose=[0.0, 0.6])
    kw = {name: getattr(hand, name) for name in sim.human._SCRIPT}
    line = dict(x_touch=0.0, wrist_start=-0.2, origin=(0.0, 0.0), approach=(1.0, 0.0))
    bodies = [chipmunk.address(h) for h in hand._handles]
    engine = world.engine
    for change, match in (
        ({"damping": math.nan}, "damping: must be finite"),
        ({"tangent": (0.0, math.inf)}, r"tangent\[1\]: must be finite"),
        ({"stiffness": 0.0}, "stiffness: must be > 0"),
        ({"mode": "push"}, "mode: expected 'depth' or 'force'"),
    ):
        args = {**kw, **line, "tangent": (0.0, 1.0), "mode": "force", **change}
        with pytest.raises(phri.PhriError, match=match):
            engine.set_hand(*bodies, **args)
    with pytest.raises(phri.PhriError, match="mode: expected 'depth' or 'force'"):
        sim.Hand(world, None, pose=[0.0, 0.6], mode="push")
    with pytest.raises(phri.PhriError, match="the world has a hand already"):
        sim.Hand(world, None, pose=[0.0, 0.6])
    assert world.engine.hand_state()[0] == 0


def test_the_spring_length_is_pythons_hypot():
    """The script's √(dx² + dy²) is CPython's `math.hypot`, bit for bit (the C library's
    `hypot` differs by an ulp on about 0.6 % of such pairs)."""
    rng = np.random.default_rng(7)
    n = 200_000
    cases = [
        (rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)),
        (rng.normal(0, 0.05, n), rng.normal(0, 0.05, n) * rng.choice([1, 1e-3, 1e-9], n)),
        (np.exp(rng.uniform(-700, 700, n)), -np.exp(rng.uniform(-700, 700, n))),
        (
            np.array([0.0, 5e-324, 3e-320, 1e308, math.inf, math.nan, math.nan, 3.0]),
            np.array([-0.0, 0.0, 4e-320, 1e308, math.nan, -math.inf, 1.0, 4.0]),
        ),
    ]
    for x, y in cases:
        got = _core._sim_hypot(x, y)
        want = np.array([math.hypot(a, b) for a, b in zip(x.tolist(), y.tolist(), strict=True)])
        np.testing.assert_array_equal(got, want)
    with pytest.raises(phri.PhriError, match="y: expected 2 values"):
        _core._sim_hypot(np.zeros(2), np.zeros(3))
