"""Running a sweep: local processes or a Dask cluster, every finished run committed to the
sweep's database (`store.Store`) in its own transaction.

At most a few runs per worker are in flight, and each finished row is committed at once, so
memory stays flat however large N is. An interrupted sweep (Ctrl-C, a killed worker, a killed
sweep) keeps every committed row; `resume=True` runs only the missing indices. A worker that
dies is replaced and its run retried; a worker whose parent dies (the sweep killed with
``kill -9``) exits by itself within a second (it watches the parent). Local workers are
started with the "spawn" method (no fork of a process with threads): a script that calls
`run_sweep` must guard its top level with ``if __name__ == "__main__":``.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import contextlib
import dataclasses
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from phri import PhriError
from phri._parallel import worker_init
from phri.calibration.sweep import progress_bar as _bar
from phri.calibration.sweep import sweep_thresholds as calibrate

from .runs import run_index
from .spec import SweepSpec
from .store import Store

__all__ = ["SweepResult", "run_sweep"]


@dataclass
class SweepResult:
    """What `run_sweep` did.

    Attributes:
        path: the sweep database.
        total: runs in the sweep; done: rows in the database now; ran: rows written by this
        call; skipped: rows already there (resume).
        errors: rows with status "error" written by this call.
        interrupted: whether the call was interrupted (Ctrl-C) before the end.
        wall_s: wall time of the runs (s).
        thresholds: the detection thresholds used, per "sensors/friction".
    """

    path: Path
    total: int
    done: int
    ran: int
    skipped: int
    errors: int
    interrupted: bool
    wall_s: float
    thresholds: dict[str, list[float]] = field(default_factory=dict)


def _pool(workers: int) -> cf.ProcessPoolExecutor:
    ctx = multiprocessing.get_context("spawn")
    return cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=worker_init)


def _warm_up() -> None:
    """A worker's imports of what a run needs (the simulated world, pymunk)."""
    from phri import sim  # noqa: F401
    from phri.safety import collisions  # noqa: F401


def _started_pool(workers: int) -> cf.ProcessPoolExecutor:
    """A local pool whose workers are starting and importing (`_warm_up`) while the caller
    goes on; the sweep's calibration is its first work, then the runs."""
    ex = _pool(workers)
    for _ in range(workers):
        ex.submit(_warm_up)
    return ex


def _local_rows(
    indices: Iterable[int],
    args: tuple,
    workers: int,
    max_restarts: int = 3,
    pool: cf.ProcessPoolExecutor | None = None,
) -> Iterator[dict[str, Any]]:
    """Rows of `indices` from a local process pool (the first one `pool` if given), in
    completion order. A dead worker (the pool breaks) is replaced and the unfinished runs
    retried, up to `max_restarts` times."""
    source = iter(indices)
    retry: collections.deque[int] = collections.deque()  # in flight when a worker died
    restarts = 0
    while True:
        todo = _chain(retry, source)  # what a dead pool left in `retry` comes first
        inflight: dict[cf.Future, int] = {}
        ex, pool = pool if pool is not None else _pool(workers), None
        try:
            for i in todo:
                inflight[ex.submit(run_index, i, *args)] = i
                if len(inflight) >= 3 * workers:
                    break
            while inflight:
                done, _ = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    row = fut.result()  # BrokenProcessPool if a worker died: still in flight
                    del inflight[fut]
                    yield row
                    nxt = next(todo, None)
                    if nxt is not None:
                        inflight[ex.submit(run_index, nxt, *args)] = nxt
            return
        except cf.process.BrokenProcessPool:
            retry.extendleft(sorted(inflight.values(), reverse=True))
            restarts += 1
            if restarts > max_restarts:
                raise PhriError(
                    f"sweep: worker processes died {restarts} times; the finished rows are "
                    f"kept (run again with --resume; a script calling run_sweep needs an "
                    f"`if __name__ == '__main__':` guard)",
                    arg="sweep",
                ) from None
        finally:
            ex.shutdown(wait=False, cancel_futures=True)


def _chain(retry: collections.deque[int], rest: Iterator[int]) -> Iterator[int]:
    """The runs to retry first (the deque may grow while this is consumed), then `rest`."""
    while True:
        if retry:
            yield retry.popleft()
            continue
        nxt = next(rest, None)
        if nxt is None:
            return
        yield nxt


def _connect(scheduler: Any) -> tuple[Any, bool]:
    """A `distributed.Client` for `scheduler` (an address or a client) and whether we own it."""
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise PhriError(
            "scheduler: Dask is not installed; pip install 'phri[sweep]' (dask[distributed])",
            arg="scheduler",
        ) from exc
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    try:
        return distributed.Client(scheduler, timeout=10), True
    except Exception as exc:  # distributed raises many kinds (OSError, TypeError for tls://…)
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise PhriError(
            f"scheduler: cannot connect to {scheduler!r} ({why})", arg="scheduler"
        ) from None


def _dask_rows(indices: Iterable[int], args: tuple, client: Any) -> Iterator[dict[str, Any]]:
    """Rows of `indices` from a Dask distributed cluster, in completion order. Dask reruns a
    run whose worker died (up to 3 times)."""
    import distributed

    slots = max(sum(client.nthreads().values()), 1)
    todo = iter(indices)
    token = f"{os.getpid()}-{time.monotonic_ns()}"

    def submit(i: int) -> Any:
        return client.submit(
            run_index, i, *args, key=f"phri-sweep-{token}-{i}", pure=False, retries=3
        )

    queue = distributed.as_completed(
        [submit(i) for _, i in zip(range(3 * slots), todo, strict=False)]
    )
    for fut in queue:
        row = fut.result()
        fut.release()
        yield row
        nxt = next(todo, None)
        if nxt is not None:
            queue.add(submit(nxt))


