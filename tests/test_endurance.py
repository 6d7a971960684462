"""The free-motion endurance preset: equal exposure per setting, varied contact-free motion
inside the calibrated envelope, per-chunk commits that resume exactly, and the exact Poisson
bound of the false-alarm rate."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from phri import PhriError
from phri.calibration import sweep_thresholds
from phri.cli import main
from phri.safety import sweep as sw
from phri.safety.sweep.endurance import poisson_upper_bound, varied_reference
from phri.sim import TRAJECTORIES

#: One-sided 95 % upper bounds of a Poisson mean, χ²_0.95(2k + 2) / 2, from the χ² table
#: (k: bound); the table's 4 significant digits are the tolerance.
CHI2_TABLE = {1: 9.488 / 2, 2: 12.592 / 2, 5: 21.026 / 2, 10: 33.924 / 2}


def _poisson_cdf(k: int, lam: float) -> float:
    """P(X ≤ k) of a Poisson mean `lam`, summed term by term (an independent formula)."""
    return math.fsum(math.exp(-lam + i * math.log(lam) - math.lgamma(i + 1)) for i in range(k + 1))


def test_zero_events_bound_is_minus_ln_alpha_over_the_hours() -> None:
    assert poisson_upper_bound(0, 50.0) == pytest.approx(2.995732 / 50.0, rel=1e-6)
    assert poisson_upper_bound(0, 1.0, confidence=0.99) == pytest.approx(math.log(100.0))


@pytest.mark.parametrize("k", sorted(CHI2_TABLE))
def test_k_events_bound_is_the_chi_square_bound(k: int) -> None:
    hours = 7.5
    bound = poisson_upper_bound(k, hours)
    assert bound * hours == pytest.approx(CHI2_TABLE[k], rel=2e-4)
    # exact: the Poisson probability of k or fewer events at the bound is 5 %
    assert _poisson_cdf(k, bound * hours) == pytest.approx(0.05, abs=1e-9)


def test_bound_for_many_events_is_exact_too() -> None:
    k, hours = 3000, 2.0
    lam = poisson_upper_bound(k, hours) * hours
    assert _poisson_cdf(k, lam) == pytest.approx(0.05, abs=1e-8)
    assert k < lam < k + 2.0 * math.sqrt(k)  # the normal approximation's 1.645 σ above k


def test_bound_rejects_bad_input_and_has_no_value_without_exposure() -> None:
    assert math.isnan(poisson_upper_bound(0, 0.0))
    with pytest.raises(PhriError, match="events"):
        poisson_upper_bound(-1, 1.0)
    with pytest.raises(PhriError, match="confidence"):
        poisson_upper_bound(1, 1.0, confidence=1.0)


def test_a_huge_count_gives_its_bound_at_once_and_the_two_forms_meet() -> None:
    # above 10⁶ events the χ² quantile's closed approximation: no array of the count's size
    exact, closed = poisson_upper_bound(10**6, 1.0), poisson_upper_bound(10**6 + 1, 1.0)
    assert 0.0 < closed - exact < 1.01  # one event more: the bound moves by about one
    for k in (10**6, 10**9, 10**18):
        lam = poisson_upper_bound(k, 1.0)
        z = (lam - k) / math.sqrt(k)  # the normal limit: 1.645 σ above k
        assert 1.64 < z < 1.65, (k, z)
    with pytest.raises(PhriError, match="events"):
        poisson_upper_bound(True, 1.0)  # a bool is not a count


def test_varied_reference_refuses_bad_input_by_name() -> None:
    env = {"offset": (0.0, 1.2), "amplitude": (0.8, 0.7), "omega": (3.0, 4.2)}
    for kw, name in (
        ({"seed": -1}, "seed"),
        ({"ticks": -5}, "ticks"),
        ({"ticks": 2.5}, "ticks"),
        ({"dt": math.nan}, "dt"),
        ({"dt": 0.0}, "dt"),
        ({"omega": (math.inf, 4.2)}, "omega"),
        ({"omega": (0.0, 4.2)}, "omega"),
        ({"amplitude": (-0.1, 0.7)}, "amplitude"),
        ({"offset": (0.0,)}, "offset"),
        ({"offset": ("a", 1.0)}, "offset"),
    ):
        args = {"seed": 1, "ticks": 10, "dt": 0.001, **env, **kw}
        with pytest.raises(PhriError, match=name):
            varied_reference(args.pop("seed"), args.pop("ticks"), args.pop("dt"), **args)
    q, qd, qdd = varied_reference(1, 0, 0.001, **env)
    assert q.shape == qd.shape == qdd.shape == (0, 2)
    with pytest.raises(PhriError, match="hours"):
        sw.endurance_spec(hours=1e12)  # more runs than a sweep holds


def test_the_spec_gives_every_setting_the_same_hours() -> None:
    spec = sw.endurance_spec(2.0, chunk_s=90.0, sensors=["paper", "ideal"], friction=["lugre"])
    per_setting = math.ceil(2.0 * 3600 / 90.0)
    assert spec.n == 2 * per_setting
    assert {k for k, _ in spec.kinds} == {"free"} and spec.reactions == ("none",)
    counts: dict[str, int] = {}
    for i in range(spec.n):
        s = sw.sample(spec, i)
        assert s["kind"] == "free"
        key = f"{s['sensors']}/{s['friction']}"
        counts[key] = counts.get(key, 0) + 1
    assert counts == {"paper/lugre": per_setting, "ideal/lugre": per_setting}
    full = sw.endurance_spec()
    assert len(full.sensors) >= 4 and len(full.friction) >= 3  # every model of phri.sim
    assert full.n * full.free_s / (len(full.sensors) * len(full.friction)) >= 50 * 3600
    with pytest.raises(PhriError, match="free_s"):
        sw.endurance_spec(1.0, chunk_s=0.0)
    with pytest.raises(PhriError, match="hours"):
        sw.endurance_spec(math.inf)


def test_varied_motion_stays_inside_the_validation_envelope_and_varies() -> None:
    traj = TRAJECTORIES["validation"]
    a, w = np.asarray(traj.amplitude), np.asarray(traj.omega)
    peaks = []
    for seed in range(20):
        q, qd, qdd = varied_reference(
            seed, 20_000, 0.001, offset=traj.offset, amplitude=traj.amplitude, omega=traj.omega
        )
        assert np.all(np.abs(q - np.asarray(traj.offset)) <= a + 1e-12)
        assert np.all(np.abs(qd) <= a * w + 1e-12)
        assert np.all(np.abs(qdd) <= a * w**2 + 1e-12)
        # the derivatives are those of q (central differences, 1 ms)
        np.testing.assert_allclose(np.gradient(q, 0.001, axis=0)[1:-1], qd[1:-1], atol=2e-5)
        peaks.append(np.abs(qd).max(axis=0))
    peaks = np.asarray(peaks)
    assert np.all(peaks.max(axis=0) > 0.4 * a * w)  # some runs move fast ...
    assert np.all(peaks.min(axis=0) < 0.8 * peaks.max(axis=0))  # ... and they differ
    again = varied_reference(3, 100, 0.001, offset=(0, 1), amplitude=(1, 1), omega=(1, 1))
    same = varied_reference(3, 100, 0.001, offset=(0, 1), amplitude=(1, 1), omega=(1, 1))
    np.testing.assert_array_equal(again[0], same[0])


def test_the_preset_runs_resumes_exactly_and_reports_the_bound(tmp_path) -> None:
    spec = sw.endurance_spec(
        4.0 / 3600.0, chunk_s=1.0, sensors=["ideal", "paper"], friction=["none"], seed=3
    )
    assert spec.n == 8
    thresholds = sweep_thresholds(spec)
    whole = tmp_path / "whole.db"
    sw.run_sweep(spec, whole, workers=1, thresholds=thresholds)
    part = tmp_path / "part.db"
    first = sw.run_sweep(replace(spec, n=3), part, workers=1, thresholds=thresholds)
    assert first.done == 3
    res = sw.run_sweep(spec, part, workers=1, resume=True)  # an interrupted run, resumed
    assert (res.skipped, res.ran, res.done) == (3, 5, 8)
    rows_whole, rows_part = list(sw.read_rows(whole)), list(sw.read_rows(part))
    for a, b in zip(rows_whole, rows_part, strict=True):
        assert a.keys() == b.keys()
        for k in a:
            same = (a[k] == b[k]) or (
                isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])
            )
            assert same, (k, a[k], b[k])
    assert all(r["status"] == "ok" and r["kind"] == "free" for r in rows_whole)
    summary = sw.summarize(whole)["false_alarms"]
    for key in ("ideal/none", "paper/none"):
        v = summary["by_setting"][key]
        rows = [r for r in rows_whole if f"{r['sensors']}/{r['friction']}" == key]
        assert v["runs"] == 4
        assert v["free_hours"] == pytest.approx(4.0 / 3600.0, rel=1e-9)
        assert v["count"] == sum(r["false_alarms"] for r in rows)
        assert v["upper_95_per_hour"] == poisson_upper_bound(v["count"], v["free_hours"])
        assert v["peak_ratio_free"]["max"] == max(r["peak_ratio_free"] for r in rows)


def test_cli_preset_options_are_checked(tmp_path, capsys) -> None:
    out = str(tmp_path / "e.db")
    assert main(["sweep", "--preset", "endurance", "--n", "5", "--out", out]) == 2
    assert "--n" in capsys.readouterr().err
    assert main(["sweep", "--hours", "1", "--out", out]) == 2
    assert "--hours: only with --preset endurance" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "--preset", "endurance", "--sensors", "bogus", "--out", out])
    assert exc.value.code == 2
    assert "bogus" in capsys.readouterr().err


def test_cli_preset_runs_and_prints_the_bound_per_setting(tmp_path, capsys) -> None:
    out = str(tmp_path / "e.db")
    argv = ["sweep", "--preset", "endurance", "--out", out, "--hours", "0.0005", "--chunk", "1"]
    argv += ["--sensors", "ideal", "--friction", "none", "--workers", "1", "--no-progress"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "ideal/none: " in text and "95 % upper bound" in text
    assert sw.count_rows(out) == 2
