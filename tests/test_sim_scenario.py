"""Scenarios as data (phri.sim.config, parsing, validation, presets): parsing, validation,
factories."""

from __future__ import annotations

import copy
import math
import sys

import numpy as np
import phri
import pytest
from phri import sim

GOOD = {
    "name": "held",
    "duration": 2.0,
    "seed": 3,
    "friction": {"model": "lugre", "coulomb": [0.5, 0.2]},
    "sensors": {"decoding": 4, "jitter_counts": 0.5, "velocity": "tracking"},
    "controller": {"residual": "momentum", "observer_gain": 50.0, "threshold": [1.0, 0.3]},
    "trajectory": {"kind": "hold", "position": [0.0, 0.6]},
    "hand": {"link": 1, "distance": 0.35, "force": 12.0},
    "obstacles": [{"name": "torso", "region": "chest", "position": [0.0, -0.4]}],
}


def with_change(path: str, value):
    """GOOD with the dotted `path` set to `value` (lists of obstacles by index)."""
    data = copy.deepcopy(GOOD)
    node = data
    parts = path.split(".")
    for p in parts[:-1]:
        node = node[int(p)] if p.isdigit() else node.setdefault(p, {})
    node[parts[-1]] = value
    return data


def test_good_dict_round_trips():
    sc = sim.Scenario.from_dict(GOOD)
    assert sc.hand is not None and sc.hand.force == 12.0
    assert sc.controller.threshold == (1.0, 0.3)
    assert sc.obstacles[0].region == "chest"
    assert sim.Scenario.from_dict(sc.to_dict()) == sc
    assert sc.ticks == 2000


def test_toml_text_and_file(tmp_path):
    text = """
name = "from toml"
duration = 1.5
[controller]
residual = "error"
kp = [400.0, 80.0]
[trajectory]
kind = "sinusoid"
offset = [0.0, 1.2]
amplitude = [0.8, 0.7]
omega = [3.14159, 5.0]
phase = [0.0, 0.0]
[[obstacles]]
name = "head"
region = "skull_forehead"
position = [0.2, 0.9]
mount = "fixed"
"""
    a = sim.Scenario.from_toml(text)
    path = tmp_path / "s.toml"
    path.write_text(text)
    b = sim.Scenario.from_toml(path)
    assert a == b
    assert a.controller.kp == (400.0, 80.0) and a.obstacles[0].mount == "fixed"
    with pytest.raises(phri.PhriError, match=r"invalid TOML"):
        sim.Scenario.from_toml("duration = = 3\n")
    with pytest.raises(phri.PhriError, match=r"cannot read"):
        sim.Scenario.from_toml(tmp_path / "missing.toml")


@pytest.mark.parametrize(
    "path, value, field",
    [
        ("hand.distance", 0.5, "hand.distance"),  # outside the 0.4 m link
        ("hand.distance", -0.01, "hand.distance"),
        ("hand.link", 2, "hand.link"),  # unknown link
        ("hand.stiffness", -1000.0, "hand.stiffness"),  # negative stiffness
        ("hand.mass", 0.0, "hand.mass"),
        ("hand.force", math.nan, "hand.force"),  # non-finite
        ("hand.region", "elbow_pit", "hand.region"),
        ("hand.mode", "push", "hand.mode"),
        ("hand.pose", [0.0], "hand.pose"),
        ("dt", 0.0, "dt"),  # dt ≤ 0
        ("dt", -1e-3, "dt"),
        ("duration", math.inf, "duration"),
        ("seed", -1, "seed"),
        ("obstacles.0.mass", -2.0, r"obstacles\[0\].mass"),
        ("obstacles.0.stiffness", 0.0, r"obstacles\[0\].stiffness"),
        ("obstacles.0.position", [0.0, math.inf], r"obstacles\[0\].position"),
        ("obstacles.0.region", "belly", r"obstacles\[0\].region"),
        ("controller.kp", [500.0, -1.0], r"controller.kp\[1\]"),
        ("controller.kp", [500.0, 100.0, 3.0], "controller.kp"),
        ("controller.residual", "energy", "controller.residual"),
        ("controller.reaction", "dance", "controller.reaction"),
        ("controller.reflex_duration", 0.0, "controller.reflex_duration"),
        ("controller.reflex_gain", [1.0, -1.0], r"controller.reflex_gain\[1\]"),
        ("controller.stiffness", -2.0, "controller.stiffness"),
        ("controller.norm_release", 1.0, "controller.norm_release"),  # without norm_threshold
        ("controller.torque_limit", [250.0, math.nan], r"controller.torque_limit\[1\]"),
        ("controller.observer_gain", 0.0, "controller.observer_gain"),
        ("controller.threshold", -1.0, "controller.threshold"),
        ("sensors.decoding", 3, "sensors.decoding"),
        ("sensors.velocity_hz", 600.0, "sensors.velocity_hz"),  # above Nyquist
        ("sensors.velocity", "psychic", "sensors.velocity"),
        ("sensors.jitter_counts", -0.5, "sensors.jitter_counts"),
        ("sensors.torque_limit", [250.0, 0.0], r"sensors.torque_limit\[1\]"),
        ("friction.model", "glue", "friction.model"),
        ("friction.coulomb", [0.5, -0.2], r"friction.coulomb\[1\]"),
        ("friction.static_ratio", 0.5, "friction.static_ratio"),
        ("world.substeps", 0, "world.substeps"),
        ("world.mismatch_mass", [1.0, -1.0], r"world.mismatch_mass\[1\]"),
        ("world.mismatch_com", 3.0, r"world.mismatch_com\[0\]"),
        ("robot.masses", [8.0, -3.0], r"robot.masses"),
        ("trajectory.kind", "spiral", "trajectory.kind"),
        ("trajectory.position", [0.0, math.nan], r"trajectory.position\[1\]"),
        ("initial_q", [0.0, 0.6, 1.0], "initial_q"),
    ],
)
def test_bad_values_name_the_field(path, value, field):
    data = with_change(path, value)
    if path == "robot.masses":
        data["robot"]["lengths"] = [0.5, 0.4]
    with pytest.raises(phri.PhriError, match=rf"^{field}"):
        sim.Scenario.from_dict(data)


