"""Contact force and point from an exact tau_ext (docs/contact-estimation.md), through the Python
binding.

tau_ext is built here from the arm's own point Jacobian (J[:2]ᵀ F); the estimator must invert
it. Hypothesis draws arms, states, links, points and forces; ill-conditioned draws are skipped
with `assume` on the conditioning of the very system the estimator solves.
"""

from __future__ import annotations

import math

import numpy as np
import phri
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from strategies import arms, floats_in, forces, positions


def link_axes(q: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    th = float(np.sum(q[: k + 1]))
    return np.array([math.cos(th), math.sin(th)]), np.array([-math.sin(th), math.cos(th)])


def wrench_matrix(arm: phri.PlanarArm, q: np.ndarray, k: int) -> np.ndarray:
    """Columns: joint torques of a unit Fx, Fy and moment at joint k (the estimator's system)."""
    jac = arm.point_jacobian(q, k, 0.0)[:, : k + 1]
    return jac.T


@st.composite
def contact_cases(draw, min_link: int):
    arm = draw(arms(min_link + 1, 6))
    q = draw(positions(arm.n))
    link = draw(st.integers(min_link, arm.n - 1))
    length = float(arm.lengths[link])
    d = draw(floats_in(0.05 * length, 0.95 * length))
    force = draw(forces(50.0))
    assume(np.linalg.norm(force) > 1.0)
    return arm, q, link, d, force


@settings(max_examples=100)
@given(contact_cases(min_link=2))
def test_k_at_least_2_recovers_any_force_and_the_point(worst, case):
    arm, q, link, d, force = case
    a = wrench_matrix(arm, q, link)
    s = np.linalg.svd(a, compute_uv=False)
    assume(s[-1] > 1e-3 * s[0])
    x, _ = link_axes(q, link)
    y = x @ np.array([[0, 1], [-1, 0]])  # +90°
    assume(abs(force @ y) > 1e-2 * np.linalg.norm(force))  # not along the link
    tau = arm.contact_torque(q, link, d, force)
    est = phri.ContactEstimator(arm, "direct", min_force=0.0).update(q, tau, link)
    assert est.valid, est.reason
    ferr = np.abs(est.force - force).max() / np.linalg.norm(force)
    derr = abs(est.distance - d) / float(arm.lengths[link])
    worst("python: estimator k>=2 force error (rel)", ferr)
    worst("python: estimator k>=2 distance error (rel to link)", derr)
    cond = s[0] / s[-1]
    assert ferr < 1e-8 * max(1.0, cond / 100)
    assert derr < 1e-8 * max(1.0, cond / 100) * np.linalg.norm(force) / abs(force @ y)


@settings(max_examples=100)
@given(contact_cases(min_link=1), st.floats(-1.0, 1.0))
def test_k_1_recovers_a_normal_force_and_the_point(worst, case, sign):
    arm, q, _, d, _ = case
    link = 1
    d = min(d, float(arm.lengths[1]) * 0.95)
    assume(abs(math.cos(q[1])) > 0.05)  # the 2×2 system: det ∝ l0 cos q1
    assume(abs(sign) > 0.05)
    _, y = link_axes(q, link)
    fn = 20.0 * sign
    tau = arm.contact_torque(q, link, d, fn * y)
    est = phri.ContactEstimator(arm, "direct", min_force=0.0).update(q, tau, link)
    assert est.valid, est.reason
    worst("python: estimator k=1 normal force error (N)", abs(est.normal_force - fn))
    worst("python: estimator k=1 distance error (m)", abs(est.distance - d))
    scale = 1.0 / abs(math.cos(q[1]))
    assert abs(est.normal_force - fn) < 1e-8 * abs(fn) * scale
    assert abs(est.distance - d) < 1e-8 * scale


@given(arms(1, 4), st.data())
def test_k_0_is_torque_only_and_every_output_is_finite(arm, data):
    q = data.draw(positions(arm.n))
    r = data.draw(st.lists(st.floats(-1e3, 1e3), min_size=arm.n, max_size=arm.n))
    est = phri.ContactEstimator(arm, "adaptive")
    for link in range(arm.n):
        e = est.update(q, r, link)
        values = [*e.force, *e.point, e.normal_force, e.distance, e.moment]
        assert all(math.isfinite(v) for v in values), (link, values)
        assert 0.0 <= e.distance <= float(arm.lengths[link])
        if link == 0:
            assert not e.valid and e.status == "torque_only"


def test_the_k1_singularity_is_flagged_with_finite_outputs():
    arm = phri.PlanarArm.default()
    q = np.array([0.3, math.pi / 2])
    tau = arm.contact_torque(q, 1, 0.3, [5.0, 1.0])
    e = phri.ContactEstimator(arm, "direct").update(q, tau, 1)
    assert not e.valid and e.status == "singular"
    assert all(math.isfinite(v) for v in (*e.force, e.distance, e.moment, e.normal_force))


def test_adaptive_point_converges_from_the_wrong_end(worst):
    """|d̂ − d| < 1 mm within 1 s at gain 10, starting at the far end of the link."""
    arm = phri.PlanarArm.default()
    q = np.array([0.0, 0.6])
    d = 0.35
    tau = arm.contact_torque(q, 1, d, 12.0 * link_axes(q, 1)[1])
    est = phri.ContactEstimator(arm, "adaptive", gain=10.0, dt=1e-3, initial_distance=0.0)
    err = []
    for _ in range(1000):
        err.append(abs(est.update(q, tau, 1).distance - d))
    worst("python: adaptive point error after 1 s (m)", err[-1])
    assert err[0] > 0.3 and err[-1] < 1e-3
    # The moment at the estimated point vanishes as it converges.
    assert abs(est.estimate.moment) < 12.0 * 1e-3


def test_below_min_force_holds_the_point():
    arm = phri.PlanarArm.default()
    q = np.array([0.0, 0.6])
    tau = arm.contact_torque(q, 1, 0.3, 0.2 * link_axes(q, 1)[1])
    e = phri.ContactEstimator(arm, "adaptive", min_force=0.5).update(q, tau, 1)
    assert not e.valid and e.status == "below_min_force"
    none = phri.ContactEstimator(arm).update(q, tau, None)
    assert none.link is None and none.status == "no_contact"
