"""Extreme finite values, wrong types and wrong shapes thrown at every public function and method:
only success with finite outputs, or a `phri.PhriError`, may come out (no NaN or inf reported,
no panic, no other exception).

Each argument of a call is, independently, its valid value or something extreme: ±1e308, the
smallest subnormal, 0, huge integers, a vector of them in the right shape, a wrong shape, or
junk (strings, None, nested lists, objects). Stateful objects are then stepped with extreme
inputs and their outputs and state checked. Example counts follow the hypothesis profile
(tests/conftest.py: 50 per call by default, 200 under ``HYPOTHESIS_PROFILE=ci``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import phri
import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import junk

ARM = phri.PlanarArm.default()
GARM = phri.PlanarArm.uniform_rods([0.5, 0.4], [8.0, 3.0], gravity=9.81)

EXTREME_FLOATS = [
    1e308,
    -1e308,
    1.7976931348623157e308,
    5e-324,
    -5e-324,
    2.2250738585072014e-308,
    0.0,
    -0.0,
    1e155,
    1e-155,
    1e19,
    3.0e300,
]
HUGE_INTS = [2**63, -(2**63), 2**64 + 1, 10**30, 10**400, 2**31, -1]


def extreme_scalar() -> st.SearchStrategy[Any]:
    return st.one_of(
        st.sampled_from(EXTREME_FLOATS),
        st.sampled_from(HUGE_INTS),
        st.floats(allow_nan=False, allow_infinity=False),
    )


def extreme_like(valid: Any) -> st.SearchStrategy[Any]:
    """Something extreme in place of `valid`. Mostly of the right shape (one entry extreme, or
    every entry), so that the call gets past its shape checks; sometimes a scalar, a wrong
    shape, huge integers or junk."""
    shape = np.shape(valid)
    same: list[st.SearchStrategy[Any]] = []
    if isinstance(valid, (tuple, list)) and valid and isinstance(valid[0], (int, float)):
        same.append(
            st.tuples(st.integers(0, len(valid) - 1), st.sampled_from(EXTREME_FLOATS)).map(
                lambda kv, v=valid: [kv[1] if i == kv[0] else x for i, x in enumerate(v)]
            )
        )
    if shape:
        size = int(np.prod(shape))
        same.append(
            st.lists(
                st.one_of(st.sampled_from(EXTREME_FLOATS), st.floats(-1e3, 1e3)),
                min_size=size,
                max_size=size,
            ).map(lambda v, s=shape: np.reshape(np.array(v, dtype=float), s))
        )
    elif isinstance(valid, (int, float)) and not isinstance(valid, bool):
        same.append(extreme_scalar())
    other: list[st.SearchStrategy[Any]] = [extreme_scalar(), junk()]
    if shape:
        other.append(
            st.lists(st.sampled_from(EXTREME_FLOATS), min_size=0, max_size=4).map(np.array)
        )
        other.append(st.sampled_from(HUGE_INTS).map(lambda v, s=shape: np.full(s, v, object)))
    if not same:
        return st.one_of(*other)
    return st.one_of(st.one_of(*same), st.one_of(*same), st.one_of(*other))


def draw_arguments(data: st.DataObject, valid: dict[str, Any]) -> dict[str, Any]:
    """The valid arguments with one or two of them (or, rarely, all) made extreme."""
    names = list(valid)
    changed = data.draw(
        st.one_of(
            st.lists(st.sampled_from(names), min_size=1, max_size=2, unique=True),
            st.just(names),
        ),
        label="changed",
    )
    return {k: data.draw(extreme_like(v), label=k) if k in changed else v for k, v in valid.items()}


def check_finite(value: Any, where: str) -> None:
    """Every number in a result is finite; a contact estimate's numbers too."""
    if isinstance(value, (bool, int, str)) or value is None:
        return
    if isinstance(value, float):
        assert math.isfinite(value), f"{where}: {value}"
        return
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc":
            assert np.all(np.isfinite(value)), f"{where}: {value}"
        return
    if isinstance(value, (tuple, list)):
        for k, v in enumerate(value):
            check_finite(v, f"{where}[{k}]")
        return
    if isinstance(value, dict):
        for k, v in value.items():
            check_finite(v, f"{where}[{k!r}]")
        return
    if isinstance(value, phri.ContactEstimate):
        for name in ("force", "normal_force", "distance", "point", "moment"):
            check_finite(getattr(value, name), f"{where}.{name}")
        return
    if isinstance(value, phri.Controller):
        check_finite(value.torque, f"{where}.torque")
        check_finite(value.estimate, f"{where}.estimate")
        return
    if isinstance(value, phri.Plant):
        check_finite(value.q, f"{where}.q")
        check_finite(value.qd, f"{where}.qd")
        return
    if isinstance(value, phri.FourierTrajectory):
        for name in ("q", "qd", "qdd", "t"):
            check_finite(getattr(value, name), f"{where}.{name}")
        return