@pytest.mark.parametrize(
    "path, value, field",
    [
        ("hand.distnce", 0.3, "hand.distnce"),  # unknown key
        ("colour", "red", "colour"),
        ("hand.distance", "far", "hand.distance"),  # wrong type
        ("hand.link", 1.5, "hand.link"),
        ("hand.groove", 1, "hand.groove"),
        ("controller.kp", "stiff", "controller.kp"),
        ("obstacles", {"name": "x"}, "obstacles"),
        ("trajectory", [1, 2], "trajectory"),
    ],
)
def test_unknown_keys_and_wrong_types(path, value, field):
    with pytest.raises(phri.PhriError, match=rf"^{field}"):
        sim.Scenario.from_dict(with_change(path, value))


def test_validation_error_message_format():
    with pytest.raises(phri.PhriError) as info:
        sim.Scenario.from_dict(with_change("hand.distance", 0.5))
    assert str(info.value) == "hand.distance: must be in [0, 0.4], got 0.5"
    assert isinstance(info.value, ValueError)


def test_direct_construction_is_validated_before_the_run():
    sc = sim.Scenario(hand=sim.HandConfig(link=1, distance=0.45))
    with pytest.raises(phri.PhriError, match=r"hand.distance"):
        sc.validate()
    with pytest.raises(phri.PhriError, match=r"hand.distance"):
        sim.Simulation(sc)


def test_custom_robot_defaults_and_n():
    sc = sim.Scenario.from_dict(
        {
            "robot": {"lengths": [0.3, 0.3, 0.2], "masses": [3.0, 2.0, 1.0]},
            "friction": {"model": "none"},
            "controller": {"kp": 100.0, "kd": 20.0, "torque_limit": 100.0},
            "sensors": {"torque_limit": 100.0},
            "hand": {"link": 2, "distance": 0.2},
        }
    )
    _, _, com, inertias = sc.robot.parameters()
    assert com == (0.15, 0.15, 0.1)
    np.testing.assert_allclose(inertias, [3 * 0.09 / 12, 2 * 0.09 / 12, 0.04 / 12])
    assert sc.trajectory.hold_position(3) == (0.0, 0.0, 0.0)
    assert sc.controller.kp == 100.0 and sc.sensors.torque_limit == 100.0  # given: kept
    # Per-joint defaults follow the arm: nothing needs spelling out for n != 2, so the first
    # error reported is the real one.
    with pytest.raises(phri.PhriError, match=r"^hand.distance"):
        sim.Scenario.from_dict(
            {
                "robot": {"lengths": [0.3, 0.3, 0.2], "masses": [3.0, 2.0, 1.0]},
                "hand": {"link": 2, "distance": 0.25},
            }
        )
    with pytest.raises(phri.PhriError, match=r"robot.masses"):
        sim.Scenario.from_dict({"robot": {"lengths": [0.3, 0.3]}}).robot.parameters()


