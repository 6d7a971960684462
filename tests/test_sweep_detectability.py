"""Honest detectability: every contact classified by its true torque against the thresholds,
the through-noise detections kept out of the estimation errors, the schema bump migrated."""

from __future__ import annotations

import json
import math
import sqlite3

import numpy as np
import pytest
from phri import PhriError, sim
from phri.cli import main
from phri.safety import sweep as sw
from phri.safety.collisions.metrics import CONTACT_FORCE_N, detectability
from phri.safety.sweep import store


def test_classes_follow_the_factor_on_the_threshold() -> None:
    assert detectability(2.01) == "detectable"
    assert detectability(2.0) == "marginal"
    assert detectability(1.01) == "marginal"
    assert detectability(1.0) == "below"
    assert detectability(0.0) == "below"


@pytest.fixture(scope="module")
def quick_db(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("det")
    spec = sw.SweepSpec(
        n=8,
        seed=11,
        kinds=(("collision", 0.5), ("press", 0.5)),
        sensors=("paper",),
        friction=("lugre",),
        quick=True,
    )
    path = tmp / "s.db"
    sw.run_sweep(spec, path, workers=1, log_dir=tmp / "logs")
    return path, tmp / "logs"


def test_each_row_is_classified_from_its_own_log(quick_db) -> None:
    path, logs = quick_db
    rows = [r for r in sw.read_rows(path) if r["contact"]]
    assert len(rows) >= 4
    for r in rows:
        log = sim.load(logs / f"run{r['index']:06d}.npz")
        thr = np.array([r["threshold_0"], r["threshold_1"]])
        touch = (np.asarray(log.contact_link) >= 0) & (
            np.asarray(log.contact_normal_force) > CONTACT_FORCE_N
        )
        # the 10 ms causal mean of the true torque, off-contact ticks as 0, tick by tick
        tau = np.where(touch[:, None], np.asarray(log.contact_tau), 0.0)
        mean = np.array([tau[max(k - 9, 0) : k + 1].sum(axis=0) / 10 for k in range(len(tau))])
        ratio = np.max(np.abs(mean) / thr, axis=1)
        assert r["torque_ratio"] == pytest.approx(float(ratio.max()), rel=1e-9)
        want = "detectable" if ratio.max() > 2 else "marginal" if ratio.max() > 1 else "below"
        assert r["detectability"] == want
        if r["through_noise"]:
            assert r["detected"]
        if r["detected"] and r["detection_delay_ms"] >= 0:
            k0 = int(np.argmax(touch))
            k_det = k0 + round(r["detection_delay_ms"] / 1e3 / float(log.meta["dt"]))
            raw = np.max(np.abs(tau[k0 : k_det + 1]) / thr, axis=1)
            assert r["through_noise"] == bool(raw.max() <= 1.0 or ratio.max() <= 1.0)
        if r["detected"] and r["detectability"] == "below":
            assert r["through_noise"]


def test_summary_counts_per_class_and_leaves_noise_out(quick_db) -> None:
    path, _ = quick_db
    rows = list(sw.read_rows(path))
    s = sw.summarize(path)
    for kind in ("collision", "press"):
        got = s["detectability"][kind]
        mine = [r for r in rows if r["kind"] == kind and r["contact"] and r["status"] == "ok"]
        for cls in ("detectable", "marginal", "below"):
            sel = [r for r in mine if r["detectability"] == cls]
            assert got[cls]["contacts"] == len(sel)
            assert got[cls]["missed"] == sum(not r["detected"] for r in sel)
            assert got[cls]["within_prompt"] == sum(
                r["detected"] and r["detection_delay_ms"] <= 20.0 for r in sel
            )
        assert got["through_noise"] == sum(r["through_noise"] for r in mine)
    press = [r for r in rows if r["kind"] == "press" and r["status"] == "ok"]
    kept = [r["force_error_pct"] for r in press if not r["through_noise"]]
    kept = [v for v in kept if math.isfinite(v)]
    assert s["force_error_pct"].get("n", 0) == len(kept)


def _downgrade_to_v2(src, dst) -> None:
    """A version-2 database holding the rows of `src` (a current one), built from the version-2
    layout: the columns before the detectability ones."""
    old = store._fields(2)
    assert old == store.ROW_FIELDS[:-6]
    new = sqlite3.connect(dst)
    new.execute(f"PRAGMA application_id = {store._APPLICATION_ID}")
    new.execute("PRAGMA user_version = 2")
    for stmt in store._schema(old):
        new.execute(stmt)
    cur = sqlite3.connect(src)
    for k, v in cur.execute("SELECT key, value FROM meta"):
        if k == "columns":
            v = json.dumps(list(old))
        elif k == "format_version":
            v = "2"
        new.execute("INSERT INTO meta VALUES (?, ?)", (k, v))
    cols = ", ".join(f'"{c}"' for c in old)
    for rec in cur.execute(f"SELECT {cols} FROM runs"):
        new.execute(f"INSERT INTO runs ({cols}) VALUES ({', '.join('?' for _ in old)})", rec)
    new.commit()
    new.close()
    cur.close()


def test_an_old_database_is_refused_then_migrated_keeping_every_value(quick_db, tmp_path) -> None:
    path, _ = quick_db
    old = tmp_path / "old.db"
    _downgrade_to_v2(path, old)
    with pytest.raises(PhriError, match=r"schema version 2.*--migrate"):
        sw.summarize(old)
    assert main(["sweep", "--summarize", str(old)]) == 2
    assert main(["sweep", "--migrate", str(old)]) == 0
    before, after = list(sw.read_rows(path)), list(sw.read_rows(old))
    assert len(before) == len(after) == 8
    for a, b in zip(before, after, strict=True):
        for k in store._fields(2):
            same = a[k] == b[k] or (
                isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])
            )
            assert same, k
        assert math.isnan(b["torque_ratio"]) and b["detectability"] == ""
        assert b["through_noise"] is False
    s = sw.summarize(old)["detectability"]
    contacts = sum(r["contact"] and r["kind"] == "collision" for r in after)
    assert s["collision"]["unclassified"] == contacts
    assert sw.migrate(old) == 8  # already current: left as it is
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not a database")
    with pytest.raises(PhriError, match="not an SQLite file"):
        sw.migrate(junk)
