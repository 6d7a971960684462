"""`phri.ContactEstimator.run` (and `phri.replay.estimate_contact`, which calls it): the
estimator over a whole log in one call, against `ContactEstimator.update` called tick by tick
from Python on a simulated press, with a link log that starts and ends many contacts and
changes link within some of them."""

from __future__ import annotations

import numpy as np
import phri
import pytest
from phri import sim
from phri.experiments import experiment_1_scenario
from phri.replay import estimate_contact

#: The residual level (N·m) above which a joint counts as in contact when the link log is
#: built here: near the paper-like setup's noise, so contacts start and end many times.
LEVEL = 0.2


@pytest.fixture(scope="module")
def press():
    """q (T, 2), the momentum and error residuals (T, 2) and a link log (T,) of a simulated
    press in the paper-like setup: per tick the last joint whose |r| exceeds `LEVEL`, −1 when
    none does."""
    log = sim.run(experiment_1_scenario("paper", hold_time=1.0), progress=False)
    r = np.asarray(log.r_error, dtype=np.float64)
    above = np.abs(r) > LEVEL
    link = np.where(above.any(axis=1), np.where(above[:, 1], 1, 0), -1).astype(np.int64)
    arm = sim.Scenario.from_dict(log.meta["scenario"]).robot.build()
    return arm, np.asarray(log.q_meas, dtype=np.float64), r, link


def loop(est: phri.ContactEstimator, q, r, link) -> dict[str, np.ndarray]:
    """The estimate of every tick from one `update` per tick (the reference)."""
    t = q.shape[0]
    out = {
        "force": np.zeros((t, 2)),
        "normal_force": np.zeros(t),
        "distance": np.full(t, np.nan),
        "point": np.full((t, 2), np.nan),
        "moment": np.zeros(t),
        "valid": np.zeros(t, dtype=bool),
    }
    for k in range(t):
        lk = int(link[k])
        e = est.update(q[k], r[k], None if lk < 0 else lk)
        if lk >= 0:
            for name in out:
                out[name][k] = getattr(e, name)
    return out


def test_the_link_log_has_many_contacts_and_link_changes(press):
    _, _, _, link = press
    on = link >= 0
    starts = np.flatnonzero(~on[:-1] & on[1:]).size
    switches = np.flatnonzero(on[:-1] & on[1:] & (link[:-1] != link[1:])).size
    assert starts >= 20
    assert switches >= 3
    assert set(np.unique(link)) == {-1, 0, 1}


@pytest.mark.parametrize("method", ["adaptive", "direct"])
@pytest.mark.parametrize("law", ["ratio", "normalised"])
def test_run_equals_the_tick_by_tick_loop_bit_for_bit(press, method, law):
    arm, q, r, link = press
    kw = {"method": method, "gain": 10.0, "dt": 0.001, "min_force": 0.5, "law": law}
    ref_est = phri.ContactEstimator(arm, **kw)
    ref = loop(ref_est, q, r, link)
    est = phri.ContactEstimator(arm, **kw)
    got = est.run(q, r, link)
    assert set(got) == set(ref)
    for name, want in ref.items():
        assert got[name].dtype == want.dtype, name
        assert got[name].shape == want.shape, name
        assert np.array_equal(got[name], want, equal_nan=True), name
    # Both estimators end in the same state: the next update agrees too.
    a = ref_est.update(q[-1], r[-1], 1)
    b = est.update(q[-1], r[-1], 1)
    assert np.array_equal(a.force, b.force) and a.distance == b.distance
    # Ticks without a link: zeros, NaN, not valid; some ticks with one are valid.
    off = link < 0
    assert np.all(got["force"][off] == 0.0) and np.all(got["moment"][off] == 0.0)
    assert np.all(np.isnan(got["distance"][off])) and np.all(np.isnan(got["point"][off]))
    assert not got["valid"][off].any() and got["valid"][~off].any()
    # Nothing non-finite is reported as valid.
    v = got["valid"]
    assert np.isfinite(got["force"][v]).all() and np.isfinite(got["distance"][v]).all()

    track = estimate_contact(arm, q, r, link, **kw)
    assert track.method == method
    for field, name in [
        ("force", "force"),
        ("normal_force", "normal_force"),
        ("distance", "distance"),
        ("point", "point"),
        ("moment", "moment"),
        ("valid", "valid"),
    ]:
        assert np.array_equal(getattr(track, field), ref[name], equal_nan=True), field


def test_run_continues_from_the_current_state(press):
    arm, q, r, link = press
    half = q.shape[0] // 2
    whole = phri.ContactEstimator(arm).run(q, r, link)
    est = phri.ContactEstimator(arm)
    first = est.run(q[:half], r[:half], link[:half])
    second = est.run(q[half:], r[half:], link[half:])
    for name in whole:
        joined = np.concatenate([first[name], second[name]])
        assert np.array_equal(joined, whole[name], equal_nan=True), name


def test_an_empty_log_gives_empty_arrays():
    arm = phri.PlanarArm.default()
    got = phri.ContactEstimator(arm).run(np.zeros((0, 2)), np.zeros((0, 2)), [])
    assert got["force"].shape == (0, 2) and got["valid"].shape == (0,)


@pytest.mark.parametrize(
    ("q", "r", "link", "exc", "arg"),
    [
        (np.zeros((3, 2)), np.zeros((3, 2)), [0, 2, -1], phri.PhriError, "link"),
        (np.zeros((3, 2)), np.zeros((3, 2)), [0, -2, -1], phri.PhriError, "link"),
        (np.zeros((3, 2)), np.zeros((3, 2)), [0, 1], phri.PhriError, "link"),
        (np.zeros((3, 2)), np.zeros((3, 2)), [0.0, 1.0, -1.0], phri.PhriTypeError, "link"),
        (np.zeros((3, 2)), np.zeros((3, 2)), [True, False, True], phri.PhriTypeError, "link"),
        (np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 1), int), phri.ShapeError, "link"),
        (np.zeros((3, 2)), np.zeros((3, 2)), np.array([2**63], np.uint64), phri.PhriError, "link"),
        (np.zeros((3, 2)), np.zeros((2, 2)), [0, 1, -1], phri.PhriError, "r"),
        (np.zeros((3, 2)), np.zeros((3, 3)), [0, 1, -1], phri.ShapeError, "r"),
        (np.zeros(6), np.zeros((3, 2)), [0, 1, -1], phri.ShapeError, "q"),
        (np.eye(3, 2) * np.nan, np.zeros((3, 2)), [0, 1, -1], phri.DomainError, "q"),
        (np.zeros((3, 2)), np.full((3, 2), np.inf), [-1, -1, -1], phri.DomainError, "r"),
        (np.zeros((3, 2)), np.zeros((3, 2)), "01", phri.PhriTypeError, "link"),
    ],
)
def test_bad_inputs_are_refused_naming_the_argument(q, r, link, exc, arg):
    arm = phri.PlanarArm.default()
    est = phri.ContactEstimator(arm)
    before = est.update(np.zeros(2), np.array([1.0, 2.0]), 1)
    with pytest.raises(exc) as info:
        est.run(q, r, link)
    assert isinstance(info.value, (ValueError, TypeError))
    assert info.value.arg == arg
    # Checked before the first update: the estimator is as it was.
    assert np.array_equal(est.estimate.force, before.force)
    assert est.estimate.distance == before.distance


def test_unknown_keywords_are_refused():
    est = phri.ContactEstimator(phri.PlanarArm.default())
    with pytest.raises(phri.PhriTypeError):
        est.run(np.zeros((1, 2)), np.zeros((1, 2)), [0], links=[0])
