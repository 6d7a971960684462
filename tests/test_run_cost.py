"""What the simulated world leaves out to save time per run changes no result: the same logs,
bit for bit."""

from __future__ import annotations

import numpy as np
import phri
import pytest
from phri import sim


def _equal_logs(a, b) -> None:
    assert list(a.keys()) == list(b.keys())
    for name in a.keys():
        x, y = np.asarray(a[name]), np.asarray(b[name])
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name


@pytest.mark.parametrize("friction", ["lugre", "none"])
def test_free_motion_without_link_shapes_logs_the_same_run(friction: str) -> None:
    sc = sim.free_motion(0.4, sensors="paper", friction=friction, seed=3)
    out = sim.Simulation(sc)
    assert not out.world.link_contacts  # no human part: the shapes are out of the space
    assert len(out.world.space.shapes) == 0 and len(out.world.shapes) == out.n
    inside = sim.Simulation(sc)
    inside.world.set_link_contacts(True)
    assert len(inside.world.space.shapes) == inside.n
    log_out, log_in = out.run(progress=False), inside.run(progress=False)
    assert float(np.max(np.abs(log_out.qd_true))) > 0.1  # the arm moved
    _equal_logs(log_out, log_in)


def test_a_scene_with_a_hand_keeps_the_link_shapes() -> None:
    sc = sim.held_contact(force=20.0, distance=0.2, link=1, hold_time=0.1, settle=0.05, seed=1)
    s = sim.Simulation(sc)
    assert s.world.link_contacts
    assert len(s.world.space.shapes) == s.n + 1  # the links and the hand
    log = s.run(progress=False)
    assert float(np.max(log.contact_normal_force)) > 5.0  # the hand touched a link


def test_link_contacts_switch_back_and_forth() -> None:
    s = sim.Simulation(sim.free_motion(0.05, seed=0))
    world = s.world
    world.set_link_contacts(False)  # already out: no change
    assert len(world.space.shapes) == 0
    world.set_link_contacts(True)
    world.set_link_contacts(True)
    assert set(world.space.shapes) == set(world.shapes) and world.link_contacts


def test_a_part_added_to_a_free_motion_world_puts_the_link_shapes_back() -> None:
    from phri.sim.human import BodyObstacle

    s = sim.Simulation(sim.free_motion(0.05, seed=0))
    world = s.world
    assert not world.link_contacts
    BodyObstacle(world, None, position=(0.5, 0.5))
    assert world.link_contacts and len(world.human_parts) == 1
    assert set(world.shapes) <= set(world.space.shapes)


def test_the_world_refuses_what_is_not_a_part_or_a_switch_and_stays_as_it_was() -> None:
    world = sim.Simulation(sim.free_motion(0.05, seed=0)).world
    for junk in (object(), None, "hand"):
        with pytest.raises(phri.PhriError, match=r"^part"):
            world.add_human_part(junk)
    for junk in ("yes", 1, None):
        with pytest.raises(phri.PhriError, match=r"^on"):
            world.set_link_contacts(junk)
    # nothing registered, the shapes still out
    assert world.human_parts == [] and not world.link_contacts


def test_a_reference_that_is_not_three_arrays_or_rows_is_refused_by_name() -> None:
    sc = sim.free_motion(0.02, seed=0)
    rows = np.zeros((sc.ticks, 2))
    for reference in ((rows, rows), "abc", lambda t: (0.0, 0.0), lambda t: ([0.0] * 3,) * 3):
        with pytest.raises(phri.PhriError, match=r"^reference"):
            sim.Simulation(sc).run(progress=False, reference=reference)
    log = sim.Simulation(sc).run(progress=False, reference=lambda t: ([0.1, 0.2], [0, 0], [0, 0]))
    np.testing.assert_array_equal(log.q_d, np.tile([0.1, 0.2], (sc.ticks, 1)))


def _drive(s: sim.Simulation, blocks: list | None) -> None:
    """Runs `s`'s scenario (a sinusoid, no human) on its world's engine, logging in `blocks`."""
    s.world.set_state(s.q0, s.qd0)
    s.sensors.prepare(s.ticks)
    sensors = (s.sensors.encoder.native, s.sensors.velocity.native, s.sensors.motor.native)
    _, qd, qm0 = s.world.engine.start(s.ticks, *sensors, 0, blocks)
    s.controller.reset(np.array(qm0), np.array(qd))
    traj = s.scenario.trajectory
    s.controller.set_sinusoid(
        np.asarray(traj.offset),
        np.asarray(traj.amplitude),
        np.asarray(traj.omega) / (2.0 * np.pi),
        np.asarray(traj.phase),
    )
    s.world.engine.run(s.controller, s.ticks)


