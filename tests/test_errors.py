"""Bad input: every public function and method refuses it with a `phri.PhriError` (a ValueError)
whose subclass says what kind of mistake it is and whose message names the argument
(docs/conventions.md):

- `ShapeError`: a wrong length or shape (`q: expected 2 values, got 3`);
- `DomainError`: NaN/inf, a value that must be positive, outside its range, a bad link index;
- `PhriError` itself: the wrong kind of object (a string, a bool as a link, ...).

Table-driven: every call is described once (its argument names and a valid value for each), and
each class of mistake is put into every argument it applies to. The last test throws random
objects at every call and accepts only success or a PhriError.

"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import phri
import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import junk, maybe_valid

ARM = phri.PlanarArm.default()  # n = 2, l = (0.5, 0.4)


def new_plant() -> phri.Plant:
    plant = phri.Plant(ARM)
    plant.set_state([0.1, 0.2], [0.3, -0.4])
    return plant


# A call: the function, then its arguments in order with a valid value for each.
Call = tuple[Callable[..., object], dict[str, object]]

CALLS: dict[str, Call] = {
    "PlanarArm": (
        phri.PlanarArm,
        {
            "lengths": [0.5, 0.4],
            "masses": [8.0, 3.0],
            "com": [0.25, 0.2],
            "inertias": [0.1, 0.04],
            "gravity": 9.81,
        },
    ),
    "PlanarArm.uniform_rods": (
        phri.PlanarArm.uniform_rods,
        {"lengths": [0.5, 0.4], "masses": [8.0, 3.0], "gravity": 9.81},
    ),
    "PlanarArm.mass_matrix": (ARM.mass_matrix, {"q": [0.1, 0.2]}),
    "PlanarArm.coriolis_matrix": (ARM.coriolis_matrix, {"q": [0.1, 0.2], "qd": [0.3, -0.4]}),
    "PlanarArm.gravity_torque": (ARM.gravity_torque, {"q": [0.1, 0.2]}),
    "PlanarArm.inverse_dynamics": (
        ARM.inverse_dynamics,
        {"q": [0.1, 0.2], "qd": [0.3, -0.4], "qdd": [1.0, -2.0]},
    ),
    "PlanarArm.forward_dynamics": (
        ARM.forward_dynamics,
        {"q": [0.1, 0.2], "qd": [0.3, -0.4], "tau": [1.0, -2.0]},
    ),
    "PlanarArm.joint_positions": (ARM.joint_positions, {"q": [0.1, 0.2]}),
    "PlanarArm.point_jacobian": (
        ARM.point_jacobian,
        {"q": [0.1, 0.2], "link": 1, "distance": 0.2},
    ),
    "PlanarArm.contact_torque": (
        ARM.contact_torque,
        {"q": [0.1, 0.2], "link": 1, "distance": 0.2, "force": [1.0, 2.0]},
    ),
    "PlanarArm.kinetic_energy": (ARM.kinetic_energy, {"q": [0.1, 0.2], "qd": [0.3, -0.4]}),
    "PlanarArm.potential_energy": (ARM.potential_energy, {"q": [0.1, 0.2]}),
    "Plant": (phri.Plant, {"arm": ARM, "dt": 0.001}),
    "Plant.set_state": (lambda *a: new_plant().set_state(*a), {"q": [0.1, 0.2], "qd": [0.0, 0.0]}),
    "Plant.step": (
        lambda *a: new_plant().step(*a),
        {"tau": [1.0, -1.0], "force": [1.0, 2.0], "link": 1, "distance": 0.2},
    ),
    "Plant.run": (
        lambda *a: new_plant().run(*a),
        {"tau": np.zeros((3, 2)), "forces": np.ones((3, 2)), "link": 1, "distance": 0.2},
    ),
}

VECTORS = ("q", "qd", "qdd", "tau", "force", "lengths", "masses", "com", "inertias")
SCALARS = ("distance", "gravity", "dt")


def args_of(call: str) -> dict[str, object]:
    return dict(CALLS[call][1])


def invoke(call: str, **changes: object) -> object:
    fn, valid = CALLS[call]
    args = dict(valid, **changes)
    return fn(*args.values())


def raises_named(exc: type[BaseException], message: str, call: str, **changes: object):
    """Asserts that the call raises exactly `exc` (or a subclass) with exactly `message`."""
    with pytest.raises(exc) as info:
        invoke(call, **changes)
    assert str(info.value) == message
    return info.value


def params_for(names: tuple[str, ...], exclude: tuple[tuple[str, str], ...] = ()):
    """(call, arg) for every call argument whose name is in `names`."""
    return [
        pytest.param(call, arg, id=f"{call}:{arg}")
        for call, (_, valid) in CALLS.items()
        for arg, value in valid.items()
        if arg in names and (call, arg) not in exclude and np.ndim(value) == 1  # type: ignore[arg-type]
    ]


def rust_float(x: float) -> str:
    """How the core prints a float in a message (Rust `{:?}`)."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(float(x))


