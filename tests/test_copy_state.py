"""Pickling and copying: a controller and a plant copied mid-simulation continue bit for bit as
the originals do, a changed copy leaves the original alone, and a wrong snapshot is refused."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import phri
import pytest

# A press at the middle of link 1 from 0.1 s: the copies are taken at 0.25 s, mid-collision.
PRESS = {"force": (0.0, -15.0), "link": 1, "t_on": 0.1}
BEFORE, AFTER = 250, 300


def pickled(x):
    return pickle.loads(pickle.dumps(x))


COPIES = {"pickle": pickled, "deepcopy": copy.deepcopy, "copy": copy.copy}


def two_link():
    return phri.PlanarArm.default()


def nine_link():
    # Longer than the compiled sizes: the heap-sized code.
    rng = np.random.default_rng(7)
    return phri.PlanarArm.uniform_rods(rng.uniform(0.1, 0.3, 9), rng.uniform(0.5, 3.0, 9), 9.81)


CASES = {
    "2 links, error residual, strategy (solved loop), RK4": (
        two_link,
        {"residual": "error", "reaction": "strategy"},
        "rk4",
    ),
    "2 links, momentum residual, brake, friction, bias, Euler": (
        two_link,
        {
            "residual": "momentum",
            "reaction": "brake",
            "friction": phri.JointFriction(viscous=0.3, coulomb=0.5, n=2),
            "bias_window": 0.02,
            "torque_limit": [250.0, 40.0],
        },
        "euler",
    ),
    "2 links, momentum residual, reflex, direct estimator": (
        two_link,
        {"residual": "momentum", "reaction": "reflex", "estimator": "direct"},
        "rk4",
    ),
    "9 links, momentum residual, impedance": (
        nine_link,
        {"residual": "momentum", "reaction": "impedance", "threshold": 0.3},
        "rk4",
    ),
}


def started(make_arm, settings, integrator):
    arm = make_arm()
    ctl = phri.Controller(arm, **settings)
    plant = phri.Plant(arm, integrator=integrator)
    q0 = np.linspace(0.1, 0.6, arm.n)
    plant.set_state(q0, np.zeros(arm.n))
    ctl.set_reference(q0)
    press = {**PRESS, "distance": 0.5 * float(arm.lengths[1])}
    phri.simulate(ctl, plant, BEFORE, **press)
    return ctl, plant, press


def assert_same_log(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        x, y = np.asarray(a[key]), np.asarray(b[key])
        assert x.dtype == y.dtype and x.shape == y.shape, key
        # Bit for bit: equal values (NaN where NaN, e.g. an estimate without contact) and
        # equal signs of zero.
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), key
        if x.dtype.kind == "f":
            assert np.array_equal(np.signbit(x), np.signbit(y)), key


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("how", COPIES)
def test_copies_continue_bit_for_bit(case, how):
    make_arm, settings, integrator = CASES[case]
    ctl, plant, press = started(make_arm, settings, integrator)
    assert ctl.steps == BEFORE
    ctl2, plant2 = COPIES[how](ctl), COPIES[how](plant)
    assert ctl2 is not ctl and plant2 is not plant
    assert type(ctl2) is phri.Controller and type(plant2) is phri.Plant
    assert ctl2.steps == BEFORE and plant2.time == plant.time

    plant3 = pickled(plant)
    original = phri.simulate(ctl, plant, AFTER, reset=False, **press)
    copied = phri.simulate(ctl2, plant2, AFTER, reset=False, **press)
    # The controller's state matters: a new one on a copy of the plant continues otherwise.
    fresh = phri.Controller(make_arm(), **settings)
    other = phri.simulate(fresh, plant3, AFTER, reset=False, **press)
    assert not np.array_equal(original["tau"], other["tau"])
    # The run is mid-collision and the reaction acts: the continuation is not trivial.
    assert original["active"].any()
    assert np.ptp(original["tau"], axis=0).max() > 0.01
    assert_same_log(original, copied)
    for name in ("q", "qd", "external_torque"):
        assert np.array_equal(getattr(plant, name), getattr(plant2, name)), name
    for name in ("torque", "momentum_residual", "error_residual", "bias", "reference"):
        assert np.array_equal(getattr(ctl, name), getattr(ctl2, name)), name
    assert (ctl.steps, ctl.active, ctl.latched, ctl.link) == (
        ctl2.steps,
        ctl2.active,
        ctl2.latched,
        ctl2.link,
    )


@pytest.mark.parametrize("how", COPIES)
def test_changing_a_copy_leaves_the_original(how):
    ctl, plant, press = started(*CASES["2 links, error residual, strategy (solved loop), RK4"])
    ctl_ref, plant_ref = pickled(ctl), pickled(plant)  # the state to compare with
    ctl2, plant2 = COPIES[how](ctl), COPIES[how](plant)
    # Change the copies every way: steps, a new state, a new reference and thresholds.
    phri.simulate(ctl2, plant2, 100, reset=False, **{**press, "force": (40.0, 0.0)})
    plant2.set_state(np.array([1.0, -1.0]), np.array([0.5, 0.5]))
    ctl2.set_reference([0.3, 0.3])
    ctl2.reset([1.0, -1.0], [0.5, 0.5])
    assert ctl2.steps == 0 and plant2.q[0] == 1.0
    # The originals are where they were, and continue as an untouched copy does.
    assert ctl.steps == BEFORE and not np.array_equal(plant.q, plant2.q)
    assert_same_log(
        phri.simulate(ctl, plant, AFTER, reset=False, **press),
        phri.simulate(ctl_ref, plant_ref, AFTER, reset=False, **press),
    )


def test_snapshot_keeps_configuration():
    friction = phri.JointFriction(viscous=0.3, coulomb=0.5, n=2)
    ctl = phri.Controller(two_link(), residual="momentum", reaction="brake", friction=friction)
    back = pickled(ctl)
    assert back.settings == ctl.settings
    assert (back.n, back.dt, back.residual_kind, back.reaction) == (
        ctl.n,
        ctl.dt,
        ctl.residual_kind,
        ctl.reaction,
    )
    assert np.array_equal(back.kc, ctl.kc) and np.array_equal(back.threshold, ctl.threshold)


@pytest.mark.parametrize("make", [lambda: phri.PlanarArm.default(), nine_link])
def test_arm_and_friction_copies(make):
    arm = make()
    friction = phri.JointFriction(
        viscous=[0.1] * arm.n, coulomb=0.4, static=0.6, stribeck_velocity=0.05
    )
    for x in (arm, friction):
        assert pickled(x) == x
        # Immutable: a copy is the object itself.
        assert copy.copy(x) is x and copy.deepcopy(x) is x
    qd = np.linspace(-1.0, 1.0, arm.n)
    assert np.array_equal(pickled(friction).torque(qd), friction.torque(qd))
    q = np.linspace(0.0, 1.0, arm.n)
    assert np.array_equal(pickled(arm).mass_matrix(q), arm.mass_matrix(q))


def test_wrong_snapshots_are_refused():
    ctl = phri.Controller(two_link())
    plant = phri.Plant(two_link())
    _, (blob,) = ctl.__reduce__()
    _, (plant_blob,) = plant.__reduce__()
    assert blob[:4] == b"phri"
    wrong = {
        "not a snapshot": b"junk",
        "empty": b"",
        "another kind": plant_blob,
        "another format": blob[:4] + bytes([blob[4] + 1]) + blob[5:],
        "truncated": blob[: len(blob) // 2],
        "trailing bytes": blob + b"\x00",
    }
    for name, bad in wrong.items():
        with pytest.raises(phri.PhriError, match="state") as err:
            phri.Controller._from_state(bad)
        assert isinstance(err.value, ValueError), name
    with pytest.raises(phri.PhriError, match="state"):
        phri.Plant._from_state(blob)
    # The good ones still load.
    assert phri.Controller._from_state(blob).steps == 0
    assert phri.Plant._from_state(plant_blob).time == 0.0
