"""phri.safety.sweep: seeded Monte Carlo runs in parallel (local processes and a local Dask cluster
of two workers give identical rows), streamed to CSV, interrupted and resumed, and summarized.

Short runs (`quick=True`) and fixed thresholds keep this file to well under a minute.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from phri import PhriError, report
from phri.safety import sweep as sw

SWEEP = sw.SweepSpec(n=8, seed=3, quick=True)
#: Fixed thresholds (N·m) instead of the calibration, to keep the tests short.
THR = {f"{s}/{f}": [6.0, 2.0] for s in SWEEP.sensors for f in SWEEP.friction}

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def _lines(path: Path) -> list[str]:
    """Data lines sorted by run index."""
    lines = path.read_text().splitlines()[1:]
    return sorted(lines, key=lambda s: int(s.split(",", 1)[0]))


@pytest.fixture(scope="module")
def local_csv(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("local") / "local.csv"
    res = sw.run_sweep(SWEEP, path, workers=2, thresholds=THR)
    assert res.done == SWEEP.n and res.ran == SWEEP.n and not res.interrupted
    return path


def test_samples_depend_only_on_spec_and_index() -> None:
    a = [sw.sample(SWEEP, i) for i in range(20)]
    b = [sw.sample(SWEEP, i) for i in reversed(range(20))][::-1]
    assert a == b
    assert len({s["run_seed"] for s in a}) == 20
    assert {s["kind"] for s in a} == {"collision", "press", "free"}
    assert sw.sample(sw.SweepSpec(seed=4), 0) != sw.sample(sw.SweepSpec(seed=3), 0)
    for s in a:
        if s["kind"] == "collision":
            assert 0.1 <= s["speed_m_s"] <= 0.5 and s["link"] in (0, 1)
        if s["kind"] == "press":
            assert s["reaction"] == "none" and 5.0 <= s["press_force_n"] <= 20.0


def test_rows_are_complete_and_survive_the_file(local_csv) -> None:
    rows = list(sw.read_rows(local_csv))
    assert sorted(r["index"] for r in rows) == list(range(SWEEP.n))
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    direct = sw.run_index(2, SWEEP.to_dict(), THR)
    stored = next(r for r in rows if r["index"] == 2)
    for k in sw.ROW_FIELDS:
        a, b = direct[k], stored[k]
        assert a == b or (isinstance(a, float) and np.isnan(a) and np.isnan(b)), k
    meta = json.loads(local_csv.with_name(local_csv.name + ".meta.json").read_text())
    assert meta["thresholds"] == THR and meta["spec"]["n"] == SWEEP.n


def test_dask_cluster_of_two_workers_gives_the_same_rows(local_csv, tmp_path) -> None:
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        res = sw.run_sweep(SWEEP, tmp_path / "dask.csv", scheduler=client, thresholds=THR)
        assert res.done == SWEEP.n
        # an address works as well as a client (first 3 runs)
        res3 = sw.run_sweep(
            sw.SweepSpec.from_dict({**SWEEP.to_dict(), "n": 3}),
            tmp_path / "dask3.csv",
            scheduler=cluster.scheduler_address,
            thresholds=THR,
        )
        assert res3.done == 3
    assert _lines(tmp_path / "dask.csv") == _lines(local_csv)
    assert _lines(tmp_path / "dask3.csv") == _lines(local_csv)[:3]


_SCRIPT = textwrap.dedent(
    """
    import json, sys
    from phri.safety import sweep as sw
    if __name__ == "__main__":
        spec = sw.SweepSpec.from_dict(json.loads(sys.argv[1]))
        res = sw.run_sweep(spec, sys.argv[2], workers=int(sys.argv[3]),
                           thresholds=json.loads(sys.argv[4]))
        print(json.dumps({"done": res.done, "interrupted": res.interrupted}))
        sys.exit(130 if res.interrupted else 0)
    """
)


def _start(tmp_path: Path, out: Path, workers: int) -> subprocess.Popen:
    script = tmp_path / "run_sweep.py"
    script.write_text(_SCRIPT)
    args = [json.dumps(SWEEP.to_dict()), str(out), str(workers), json.dumps(THR)]
    return subprocess.Popen(
        [sys.executable, str(script), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # a Ctrl-C of our own: signal the group, not pytest
    )


def _wait_rows(path: Path, k: int, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists() and len(path.read_text().splitlines()) - 1 >= k:
            return
        if proc.poll() is not None:
            pytest.fail(f"sweep ended early: {proc.communicate()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("no rows appeared")


def test_ctrl_c_keeps_finished_rows_and_resume_runs_only_the_missing(local_csv, tmp_path) -> None:
    out = tmp_path / "int.csv"
    proc = _start(tmp_path, out, workers=1)
    _wait_rows(out, 2, proc)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the sweep and its workers
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, (stdout, stderr)
    assert "Traceback" not in stderr, stderr
    kept = _lines(out)
    assert 2 <= len(kept) < SWEEP.n
    assert set(kept) <= set(_lines(local_csv))  # finished rows are complete and correct
    res = sw.run_sweep(SWEEP, out, workers=2, resume=True)
    assert res.skipped == len(kept) and res.ran == SWEEP.n - len(kept)
    assert _lines(out) == _lines(local_csv)


def test_a_killed_worker_is_replaced_and_its_run_retried(local_csv, tmp_path) -> None:
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "kill.csv"
    proc = _start(tmp_path, out, workers=2)
    _wait_rows(out, 1, proc)
    workers = [
        c
        for c in psutil.Process(proc.pid).children()
        if "resource_tracker" not in " ".join(c.cmdline())
    ]
    assert workers
    workers[0].kill()
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, (stdout, stderr)
    assert _lines(out) == _lines(local_csv)


def test_a_partial_last_line_is_dropped_on_resume(local_csv, tmp_path) -> None:
    out = tmp_path / "crash.csv"
    text = local_csv.read_text().splitlines(keepends=True)
    out.write_text("".join(text[:4]) + text[4][: len(text[4]) // 2])  # killed mid-write
    shutil.copy(
        local_csv.with_name(local_csv.name + ".meta.json"), out.with_name("crash.csv.meta.json")
    )
    assert sum(1 for _ in sw.read_rows(out)) == 3
    res = sw.run_sweep(SWEEP, out, workers=2, resume=True)
    assert res.skipped == 3 and res.ran == SWEEP.n - 3
    assert _lines(out) == _lines(local_csv)


def test_resume_and_overwrite_rules(local_csv, tmp_path) -> None:
    with pytest.raises(PhriError, match="exists; use --resume"):
        sw.run_sweep(SWEEP, local_csv, thresholds=THR)
    with pytest.raises(PhriError, match="nothing to resume"):
        sw.run_sweep(SWEEP, tmp_path / "none.csv", resume=True)
    out = tmp_path / "other.csv"
    shutil.copy(local_csv, out)
    shutil.copy(
        local_csv.with_name(local_csv.name + ".meta.json"), out.with_name("other.csv.meta.json")
    )
    with pytest.raises(PhriError, match="other settings"):
        sw.run_sweep(sw.SweepSpec(n=8, seed=99, quick=True), out, resume=True)
    # resuming a finished file with a larger n runs only the new indices
    res = sw.run_sweep(sw.SweepSpec.from_dict({**SWEEP.to_dict(), "n": 10}), out, resume=True)
    assert res.skipped == 8 and res.ran == 2 and res.done == 10


def test_bad_specs_are_refused_by_name() -> None:
    for changes, match in (
        ({"n": 0}, "n:"),
        ({"reactions": ("dodge",)}, "reactions"),
        ({"parts": ("knee",)}, "parts"),
        ({"speed_m_s": (0.5, 0.1)}, "speed_m_s"),
        ({"kinds": (("walk", 1.0),)}, "kinds"),
        ({"mismatch": 0.7}, "mismatch"),
        ({"sensors": ("perfect",)}, "sensors"),
        ({"controller": (("contact_level", 0.5),)}, "controller: unknown setting 'contact_level'"),
    ):
        with pytest.raises(PhriError, match=match):
            sw.SweepSpec(**changes).validate()


def test_memory_stays_flat_over_200_runs(tmp_path) -> None:
    psutil = pytest.importorskip("psutil")
    spec = sw.SweepSpec(n=200, seed=5, quick=True)
    me = psutil.Process()
    samples: list[tuple[int, float]] = []
    stop = threading.Event()
    out = tmp_path / "mem.csv"

    def watch() -> None:
        while not stop.is_set():
            total = me.memory_info().rss
            for c in me.children(recursive=True):
                try:
                    total += c.memory_info().rss
                except psutil.Error:
                    pass
            rows = max(len(out.read_text().splitlines()) - 1, 0) if out.exists() else 0
            samples.append((rows, total / 2**20))
            time.sleep(0.1)

    # The pytest process already holds whatever earlier tests loaded (module-scoped results,
    # matplotlib, dask): the sweep's own footprint is the workers plus what it adds to that.
    baseline = me.memory_info().rss / 2**20
    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    try:
        res = sw.run_sweep(spec, out, workers=2, thresholds=THR)
    finally:
        stop.set()
        thread.join()
    assert res.done == 200
    early = [m for r, m in samples if 20 <= r < 80]
    late = [m for r, m in samples if r >= 140]
    assert early and late
    assert max(late) < max(early) + 30.0, (max(early), max(late))
    assert max(m for _, m in samples) - baseline < 500.0, (baseline, max(m for _, m in samples))


def test_summary_and_report(local_csv, tmp_path) -> None:
    s = sw.summarize(local_csv)
    assert s["runs"]["total"] == SWEEP.n
    assert set(s) >= {
        "detection_delay_ms",
        "false_alarms",
        "isolation_accuracy",
        "force_error_pct",
        "point_error_cm",
        "iso_pass_rate",
        "roc",
    }
    roc = s["roc"]
    assert len(roc["scale"]) == len(roc["detection_rate"]) == len(roc["false_alarm_rate"])
    assert all(np.diff(roc["detection_rate"]) <= 0)  # higher thresholds detect less
    text = report.format_summary(s)
    assert "false alarms in free motion" in text and "ISO/TS 15066 pass rate" in text
    paths = report.write_sweep_report(s, tmp_path / "rep")
    assert {p.name for p in paths} == {
        "summary.json",
        "summary.txt",
        "roc.png",
        "detection_delay.png",
    }


def test_cli_sweep_runs_resumes_and_summarizes(tmp_path, capsys) -> None:
    from phri.cli import main

    out = tmp_path / "cli.csv"
    argv = ["sweep", "--n", "3", "--out", str(out), "--quick", "--workers", "2", "--no-progress"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "3 runs in" in text and "isolation accuracy" in text
    assert main([*argv[:2], "4", *argv[3:], "--resume"]) == 0
    assert "3 kept from before" in capsys.readouterr().out
    assert main(["sweep", "--summarize", str(out), "--report", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "roc.png").exists()
    for bad, match in (
        (["sweep", "--n", "3", "--out", str(out)], "exists; use --resume"),
        (["sweep", "--out", str(tmp_path / "x.csv"), "--resume"], "cannot read the sweep"),
        (["sweep", "--summarize", str(tmp_path / "missing.csv")], "cannot read the results"),
        (["sweep", "--n", "3"], "--out"),
    ):
        assert main(bad) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and match in err[0], err