CONTAINERS = {"list": list, "tuple": tuple, "ndarray": np.array}


# ---------------------------------------------------------------------------------------------
# The exception tree
# ---------------------------------------------------------------------------------------------


def test_exception_tree():
    assert issubclass(phri.PhriError, ValueError)
    for sub in (phri.ShapeError, phri.DomainError, phri.StabilityError, phri.SingularityError):
        assert issubclass(sub, phri.PhriError)
        assert sub is getattr(phri._core, sub.__name__)
    assert not issubclass(phri.ShapeError, phri.DomainError)
    assert not issubclass(phri.DomainError, phri.ShapeError)


# ---------------------------------------------------------------------------------------------
# NaN and infinity
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("container", list(CONTAINERS))
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize(("call", "arg"), params_for(VECTORS))
def test_non_finite_vector_element(call, arg, bad, container):
    value = list(args_of(call)[arg])
    value[1] = bad
    expected = f"{arg}[1]: must be finite, got {rust_float(bad)}"
    raises_named(phri.DomainError, expected, call, **{arg: CONTAINERS[container](value)})


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize(
    ("call", "arg"),
    [
        pytest.param(call, arg, id=f"{call}:{arg}")
        for call, (_, valid) in CALLS.items()
        for arg in valid
        if arg in SCALARS
    ],
)
def test_non_finite_scalar(call, arg, bad):
    expected = f"{arg}: must be finite, got {rust_float(bad)}"
    raises_named(phri.DomainError, expected, call, **{arg: bad})
    raises_named(phri.DomainError, expected, call, **{arg: np.float64(bad)})


@pytest.mark.parametrize("arg", ["tau", "forces"])
def test_non_finite_in_a_log(arg):
    log = np.zeros((3, 2)) if arg == "tau" else np.ones((3, 2))
    log[2, 1] = math.nan
    # The message names the row and the column of the T×m log.
    with pytest.raises(phri.DomainError, match=rf"^{arg}\[2, 1\]: must be finite, got NaN$"):
        invoke("Plant.run", **{arg: log})


# ---------------------------------------------------------------------------------------------
# Lengths and shapes
# ---------------------------------------------------------------------------------------------

# For the constructor `lengths` defines n: a wrong length of it is reported on the next argument.
CONSTRUCTOR_LENGTHS = (("PlanarArm", "lengths"), ("PlanarArm.uniform_rods", "lengths"))


@pytest.mark.parametrize("container", list(CONTAINERS))
@pytest.mark.parametrize("length", [0, 1, 3, 70])
@pytest.mark.parametrize(("call", "arg"), params_for(VECTORS, exclude=CONSTRUCTOR_LENGTHS))
def test_wrong_length(call, arg, length, container):
    expected_len = len(args_of(call)[arg])
    value = CONTAINERS[container]([0.1] * length)
    expected = f"{arg}: expected {expected_len} values, got {length}"
    raises_named(phri.ShapeError, expected, call, **{arg: value})


@pytest.mark.parametrize(("call", "arg"), params_for(VECTORS, exclude=CONSTRUCTOR_LENGTHS))
def test_scalar_where_a_vector_is_expected(call, arg):
    expected = f"{arg}: expected {len(args_of(call)[arg])} values, got 1"
    raises_named(phri.ShapeError, expected, call, **{arg: 0.1})
    raises_named(phri.ShapeError, expected, call, **{arg: np.float64(0.1)})


