"""A (T, n) log reads the same whatever its memory order: C-ordered, Fortran-ordered (as
``np.asfortranarray`` or a transposed array gives) or a strided view."""

from __future__ import annotations

import numpy as np
import phri
import pytest

ARM = phri.PlanarArm.default()
DT = 1e-3


def _signals(ticks: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(7)
    t = np.arange(ticks)[:, None] * DT
    q = np.hstack([0.4 * np.sin(2.0 * t), 1.1 + 0.3 * np.cos(3.0 * t)])
    qd = np.hstack([0.8 * np.cos(2.0 * t), -0.9 * np.sin(3.0 * t)])
    tau = rng.normal(0.0, 2.0, size=(ticks, 2))
    return q, qd, tau


def _orders(a: np.ndarray) -> dict[str, np.ndarray]:
    wide = np.zeros((a.shape[0], 2 * a.shape[1]))
    wide[:, ::2] = a
    return {"fortran": np.asfortranarray(a), "strided": wide[:, ::2]}


@pytest.mark.parametrize("order", ["fortran", "strided"])
def test_replayed_observer_and_generator_do_not_depend_on_memory_order(order: str) -> None:
    q, qd, tau = _signals()
    assert not np.asfortranarray(q).flags.c_contiguous  # the case under test is real
    ref_obs = phri.replay_observer(ARM, q, qd, tau, 50.0, DT)
    ref_dob = phri.replay_residual(ARM, "dob", q, qd, tau, DT)
    assert np.ptp(ref_obs) > 0.1  # a residual that moves: a transposed read would differ
    oq, oqd, otau = (_orders(a)[order] for a in (q, qd, tau))
    np.testing.assert_array_equal(phri.replay_observer(ARM, oq, oqd, otau, 50.0, DT), ref_obs)
    np.testing.assert_array_equal(phri.replay_residual(ARM, "dob", oq, oqd, otau, DT), ref_dob)


@pytest.mark.parametrize("order", ["fortran", "strided"])
def test_offline_detection_does_not_depend_on_memory_order(order: str) -> None:
    _, _, tau = _signals()
    ref = phri.CollisionDetector([2.5, 2.5]).run(tau)
    got = phri.CollisionDetector([2.5, 2.5]).run(_orders(tau)[order])
    assert ref[0].any()  # some detections to compare
    np.testing.assert_array_equal(got[0], ref[0])
    np.testing.assert_array_equal(got[1], ref[1])
