"""phri.safety: the ISO/TS 15066 limit table shipped with the package, user tables, and the
judgement of a force history (transient and quasi-static phases, clamping)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from importlib import resources

import numpy as np
import pytest
from phri import PhriError
from phri.safety import LimitTable, default_limits, load_limits, transient_mask

DT = 0.001


def test_shipped_table_has_the_iso_values_and_names_its_source() -> None:
    t = default_limits()
    expected = {
        "hand": (140.0, 280.0),
        "lower_arm": (160.0, 320.0),
        "chest": (140.0, 280.0),
        "face": (65.0, None),
        "skull_forehead": (130.0, None),
    }
    for region, (qs, tr) in expected.items():
        lim = t[region]
        assert lim.quasi_static_force_n == qs
        assert lim.transient_force_n == tr
    assert "ISO/TS 15066" in t.source and "Table A.2" in t.source
    assert t["hand"].stiffness_n_per_m == 75_000.0 and t["hand"].effective_mass_kg == 0.6
    assert t.resolve("head") == "skull_forehead" and t.resolve("torso") == "chest"
    ref = resources.files("phri") / "data" / "iso_ts_15066.json"
    assert ref.is_file()


def test_unknown_region_names_the_table() -> None:
    with pytest.raises(PhriError, match="no limits for 'elbow'"):
        default_limits()["elbow"]


def test_a_user_file_replaces_the_table(tmp_path) -> None:
    p = tmp_path / "site.json"
    p.write_text(
        json.dumps(
            {
                "source": "site risk assessment 2024",
                "regions": {"hand": {"quasi_static_force_n": 50, "transient_force_n": 90}},
                "aliases": {"fingers": "hand"},
            }
        )
    )
    t = load_limits(p)
    assert t["fingers"].quasi_static_force_n == 50.0 and t["hand"].transient_force_n == 90.0
    f = np.zeros(1000)
    f[100:200] = 60.0
    j = t.judge(f, f > 0, DT, "fingers")
    assert j.passed and j.peak_transient_n == 60.0  # 60 N within 90 N (transient phase)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("{not json", "invalid JSON"),
        ('{"regions": {}}', "non-empty"),
        ('{"regions": {"hand": {"quasi_static_force_n": -1}}}', "quasi_static_force_n"),
        ('{"regions": {"hand": {"quasi_static_force_n": 10, "colour": 1}}}', "unknown field"),
        ('{"regions": {"hand": {"quasi_static_force_n": 10}}, "aliases": {"x": "y"}}', "aliases.x"),
        (
            '{"regions": {"hand": {"quasi_static_force_n": 10, "transient_multiplier": 2,'
            ' "transient_force_n": 20}}}',
            "not both",
        ),
    ],
)
def test_bad_user_files_name_the_file_and_field(tmp_path, content: str, match: str) -> None:
    p = tmp_path / "bad.json"
    p.write_text(content)
    with pytest.raises(PhriError, match=match) as info:
        load_limits(p)
    assert "bad.json" in str(info.value)


def test_missing_file() -> None:
    with pytest.raises(PhriError, match="cannot read the limits file"):
        load_limits("/nonexistent/limits.json")


def _episode(peak: float, steady: float, ticks: int = 2000) -> np.ndarray:
    f = np.zeros(ticks)
    f[100:1800] = steady
    f[110:130] = peak  # an impact peak in the first 30 ms
    return f


def test_transient_peak_against_transient_limit_and_steady_force_against_quasi_static() -> None:
    t = default_limits()
    f = _episode(200.0, 100.0)
    j = t.judge(f, f > 0, DT, "hand")
    assert j.passed and j.peak_transient_n == 200.0 and j.peak_quasi_static_n == 100.0
    assert math.isclose(j.margin, min(1 - 200 / 280, 1 - 100 / 140))
    f = _episode(200.0, 150.0)
    j = t.judge(f, f > 0, DT, "hand")
    assert j.transient_ok and not j.quasi_static_ok and not j.passed


def test_clamped_parts_and_regions_without_transient_value_use_the_quasi_static_limit() -> None:
    t = default_limits()
    f = _episode(200.0, 100.0)
    j = t.judge(f, f > 0, DT, "hand", clamped=True)
    assert j.transient_limit_n == 140.0 and not j.passed
    f = _episode(100.0, 30.0)
    j = t.judge(f, f > 0, DT, "face")
    assert j.transient_limit_n == 65.0 and not j.transient_ok
    assert t.judge(np.zeros(10), np.zeros(10, bool), DT, "chest").passed


def test_transient_mask_restarts_after_a_gap() -> None:
    c = np.zeros(3000, bool)
    c[100:900] = True  # episode 1: its first 500 ticks are transient
    c[905:1000] = True  # 5 ms gap: the same episode
    c[1500:2500] = True  # a new episode after 0.5 s without contact
    m = transient_mask(c, DT, 0.5, 0.02)
    assert m[100:600].all() and not m[600:900].any() and not m[905:1000].any()
    assert m[1500:2000].all() and not m[2000:2500].any()


def test_permissible_speed_follows_the_energy_model() -> None:
    lim = default_limits()["hand"]
    mu = 1.0 / (1.0 / 2.0 + 1.0 / 0.6)
    assert math.isclose(lim.permissible_speed(2.0), 280.0 / math.sqrt(mu * 75_000.0))
    assert lim.permissible_speed(2.0, transient=False) < lim.permissible_speed(2.0)
    with pytest.raises(PhriError, match="robot_mass_kg"):
        lim.permissible_speed(0.0)


def test_judge_rejects_mismatched_inputs() -> None:
    with pytest.raises(PhriError, match="equal 1-D shapes"):
        default_limits().judge(np.zeros(3), np.zeros(4, bool), DT, "hand")
    with pytest.raises(PhriError, match="top level"):
        LimitTable([])  # type: ignore[arg-type]


def test_import_phri_imports_no_pymunk_matplotlib_or_dask() -> None:
    code = (
        "import sys, phri, phri.safety, phri.safety.collisions, phri.safety.sweep, phri.cli; "
        "bad = {'pymunk', 'matplotlib', 'dask', 'distributed'} & set(sys.modules); "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