TWO_D = {
    "(1, n) list": lambda v: [list(v)],
    "(n, 1) list": lambda v: [[x] for x in v],
    "(n, n) list": lambda v: [list(v) for _ in v],
    "(n, 1) tuple": lambda v: tuple((x,) for x in v),
    "(1, n) array": lambda v: np.array([v]),
    "(n, 1) array": lambda v: np.array(v)[:, None],
    "(n, n, 1) array": lambda v: np.ones((len(v), len(v), 1)),
}


def two_d_params():
    out = []
    for p in params_for(VECTORS):
        call, arg = p.values
        for shape in TWO_D:
            out.append(pytest.param(call, arg, shape, id=f"{call}:{arg}:{shape}"))
    return out


@pytest.mark.parametrize(("call", "arg", "shape"), two_d_params())
def test_two_d_where_one_d_is_expected(call, arg, shape):
    value = TWO_D[shape](args_of(call)[arg])
    try:
        invoke(call, **{arg: value})
    except phri.ShapeError as e:
        assert str(e).startswith(f"{arg}: expected "), str(e)
    except BaseException as e:
        raise AssertionError(f"{type(e).__name__}: {e}") from e
    else:
        raise AssertionError("accepted a 2-D argument")


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"tau": np.zeros(2)}, "tau: expected an array of shape (T, 2), got shape [2]"),
        ({"tau": np.zeros((3, 3))}, "tau: expected an array of shape (T, 2), got shape [3, 3]"),
        (
            {"tau": np.zeros((3, 2, 1))},
            "tau: expected an array of shape (T, 2), got shape [3, 2, 1]",
        ),
        ({"forces": np.zeros((2, 2))}, "forces: expected 3 rows (one per torque row), got 2"),
        (
            {"forces": np.zeros((3, 3))},
            "forces: expected an array of shape (T, 2), got shape [3, 3]",
        ),
        ({"forces": np.zeros(2)}, "forces: expected an array of shape (T, 2), got shape [2]"),
    ],
    ids=["tau 1-D", "tau 3 columns", "tau 3-D", "forces rows", "forces 3 columns", "forces 1-D"],
)
def test_run_log_shapes(changes, message):
    raises_named(phri.ShapeError, message, "Plant.run", **changes)


@pytest.mark.parametrize("call", ["PlanarArm", "PlanarArm.uniform_rods"])
def test_empty_arm_is_a_shape_error(call):
    empty = {k: [] for k in args_of(call) if k != "gravity"}
    with pytest.raises(phri.PhriError) as info:
        invoke(call, **empty)
    assert str(info.value) == "lengths: expected at least 1 link, got 0"
    assert isinstance(info.value, phri.ShapeError), type(info.value).__name__


# ---------------------------------------------------------------------------------------------
# The wrong kind of object
# ---------------------------------------------------------------------------------------------


def _ident(value: object) -> str:
    """A test id that is the same in every process (a bare object's repr holds its address,
    and pytest-xdist's workers must collect the same ids)."""
    return "object()" if type(value) is object else repr(value)


@pytest.mark.parametrize(
    "value", ["ab", "", ["a", "b"], b"ab", {"q": 1}, {0.1, 0.2}, object()], ids=_ident
)
@pytest.mark.parametrize(("call", "arg"), params_for(VECTORS))
def test_not_numbers_where_a_vector_is_expected(call, arg, value):
    with pytest.raises(phri.PhriError) as info:
        invoke(call, **{arg: value})
    assert str(info.value).startswith(f"{arg}: expected an array of numbers, got "), info.value


def scalar_params():
    out = []
    for call, (_, valid) in CALLS.items():
        for arg in valid:
            if arg not in SCALARS:
                continue
            for value in ("0.2", "x", [0.2], np.array([0.2]), object(), None, 1j):
                if value is None and arg == "gravity":
                    continue  # gravity=None is the default (0)
                if value is None and call.startswith("Plant."):
                    continue  # None means "no force" in Plant.step/run (tested below)
                ident = f"{call}:{arg}:{type(value).__name__}:{_ident(value)}"
                out.append(pytest.param(call, arg, value, id=ident))
    return out


