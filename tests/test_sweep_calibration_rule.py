"""The sweep's calibration rule: the rate rule's level against upcrossings counted on synthetic
Gaussian noise, its deterministic part, the sweep's thresholds against every peak of their own
calibration runs, determinism by seed, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from phri import PhriError
from phri.calibration import THRESHOLD_FACTOR, sweep_thresholds
from phri.calibration.rule import FALSE_ALARM_RATE, crossing_rate, rate_levels
from phri.safety import sweep as sw

DT = 0.001


def _ar1(ticks: int, joints: int, rho: float, sd: float, seed: int) -> np.ndarray:
    """A stationary Gaussian AR(1) sequence with lag-1 correlation `rho` and standard
    deviation `sd` per joint."""
    rng = np.random.default_rng(seed)
    w = rng.normal(0.0, sd * math.sqrt(1.0 - rho**2), size=(ticks, joints))
    x = np.empty_like(w)
    x[0] = rng.normal(0.0, sd, size=joints)
    for k in range(1, ticks):
        x[k] = rho * x[k - 1] + w[k]
    return x


def _upcrossings_per_hour(x: np.ndarray, level: float) -> float:
    """|x| crossing `level` upwards, counted tick by tick (an independent count)."""
    a = np.abs(x) > level
    return float(np.sum(~a[:-1] & a[1:])) / (len(x) * DT / 3600.0)


def test_rice_rate_against_the_counted_upcrossings_of_gaussian_noise() -> None:
    # 600 s of AR(1) noise per case, at 2σ to 3.5σ (10^3 to 10^5 crossings counted). Smooth
    # noise (lag-1 correlation 0.95): the formula, with the noise's own σ and zero-crossing
    # rate, gives the counted rate within 10 %. Noise as rough as the residual's (0.6, about
    # 150 zero upcrossings per second like the paper-like residual's): the continuous-time
    # formula over-counts a sampled sequence's crossings, by 10-40 %: a conservative level.
    for rho, lo, hi in ((0.95, 0.9, 1.1), (0.6, 1.1, 1.4)):
        x = _ar1(600_000, 1, rho, 2.0, seed=11)[:, 0]
        smooth = np.zeros(len(x))
        sd = np.full(len(x), x.std())
        nu = np.full(len(x), np.sum((x[:-1] < 0) & (x[1:] >= 0)) / (len(x) * DT))
        for level in (4.0, 5.0, 6.0, 7.0):
            ratio = crossing_rate(level, smooth, sd, nu) / _upcrossings_per_hour(x, level)
            assert lo < ratio < hi, (rho, level, ratio)


def test_the_level_of_stationary_noise_is_the_closed_form_rice_level() -> None:
    # For stationary noise the level solves 2ν·exp(−u²/2σ²)·3600 = rate/n; the noise left
    # after the 20 ms moving average keeps most of the variance of noise this fast, so the
    # level is that closed form within 10 % (the σ and ν are estimated per window).
    sd, rho = 2.0, 0.6
    x = _ar1(60_000, 2, rho, sd, seed=5)
    levels = rate_levels(x, DT, rate=FALSE_ALARM_RATE)
    nu = np.mean(np.sum((x[:-1] < 0) & (x[1:] >= 0), axis=0)) / (len(x) * DT)
    closed = sd * math.sqrt(2.0 * math.log(2.0 * nu * 3600.0 / (FALSE_ALARM_RATE / 2)))
    np.testing.assert_allclose(levels, closed, rtol=0.10)
    # a hundredth of the rate costs σ·(√(2 ln(100·N)) − √(2 ln N)) more, and never less
    lower = rate_levels(x, DT, rate=FALSE_ALARM_RATE / 100.0)
    assert np.all(lower > levels + 0.5 * sd)


def test_a_deterministic_residual_gets_its_own_peak_not_a_noise_extrapolation() -> None:
    # a smooth 1 Hz torque of 3 N·m with no noise: no level above its peak is ever crossed,
    # so the level is the peak, to 1 % (the moving average leaves the sinusoid's curvature,
    # ~0.07 % of its amplitude, as "noise", which the rule extrapolates)
    t = np.arange(30_000)[:, None] * DT
    r = 3.0 * np.sin(2.0 * math.pi * t) * np.array([1.0, 0.5])
    np.testing.assert_allclose(rate_levels(r, DT), [3.0, 1.5], rtol=0.01)
    # the same torque plus noise of σ = 0.5: the level is above the peak plus the noise's
    # own Rice level at the crest less the crest's share of the time, i.e. between
    # peak + 4σ and peak + √(2 ln(2ν·3600·n/rate))·σ
    noisy = r + _ar1(30_000, 2, 0.6, 0.5, seed=2)
    lv = rate_levels(noisy, DT)
    assert np.all(lv > np.array([3.0, 1.5]) + 4.0 * 0.5)
    assert np.all(lv < np.array([3.0, 1.5]) + 7.5 * 0.5)


def test_sweep_thresholds_cover_every_peak_of_their_runs_and_repeat_by_seed() -> None:
    spec = sw.endurance_spec(1.0, sensors=["paper"], friction=["none"], seed=4)
    thr = np.asarray(sweep_thresholds(spec)["paper/none"])
    again = np.asarray(sweep_thresholds(spec)["paper/none"])
    np.testing.assert_array_equal(thr, again)  # deterministic by seed
    other = np.asarray(
        sweep_thresholds(sw.endurance_spec(1.0, sensors=["paper"], friction=["none"], seed=5))[
            "paper/none"
        ]
    )
    assert np.all(other != thr)  # another seed: other noise, other thresholds ...
    np.testing.assert_allclose(other, thr, rtol=0.08)  # ... of the same noise level

    # the same runs through calibrate_thresholds: every run's peak is below the threshold
    # by at least the peak rule's factor, and the rate rule sets it for paper-like sensors
    # without friction (noise-dominated: the level exceeds 1.25 × the peak)
    from phri import sim
    from phri.calibration import CALIBRATION_HOLDS, calibrate_thresholds
    from phri.calibration.sweep import CALIBRATION_FREE_S, CALIBRATION_HOLD_S

    cal = calibrate_thresholds(
        sim.free_motion(
            CALIBRATION_FREE_S,
            sensors="paper",
            friction="none",
            residual="momentum",
            seed=spec.seed + 7919,
        ),
        hold_poses=[(0.0, e) for e in CALIBRATION_HOLDS],
        hold_duration=CALIBRATION_HOLD_S,
        mismatch=[0.95, 1.05],
        rate=FALSE_ALARM_RATE,
    )
    np.testing.assert_array_equal(cal.threshold, thr)
    peaks = np.max([p["momentum"] for p in cal.peaks], axis=0)
    levels = np.max([lv["momentum"] for lv in cal.levels], axis=0)
    assert np.all(thr >= THRESHOLD_FACTOR * peaks)
    np.testing.assert_array_equal(thr, np.maximum(THRESHOLD_FACTOR * peaks, levels))
    assert np.all(levels > THRESHOLD_FACTOR * peaks)
    assert len(cal.levels) == len(cal.runs) == 14


def test_bad_input_is_refused_by_name() -> None:
    x = np.zeros((100, 2))
    for kw, name in (({"rate": 0.0}, "rate"), ({"window_s": -1.0}, "window_s")):
        with pytest.raises(PhriError, match=name):
            rate_levels(x, DT, **kw)
    with pytest.raises(PhriError, match="residual"):
        rate_levels(np.array([[np.nan, 0.0], [0.0, 0.0]]), DT)
    with pytest.raises(PhriError, match="residual"):
        rate_levels(np.zeros(10), DT)
    from phri import sim
    from phri.calibration import calibrate_thresholds

    with pytest.raises(PhriError, match="rate"):
        calibrate_thresholds(sim.free_motion(0.1), rate=-1.0)


def test_a_residual_too_large_for_the_sums_is_refused_not_given_a_nan_threshold() -> None:
    from phri.calibration.rule import peak_thresholds

    noise = np.random.default_rng(3).uniform(-1.0, 1.0, (3000, 2))
    # the rule scales with the residual while its sums stay finite
    small, large = rate_levels(noise, DT), rate_levels(1e100 * noise, DT)
    np.testing.assert_allclose(large, 1e100 * small, rtol=1e-9)
    for magnitude in (1e200, 1e300, 1e308):  # mean of r² or the running sum overflows
        with pytest.raises(PhriError, match="residual: too large"):
            rate_levels(magnitude * noise, DT)
    with pytest.raises(PhriError, match="peaks"):
        peak_thresholds([np.array([1.7e308, 1.0])])  # 1.25 × 1.7e308 is inf
    np.testing.assert_array_equal(
        peak_thresholds([np.array([2.0, 1.0]), np.array([1.0, 3.0])], 1.5), [3.0, 4.5]
    )
    for peaks in (
        [],
        [np.ones(2), np.ones(3)],
        [np.array([-1.0, 1.0])],
        [np.array([np.nan, 1.0])],
        ["ab"],
    ):
        with pytest.raises(PhriError, match="peaks"):
            peak_thresholds(peaks)
    for factor in (True, "x", 0.0, math.inf):
        with pytest.raises(PhriError, match="factor"):
            peak_thresholds([np.ones(2)], factor)
    with pytest.raises(PhriError, match="index"):
        sw.sample(sw.SweepSpec(n=10), -1)


def test_pairs_calibrated_as_an_executors_tasks_equal_the_serial_calibration() -> None:
    # The sweep hands its worker pool to the calibration; each pair's thresholds depend on the
    # pair and the spec alone, so a pool (here threads: the same code path) changes nothing,
    # the keys keep the sensors × friction order.
    from concurrent.futures import ThreadPoolExecutor

    spec = sw.SweepSpec(n=1, sensors=("x4",), friction=("none", "lugre")).validate()
    serial = sweep_thresholds(spec)
    with ThreadPoolExecutor(2) as pool:
        pooled = sweep_thresholds(spec, executor=pool)
    assert list(pooled) == ["x4/none", "x4/lugre"] == list(serial)
    for key in serial:
        assert pooled[key] == serial[key], key  # bit for bit
        assert all(math.isfinite(v) and v > 0.0 for v in pooled[key])


def test_the_calibration_runs_the_controller_of_the_sweeps_runs() -> None:
    # A residual generator's gain set in the spec's controller reaches the calibration: its
    # thresholds are those of a calibration run on that controller, not on the default gains.
    from phri.calibration.sweep import setting_thresholds

    setting = dict(n=1, residual="dob", reactions=("none",), sensors=("x4",), friction=("none",))
    base = sw.SweepSpec(**setting).validate()
    slow = sw.SweepSpec(**setting, controller=(("bandwidth", 5.0),)).validate()
    default = setting_thresholds(base, "x4", "none")
    narrow = setting_thresholds(slow, "x4", "none")
    # A 5 rad/s observer filters the encoder's noise far more than the default bandwidth.
    assert all(n < 0.9 * d for n, d in zip(narrow, default, strict=True)), (narrow, default)
    assert setting_thresholds(slow, "x4", "none") == narrow  # repeatable


def _rice_reference(level, smooth, sd, nu) -> float:
    """Rice's rate (1/h) written out with np.where, independently of the rule's buffers."""
    hi = np.maximum(level - smooth, 0.0)
    lo = np.maximum(level + smooth, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        z_hi = np.where(sd > 0.0, hi / sd, np.where(hi > 0.0, np.inf, 0.0))
        z_lo = np.where(sd > 0.0, lo / sd, np.where(lo > 0.0, np.inf, 0.0))
    per_s = np.maximum(nu, 1.0) * (np.exp(-0.5 * z_hi**2) + np.exp(-0.5 * z_lo**2))
    return float(3600.0 * np.mean(per_s))


def test_the_bisection_reads_the_same_rates_as_the_written_out_formula_to_the_bit() -> None:
    from phri.calibration.rule import _Crossings, _noise_stats

    rng = np.random.default_rng(7)
    r = _ar1(20_000, 2, 0.8, 0.05, 3) + 0.3 * np.sin(np.linspace(0.0, 40.0, 20_000))[:, None]
    smooth, sd, nu = _noise_stats(r, 1e-3, 1.0)
    for j in range(2):
        rate_at = _Crossings(smooth[:, j], sd[:, j], nu[:, j])
        assert not rate_at.any_silent
        for level in (0.0, *rng.uniform(0.0, 2.0, 40), 5.0, 1e9):
            want = _rice_reference(level, smooth[:, j], sd[:, j], nu[:, j])
            assert rate_at(level) == want
            assert crossing_rate(level, smooth[:, j], sd[:, j], nu[:, j]) == want
    # ticks without noise (σ = 0): no crossing where |s| < u, ν where s reaches u
    flat = sd[:, 0].copy()
    flat[:1000] = 0.0
    rate_at = _Crossings(smooth[:, 0], flat, nu[:, 0])
    assert rate_at.any_silent
    for level in (0.0, 0.4, 3.0, float(smooth[0, 0])):
        assert rate_at(level) == _rice_reference(level, smooth[:, 0], flat, nu[:, 0])
