"""`phri._parallel.JobPool`: the same results in the same order for any number of workers, every
job's progress and wall time reported, bad worker counts refused, a job's error raised as is."""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import phri
import pytest
from phri._parallel import JobPool, check_workers, default_workers


def _draws(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal(n)


def _fails(message: str) -> None:
    raise phri.PhriError(message)


def _jobs() -> dict[str, partial]:
    return {f"job {k}": partial(_draws, k, 1000 + k) for k in (5, 1, 4, 2, 3)}


@pytest.mark.parametrize("workers", [1, 2])
def test_results_come_back_by_name_in_the_order_given(workers):
    timing: dict[str, float] = {}
    seen: list[str] = []
    with JobPool(workers) as pool:
        got = pool.run(_jobs(), timing=timing, progress=seen.append)
    assert list(got) == list(_jobs())
    for name, job in _jobs().items():
        np.testing.assert_array_equal(got[name], job())
    assert list(timing) == list(_jobs())
    assert all(math.isfinite(t) and t >= 0.0 for t in timing.values())
    assert sorted(seen) == sorted(_jobs())


def test_submit_returns_the_result_with_either_worker_count():
    with JobPool(1) as one, JobPool(2) as two:
        a, b = one.submit(partial(_draws, 7, 10)), two.submit(partial(_draws, 7, 10))
        np.testing.assert_array_equal(a(), b())


@pytest.mark.parametrize("workers", [1, 2])
def test_an_error_in_a_job_is_raised_as_itself(workers):
    with pytest.raises(phri.PhriError, match="broken on purpose"), JobPool(workers) as pool:
        pool.run({"bad": partial(_fails, "broken on purpose")})


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2", None])
def test_bad_worker_counts_are_refused_by_name(bad):
    with pytest.raises(phri.PhriError, match=r"^workers: must be a whole number"):
        check_workers(bad)
    with pytest.raises(phri.PhriError, match="workers"):
        JobPool(bad)  # type: ignore[arg-type]


def test_the_default_is_the_cores_at_most_two():
    assert 1 <= default_workers() <= 2