def run_sweep(
    spec: SweepSpec,
    path: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    resume: bool = False,
    overwrite: bool = False,
    log_dir: str | os.PathLike | None = None,
    progress: bool = False,
    thresholds: dict[str, list[float]] | None = None,
    announce: Callable[[SweepSpec], None] | None = None,
) -> SweepResult:
    """Runs the sweep `spec` and commits its rows, one transaction each, to the SQLite
    database `path` (`store.Store`; the spec and the thresholds are stored in it too).

    Args:
        spec: what to draw (`SweepSpec`).
        path: the sweep database (e.g. "sweep.db").
        workers: local processes (default: every core); ignored with `scheduler`.
        scheduler: a Dask scheduler address ("tcp://host:8786") or a `distributed.Client`.
        resume: keep the rows already in `path` and run only the missing indices; the sweep's
            settings are read from the database (`spec` may only raise n).
        overwrite: start over when `path` exists (only a phri sweep database is replaced).
        log_dir: also save every run's phri.sim log there (run<index>.npz).
        progress: a tqdm bar on stderr.
        thresholds: detection thresholds per "sensors/friction" (default: `calibrate`).
        announce: called with the sweep's spec once everything is checked, before the runs.

    Everything is checked before a file is written: the spec, an existing file (refused
    unless resumed or overwritten), the scheduler, and the controller settings against the
    thresholds. A second sweep writing to the same file is refused (the first keeps running).
    Ctrl-C stops the sweep with every finished row committed; the result says `interrupted`
    and the database can be resumed.
    """
    spec = spec.validate()
    p = Path(path)
    store: Store | None = None
    if resume:
        store = Store.resume(p)
        stored = store.spec
        if replace(stored, n=spec.n) != spec:
            store.close()
            diff = [
                f.name
                for f in dataclasses.fields(SweepSpec)
                if f.name != "n" and getattr(stored, f.name) != getattr(spec, f.name)
            ]
            raise PhriError(
                f"{p}: was started with other settings ({', '.join(diff)}); resume with the "
                f"same settings, or write to another file"
            )
        thresholds = store.thresholds
    elif p.exists() and not overwrite:
        raise PhriError(f"{p}: exists; use --resume to continue it or --overwrite to start over")
    pool: cf.ProcessPoolExecutor | None = None
    try:
        client, own_client = _connect(scheduler) if scheduler is not None else (None, False)
        try:
            if store is None:
                if thresholds is None:
                    if client is None:  # the pairs calibrate on the sweep's own workers
                        pool = _started_pool(_workers(workers))
                    thresholds = calibrate(spec, progress=progress, executor=pool)
                check_controller(spec, thresholds)
                store = Store.create(p, spec, thresholds, overwrite=overwrite)
            elif spec.n > store.spec.n:
                store.set_n(spec.n)
            if announce is not None:
                announce(store.spec)
            return _run(store, workers, client, log_dir, progress, pool)
        finally:
            if own_client:
                client.close()
    finally:
        if pool is not None:  # the runs shut it down; this is for an error before them
            pool.shutdown(wait=False, cancel_futures=True)
        if store is not None:
            store.close()


def _workers(workers: int | None) -> int:
    return workers or os.cpu_count() or 1


def check_controller(spec: SweepSpec, thresholds: dict[str, list[float]]) -> None:
    """Builds the controller of every sensors/friction pair once (the calibrated thresholds with
    `spec.controller`), so that a setting the thresholds make invalid (a contact level above a
    threshold, say) fails here, naming the setting, instead of in every run."""
    import phri
    from phri.sim import ControllerConfig

    arm = phri.PlanarArm.default()
    for key, thr in thresholds.items():
        cfg = replace(
            ControllerConfig(residual=spec.residual, threshold=tuple(thr)), **dict(spec.controller)
        )
        try:
            phri.Controller(arm, **cfg.kwargs())
        except phri.PhriError as exc:
            raise exc.restated(f"{exc} (with the thresholds calibrated for {key})") from None


def _run(
    store: Store,
    workers: int | None,
    client: Any,
    log_dir: str | os.PathLike | None,
    progress: bool,
    pool: cf.ProcessPoolExecutor | None = None,
) -> SweepResult:
    spec, thresholds = store.spec, store.thresholds
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
    skipped = store.done()
    todo = store.missing()
    args = (spec.to_dict(), thresholds, None if log_dir is None else str(log_dir))
    ran = errors = 0
    interrupted = False
    t0 = time.perf_counter()
    bar = _bar(spec.n, "sweep", progress, initial=skipped)
    if client is not None:
        rows = _dask_rows(todo, args, client)
    else:
        rows = _local_rows(todo, args, _workers(workers), pool=pool)
    try:
        for row in rows:
            store.add(row)
            ran += 1
            errors += row["status"] != "ok"
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        with contextlib.suppress(Exception):
            rows.close()  # type: ignore[attr-defined]
        if bar is not None:
            bar.close()
    return SweepResult(
        path=store.path,
        total=spec.n,
        done=store.done(),
        ran=ran,
        skipped=skipped,
        errors=errors,
        interrupted=interrupted,
        wall_s=time.perf_counter() - t0,
        thresholds=thresholds,
    )