@pytest.mark.parametrize(("call", "arg", "value"), scalar_params())
def test_not_a_number_where_a_scalar_is_expected(call, arg, value):
    expected = f"{arg}: expected a number, got {type(value).__name__}"
    raises_named(phri.PhriError, expected, call, **{arg: value})


LINK_CALLS = [c for c, (_, valid) in CALLS.items() if "link" in valid]


@pytest.mark.parametrize("value", [True, False, np.bool_(True)], ids=repr)
@pytest.mark.parametrize("call", LINK_CALLS)
def test_bool_is_not_a_link(call, value):
    raises_named(phri.PhriError, "link: expected an integer link index, got bool", call, link=value)


@pytest.mark.parametrize(
    ("call", "value"),
    [
        pytest.param(call, value, id=f"{call}:{value!r}")
        for call in LINK_CALLS
        for value in (1.0, "1", [1], np.array([1]), None, 1j)
        # In Plant.step/run None means "no force" (tested below).
        if not (value is None and call.startswith("Plant."))
    ],
)
def test_link_must_be_an_integer(call, value):
    expected = f"link: expected an integer link index, got {type(value).__name__}"
    raises_named(phri.PhriError, expected, call, link=value)


@pytest.mark.parametrize("call", ["Plant.step", "Plant.run"])
@pytest.mark.parametrize("given_", ["force", "link", "distance", "force+link", "link+distance"])
def test_force_link_and_distance_come_together(call, given_):
    name = "force" if call == "Plant.step" else "forces"
    fn, valid = CALLS[call]
    keep = {name if g == "force" else g for g in given_.split("+")}
    args = [v if (k in keep or k == "tau") else None for k, v in valid.items()]
    with pytest.raises(phri.PhriError) as info:
        fn(*args)
    expected = f"{name}: give {name}, link and distance together (or none of them)"
    assert str(info.value) == expected


@pytest.mark.parametrize("value", [None, "arm", [0.5, 0.4], 2], ids=repr)
def test_plant_needs_an_arm(value):
    with pytest.raises(phri.PhriError) as info:
        invoke("Plant", arm=value)
    assert str(info.value).startswith("arm: ")


@pytest.mark.filterwarnings("ignore::numpy.exceptions.ComplexWarning")
@pytest.mark.parametrize(("call", "arg"), params_for(VECTORS))
def test_complex_arrays_are_refused(call, arg):
    value = np.array(args_of(call)[arg], dtype=complex) + 1j
    with pytest.raises(phri.PhriError, match=f"^{arg}: "):
        invoke(call, **{arg: value})


# ---------------------------------------------------------------------------------------------
# Values outside their domain
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [0.0, -0.0, -1.0, -1e-300])
@pytest.mark.parametrize(
    ("call", "arg"),
    [
        ("PlanarArm", "lengths"),
        ("PlanarArm", "masses"),
        ("PlanarArm", "inertias"),
        ("PlanarArm.uniform_rods", "lengths"),
        ("PlanarArm.uniform_rods", "masses"),
    ],
)
def test_non_positive_parameter(call, arg, bad):
    value = list(args_of(call)[arg])
    value[1] = bad
    expected = f"{arg}[1]: must be > 0, got {rust_float(bad)}"
    raises_named(phri.DomainError, expected, call, **{arg: value})


@pytest.mark.parametrize("arg", ["lengths", "masses", "inertias"])
def test_non_positive_parameter_of_a_single_link(arg):
    valid = {"lengths": [0.5], "masses": [1.0], "com": [0.2], "inertias": [0.1]}
    with pytest.raises(phri.DomainError) as info:
        phri.PlanarArm(**dict(valid, **{arg: [-2.0]}))
    assert str(info.value) == f"{arg}: must be > 0, got -2.0"


@pytest.mark.parametrize("bad", [0.0, -0.0, -1e-3, -math.inf])
def test_non_positive_dt(bad):
    message = "dt: must be finite, got -inf" if math.isinf(bad) else f"dt: must be > 0, got {bad!r}"
    raises_named(phri.DomainError, message, "Plant", dt=bad)


