"""Bad input to the 1 kHz path: every constructor and update refuses wrong shapes,
NaN/inf, non-positive gains or dt, release above threshold and bad link indices with a
PhriError naming the argument, and leaves the object's state unchanged. A fuzz test throws
junk at every argument and accepts only success or a PhriError.
"""

from __future__ import annotations

import math

import numpy as np
import phri
import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import junk, maybe_valid

ARM = phri.PlanarArm.default()
PLANT = phri.Plant(ARM, 1e-3)
GOOD_Q = [0.1, 0.6]


def ctl(**kw):
    return phri.Controller(ARM, **kw)


# Each entry: name -> (callable taking keyword arguments, the valid keyword arguments).
CALLS = {
    "MomentumObserver": (phri.MomentumObserver, {"arm": ARM, "gain": 200.0, "dt": 1e-3}),
    "MomentumObserver.update": (
        lambda **k: phri.MomentumObserver(ARM, 50.0).update(**k),
        {"q": GOOD_Q, "qd": [0.0, 0.0], "tau": [1.0, 2.0]},
    ),
    "error_residual": (
        phri.error_residual,
        {"arm": ARM, "q": GOOD_Q, "qd": [0, 0], "q_ref": [0, 0], "qd_ref": [0, 0], "kp": 100.0},
    ),
    "replay_observer": (
        phri.replay_observer,
        {
            "arm": ARM,
            "q": np.zeros((3, 2)),
            "qd": np.zeros((3, 2)),
            "tau": np.zeros((3, 2)),
            "gain": 50.0,
            "dt": 1e-3,
        },
    ),
    "CollisionDetector": (
        phri.CollisionDetector,
        {"threshold": [1.0, 0.5], "release": [0.5, 0.2], "dt": 1e-3},
    ),
    "CollisionDetector.update": (
        lambda **k: phri.CollisionDetector([1.0, 0.5]).update(**k),
        {"r": [0.1, 0.2]},
    ),
    "ComputedTorque": (phri.ComputedTorque, {"arm": ARM, "kp": 500.0, "kd": 50.0}),
    "ComputedTorque.torque": (
        lambda **k: phri.ComputedTorque(ARM, 500.0, 50.0).torque(**k),
        {"q": GOOD_Q, "qd": [0, 0], "q_d": [0, 0]},
    ),
    "JointImpedance": (phri.JointImpedance, {"arm": ARM, "stiffness": 10.0, "damping": 5.0}),
    "max_stable_kc": (phri.max_stable_kc, {"arm": ARM, "observer_gain": 200.0, "dt": 1e-3}),
    "ContactEstimator": (
        phri.ContactEstimator,
        {"arm": ARM, "method": "adaptive", "gain": 10.0, "dt": 1e-3, "min_force": 0.5},
    ),
    "ContactEstimator.update": (
        lambda **k: phri.ContactEstimator(ARM).update(**k),
        {"q": GOOD_Q, "r": [1.0, 2.0], "link": 1},
    ),
    "Controller": (
        lambda **k: phri.Controller(ARM, **k),
        {
            "dt": 1e-3,
            "kp": 500.0,
            "kd": 50.0,
            "residual": "momentum",
            "observer_gain": 100.0,
            "threshold": [1.0, 0.5],
            "release": [0.5, 0.25],
            "reaction": "strategy",
            "kc": 1.0,
            "torque_limit": [250.0, 40.0],
            "estimator": "direct",
            "estimator_gain": 10.0,
        },
    ),
    "Controller.step": (lambda **k: ctl().step(**k), {"q": GOOD_Q, "qd": [0.0, 0.0]}),
    "Controller.set_reference": (lambda **k: ctl().set_reference(**k), {"q_d": GOOD_Q}),
    "Controller.set_thresholds": (
        lambda **k: ctl().set_thresholds(**k),
        {"threshold": [1.0, 0.5], "release": [0.5, 0.2]},
    ),
    "simulate": (
        lambda **k: phri.simulate(ctl(), PLANT, **k),
        {"steps": 3, "force": [1.0, 2.0], "link": 1, "distance": 0.2},
    ),
}


def call(name: str, **changes):
    fn, valid = CALLS[name]
    return fn(**{**valid, **changes})


@pytest.mark.parametrize("name", sorted(CALLS))
def test_valid_arguments_succeed(name):
    call(name)


VECTOR_ARGS = [
    (name, arg)
    for name, (_, valid) in CALLS.items()
    for arg, v in valid.items()
    # (the detector takes n from its settings: a 3-value threshold is valid, its 2-value
    # release then is not — tested below)
    if isinstance(v, list) and len(v) == 2 and name != "CollisionDetector"
]


