"""The delay counted from the tick a contact becomes detectable, the isolation at the confirmed
tick (the controller's confirmed link in the log, a row field, the summary), and the schema
bump from version 3 migrated."""

from __future__ import annotations

import json
import math
import sqlite3

import numpy as np
import pytest
from phri import PhriError, sim
from phri.safety import collisions as col
from phri.safety import sweep as sw
from phri.safety.collisions.metrics import CONTACT_FORCE_N, DETECTABLE_FACTOR
from phri.safety.sweep import store

_NEW_IN_4 = ("detectable_delay_ms", "isolated_link_confirmed", "isolation_confirmed_correct")


def _fake_log(force, tau, detected, link=1, confirmed=None):
    from phri.sim import Log, free_motion

    t = force.size
    signals = {
        "time": np.arange(t) * 1e-3,
        "contact_normal_force": force,
        "contact_link": np.where(force > 0, link, -1),
        "contact_distance": np.full(t, 0.2),
        "contact_tau": tau,
        "detected": detected,
        "detected_link": np.where(detected, link, -1),
        "contact": detected,
        "q_true": np.tile([0.0, 0.6], (t, 1)),
        "qd_true": np.tile([1.0, 0.0], (t, 1)),
    }
    if confirmed is not None:
        signals["confirmed_link"] = confirmed
    return Log(signals, {"dt": 1e-3, "scenario": free_motion(1.0).to_dict()})


def _ramp(ticks=1000, start=100, stop=600, slope=0.01):
    """A contact from `start` to `stop` whose joint-1 torque rises by `slope` N·m per tick."""
    f = np.zeros(ticks)
    f[start:stop] = 10.0
    tau = np.zeros((ticks, 2))
    tau[start:stop, 1] = slope * np.arange(1, stop - start + 1)
    return f, tau


def test_delay_from_detectable_counts_from_the_torque_reaching_twice_the_threshold() -> None:
    f, tau = _ramp()
    thr = (1.0, 1.0)
    # the 10-tick causal mean of slope·k after k ticks of contact is slope·(k − 4.5) for k ≥ 10:
    # above 2 N·m from the first tick with k > 204.5, i.e. contact tick index 204 (k = 205)
    mean = np.array([tau[max(i - 9, 0) : i + 1, 1].sum() / 10 for i in range(f.size)])
    k2 = int(np.argmax(mean > DETECTABLE_FACTOR * thr[1]))
    assert k2 == 100 + 204
    det = np.zeros(f.size, bool)
    det[215:700] = True  # the residual crosses 1× near tick 100 + 105 + its lag
    m = col.collision_metrics(_fake_log(f, tau, det), region="hand", threshold=thr)
    assert m["detectability"] == "detectable"
    assert m["detection_delay_ms"] == pytest.approx(115.0)  # from the first touch
    assert m["detectable_delay_ms"] == pytest.approx(215 - k2)  # −89: fired on the way up
    det2 = np.zeros(f.size, bool)
    det2[k2 + 12 : 700] = True
    m2 = col.collision_metrics(_fake_log(f, tau, det2), region="hand", threshold=thr)
    assert m2["detectable_delay_ms"] == pytest.approx(12.0)
    assert m2["detection_delay_ms"] == pytest.approx(k2 + 12 - 100)
    # never above 2×: no delay from detectability, whatever the detection
    weak = _ramp(slope=0.003)
    m3 = col.collision_metrics(_fake_log(weak[0], weak[1], det2), region="hand", threshold=thr)
    assert m3["detectability"] != "detectable" and math.isnan(m3["detectable_delay_ms"])
    m4 = col.collision_metrics(
        _fake_log(f, tau, np.zeros(f.size, bool)), region="hand", threshold=thr
    )
    assert not m4["detected"] and math.isnan(m4["detectable_delay_ms"])