def test_the_log_in_blocks_holds_the_values_of_whole_rows() -> None:
    """The same run logged as whole rows (`log`) and in blocks of columns, one per signal
    (`log_blocks`, as `Simulation.run` logs): the same values, column by column."""
    sc = sim.free_motion(0.05, sensors="paper", seed=2)
    by_rows, by_blocks = sim.Simulation(sc), sim.Simulation(sc)
    layout = by_blocks._layout()
    _drive(by_rows, None)
    rows = by_rows.world.engine.log()
    _drive(by_blocks, [(w, np.dtype(d) == np.float64) for _, w, d in layout])
    floats, others = by_blocks.world.engine.log_blocks()
    assert floats.size + others.size == rows.size and others.size > 0
    at = {True: 0, False: 0}
    col = 0
    for name, w, dtype in layout:
        is_float = np.dtype(dtype) == np.float64
        store = floats if is_float else others
        block = store[at[is_float] : at[is_float] + sc.ticks * w].reshape(sc.ticks, w)
        at[is_float] += sc.ticks * w
        assert np.array_equal(block, rows[:, col : col + w], equal_nan=True), name
        col += w
    assert col == rows.shape[1] and float(np.max(np.abs(rows))) > 0.0
    engine = by_blocks.world.engine
    with pytest.raises(phri.PhriError, match="log: the run's log was handed over"):
        engine.log_blocks()
    with pytest.raises(phri.ShapeError, match="blocks"):
        _drive(by_blocks, [(1, True)])
    _drive(by_blocks, [(rows.shape[1], False)])
    with pytest.raises(phri.PhriError, match="log_blocks"):
        engine.log()
    floats, others = engine.log_blocks()
    assert floats.size == 0 and others.size == rows.size  # one block, in the second store
    n = by_blocks.n  # the rows start with q_true: the same start state
    assert np.array_equal(others.reshape(rows.shape)[0, :n], rows[0, :n])


@pytest.mark.parametrize("ticks", [1, 7, 3000])
def test_the_varied_reference_is_the_plain_sum_of_its_sinusoids(ticks: int) -> None:
    """`varied_reference` laid out along the ticks gives, bit for bit, the sums written plainly
    over (tick, joint, component) from the same draws: offset + Σ a sin, Σ a ω cos, −Σ a ω² sin."""
    from phri.safety.sweep import endurance

    env = {"offset": (0.1, 1.2), "amplitude": (0.8, 0.6), "omega": (1.3, 2.1)}
    q, qd, qdd = endurance.varied_reference(11, ticks, 1e-3, **env)
    # The draws, as the function makes them, and the scaling to the envelope.
    rng = np.random.default_rng(np.random.SeedSequence((11, 0x5EED)))
    a_env, w_env = np.array(env["amplitude"]), np.array(env["omega"])
    w = w_env[:, None] * rng.uniform(0.3, 1.0, size=(2, 3))
    phase = rng.uniform(0.0, 2.0 * np.pi, size=(2, 3))
    weight = rng.uniform(0.2, 1.0, size=(2, 3))
    intensity = rng.uniform(0.5, 1.0, size=2)
    scale = np.min(
        [
            a_env / weight.sum(axis=1),
            a_env * w_env / (weight * w).sum(axis=1),
            a_env * w_env**2 / (weight * w**2).sum(axis=1),
        ],
        axis=0,
    )
    amp = weight * (scale * intensity)[:, None]
    arg = w[None] * (np.arange(ticks, dtype=np.float64)[:, None, None] * 1e-3) + phase[None]
    assert np.array_equal(q, np.array(env["offset"])[None] + np.sum(amp * np.sin(arg), axis=2))
    assert np.array_equal(qd, np.sum(amp * w * np.cos(arg), axis=2))
    assert np.array_equal(qdd, -np.sum(amp * w**2 * np.sin(arg), axis=2))
    assert q.shape == (ticks, 2) and all(x.flags.c_contiguous for x in (q, qd, qdd))
    # Inside the envelope: |q − offset| ≤ A, |q̇| ≤ A Ω, |q̈| ≤ A Ω² per joint.
    assert np.all(np.abs(q - np.array(env["offset"])) <= a_env + 1e-12)
    assert np.all(np.abs(qd) <= a_env * w_env + 1e-12)
    assert np.all(np.abs(qdd) <= a_env * w_env**2 + 1e-12)
