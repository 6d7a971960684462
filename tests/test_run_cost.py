"""What the simulated world leaves out to save time per run changes no result: the same logs,
bit for bit."""

from __future__ import annotations

import numpy as np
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