def test_confirmed_link_is_read_from_the_detection_it_belongs_to() -> None:
    f, tau = _ramp()
    det = np.zeros(f.size, bool)
    det[120:130] = True  # a first detection over before its confirmation
    det[300:700] = True
    conf = np.full(f.size, -1)
    conf[305:] = 0  # the second detection confirmed link 0 (the touched one is 1)
    m = col.collision_metrics(_fake_log(f, tau, det, confirmed=conf), region="hand")
    assert m["isolated_link"] == 1 and m["isolation_correct"]
    # the first detection (tick 120) ended unconfirmed: the link of the second is not its own
    assert m["isolated_link_confirmed"] == -1 and not m["isolation_confirmed_correct"]
    det[120:130] = False
    m = col.collision_metrics(_fake_log(f, tau, det, confirmed=conf), region="hand")
    assert m["isolated_link_confirmed"] == 0 and not m["isolation_confirmed_correct"]
    conf[305:] = 1
    m = col.collision_metrics(_fake_log(f, tau, det, confirmed=conf), region="hand")
    assert m["isolated_link_confirmed"] == 1 and m["isolation_confirmed_correct"]
    m = col.collision_metrics(_fake_log(f, tau, det), region="hand")  # an older log
    assert m["isolated_link_confirmed"] == -1 and not m["isolation_confirmed_correct"]


