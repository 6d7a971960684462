"""The reaction filter of the momentum-residual strategy and the normalised adaptive law: their
options, refusals and stability bound (docs/reaction.md, docs/contact-estimation.md)."""

from __future__ import annotations

import math

import numpy as np
import phri
import pytest
from phri import PhriError

ARM = phri.PlanarArm.default()


def test_defaults_and_settings():
    ctl = phri.Controller(ARM, residual="momentum", reaction="strategy")
    assert ctl.settings["reaction_filter"] == 20.0
    assert ctl.settings["estimator_law"] == "ratio"  # the paper's eq. 23 by default
    assert list(ctl.kc) == [5.0, 5.0]  # the paper's K_C, stable with the filter
    # Without the filter the default K_C is 80 % of the unfiltered bound.
    ctl0 = phri.Controller(ARM, residual="momentum", reaction="strategy", reaction_filter=0.0)
    assert ctl0.kc[0] == pytest.approx(0.8 * phri.max_stable_kc(ARM), rel=1e-12)
    assert ctl0.reaction_estimate is None
    assert phri.Controller(ARM, reaction="strategy").reaction_estimate is None


def test_filtered_bound_matches_its_formula():
    """(2 − κ)(2 − a)/(a κ max λ(M)) with κ = K_I dt, a = 1 − exp(−f dt), max λ(M) at q = 0."""
    dt, k, f = 1e-3, 200.0, 20.0
    kappa, a = k * dt, 1.0 - math.exp(-f * dt)
    lam = float(np.linalg.eigvalsh(np.asarray(ARM.mass_matrix([0.0, 0.0]))).max())
    expected = (2 - kappa) * (2 - a) / (a * kappa * lam)
    bound = phri.max_stable_kc(ARM, observer_gain=k, dt=dt, reaction_filter=f)
    assert bound == pytest.approx(expected, rel=1e-9)
    assert phri.max_stable_kc(ARM, observer_gain=k, dt=dt) == pytest.approx(
        (2 / kappa - 1) / lam, rel=1e-9
    )
    # Above the bound the controller refuses to be built, naming kc.
    with pytest.raises(phri.StabilityError, match="kc"):
        phri.Controller(ARM, residual="momentum", reaction="strategy", kc=1.01 * bound)
    phri.Controller(ARM, residual="momentum", reaction="strategy", kc=0.99 * bound)


@pytest.mark.parametrize("value", [-1.0, math.nan, math.inf])
def test_bad_reaction_filter_is_refused(value):
    with pytest.raises(PhriError, match="reaction_filter"):
        phri.Controller(ARM, residual="momentum", reaction="strategy", reaction_filter=value)


def test_bad_law_is_refused():
    with pytest.raises(PhriError, match="estimator_law"):
        phri.Controller(ARM, estimator_law="gradient")
    with pytest.raises(PhriError, match="law"):
        phri.ContactEstimator(ARM, law="gradient")


def test_the_filtered_estimate_is_reported_and_low_passed():
    """Under a constant push τ̄ rises towards the residual with the filter's time constant."""
    ctl = phri.Controller(
        ARM, residual="momentum", reaction="strategy", threshold=0.5, torque_limit=None
    )
    plant = phri.Plant(ARM)
    q0 = [0.0, 0.6]
    ctl.set_reference(q0)
    plant.set_state(q0, [0.0, 0.0])
    ctl.reset(q0, [0.0, 0.0])
    tau_ext = np.asarray(ARM.contact_torque(q0, 1, 0.3, [-5.0, 8.0]))
    seen = []
    for _ in range(400):
        q, qd = plant.q, plant.qd
        tau = ctl.step(q, qd)
        plant.step(tau, force=[-5.0, 8.0], link=1, distance=0.3)
        if ctl.active:
            seen.append(np.asarray(ctl.reaction_estimate))
    assert seen, "the push is detected"
    est = np.asarray(seen)
    # Starts well below the residual, ends near it (|error| < 15 % after 5 time constants).
    assert np.linalg.norm(est[0]) < 0.3 * np.linalg.norm(tau_ext)
    assert np.linalg.norm(est[-1] - tau_ext) < 0.15 * np.linalg.norm(tau_ext)
    assert np.all(np.isfinite(est))


def test_normalised_law_estimator_converges_like_the_ratio_law():
    """Without noise both laws converge to the point the direct method reads (k = 1: the point of
    the normal force that explains the torque), with zero moment there."""
    q = [0.0, 0.6]
    tau = ARM.contact_torque(q, 1, 0.3, [-6.0, 10.0])
    direct = phri.ContactEstimator(ARM, method="direct").update(q, tau, 1)
    for law in ("ratio", "normalised"):
        est = phri.ContactEstimator(ARM, law=law, min_force=0.5)
        for _ in range(2000):
            e = est.update(q, tau, 1)
        assert e.valid and abs(e.distance - direct.distance) < 1e-6, law
        assert abs(e.moment) < 1e-6
