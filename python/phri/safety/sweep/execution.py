"""Running a sweep: local processes or a Dask cluster, rows streamed to the results file.

At most a few runs per worker are in flight, and each finished row is appended to the CSV file
at once (flushed), so memory stays flat however large N is. An interrupted sweep (Ctrl-C, a
killed worker or a killed sweep) keeps every finished row; `resume=True` runs only the missing
indices. A worker that dies is replaced and its run retried. Local workers are started with the
"spawn" method (no fork of a process with threads): a script that calls `run_sweep` must guard
its top level with ``if __name__ == "__main__":``.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import dataclasses
import multiprocessing
import os
import signal
import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from phri import PhriError

from .calibration import _bar, calibrate
from .runs import run_index
from .spec import SweepSpec
from .store import (
    ROW_FIELDS,
    _done_indices,
    _meta_path,
    _read_meta,
    _repair,
    format_row,
    write_meta,
)

__all__ = ["SweepResult", "run_sweep"]


@dataclass
class SweepResult:
    """What `run_sweep` did.

    Attributes:
        path: the results file.
        total: runs in the sweep; done: rows in the file now; ran: rows written by this call;
        skipped: rows already there (resume).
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


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group: the parent handles it and keeps every finished
    # row; workers finish or drop their current run quietly.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _local_rows(
    indices: list[int],
    args: tuple,
    workers: int,
    max_restarts: int = 3,
) -> Iterator[dict[str, Any]]:
    """Rows of `indices` from a local process pool, in completion order. A dead worker (the
    pool breaks) is replaced and the unfinished runs retried, up to `max_restarts` times."""
    remaining = list(indices)
    restarts = 0
    ctx = multiprocessing.get_context("spawn")
    while remaining:
        todo = iter(list(remaining))
        finished: set[int] = set()
        inflight: dict[cf.Future, int] = {}
        ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
        try:
            for i in todo:
                inflight[ex.submit(run_index, i, *args)] = i
                if len(inflight) >= 3 * workers:
                    break
            while inflight:
                done, _ = cf.wait(inflight, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    i = inflight.pop(fut)
                    row = fut.result()  # BrokenProcessPool if a worker died
                    finished.add(i)
                    yield row
                    nxt = next(todo, None)
                    if nxt is not None:
                        inflight[ex.submit(run_index, nxt, *args)] = nxt
            remaining = []
        except cf.process.BrokenProcessPool:
            remaining = [i for i in remaining if i not in finished]
            restarts += 1
            if restarts > max_restarts:
                raise PhriError(
                    f"sweep: worker processes died {restarts} times; the finished rows are "
                    f"kept, {len(remaining)} runs are missing (run again with --resume; a "
                    f"script calling run_sweep needs an `if __name__ == '__main__':` guard)"
                ) from None
        finally:
            ex.shutdown(wait=False, cancel_futures=True)


def _connect(scheduler: Any) -> tuple[Any, bool]:
    """A `distributed.Client` for `scheduler` (an address or a client) and whether we own it."""
    try:
        import distributed
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise PhriError(
            "scheduler: Dask is not installed; pip install 'phri[sweep]' (dask[distributed])"
        ) from exc
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    try:
        return distributed.Client(scheduler, timeout=10), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise PhriError(f"scheduler: cannot connect to {scheduler!r} ({exc})") from exc


def _dask_rows(indices: list[int], args: tuple, client: Any) -> Iterator[dict[str, Any]]:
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
) -> SweepResult:
    """Runs the sweep `spec` and streams its rows into the CSV file `path`.

    Args:
        spec: what to draw (`SweepSpec`).
        path: the results table (CSV, one row per run, `ROW_FIELDS`); its settings go to
            ``<path>.meta.json``.
        workers: local processes (default: every core); ignored with `scheduler`.
        scheduler: a Dask scheduler address ("tcp://host:8786") or a `distributed.Client`.
        resume: keep the rows already in `path` and run only the missing indices; the sweep's
            settings are read from the meta file (`spec` may only raise n).
        overwrite: start over when `path` exists.
        log_dir: also save every run's phri.sim log there (run<index>.npz).
        progress: a tqdm bar on stderr.
        thresholds: detection thresholds per "sensors/friction" (default: `calibrate`).

    Ctrl-C stops the sweep after writing every finished row; the result says `interrupted`
    and the file can be resumed.
    """
    spec = spec.validate()
    p = Path(path)
    meta_p = _meta_path(p)
    done: set[int] = set()
    if resume:
        if not p.exists() or not meta_p.exists():
            raise PhriError(f"{p}: nothing to resume (the results or {meta_p.name} is missing)")
        meta = _read_meta(meta_p)
        stored = SweepSpec.from_dict(meta["spec"])
        if replace(stored, n=spec.n) != spec:
            diff = [
                f.name
                for f in dataclasses.fields(SweepSpec)
                if f.name != "n" and getattr(stored, f.name) != getattr(spec, f.name)
            ]
            raise PhriError(
                f"{p}: was started with other settings ({', '.join(diff)}); resume with the "
                f"same settings, or write to another file"
            )
        spec = replace(stored, n=max(spec.n, stored.n))
        thresholds = meta["thresholds"]
        _repair(p)
        done = _done_indices(p)
    elif p.exists() and not overwrite:
        raise PhriError(f"{p}: exists; use --resume to continue it or --overwrite to start over")
    client, own_client = _connect(scheduler) if scheduler is not None else (None, False)
    try:
        return _run(spec, p, meta_p, done, resume, thresholds, workers, client, log_dir, progress)
    finally:
        if own_client:
            client.close()


def _run(
    spec: SweepSpec,
    p: Path,
    meta_p: Path,
    done: set[int],
    resume: bool,
    thresholds: dict[str, list[float]] | None,
    workers: int | None,
    client: Any,
    log_dir: str | os.PathLike | None,
    progress: bool,
) -> SweepResult:
    if thresholds is None:
        thresholds = calibrate(spec, progress=progress)
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_meta(meta_p, spec, thresholds)
    todo = [i for i in range(spec.n) if i not in done]
    args = (spec.to_dict(), thresholds, None if log_dir is None else str(log_dir))
    mode = "a" if resume else "w"
    ran = errors = 0
    interrupted = False
    t0 = time.perf_counter()
    bar = _bar(spec.n, "sweep", progress, initial=len(done))
    with p.open(mode, newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        if mode == "w" or fh.tell() == 0:
            writer.writerow(ROW_FIELDS)
            fh.flush()
        if client is not None:
            rows = _dask_rows(todo, args, client)
        else:
            rows = _local_rows(todo, args, workers or os.cpu_count() or 1)
        try:
            for row in rows:
                writer.writerow(format_row(row))
                fh.flush()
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
        path=p,
        total=spec.n,
        done=len(done) + ran,
        ran=ran,
        skipped=len(done),
        errors=errors,
        interrupted=interrupted,
        wall_s=time.perf_counter() - t0,
        thresholds=thresholds,
    )