@pytest.mark.parametrize(
    ("index", "bad", "length"), [(0, -0.01, 0.5), (0, 0.51, 0.5), (1, 0.41, 0.4), (1, -1e-12, 0.4)]
)
def test_com_outside_the_link(index, bad, length):
    com = [0.25, 0.2]
    com[index] = bad
    expected = f"com[{index}]: must be in [0.0, {length}], got {bad!r}"
    raises_named(phri.DomainError, expected, "PlanarArm", com=com)


def test_com_at_either_end_of_the_link_is_valid():
    for com in ([0.0, 0.0], [0.5, 0.4], [0.0, 0.4]):
        assert np.array_equal(invoke("PlanarArm", com=com).com, com)


@pytest.mark.parametrize("link", [2, 3, 1000, -1, -2, np.int64(2), np.int32(-1)], ids=repr)
@pytest.mark.parametrize("call", LINK_CALLS)
def test_link_index_out_of_range(call, link):
    expected = f"link: expected a link index in 0..=1, got {int(link)}"
    raises_named(phri.DomainError, expected, call, link=link)


@pytest.mark.parametrize("link", [2**63, -(2**63) - 1, 10**30], ids=repr)
@pytest.mark.parametrize("call", LINK_CALLS)
def test_huge_link_index_is_out_of_range(call, link):
    with pytest.raises(phri.PhriError) as info:
        invoke(call, link=link)
    assert isinstance(info.value, phri.DomainError), str(info.value)


@pytest.mark.parametrize(
    ("link", "distance", "length"), [(1, 0.41, 0.4), (1, -0.01, 0.4), (0, 0.5000001, 0.5)]
)
@pytest.mark.parametrize("call", LINK_CALLS)
def test_distance_beyond_the_link(call, link, distance, length):
    expected = f"distance: must be in [0.0, {length}], got {distance!r}"
    raises_named(phri.DomainError, expected, call, link=link, distance=distance)


@pytest.mark.parametrize("call", LINK_CALLS)
def test_distance_at_either_end_of_the_link_is_valid(call):
    for link, distance in ((0, 0.0), (0, 0.5), (1, 0.0), (1, 0.4)):
        invoke(call, link=link, distance=distance)


# ---------------------------------------------------------------------------------------------
# Results that overflow
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "magnitude",
    [
        1e50,
        1e300,
    ],
)
@pytest.mark.parametrize("call", ["Plant.step", "Plant.run"])
def test_a_torque_too_large_for_dt_is_refused_naming_tau(call, magnitude):
    row = [magnitude, -magnitude]
    tau = row if call == "Plant.step" else np.tile(row, (3, 1))
    with pytest.raises(phri.PhriError) as info:
        invoke(call, tau=tau)
    # Plant.run names the row too: tau[0]: ...
    assert str(info.value).startswith("tau: " if call == "Plant.step" else "tau[0]: "), str(
        info.value
    )


# ---------------------------------------------------------------------------------------------
# Anything at all: only success or a PhriError may come out
# ---------------------------------------------------------------------------------------------


def fuzz_params():
    out = []
    for call in CALLS:
        out.append(pytest.param(call, id=call))
    return out


def arguments(call: str) -> st.SearchStrategy[tuple]:
    """Every argument of `call` either valid or junk, independently."""
    return st.tuples(*(maybe_valid(st.just(v)) for v in CALLS[call][1].values()))


@pytest.mark.filterwarnings("ignore::numpy.exceptions.ComplexWarning")
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("call", fuzz_params())
@given(data=st.data())
def test_any_input_gives_success_or_phri_error(call, data):
    fn = CALLS[call][0]
    args = data.draw(arguments(call), label="args")
    try:
        fn(*args)
    except phri.PhriError:
        pass
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as e:  # pyo3's PanicException is a BaseException
        raise AssertionError(f"{call}{args!r} raised {type(e).__name__}: {e}") from e


@given(other=junk())
def test_equality_with_anything_is_a_bool(other):
    assert (ARM == other) is False
    assert (ARM != other) is True
