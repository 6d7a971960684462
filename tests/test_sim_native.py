"""The Rust side of the simulated world (`phri._core._Sim*`, docs/simulation.md): what it refuses
instead of crashing, and the C-type check that guards its calls into pymunk's library."""

from __future__ import annotations

import numpy as np
import phri
import pytest
from phri import _core, sim
from phri.sim import chipmunk


def test_a_function_with_another_c_type_is_refused():
    names = _core._SimWorld.function_names()
    assert len(chipmunk.world_functions(names)) == len(names)
    with pytest.raises(ImportError, match="cpSpaceStep"):
        chipmunk.world_functions([("cpSpaceStep", "void(*)(struct cpSpace *, int)")])
    with pytest.raises(ImportError, match="cpNoSuchFunction"):
        chipmunk.world_functions([("cpNoSuchFunction", "void(*)(void)")])


def test_null_or_missing_addresses_and_wrong_sizes_are_refused():
    arm = phri.PlanarArm.default()
    fns = chipmunk.world_functions(_core._SimWorld.function_names())
    friction = _core._SimFriction.none(2)
    with pytest.raises(phri.PhriError, match="null or missing"):
        _core._SimWorld(fns, 0, [1, 2], arm, [0.25, 0.2], 1e-3, 10, friction, [])
    with pytest.raises(phri.PhriError, match="null or missing"):
        _core._SimWorld(fns[:-1], 1, [1, 2], arm, [0.25, 0.2], 1e-3, 10, friction, [])
    with pytest.raises(phri.ShapeError):
        _core._SimWorld(fns, 1, [1], arm, [0.25, 0.2], 1e-3, 10, friction, [])
    with pytest.raises(phri.ShapeError):
        _core._SimWorld(fns, 1, [1, 2], arm, [0.25, 0.2], 1e-3, 0, friction, [])


def test_a_run_refuses_ticks_it_was_not_prepared_for():
    s = sim.Simulation(sim.free_motion(0.01))
    log = s.run(progress=False)
    assert log.q_true.shape == (10, 2)
    engine = s.world.engine
    engine.run(s.controller, 11)  # nothing left to run: a no-op
    assert engine.tick == 10
    with pytest.raises(phri.PhriError, match="all done"):
        engine.act([0.0, 0.0], [0.0] * (4 * 2 + 14))
    enc = sim.Encoder(2, jitter_counts=0.5)
    enc.prepare(3)
    assert len(enc.measure(2, [0.1, 0.2])) == 2
    with pytest.raises(phri.PhriError, match="tick 3"):
        enc.measure(3, [0.1, 0.2])
    with pytest.raises(phri.ShapeError):
        enc.native.set_jitter(np.zeros((3, 5)))
    with pytest.raises(phri.ShapeError):
        enc.measure(0, [0.1])


def test_the_world_keeps_the_pymunk_objects_alive():
    """The Rust world holds the space and bodies it points into: dropping every other
    reference and running again is safe."""
    import gc

    s = sim.Simulation(sim.held_contact(duration=0.3))
    world = s.world
    engine = world.engine
    del s.world, world
    gc.collect()
    s.world = type("Stub", (), {})()  # the Simulation's own reference is gone
    q, qd = engine.state()
    assert len(q) == 2 and all(np.isfinite(q + qd))
    engine.step([0.0, 0.0])


def test_trajectory_kinematics_are_the_cores_row_by_row():
    """`geometry.link_frames` (one Rust call for a whole trajectory) equals the core's
    `joint_positions` and the angles summed in its order, row by row, bit for bit."""
    from phri.sim import geometry

    arm = phri.PlanarArm.uniform_rods([0.3, 0.2, 0.1], [1.0, 1.0, 1.0], 9.81)
    q = np.random.default_rng(2).normal(size=(500, 3)) * 3.0
    origins, angles = geometry.link_frames(arm, q)
    assert origins.shape == (500, 4, 2) and angles.shape == (500, 3)
    assert np.array_equal(origins, np.array([arm.joint_positions(row) for row in q]))
    assert np.array_equal(angles, np.array([geometry.link_angles(row) for row in q]))
    with pytest.raises(phri.ShapeError, match="columns"):
        _core._sim_joint_positions(arm, np.zeros((4, 2)))
    with pytest.raises(phri.PhriError):
        _core._sim_joint_positions(arm, np.full((2, 3), np.nan))


def test_the_log_is_handed_over_once_and_a_tick_after_it_is_refused():
    s = sim.Simulation(sim.free_motion(0.01))
    first = s.run(progress=False)
    engine = s.world.engine
    with pytest.raises(phri.PhriError, match="log: the run's log was handed over"):
        engine.log()
    s.world.set_state(s.q0, s.qd0)
    s.sensors.prepare(10)
    sensors = (s.sensors.encoder.native, s.sensors.velocity.native, s.sensors.motor.native)
    engine.start(10, *sensors, 0)
    engine.run(s.controller, 4)
    rows = engine.log()
    assert rows.shape[0] == 10 and rows.flags.c_contiguous and rows.flags.owndata is False
    assert np.all(rows[4:] == 0.0) and np.all(np.isfinite(rows[:4])) and rows[:4].any()
    with pytest.raises(phri.PhriError, match="tick: the run's log was handed over"):
        engine.run(s.controller, 6)
    engine.start(10, *sensors, 0)  # a new run starts a new log
    engine.run(s.controller, 2)
    assert engine.tick == 2 and engine.log()[:2].any()
    assert first.q_true.shape == (10, 2) and np.all(np.isfinite(first.q_true))


def test_the_log_signals_are_the_engine_blocks_one_by_one(monkeypatch):
    # The engine logs each signal as a block of its own (tests/test_run_cost.py checks the
    # blocks against whole rows); the float signals are views of the first store.
    s = sim.Simulation(sim.held_contact(force=5.0, duration=5.0, threshold=(0.5, 0.2)))
    make_log = sim.Simulation._make_log
    seen: dict = {}

    def spy(self, floats, others, layout, q_d, reasons):
        seen["stores"], seen["layout"] = (floats.copy(), others.copy()), layout
        return make_log(self, floats, others, layout, q_d, reasons)

    monkeypatch.setattr(sim.Simulation, "_make_log", spy)
    log = s.run(progress=False)
    (floats, others), at = seen["stores"], {True: 0, False: 0}
    for name, w, dtype in seen["layout"]:
        is_float = np.dtype(dtype) == np.float64
        store = floats if is_float else others
        want = store[at[is_float] : at[is_float] + 5000 * w].reshape(5000, w).astype(dtype)
        at[is_float] += 5000 * w
        got = log[name]
        assert got.dtype == np.dtype(dtype) and got.flags.c_contiguous, name
        np.testing.assert_array_equal(got.reshape(5000, w), want, err_msg=name)
    assert at[True] == floats.size and at[False] == others.size > 0
