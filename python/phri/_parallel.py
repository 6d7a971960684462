"""Independent jobs of one phase on a few local processes, results in the order given.

Used where a command's work splits into independent, separately seeded pieces (the stages of a
reproduction, groups of figures): the results are the same for any number of workers, and one
worker runs everything in the calling process. Worker processes are started from a fork server
that imported phri once (no fork of a process with threads, such as a progress bar's), ignore
Ctrl-C (the parent handles it) and exit when their parent dies. A script that passes
``workers > 1`` must guard its top level with ``if __name__ == "__main__":``, as for any
process pool.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import queue
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager, nullcontext
from typing import Any

from phri import PhriError

__all__ = ["JobPool", "check_workers", "default_workers", "worker_init"]

#: Jobs of a phase are few and large: more workers than cores only adds memory.
MAX_DEFAULT_WORKERS = 2


def default_workers() -> int:
    """The number of workers a command uses when none is given: the cores, at most 2."""
    return max(1, min(MAX_DEFAULT_WORKERS, os.cpu_count() or 1))


def check_workers(workers: object, name: str = "workers") -> int:
    """`workers` as a whole number ≥ 1, or a PhriError naming `name`."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise PhriError(f"{name}: must be a whole number >= 1, got {workers!r}")
    return workers


def _exit_with_parent() -> None:
    parent = multiprocessing.parent_process()
    if parent is None:  # pragma: no cover - not a multiprocessing child
        return
    from multiprocessing.connection import wait

    def watch() -> None:
        wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="phri-parent-watch", daemon=True).start()


def worker_init() -> None:
    """A local worker's set-up: Ctrl-C goes to the whole process group, so the parent handles
    it (and keeps what has finished) while the worker ignores it; the worker exits when its
    parent dies (a parent killed with ``kill -9`` cannot shut its pool down)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _exit_with_parent()


def _timed(job: Callable[[], Any]) -> tuple[Any, float]:
    t = time.perf_counter()
    return job(), time.perf_counter() - t


class JobPool:
    """A context manager running mappings of named jobs (zero-argument callables that pickle:
    module-level functions or `functools.partial` of them) on `workers` processes."""

    def __init__(self, workers: int = 1, *, preload: tuple[str, ...] = ("phri",)) -> None:
        self._workers = check_workers(workers)
        self._executor: cf.ProcessPoolExecutor | None = None
        if workers > 1:
            method = (
                "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
            )
            ctx = multiprocessing.get_context(method)
            if method == "forkserver":
                ctx.set_forkserver_preload(list(preload))
            self._executor = cf.ProcessPoolExecutor(
                max_workers=workers, mp_context=ctx, initializer=worker_init
            )

    @staticmethod
    def given_or_new(
        pool: JobPool | None, workers: int = 1, *, preload: tuple[str, ...] = ("phri",)
    ) -> AbstractContextManager[JobPool]:
        """`pool` when one is given, left open for its owner (the ``with`` block does not shut
        it down); else a new pool of `workers`, shut down at the end of the block."""
        return nullcontext(pool) if pool is not None else JobPool(workers, preload=preload)

    def submit(self, job: Callable[[], Any]) -> Callable[[], Any]:
        """Starts `job` on a worker (or, with one worker, defers it); returns a callable that
        waits for and returns its result."""
        if self._executor is None:
            return job
        future = self._executor.submit(job)
        return future.result

    def run(
        self,
        jobs: Mapping[str, Callable[[], Any]],
        *,
        timing: dict[str, float] | None = None,
        progress: Callable[[str], None] | None = None,
        share: bool = False,
    ) -> dict[str, Any]:
        """Runs every job; returns the results by name in the order of `jobs`. `progress(name)`
        is called as each finishes; `timing[name]` receives its wall time (s), in `jobs` order.
        With `share`, this process runs jobs too while it waits: the workers are handed the
        jobs from the front of `jobs` as they finish theirs, and this process takes jobs from
        the back (a job it takes is never pickled) until none is left."""
        done: dict[str, tuple[Any, float]] = {}
        if self._executor is None:
            for name, job in jobs.items():
                done[name] = _timed(job)
                if progress is not None:
                    progress(name)
        elif share:
            for name, result in self._shared(jobs):
                done[name] = result
                if progress is not None:
                    progress(name)
        else:
            futures = {self._executor.submit(_timed, job): name for name, job in jobs.items()}
            for future in cf.as_completed(futures):
                done[futures[future]] = future.result()
                if progress is not None:
                    progress(futures[future])
        if timing is not None:
            timing.update((name, done[name][1]) for name in jobs)
        return {name: done[name][0] for name in jobs}

    def _shared(self, jobs: Mapping[str, Callable[[], Any]]) -> list[tuple[str, Any]]:
        """`run` with ``share``; returns (name, (result, seconds)) in the order they finished."""
        executor = self._executor
        assert executor is not None
        todo = deque(jobs)
        finished: queue.SimpleQueue[tuple[str, cf.Future[Any]]] = queue.SimpleQueue()
        lock = threading.Lock()
        stopped = False

        def hand_out() -> None:
            # Called here and, as a job finishes, on the executor's thread: one job more than
            # there are workers is handed out (one waits, sent, for the first worker free, so
            # that no worker waits on this process while it runs a job of its own), and no
            # other job is queued where this process could not take it.
            with lock:
                if stopped or not todo:
                    return
                name = todo.popleft()
                future = executor.submit(_timed, jobs[name])
            future.add_done_callback(lambda f: (hand_out(), finished.put((name, f))))

        out: list[tuple[str, Any]] = []
        try:
            for _ in range(self._workers + 1):
                hand_out()
            while len(out) < len(jobs):
                try:
                    name, future = finished.get_nowait() if todo else finished.get()
                except queue.Empty:
                    with lock:
                        local = todo.pop() if todo else None
                    if local is not None:
                        out.append((local, _timed(jobs[local])))
                    continue
                out.append((name, future.result()))
        finally:
            with lock:
                stopped = True
        return out

    def __enter__(self) -> JobPool:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._executor is not None:
            # On an error or an interrupt, queued jobs are dropped rather than waited for.
            self._executor.shutdown(wait=True, cancel_futures=True)
