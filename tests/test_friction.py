"""`phri.JointFriction`: the static friction map, its validation, shapes and pickling.

The formula is checked against the simulated world's own smooth model
(`phri.sim.friction.ViscousCoulomb`, written independently in Python) and against the formula
written out here for the Stribeck term.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import phri
import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import junk, maybe_valid


def test_matches_the_simulated_worlds_viscous_coulomb_model():
    from phri.sim.friction import ViscousCoulomb

    world = ViscousCoulomb(
        3, viscous=(0.5, 0.1, 0.05), coulomb=(0.5, 0.2, 0.1), smoothing_velocity=0.02
    )
    model = phri.JointFriction(
        viscous=[0.5, 0.1, 0.05], coulomb=[0.5, 0.2, 0.1], smoothing_velocity=0.02
    )
    rng = np.random.default_rng(0)
    for qd in rng.normal(0.0, 0.5, size=(200, 3)):
        assert np.allclose(model.torque(qd), world.torques(qd.tolist(), 1e-4), rtol=0, atol=1e-15)


def test_stribeck_term_is_the_formula_and_odd():
    f = phri.JointFriction(
        viscous=[0.5, 0.1], coulomb=[0.5, 0.2], static=[0.6, 0.3], stribeck_velocity=0.05
    )
    qd = np.linspace(-2.0, 2.0, 401)[:, None] * np.ones((1, 2))
    b, fc, fs = np.array([0.5, 0.1]), np.array([0.5, 0.2]), np.array([0.6, 0.3])
    want = b * qd + (fc + (fs - fc) * np.exp(-((qd / 0.05) ** 2))) * np.tanh(qd / 0.02)
    got = f.torque(qd)
    assert got.shape == (401, 2)
    assert np.allclose(got, want, rtol=0, atol=1e-14)
    assert np.array_equal(f.torque(-qd), -got)
    assert np.array_equal(f.static, fs) and np.array_equal(f.stribeck_velocity, [0.05, 0.05])


def test_smoothing_reaches_the_coulomb_level():
    """tanh(qd / v_s): 96 % of F_c at 2 v_s, 99.5 % at 3 v_s, 0 at rest."""
    f = phri.JointFriction(viscous=0.0, coulomb=1.0, n=1)
    vs = phri.JointFriction.DEFAULT_SMOOTHING_VELOCITY
    assert f.smoothing_velocity[0] == vs
    assert f.torque([0.0])[0] == 0.0
    assert f.torque([2 * vs])[0] == pytest.approx(math.tanh(2.0)) and math.tanh(2.0) > 0.96
    assert f.torque([3 * vs])[0] > 0.995


def test_shapes_and_parameters():
    f = phri.JointFriction(viscous=[0.5, 0.1], coulomb=0.3)
    assert f.n == 2
    assert np.array_equal(f.coulomb, [0.3, 0.3])
    assert f.static is None and f.stribeck_velocity is None
    assert f.torque([1.0, -1.0]).shape == (2,)
    assert f.torque(np.zeros((0, 2))).shape == (0, 2)
    none = phri.JointFriction.none(3)
    assert np.array_equal(none.torque(np.ones((4, 3))), np.zeros((4, 3)))
    with pytest.raises(phri.ShapeError, match=r"^qd: expected 2 values, got 3$"):
        f.torque([1.0, 2.0, 3.0])
    with pytest.raises(phri.ShapeError, match=r"^qd: expected an array of shape \(T, 2\)"):
        f.torque(np.zeros((4, 3)))
    with pytest.raises(phri.ShapeError, match=r"^qd: expected shape"):
        f.torque(np.zeros((2, 2, 2)))
    with pytest.raises(phri.DomainError, match=r"^qd\[1\]: must be finite, got NaN$"):
        f.torque([0.0, math.nan])


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        (
            {"viscous": [0.5, -0.1], "coulomb": 0.2},
            phri.DomainError,
            r"^viscous\[1\]: must be in \[0.0, inf\], got -0.1$",
        ),
        (
            {"viscous": 0.5, "coulomb": math.inf, "n": 2},
            phri.DomainError,
            r"^coulomb: must be finite, got inf$",
        ),
        (
            {"viscous": [0.5, 0.1], "coulomb": [0.5, 0.2, 0.1]},
            phri.ShapeError,
            r"^coulomb: expected 1 value \(every joint\) or 2 values \(one per joint\), got 3$",
        ),
        (
            {"viscous": 0.5, "coulomb": 0.2},
            phri.PhriError,
            r"^n: every parameter is a single value; give n",
        ),
        (
            {"viscous": [0.5, 0.1], "coulomb": 0.2, "smoothing_velocity": 0.0},
            phri.DomainError,
            r"^smoothing_velocity: must be > 0, got 0.0$",
        ),
        (
            {"viscous": [0.5, 0.1], "coulomb": 0.2, "static": 0.3},
            phri.PhriError,
            r"^stribeck_velocity: required with static",
        ),
        (
            {"viscous": [0.5, 0.1], "coulomb": 0.2, "stribeck_velocity": 0.1},
            phri.PhriError,
            r"^static: required with stribeck_velocity",
        ),
        (
            {
                "viscous": [0.5, 0.1],
                "coulomb": [0.5, 0.2],
                "static": [0.6, 0.1],
                "stribeck_velocity": 0.1,
            },
            phri.DomainError,
            r"^static\[1\]: must be in \[0.2, inf\], got 0.1$",
        ),
        (
            {"viscous": [0.5, 0.1], "coulomb": 0.2, "static": 0.3, "stribeck_velocity": -1.0},
            phri.DomainError,
            r"^stribeck_velocity: must be > 0, got -1.0$",
        ),
        (
            {"viscous": "x", "coulomb": 0.2, "n": 2},
            phri.PhriError,
            r"^viscous: expected an array of numbers",
        ),
        ({"viscous": 0.5, "coulomb": 0.2, "n": -1}, phri.DomainError, r"^n: must be >= 0, got -1$"),
        (
            {"viscous": 0.5, "coulomb": 0.2, "n": 0},
            phri.ShapeError,
            r"^n: expected at least 1 link, got 0$",
        ),
    ],
)
def test_refuses_bad_parameters(kwargs, error, message):
    with pytest.raises(error, match=message):
        phri.JointFriction(**kwargs)


def test_equality_repr_and_pickling():
    f = phri.JointFriction(
        viscous=[0.5, 0.1], coulomb=[0.5, 0.2], static=[0.6, 0.3], stribeck_velocity=0.05
    )
    g = pickle.loads(pickle.dumps(f))
    assert g == f and g is not f
    assert f != phri.JointFriction(viscous=[0.5, 0.1], coulomb=[0.5, 0.2])
    assert f != "friction"
    assert repr(f) == (
        "JointFriction(viscous=[0.5, 0.1], coulomb=[0.5, 0.2], static=[0.6, 0.3], "
        "stribeck_velocity=[0.05, 0.05], smoothing_velocity=[0.02, 0.02])"
    )
    one = phri.JointFriction(viscous=0.5, coulomb=0.2, n=1)
    assert pickle.loads(pickle.dumps(one)) == one


@given(
    viscous=maybe_valid(st.just([0.5, 0.1])),
    coulomb=maybe_valid(st.just(0.2)),
    static=st.one_of(st.none(), junk()),
    stribeck=st.one_of(st.none(), junk()),
    smoothing=st.one_of(st.none(), junk()),
    qd=maybe_valid(st.just(np.zeros((3, 2)))),
)
def test_junk_raises_phri_errors_only(viscous, coulomb, static, stribeck, smoothing, qd):
    try:
        f = phri.JointFriction(
            viscous=viscous,
            coulomb=coulomb,
            static=static,
            stribeck_velocity=stribeck,
            smoothing_velocity=smoothing,
        )
    except phri.PhriError:
        return
    try:
        out = f.torque(qd)
    except phri.PhriError:
        return
    assert np.all(np.isfinite(out))