def test_detector_settings_of_different_lengths_name_the_second():
    with pytest.raises(phri.ShapeError, match=r"^release: expected 1 value .* or 3 values"):
        phri.CollisionDetector([1.0, 1.0, 1.0], release=[0.5, 0.5])
    det = phri.CollisionDetector([1.0, 0.5])
    with pytest.raises(phri.ShapeError, match=r"^r: expected 2 values, got 3"):
        det.update([0.0, 0.0, 0.0])


@pytest.mark.parametrize(("name", "arg"), VECTOR_ARGS, ids=[f"{n}:{a}" for n, a in VECTOR_ARGS])
def test_wrong_length_is_a_shape_error_naming_the_argument(name, arg):
    with pytest.raises(phri.ShapeError, match=rf"^{arg}: "):
        call(name, **{arg: [1.0, 2.0, 3.0]})


@pytest.mark.parametrize(("name", "arg"), VECTOR_ARGS, ids=[f"{n}:{a}" for n, a in VECTOR_ARGS])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_is_a_domain_error_naming_the_argument(name, arg, bad):
    if arg == "torque_limit" and bad == math.inf:
        pytest.skip("an infinite torque limit is allowed: that joint is unlimited")
    with pytest.raises(phri.DomainError, match=rf"^{arg}"):
        call(name, **{arg: [0.1, bad]})


@pytest.mark.parametrize(
    ("name", "arg"),
    [
        ("MomentumObserver", "gain"),
        ("MomentumObserver", "dt"),
        ("replay_observer", "gain"),
        ("replay_observer", "dt"),
        ("CollisionDetector", "threshold"),
        ("CollisionDetector", "dt"),
        ("ComputedTorque", "kp"),
        ("ComputedTorque", "kd"),
        ("JointImpedance", "damping"),
        ("max_stable_kc", "observer_gain"),
        ("max_stable_kc", "dt"),
        ("ContactEstimator", "gain"),
        ("ContactEstimator", "dt"),
        ("Controller", "dt"),
        ("Controller", "kp"),
        ("Controller", "kd"),
        ("Controller", "observer_gain"),
        ("Controller", "kc"),
        ("Controller", "torque_limit"),
    ],
)
@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_non_positive_gains_and_dt_are_refused(name, arg, bad):
    with pytest.raises(phri.PhriError, match=rf"^{arg}"):
        call(name, **{arg: bad})


@pytest.mark.parametrize("name", ["CollisionDetector", "Controller.set_thresholds"])
def test_release_above_threshold_is_refused(name):
    with pytest.raises(phri.PhriError, match=r"^release"):
        call(name, release=[2.0, 0.2])


@pytest.mark.parametrize("name", ["ContactEstimator.update", "simulate"])
@pytest.mark.parametrize("link", [-1, 2, 10**30])
def test_link_out_of_range_is_a_domain_error(name, link):
    with pytest.raises(phri.DomainError, match=r"^link: expected a link index in 0..=1"):
        call(name, link=link)


@pytest.mark.parametrize(
    ("name", "arg", "value"),
    [
        ("Controller", "residual", "momentun"),
        ("Controller", "reaction", "explode"),
        ("Controller", "estimator", "guess"),
        ("ContactEstimator", "method", "guess"),
        ("Controller", "residual", 3),
        ("Controller", "dt", "0.001"),
        ("Controller", "error_kd", "yes"),
        ("MomentumObserver", "arm", "arm"),
        ("simulate", "steps", -1),
        ("simulate", "steps", 2.5),
    ],
)
def test_wrong_kind_of_value_names_the_argument(name, arg, value):
    with pytest.raises(phri.PhriError, match=rf"^{arg}: "):
        call(name, **{arg: value})


def test_a_refused_step_leaves_the_controller_unchanged():
    c = ctl(residual="momentum")
    c.set_reference(GOOD_Q)
    c.step(GOOD_Q, [0.0, 0.0])
    c.step([0.11, 0.6], [0.1, 0.0])
    before = (c.steps, c.momentum_residual.copy(), c.torque.copy(), c.reference.copy())
    for bad in ([math.nan, 0.0], [1.0, 2.0, 3.0], "x"):
        with pytest.raises(phri.PhriError):
            c.step(bad, [0.0, 0.0])
    after = (c.steps, c.momentum_residual, c.torque, c.reference)
    assert before[0] == after[0]
    for x, y in zip(before[1:], after[1:], strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("name", sorted(CALLS))
@given(data=st.data())
def test_any_input_gives_success_or_phri_error(name, data):
    _, valid = CALLS[name]
    kwargs = {k: data.draw(maybe_valid(st.just(v)), label=k) for k, v in valid.items()}
    if data.draw(st.booleans(), label="extra junk argument"):
        key = data.draw(st.sampled_from(sorted(valid)), label="junk key")
        kwargs[key] = data.draw(junk(), label="junk value")
    try:
        CALLS[name][0](**kwargs)
    except phri.PhriError:
        pass
