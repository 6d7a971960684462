"""Hypothesis strategies for phri's tests: arms, states, link points, forces, and junk inputs.

Every strategy returns numpy float64 arrays (or plain ints/floats for scalars) in SI units.
Parameter ranges are physical but wide (masses over two decades, inertias over three), and
stay away from values that make the mass matrix so ill-conditioned that a test's tolerance
would have to depend on the draw.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import phri
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

MAX_N = 8

LENGTH_RANGE = (0.1, 1.0)  # m
MASS_RANGE = (0.1, 10.0)  # kg
INERTIA_RANGE = (1e-3, 1.0)  # kg·m² about the centre of mass
GRAVITY_RANGE = (0.5, 20.0)  # m/s², when gravity is on


def floats_in(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Finite floats in the closed interval [lo, hi]."""
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def vectors(n: int, lo: float, hi: float) -> st.SearchStrategy[np.ndarray]:
    """Float64 vectors of length ``n`` with every element in [lo, hi]."""
    return hnp.arrays(np.float64, n, elements=floats_in(lo, hi))


def gravities(gravity: bool | None) -> st.SearchStrategy[float]:
    """``True``: a non-zero g0; ``False``: 0 (horizontal plane); ``None``: either."""
    on = floats_in(*GRAVITY_RANGE)
    if gravity is None:
        return st.one_of(st.just(0.0), on)
    return on if gravity else st.just(0.0)


@st.composite
def arm_parameters(
    draw: st.DrawFn, min_n: int = 1, max_n: int = MAX_N, gravity: bool | None = None
) -> dict[str, Any]:
    """Keyword arguments of a valid ``phri.PlanarArm``: com is drawn as a fraction of the length,
    so it covers both ends of [0, l] (0 and l themselves included)."""
    n = draw(st.integers(min_n, max_n))
    lengths = draw(vectors(n, *LENGTH_RANGE))
    fraction = draw(vectors(n, 0.0, 1.0))
    return {
        "lengths": lengths,
        "masses": draw(vectors(n, *MASS_RANGE)),
        "com": fraction * lengths,  # fraction <= 1 and rounding is monotone: com <= l
        "inertias": draw(vectors(n, *INERTIA_RANGE)),
        "gravity": draw(gravities(gravity)),
    }


def arms(
    min_n: int = 1, max_n: int = MAX_N, gravity: bool | None = None
) -> st.SearchStrategy[phri.PlanarArm]:
    """Valid arms of ``min_n..=max_n`` links (see :func:`gravities` for ``gravity``)."""
    return arm_parameters(min_n, max_n, gravity).map(lambda p: phri.PlanarArm(**p))


def joint_vectors(n: int, bound: float) -> st.SearchStrategy[np.ndarray]:
    """Length-n vectors with every element in [−bound, bound]."""
    return vectors(n, -bound, bound)


def positions(n: int) -> st.SearchStrategy[np.ndarray]:
    """Joint positions q (rad): a full turn of every joint."""
    return joint_vectors(n, math.pi)


def velocities(n: int) -> st.SearchStrategy[np.ndarray]:
    """Joint velocities qd (rad/s)."""
    return joint_vectors(n, 3.0)


def accelerations(n: int) -> st.SearchStrategy[np.ndarray]:
    """Joint accelerations qdd (rad/s²)."""
    return joint_vectors(n, 10.0)


def states(n: int) -> st.SearchStrategy[tuple[np.ndarray, np.ndarray]]:
    """A state (q, qd) of an arm of n links."""
    return st.tuples(positions(n), velocities(n))


@st.composite
def arm_states(
    draw: st.DrawFn, min_n: int = 1, max_n: int = MAX_N, gravity: bool | None = None
) -> tuple[phri.PlanarArm, np.ndarray, np.ndarray]:
    """An arm together with a state (q, qd) of matching length."""
    arm = draw(arms(min_n, max_n, gravity))
    q, qd = draw(states(arm.n))
    return arm, q, qd


def links(n: int) -> st.SearchStrategy[int]:
    """A valid 0-based link index of an arm of n links."""
    return st.integers(0, n - 1)


@st.composite
def points_on_link(draw: st.DrawFn, arm: phri.PlanarArm) -> tuple[int, float]:
    """``(link, distance)``: a point on the arm, distance in [0, l_link] (both ends included)."""
    link = draw(links(arm.n))
    length = float(arm.lengths[link])
    distance = draw(st.one_of(st.just(0.0), st.just(length), floats_in(0.0, length)))
    return link, distance


def forces(max_component: float = 100.0) -> st.SearchStrategy[np.ndarray]:
    """Base-frame planar forces (Fx, Fy) in N."""
    return vectors(2, -max_component, max_component)


# -------------------------------------------------------------------------------------------
# Junk: anything a caller might pass by mistake. Used to check that every bad input raises a
# phri.PhriError (never TypeError, never a panic).
# -------------------------------------------------------------------------------------------

special_floats = st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1e308, 5e-324])

scalars = st.one_of(
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    special_floats,
    st.booleans(),
    st.complex_numbers(max_magnitude=10.0),
)

numpy_arrays: st.SearchStrategy[np.ndarray] = hnp.arrays(
    dtype=st.sampled_from([np.dtype(t) for t in ("f8", "f4", "i8", "i1", "u1", "?", "c16", "U3")]),
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4),
)

object_arrays = hnp.arrays(
    dtype=np.dtype("O"),
    shape=hnp.array_shapes(min_dims=1, max_dims=2, min_side=0, max_side=3),
    elements=st.one_of(st.none(), st.floats(), st.text(max_size=2), st.lists(st.floats())),
)


def _junk() -> st.SearchStrategy[object]:
    leaves = st.one_of(st.none(), scalars, st.text(max_size=3), st.binary(max_size=3))
    nested = st.recursive(
        leaves,
        lambda inner: st.one_of(
            st.lists(inner, max_size=4), st.tuples(inner, inner), st.dictionaries(st.text(), inner)
        ),
        max_leaves=10,
    )
    float_lists = st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=10)
    return st.one_of(
        leaves,
        nested,
        float_lists,
        float_lists.map(tuple),
        numpy_arrays,
        object_arrays,
        st.builds(object),
        st.just(np.float64(math.nan)),
        st.just(np.int64(1)),
        st.just(np.array(1.0)),
        st.just(range(2)),
    )


_JUNK = _junk()


def junk() -> st.SearchStrategy[object]:
    """Arbitrary values of arbitrary types and shapes (some of them valid by accident)."""
    return _JUNK


def maybe_valid(valid: st.SearchStrategy[object]) -> st.SearchStrategy[object]:
    """Mostly valid values with junk mixed in: so that a call gets past its first argument's
    checks often enough to exercise the later ones."""
    return st.one_of(valid, valid, _JUNK)
