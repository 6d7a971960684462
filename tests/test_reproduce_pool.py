"""One process pool for the whole `phri reproduce` job: `JobPool.run(share=True)` (the calling
process takes jobs from the back while the workers take them from the front) gives the results
of one process, and a quick reproduction run and reported on one shared pool gives the metrics,
the figures (byte for byte) and the log signals of one run in a single process."""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path

import numpy as np
import phri
import pytest
from phri import experiments, io, report
from phri._parallel import JobPool

pytest.importorskip("matplotlib")


def _where(k: int) -> tuple[int, int]:
    time.sleep(0.02)
    return k * k, os.getpid()


def _broken(k: int) -> int:
    raise phri.PhriError(f"job {k} broken on purpose")


def test_shared_run_gives_the_results_in_order_and_uses_both_sides():
    from functools import partial

    jobs = {f"job {k}": partial(_where, k) for k in range(24)}
    seen: list[str] = []
    timing: dict[str, float] = {}
    with JobPool(2) as pool:
        out = pool.run(jobs, share=True, progress=seen.append, timing=timing)
    assert list(out) == list(jobs)
    assert [v[0] for v in out.values()] == [k * k for k in range(24)]
    assert sorted(seen) == sorted(jobs) and len(seen) == len(jobs)
    assert list(timing) == list(jobs) and all(t >= 0.02 for t in timing.values())
    here = {name for name, (_, pid) in out.items() if pid == os.getpid()}
    # This process takes the last jobs, the workers the first ones.
    assert "job 23" in here and "job 0" not in here
    assert 0 < len(here) < len(jobs)


def test_a_given_pool_stays_open_and_a_new_one_is_shut_down():
    from functools import partial

    with JobPool(2) as owned:
        with JobPool.given_or_new(owned, 1) as jobs:
            assert jobs is owned
        # still the owner's: it runs jobs after the block
        assert owned.run({"a": partial(_where, 3)})["a"][0] == 9
    with JobPool.given_or_new(None, 2) as made:
        assert made.run({"b": partial(_where, 4)})["b"][0] == 16
    with pytest.raises(RuntimeError, match="shutdown"):
        made.submit(partial(_where, 5))
    with JobPool.given_or_new(None, 1) as here:  # one worker: this process, no pool
        assert here.run({"c": partial(_where, 2)})["c"] == (4, os.getpid())


def test_shared_run_raises_a_failed_job_as_itself():
    from functools import partial

    jobs = {f"job {k}": partial(_where, k) for k in range(6)}
    jobs["bad front"] = partial(_broken, 0)
    jobs = {"bad front": jobs.pop("bad front"), **jobs}
    with pytest.raises(phri.PhriError, match="job 0 broken on purpose"), JobPool(2) as pool:
        pool.run(jobs, share=True)
    tail = {f"job {k}": partial(_where, k) for k in range(6)}
    tail["bad back"] = partial(_broken, 1)
    with pytest.raises(phri.PhriError, match="job 1 broken on purpose"), JobPool(2) as pool:
        pool.run(tail, share=True)


def _strip(x):
    if isinstance(x, dict):
        return {k: _strip(v) for k, v in x.items() if k != "timing_s"}
    if isinstance(x, list):
        return [_strip(v) for v in x]
    return x


def _digests(d: Path) -> dict[str, str]:
    return {
        str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted((d / "figures").iterdir())
    }


def test_one_shared_pool_gives_what_one_process_gives(tmp_path):
    one = experiments.reproduce(quick=True)
    a = report.write_report(one, tmp_path / "one", workers=1)
    with JobPool(2, preload=("phri.experiments", "phri.report.experiment_figures")) as pool:
        two = experiments.reproduce(quick=True, pool=pool)
        b = report.write_report(two, tmp_path / "shared", pool=pool)
    assert _strip(one.metrics()) == _strip(two.metrics())
    assert sorted(a) == sorted(b)
    figures = _digests(tmp_path / "one")
    assert len(figures) == 15
    assert figures == _digests(tmp_path / "shared")
    logs = sorted(k for k in a if k.startswith("log "))
    assert len(logs) > 60
    for k in logs:
        la, lb = io.load(a[k]), io.load(b[k])
        assert list(la.signals) == list(lb.signals), k
        for name in la.signals:
            assert np.array_equal(la[name], lb[name], equal_nan=True), (k, name)