def fresh_plant() -> phri.Plant:
    p = phri.Plant(ARM)
    p.set_state([0.1, 0.2], [0.3, -0.4])
    return p


def fresh_controller(**kw: Any) -> phri.Controller:
    c = phri.Controller(ARM, **kw)
    c.reset([0.1, 0.2], [0.0, 0.0])
    return c


def estimator() -> phri.ContactEstimator:
    return phri.ContactEstimator(ARM)


_T = np.linspace(0.0, 0.5, 51)
_Q = np.column_stack([0.1 * np.sin(_T), 0.2 * np.cos(_T)])
_QD = np.column_stack([0.1 * np.cos(_T), -0.2 * np.sin(_T)])
_TAU = np.ones((51, 2))

# Every public call: (function of keyword arguments, valid arguments). Positional-only calls
# get their arguments in order.
CALLS: dict[str, tuple[Callable[..., Any], dict[str, Any]]] = {
    "PlanarArm": (
        lambda **a: phri.PlanarArm(**a),
        {
            "lengths": [0.5, 0.4],
            "masses": [8.0, 3.0],
            "com": [0.25, 0.2],
            "inertias": [0.1, 0.04],
            "gravity": 9.81,
        },
    ),
    "PlanarArm.uniform_rods": (
        lambda **a: phri.PlanarArm.uniform_rods(**a),
        {"lengths": [0.5, 0.4], "masses": [8.0, 3.0], "gravity": 9.81},
    ),
    "mass_matrix": (lambda **a: GARM.mass_matrix(**a), {"q": [0.1, 0.2]}),
    "coriolis_matrix": (
        lambda **a: GARM.coriolis_matrix(**a),
        {"q": [0.1, 0.2], "qd": [0.3, -0.4]},
    ),
    "gravity_torque": (lambda **a: GARM.gravity_torque(**a), {"q": [0.1, 0.2]}),
    "inverse_dynamics": (
        lambda **a: GARM.inverse_dynamics(**a),
        {"q": [0.1, 0.2], "qd": [0.3, -0.4], "qdd": [1.0, -2.0]},
    ),
    "forward_dynamics": (
        lambda **a: GARM.forward_dynamics(**a),
        {"q": [0.1, 0.2], "qd": [0.3, -0.4], "tau": [1.0, -2.0]},
    ),
    "joint_positions": (lambda **a: GARM.joint_positions(**a), {"q": [0.1, 0.2]}),
    "point_jacobian": (
        lambda **a: GARM.point_jacobian(**a),
        {"q": [0.1, 0.2], "link": 1, "distance": 0.2},
    ),
    "contact_torque": (
        lambda **a: GARM.contact_torque(**a),
        {"q": [0.1, 0.2], "link": 1, "distance": 0.2, "force": [1.0, 2.0]},
    ),
    "kinetic_energy": (lambda **a: GARM.kinetic_energy(**a), {"q": [0.1, 0.2], "qd": [0.3, -0.4]}),
    "potential_energy": (lambda **a: GARM.potential_energy(**a), {"q": [0.1, 0.2]}),
    "Plant": (lambda **a: phri.Plant(ARM, **a), {"dt": 0.001}),
    "Plant.set_state": (
        lambda **a: (p := fresh_plant(), p.set_state(**a), p)[2],
        {"q": [0.1, 0.2], "qd": [0.0, 0.0]},
    ),
    "Plant.step": (
        lambda **a: (p := fresh_plant(), p.step(**a), p)[2],
        {"tau": [1.0, -1.0], "force": [1.0, 2.0], "link": 1, "distance": 0.2},
    ),
    "Plant.run": (
        lambda **a: fresh_plant().run(**a),
        {"tau": np.zeros((3, 2)), "forces": np.ones((3, 2)), "link": 1, "distance": 0.2},
    ),
    "MomentumObserver": (
        lambda **a: phri.MomentumObserver(ARM, **a).update([0.1, 0.2], [0.3, 0.1], [1.0, 2.0]),
        {"gain": 50.0, "dt": 0.001},
    ),
    "MomentumObserver.update": (
        lambda **a: (
            o := phri.MomentumObserver(GARM, 50.0),
            o.reset([0, 0], [0, 0]),
            o.update(**a),
        )[2],
        {"q": [0.1, 0.2], "qd": [0.3, 0.1], "tau": [1.0, 2.0]},
    ),
    "error_residual": (
        lambda **a: phri.error_residual(ARM, **a),
        {
            "q": [0.1, 0.2],
            "qd": [0.0, 0.1],
            "q_ref": [0.0, 0.0],
            "qd_ref": [0.0, 0.0],
            "kp": 100.0,
            "kd": 20.0,
        },
    ),
    "replay_observer": (
        lambda **a: phri.replay_observer(ARM, **a),
        {"q": _Q, "qd": _QD, "tau": _TAU, "gain": 50.0, "dt": 0.001},
    ),
    "CollisionDetector": (
        lambda **a: phri.CollisionDetector(**a).update([1.0, 2.0]),
        {"threshold": 1.5, "release": 1.0, "norm_threshold": 3.0, "norm_release": 2.0, "dt": 0.001},
    ),
    "CollisionDetector.update": (
        lambda **a: phri.CollisionDetector(1.0).update(**a),
        {"r": [0.5, 2.0]},
    ),
    "ComputedTorque": (
        lambda **a: phri.ComputedTorque(ARM, **a).torque([0.1, 0.2], [0.0, 0.1], [0.0, 0.0]),
        {"kp": 100.0, "kd": 20.0, "torque_limit": 10.0},
    ),
    "ComputedTorque.torque": (
        lambda **a: phri.ComputedTorque(GARM, 100.0, 20.0, 10.0).torque(**a),
        {
            "q": [0.1, 0.2],
            "qd": [0.0, 0.1],
            "q_d": [0.0, 0.0],
            "qd_d": [0.0, 0.0],
            "qdd_d": [0.0, 0.0],
        },
    ),
    "JointImpedance": (
        lambda **a: phri.JointImpedance(ARM, **a).torque([0.1, 0.2], [0.0, 0.1], [0.0, 0.0]),
        {"stiffness": 100.0, "damping": 20.0, "inertia": 1.0, "torque_limit": 10.0},
    ),
    "JointImpedance.torque": (
        lambda **a: phri.JointImpedance(GARM, 100.0, 20.0, None, 10.0).torque(**a),
        {
            "q": [0.1, 0.2],
            "qd": [0.0, 0.1],
            "q_d": [0.0, 0.0],
            "qd_d": [0.0, 0.0],
            "qdd_d": [0.0, 0.0],
            "tau_ext_hat": [1.0, 1.0],
        },
    ),
    "max_stable_kc": (
        lambda **a: phri.max_stable_kc(ARM, **a),
        {"observer_gain": 200.0, "dt": 0.001},
    ),
    "assigned_deflection": (
        lambda **a: phri.assigned_deflection(ARM, **a),
        {"q": [0.1, 0.2], "tau_ext": [1.0, -1.0], "kp": 100.0, "kc": 0.5},
    ),
    "ContactEstimator": (
        lambda **a: phri.ContactEstimator(ARM, **a).update([0.1, 0.2], [1.0, 2.0], 1),
        {
            "method": "adaptive",
            "gain": 50.0,
            "dt": 0.001,
            "min_force": 1.0,
            "initial_distance": 0.2,
        },
    ),
    "ContactEstimator.update": (
        lambda **a: estimator().update(**a),
        {"q": [0.1, 0.2], "r": [1.0, 2.0], "link": 1},
    ),
    "Controller": (
        lambda **a: fresh_controller(**a),
        {
            "dt": 0.001,
            "kp": 100.0,
            "kd": 20.0,
            "observer_gain": 50.0,
            "threshold": 2.0,
            "kc": 0.5,
            "torque_limit": 10.0,
            "estimator_gain": 50.0,
            "min_force": 1.0,
            "contact_threshold": 1.0,
            "threshold_velocity_gain": 0.1,
            "bias_window": 0.0,
            "reflex_duration": 0.1,
        },
    ),
    "Controller.step": (
        lambda **a: (c := fresh_controller(residual="momentum", torque_limit=10.0), c.step(**a), c)[
            2
        ],
        {"q": [0.1, 0.2], "qd": [0.0, 0.1], "tau_applied": [1.0, 1.0]},
    ),
    "Controller.set_reference": (
        lambda **a: (c := fresh_controller(), c.set_reference(**a), c.step([0.1, 0.2], [0, 0]), c)[
            3
        ],
        {"q_d": [0.1, 0.2], "qd_d": [0.0, 0.0], "qdd_d": [0.0, 0.0]},
    ),
    "Controller.set_sinusoid": (
        lambda **a: (
            c := fresh_controller(),
            c.set_sinusoid(**a),
            [c.step([0.1, 0.2], [0, 0]) for _ in range(3)],
            c,
        )[3],
        {"offset": 0.1, "amplitude": 0.2, "frequency": 1.0, "phase": 0.0},
    ),
    "Controller.set_thresholds": (
        lambda **a: (c := fresh_controller(), c.set_thresholds(**a), c.step([0.1, 0.2], [0, 0]), c)[
            3
        ],
        {"threshold": 2.0, "release": 1.0, "norm_threshold": 3.0, "norm_release": 2.0},
    ),
    "simulate": (
        lambda **a: phri.simulate(fresh_controller(), fresh_plant(), **a),
        {"steps": 20, "force": [1.0, 2.0], "link": 1, "distance": 0.2, "t_on": 0.0, "t_off": 0.01},
    ),
    "JointFriction": (
        lambda **a: phri.JointFriction(**a).torque([0.1, -0.2]),
        {
            "viscous": 0.1,
            "coulomb": 0.2,
            "static": 0.3,
            "stribeck_velocity": 0.05,
            "smoothing_velocity": 0.01,
            "n": 2,
        },
    ),
    "JointFriction.torque": (
        lambda **a: phri.JointFriction(viscous=0.1, coulomb=0.2, n=2).torque(**a),
        {"qd": [0.1, -0.2]},
    ),
    "base_parameters": (lambda **a: phri.base_parameters(**a), {"arm": GARM}),
    "zero_phase_velocity": (
        lambda **a: phri.zero_phase_velocity(**a),
        {"t": _T, "q": _Q, "cutoff_hz": 10.0, "filter_order": 2},
    ),
    "fourier_trajectory": (
        lambda **a: phri.fourier_trajectory(ARM, **a),
        {
            "position_limits": (-1.0, 1.0),
            "velocity_limits": 1.0,
            "acceleration_limits": 5.0,
            "base_frequency": 0.5,
            "harmonics": 2,
            "periods": 1,
            "dt": 0.01,
            "candidates": 2,
            "seed": 0,
        },
    ),
}


