"""`CollisionDetector.run` (a whole residual log in one call) against `update` row by row:
the same per-row activity and link, the same final state, and bad logs refused by name with
the state unchanged."""

import math

import numpy as np
import phri
import pytest
from phri.replay.detection import detect

STATE = (
    "active",
    "link",
    "last_link",
    "onset_link",
    "confirmed_link",
    "detection_time",
    "detection_step",
    "release_time",
    "detections",
)


def _loop(det, r):
    """The row-by-row reference: `update` on every row, the link read while active."""
    active = np.zeros(len(r), dtype=bool)
    link = np.full(len(r), -1, dtype=np.int64)
    for k, row in enumerate(r):
        if det.update(row):
            active[k] = True
            link[k] = -1 if det.link is None else det.link
    return active, link


def _state(det):
    return {name: getattr(det, name) for name in STATE}


def _bursts(rng, t, n, threshold, noise=None):
    """Noise (standard deviation `noise`, default a twentieth of `threshold`) with bursts
    above `threshold` on random joints."""
    r = rng.normal(0.0, 0.05 * threshold if noise is None else noise, size=(t, n))
    for _ in range(t // 300):
        start = int(rng.integers(0, t - 1))
        stop = min(t, start + int(rng.integers(1, 200)))
        joints = rng.random(n) < 0.6
        r[start:stop, joints] += rng.choice([-1.0, 1.0]) * rng.uniform(0.6, 3.0) * threshold
    return r


def _pair(**settings):
    return phri.CollisionDetector(**settings), phri.CollisionDetector(**settings)


SETTINGS = [
    {"threshold": 0.5},
    {"threshold": [0.5, 0.8]},
    {"threshold": [0.5, 0.8, 0.3], "release": [0.1, 0.4, 0.3], "release_delay": 0.0},
    {"threshold": [0.5, 0.8], "norm_threshold": 0.7, "release_delay": 0.01},
    {"threshold": [0.4, 0.4, 0.4, 0.4], "dt": 0.002, "release_delay": 0.2},
]


@pytest.mark.parametrize("settings", SETTINGS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_run_is_the_update_loop_on_random_residuals(settings, seed):
    rng = np.random.default_rng(seed)
    thr = np.asarray(settings["threshold"], dtype=np.float64)
    n = thr.size if thr.size > 1 else 3
    noise = 0.04 * float(thr.min())
    r = _bursts(rng, 4000, n, float(thr.max()), noise)
    batch, rows = _pair(**settings)
    active, link = batch.run(r)
    ref_active, ref_link = _loop(rows, r)
    assert active.dtype == np.bool_ and link.dtype == np.int64
    assert active.shape == link.shape == (len(r),)
    # The log has collisions and quiet spells (otherwise the comparison proves little).
    assert 0 < ref_active.sum() < len(r) and rows.detections >= 2
    np.testing.assert_array_equal(active, ref_active)
    np.testing.assert_array_equal(link, ref_link)
    assert _state(batch) == _state(rows)
    # The final state carries on: further updates and a second log agree.
    tail = _bursts(rng, 1000, n, float(thr.max()), noise)
    for row in tail[:50]:
        assert batch.update(row) == rows.update(row)
        assert _state(batch) == _state(rows)
    a2, l2 = batch.run(tail[50:])
    r2, rl2 = _loop(rows, tail[50:])
    np.testing.assert_array_equal(a2, r2)
    np.testing.assert_array_equal(l2, rl2)
    assert _state(batch) == _state(rows)


def test_run_is_the_update_loop_on_a_logged_residual():
    arm = phri.PlanarArm.default()
    ctl = phri.Controller(arm, dt=1e-3, residual="momentum", threshold=0.2)
    ctl.set_reference([0.0, 0.6])
    plant = phri.Plant(arm, dt=1e-3, integrator="rk4")
    plant.set_state([0.0, 0.6], [0.0, 0.0])
    theta = 0.6
    push = [10.0 * math.sin(theta), -10.0 * math.cos(theta)]
    log = phri.simulate(ctl, plant, 3000, force=push, link=1, distance=0.3, t_on=0.5)
    r = np.asarray(log["r_momentum"], dtype=np.float64)
    for threshold in (0.2, [0.3, 0.1], 2.0):
        batch, rows = _pair(threshold=threshold)
        active, link = batch.run(r)
        ref_active, ref_link = _loop(rows, r)
        assert ref_active.any()
        np.testing.assert_array_equal(active, ref_active)
        np.testing.assert_array_equal(link, ref_link)
        assert _state(batch) == _state(rows)
    # With the controller's own threshold the replay is the controller's detection.
    det = phri.CollisionDetector(0.2)
    active, _ = det.run(r)
    np.testing.assert_array_equal(active, np.asarray(log["active"], dtype=bool))


def test_detect_is_the_update_loop():
    rng = np.random.default_rng(7)
    thr = np.array([0.5, 0.8])
    r = _bursts(rng, 3000, 2, 0.8)
    d = detect(r, thr)
    ref_active, ref_link = _loop(phri.CollisionDetector(thr, release=0.5 * thr), r)
    np.testing.assert_array_equal(d.active, ref_active)
    np.testing.assert_array_equal(d.link, ref_link)
    rising = np.flatnonzero(ref_active & ~np.concatenate(([False], ref_active[:-1])))
    np.testing.assert_array_equal(d.onsets, rising)
    # A column slice of a wider log (not C-contiguous) gives the same detection.
    wide = np.zeros((len(r), 4))
    wide[:, 1:3] = r
    np.testing.assert_array_equal(detect(wide[:, 1:3], thr).active, ref_active)


def test_run_converts_any_layout():
    rng = np.random.default_rng(3)
    r = _bursts(rng, 2000, 2, 0.5)
    ref_active, ref_link = phri.CollisionDetector([0.5, 0.5]).run(r)
    for same in (np.asfortranarray(r), np.repeat(r, 2, axis=0)[::2], r.tolist()):
        active, link = phri.CollisionDetector([0.5, 0.5]).run(same)
        np.testing.assert_array_equal(active, ref_active)
        np.testing.assert_array_equal(link, ref_link)


def test_an_empty_log_changes_nothing():
    det = phri.CollisionDetector(0.5)
    active, link = det.run(np.zeros((0, 2)))
    assert active.shape == link.shape == (0,)
    # No row was seen, so the number of joints is still open.
    assert det.update([1.0, 0.0, 0.0]) is True and det.link == 0


@pytest.mark.parametrize(
    "bad",
    [np.zeros((10, 3)), np.zeros(10), np.zeros((2, 5, 2)), np.zeros((4, 0))],
)
def test_a_log_of_the_wrong_shape_is_refused_by_name(bad):
    det = phri.CollisionDetector([0.5, 0.5])
    before = _state(det)
    with pytest.raises(phri.ShapeError) as e:
        det.run(bad)
    assert e.value.arg == "r" and "(T, 2)" in str(e.value)
    assert _state(det) == before


def test_a_scalar_threshold_takes_its_width_from_the_first_log():
    det = phri.CollisionDetector(0.5)
    with pytest.raises(phri.ShapeError) as e:
        det.run(np.zeros(5))
    assert e.value.arg == "r"
    det.run(np.zeros((3, 4)))
    with pytest.raises(phri.ShapeError):
        det.run(np.zeros((3, 2)))
    with pytest.raises(phri.ShapeError):
        det.update([0.0, 0.0])


def test_something_not_numbers_is_refused_by_name():
    det = phri.CollisionDetector([0.5, 0.5])
    with pytest.raises(phri.PhriTypeError) as e:
        det.run("residual")
    assert e.value.arg == "r"
    with pytest.raises(phri.PhriError, match=r"unexpected|unknown"):
        det.run(np.zeros((3, 2)), bogus=1)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_log_is_refused_whole_with_the_state_unchanged(value):
    rng = np.random.default_rng(11)
    r = _bursts(rng, 2000, 2, 0.5)
    det, ref = _pair(threshold=[0.5, 0.5])
    det.run(r[:1000])
    _loop(ref, r[:1000])
    before = _state(det)
    bad = r[1000:].copy()
    bad[600, 1] = value
    # `update` refuses the same value with the same error class, naming r.
    with pytest.raises(phri.DomainError) as one:
        phri.CollisionDetector([0.5, 0.5]).update(bad[600])
    with pytest.raises(type(one.value)) as e:
        det.run(bad)
    assert e.value.arg == "r" and "600" in str(e.value)
    assert _state(det) == before
    # Nothing was stepped: the rest of the log continues exactly as the reference does.
    a, l = det.run(r[1000:])
    ra, rl = _loop(ref, r[1000:])
    np.testing.assert_array_equal(a, ra)
    np.testing.assert_array_equal(l, rl)
    assert _state(det) == _state(ref)