def test_per_joint_defaults_for_any_n():
    """None = the defaults of docs/conventions.md: exactly the paper's on the default robot; joint
    0's and joint 1's pattern on any other arm; the paper's motor limits only on the paper's robot.
    """
    default = sim.Scenario()
    assert default.controller.kp == (500.0, 100.0) and default.controller.kd == (50.0, 10.0)
    assert default.controller.torque_limit == (250.0, 40.0)
    assert default.sensors.torque_limit == (250.0, 40.0)
    assert default.friction.viscous == (0.5, 0.1) and default.friction.coulomb == (0.5, 0.2)
    three = sim.Scenario(robot=sim.RobotConfig(lengths=(0.3, 0.3, 0.2), masses=(3.0, 2.0, 1.0)))
    assert three.controller.kp == (500.0, 100.0, 100.0)
    assert three.controller.kd == (50.0, 10.0, 10.0)
    assert three.friction.coulomb == (0.5, 0.2, 0.2)
    assert three.controller.torque_limit == math.inf == three.sensors.torque_limit
    assert "torque_limit" not in three.controller.kwargs()  # no limit for phri.Controller
    one = sim.Scenario(robot=sim.RobotConfig(lengths=(0.5,), masses=(2.0,)))
    assert one.controller.kp == (500.0,) and one.friction.viscous == (0.5,)
    # Round trips keep the filled-in values; a mixed limit passes inf as the largest float.
    assert sim.Scenario.from_dict(three.to_dict()) == three
    mixed = sim.ControllerConfig(torque_limit=(250.0, math.inf)).kwargs()["torque_limit"]
    assert mixed.tolist() == [250.0, sys.float_info.max]
    # Changing the robot after the fact keeps the old values, and says so.
    with pytest.raises(phri.PhriError, match=r"must be a scalar or have 3 entries, got 2"):
        default.replace(robot=three.robot).validate()


def test_three_link_held_contact_matches_the_force_sensor():
    """The whole loop on a 3-link arm with every per-joint default: a 5 N push on the last link;
    in the hold the momentum residual equals J_cᵀF (ideal sensors, no friction)."""
    sc = sim.Scenario.from_dict(
        {
            "name": "three links",
            "duration": 2.2,
            "robot": {"lengths": [0.3, 0.3, 0.2], "masses": [3.0, 2.0, 1.0]},
            "friction": {"model": "none"},
            "sensors": {"ideal": True},
            "controller": {"residual": "momentum", "threshold": [3.0, 1.5, 0.5]},
            "trajectory": {"kind": "hold", "position": [0.3, 0.5, 0.4]},
            "hand": {"link": 2, "distance": 0.15, "force": 5.0, "t_start": 0.2, "hold_time": 1.0},
        }
    )
    log = sim.run(sc, progress=False)
    hold = np.nonzero(log.hand_phase == sim.PHASES.index("hold"))[0][300:]
    tau = log.contact_tau[hold]
    assert np.all(log.contact_link[hold] == 2) and np.all(log.detected_link[hold] == 2)
    np.testing.assert_allclose(log.contact_normal_force[hold], 5.0, rtol=0.05)
    err = np.abs(log.r_momentum[hold] - tau).max(axis=0) / np.abs(tau).min(axis=0)
    assert np.all(err < 0.005), err


def test_factories_are_valid_and_as_specified():
    fm = sim.free_motion()
    t = np.array([0.25, 0.5])
    q, qd, qdd = fm.trajectory.sample(t, 2)
    np.testing.assert_allclose(q[:, 0], 0.8 * np.sin(np.pi * t))
    np.testing.assert_allclose(q[:, 1], 1.2 + 0.7 * np.sin(1.6 * np.pi * t))
    np.testing.assert_allclose(qd[:, 0], 0.8 * np.pi * np.cos(np.pi * t))
    np.testing.assert_allclose(qdd[:, 1], -0.7 * (1.6 * np.pi) ** 2 * np.sin(1.6 * np.pi * t))
    assert fm.sensors.ideal and fm.friction.model == "none" and fm.hand is None
    val = sim.free_motion(trajectory="validation")
    assert val.trajectory.omega != fm.trajectory.omega
    hc = sim.held_contact(force=12.0, distance=0.3)
    assert hc.trajectory.hold_position(2) == (0.0, 0.6)
    assert hc.hand.link == 1 and hc.hand.distance == 0.3 and hc.hand.force == 12.0
    oc = sim.obstacle_collision(region="chest")
    assert oc.obstacles[0].region == "chest" and oc.trajectory.kind == "move"
    paper = sim.held_contact(sensors="paper", friction="lugre")
    assert paper.sensors.jitter_counts == 0.5 and paper.friction.model == "lugre"
    with pytest.raises(phri.PhriError, match=r"sensors"):
        sim.sensor_preset("perfect")


def test_min_jerk_and_sinusoid_helpers():
    t = np.linspace(0.0, 3.0, 3001)
    q, qd, qdd = sim.min_jerk(t, [0.0, 1.0], [1.0, 0.0], 1.0, 1.0)
    assert q[0, 0] == 0.0 and q[-1, 0] == 1.0 and q[-1, 1] == 0.0
    np.testing.assert_allclose(np.gradient(q[:, 0], t), qd[:, 0], atol=2e-3)
    np.testing.assert_allclose(np.gradient(qd[:, 0], t), qdd[:, 0], atol=2e-2)
    assert np.max(qd[:, 0]) == pytest.approx(1.875, rel=1e-3)