@pytest.mark.filterwarnings("ignore::numpy.exceptions.ComplexWarning")
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("call", list(CALLS))
@given(data=st.data())
def test_extreme_input_gives_finite_success_or_phri_error(call, data):
    fn, valid = CALLS[call]
    args = draw_arguments(data, valid)
    try:
        result = fn(**args)
    except phri.PhriError:
        return
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as e:  # pyo3's PanicException is a BaseException
        raise AssertionError(f"{call}({args!r}) raised {type(e).__name__}: {e}") from e
    check_finite(result, call)


STEP_INPUT = st.lists(
    st.one_of(st.sampled_from(EXTREME_FLOATS), st.floats(-10, 10)), min_size=2, max_size=2
)


@pytest.mark.parametrize("residual", ["error", "momentum"])
@pytest.mark.parametrize("reaction", ["none", "strategy", "impedance", "reflex"])
@given(ticks=st.lists(st.tuples(STEP_INPUT, STEP_INPUT), min_size=1, max_size=6))
def test_a_controller_stepped_with_extreme_states_commands_a_finite_torque(
    residual, reaction, ticks
):
    c = fresh_controller(residual=residual, reaction=reaction, torque_limit=[10.0, 5.0])
    reasons = phri.Controller.estimate_reasons()
    for q, qd in ticks:
        try:
            tau = c.step(q, qd)
        except phri.PhriError:
            continue
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= [10.0, 5.0]), (q, qd, tau)
        e = c.estimate
        check_finite(e, "estimate")
        row = c.state_row()
        status = int(row[c.state_layout.index("est_status")])
        if e.valid:
            assert reasons[status].startswith("ok")
    # and it recovers: finite ordinary input after a fault gives a finite, valid tick
    tau = c.step([0.1, 0.2], [0.0, 0.0])
    assert np.all(np.isfinite(tau))


@given(ticks=st.lists(st.tuples(STEP_INPUT, STEP_INPUT), min_size=1, max_size=6))
def test_an_estimator_never_reports_a_non_finite_estimate(ticks):
    est = phri.ContactEstimator(ARM)
    for q, r in ticks:
        try:
            e = est.update(q, r, 1)
        except phri.PhriError:
            continue
        check_finite(e, "estimate")