@pytest.fixture(scope="module")
def quick_db(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("conf")
    spec = sw.SweepSpec(
        n=8,
        seed=5,
        kinds=(("collision", 0.7), ("press", 0.3)),
        sensors=("paper",),
        friction=("none",),
        quick=True,
    )
    path = tmp / "s.db"
    sw.run_sweep(spec, path, workers=1, log_dir=tmp / "logs")
    return path, tmp / "logs"


def test_the_log_holds_the_controllers_confirmed_link(quick_db) -> None:
    path, logs = quick_db
    rows = [r for r in sw.read_rows(path) if r["contact"] and r["detected"]]
    assert len(rows) >= 4
    hold = 5  # the detector's confirmation delay (ms) at dt = 1 ms
    for r in rows:
        log = sim.load(logs / f"run{r['index']:06d}.npz")
        det = np.asarray(log.detected, dtype=bool)
        conf = np.asarray(log.confirmed_link)
        first = int(np.argmax(det))
        assert np.all(conf[:first] == -1)  # nothing confirmed before the first detection
        touch = (np.asarray(log.contact_link) >= 0) & (
            np.asarray(log.contact_normal_force) > CONTACT_FORCE_N
        )
        k_det = int(np.argmax(touch)) + round(r["detection_delay_ms"])
        assert det[k_det] and (k_det == 0 or not det[k_det - 1])
        if det[k_det : k_det + hold + 1].all():
            # confirmed `hold` ticks after the onset: the onset's link, held
            assert np.all(conf[k_det : k_det + hold] == -1)
            assert conf[k_det + hold] == r["isolated_link"] == r["isolated_link_confirmed"]
        assert r["isolation_confirmed_correct"] == (
            r["isolated_link_confirmed"] >= 0 and r["isolated_link_confirmed"] == r["true_link"]
        )
        if r["detectability"] == "detectable":
            assert math.isfinite(r["detectable_delay_ms"])
            assert r["detectable_delay_ms"] <= r["detection_delay_ms"]


def test_summary_reports_the_confirmed_isolation_and_the_delay_from_detectable(quick_db) -> None:
    path, _ = quick_db
    rows = [r for r in sw.read_rows(path) if r["status"] == "ok"]
    s = sw.summarize(path)
    det = [r for r in rows if r["contact"] and r["detected"]]
    c = s["isolation_accuracy"]["confirmed"]
    assert c["detected"] == len(det)
    assert c["confirmed"] == sum(r["isolated_link_confirmed"] >= 0 for r in det)
    assert c["correct"] == sum(r["isolation_confirmed_correct"] for r in det)
    assert c["rate"] == pytest.approx(c["correct"] / len(det))
    for kind in ("collision", "press"):
        strong = [
            r
            for r in rows
            if r["kind"] == kind and r["contact"] and r["detectability"] == "detectable"
        ]
        got = s["detectability"][kind]["detectable"]
        assert got["within_prompt_of_detectable"] == sum(
            r["detected"] and r["detectable_delay_ms"] <= 20.0 for r in strong
        )
        per = got["by_sensors"].get("paper", {"contacts": 0})
        assert per["contacts"] == len(strong)
    for key in ("force_error_pct", "point_error_cm"):
        strong = s[key]["detectable"]
        # one friction model in this sweep: its presses are all the detectable ones
        assert sum(v.get("n", 0) for v in strong["by_friction"].values()) == strong.get("n", 0)
        assert set(strong["by_friction"]) <= {"none"}
        # per sensor preset, recomputed from the rows
        mine = [
            r[key]
            for r in rows
            if r["kind"] == "press"
            and r["detectability"] == "detectable"
            and r["press_force_n"] >= 5.0
            and not r["through_noise"]
            and r["sensors"] == "paper"
            and math.isfinite(r[key])
        ]
        paper = strong["by_sensors"].get("paper", {"n": 0})
        assert paper["n"] == len(mine)
        if mine:
            assert paper["p90"] == pytest.approx(float(np.percentile(mine, 90)), rel=1e-12)
    from phri.report.text import format_summary

    text = format_summary(s)
    assert "isolation accuracy at the confirmed tick:" in text


def _downgrade(src, dst, version: int) -> None:
    """A database of schema `version` holding the rows of `src` (a current one), built from
    that version's layout."""
    old = store._fields(version)
    new = sqlite3.connect(dst)
    new.execute(f"PRAGMA application_id = {store._APPLICATION_ID}")
    new.execute(f"PRAGMA user_version = {version}")
    for stmt in store._schema(old):
        new.execute(stmt)
    cur = sqlite3.connect(src)
    for k, v in cur.execute("SELECT key, value FROM meta"):
        if k == "columns":
            v = json.dumps(list(old))
        elif k == "format_version":
            v = str(version)
        new.execute("INSERT INTO meta VALUES (?, ?)", (k, v))
    cols = ", ".join(f'"{c}"' for c in old)
    for rec in cur.execute(f"SELECT {cols} FROM runs"):
        new.execute(f"INSERT INTO runs ({cols}) VALUES ({', '.join('?' for _ in old)})", rec)
    new.commit()
    new.close()
    cur.close()


def test_a_version_3_database_is_migrated_keeping_every_value(quick_db, tmp_path) -> None:
    path, _ = quick_db
    assert store._fields(3) == tuple(c for c in store.ROW_FIELDS if c not in _NEW_IN_4)
    old = tmp_path / "v3.db"
    _downgrade(path, old, 3)
    with pytest.raises(PhriError, match=r"schema version 3.*--migrate"):
        sw.summarize(old)
    assert sw.migrate(old) == 8
    before, after = list(sw.read_rows(path)), list(sw.read_rows(old))
    for a, b in zip(before, after, strict=True):
        for k in store._fields(3):  # the detectability columns of version 3 are kept
            same = a[k] == b[k] or (
                isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])
            )
            assert same, k
        assert math.isnan(b["detectable_delay_ms"])
        assert b["isolated_link_confirmed"] == -1 and b["isolation_confirmed_correct"] is False
    s = sw.summarize(old)
    assert math.isnan(s["isolation_accuracy"]["confirmed"]["rate"])
    strong = s["detectability"]["collision"]["detectable"]
    if strong["detected"]:  # the delay from detectability: not measured, not 0 %
        assert math.isnan(strong["within_prompt_of_detectable_rate"])
    assert "within_prompt_of_detectable" not in s["detectability"]["collision"]["marginal"]
    from phri.report.text import format_summary

    assert "confirmed tick: not measured" in format_summary(s)
