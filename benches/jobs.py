"""Wall time of the jobs a user waits for, each run as a whole process.

Run from the repository root (with phri installed)::

    python benches/jobs.py                     # every job, medians of 3 (~6 min on 2 cores)
    python benches/jobs.py --jobs quick,sweep  # a subset
    python benches/jobs.py --repeat 5 --json out.json
    python benches/jobs.py --jobs quick --workers 1   # the CPU time of the whole job

Each job is a fresh ``python -m phri …`` process writing into a new temporary directory, so
process start, imports, the world, logging, the report and the figures are all in the figure.
The jobs are timed round-robin (job A, job B, …, then again), so a machine that slows down
slows them alike. For every job the table gives the median wall time and its spread; for
``phri reproduce`` it also gives the breakdown the run records itself (``timing_s`` of its
``metrics.json``: the simulation stages), the rest being the report and the figures; the
``startup`` row is a bare ``import phri`` (the floor every job pays). The ``cpu s`` column is
the median user + system time of the job's process and of the children it waited for: all of
``sweep``'s workers, but not ``reproduce``'s, which are forked by a server process that nobody
waits for; ``--workers 1`` runs ``reproduce`` in one process, so that its CPU time is the whole
job's. On a shared machine CPU time varies less than wall time; the idle wall time of a job on
W cores is about its CPU time / W when its work spreads evenly.

Targets (2 cores, medians of 3): ``reproduce`` ≤ 20 s, ``quick`` ≤ 10 s, ``sweep`` (1,000 runs
on 2 workers) ≤ 20 s, 50 h of endurance free motion ≤ 10 min (``endurance``, 1 h: ≤ 12 s).
Timings on a shared machine are noisy: compare rows of one run.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

Command = Callable[[Path], list[str]]

PHRI = [sys.executable, "-m", "phri"]

#: Worker processes of `reproduce` (`--workers`); None: the command's default.
WORKERS: list[str] = []

JOBS: dict[str, Command] = {
    "startup": lambda out: [sys.executable, "-c", "import phri"],
    "quick": lambda out: [*PHRI, "reproduce", "--quick", *WORKERS, "--out", str(out / "r")],
    "reproduce": lambda out: [*PHRI, "reproduce", *WORKERS, "--out", str(out / "r")],
    "sweep": lambda out: [
        *PHRI,
        "sweep",
        "--n",
        "1000",
        "--workers",
        "2",
        "--out",
        str(out / "s.db"),
    ],
    # One hour of the endurance preset's free motion in one setting (the 50 h run is 50 times
    # as much work, in chunks of the same size).
    "endurance": lambda out: [
        *PHRI,
        "sweep",
        "--preset",
        "endurance",
        "--sensors",
        "paper",
        "--friction",
        "lugre",
        "--hours",
        "1",
        "--workers",
        "2",
        "--no-progress",
        "--out",
        str(out / "e.db"),
    ],
}


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(name: str) -> tuple[float, float, dict[str, float]]:
    """Wall time (s) of one run of job `name`, its CPU time (s, see the module docstring) and
    the stage breakdown it recorded, if any."""
    with tempfile.TemporaryDirectory(prefix=f"phri-job-{name}-") as tmp:
        out = Path(tmp)
        c0 = _children_cpu()
        t0 = time.perf_counter()
        done = subprocess.run(JOBS[name](out), capture_output=True, text=True)
        wall = time.perf_counter() - t0
        cpu = _children_cpu() - c0
        if done.returncode != 0:
            raise SystemExit(f"job {name!r} failed ({done.returncode}): {done.stderr.strip()}")
        metrics = out / "r" / "metrics.json"
        stages = json.loads(metrics.read_text()).get("timing_s", {}) if metrics.exists() else {}
    return wall, cpu, stages


STAGE_KINDS = ("calibration", "validation", "experiment 1", "experiment 2", "robustness")


def group_stages(stages: dict[str, float]) -> dict[str, float]:
    """Sums the per-setup stages of a reproduction by kind (calibration, validation, …)."""
    out: dict[str, float] = {}
    for key, seconds in stages.items():
        kind = next((k for k in STAGE_KINDS if key.startswith(k + " ")), None)
        if kind is not None:
            out[kind] = out.get(kind, 0.0) + seconds
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jobs", default=",".join(JOBS), help="comma-separated subset of jobs")
    p.add_argument("--repeat", type=int, default=3, help="runs of each job (median quoted)")
    p.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    p.add_argument("--workers", type=int, help="reproduce's --workers (default: its own)")
    args = p.parse_args(argv)
    if args.workers is not None:
        if args.workers < 1:
            p.error("--workers: must be >= 1")
        WORKERS[:] = ["--workers", str(args.workers)]
    names = [j.strip() for j in args.jobs.split(",") if j.strip()]
    unknown = [j for j in names if j not in JOBS]
    if unknown or args.repeat < 1:
        p.error(f"unknown jobs {unknown} (known: {', '.join(JOBS)})" if unknown else "--repeat")
    walls: dict[str, list[float]] = {j: [] for j in names}
    cpus: dict[str, list[float]] = {j: [] for j in names}
    stages: dict[str, list[dict[str, float]]] = {j: [] for j in names}
    for rep in range(args.repeat):
        for name in names:
            wall, cpu, recorded = run_once(name)
            walls[name].append(wall)
            cpus[name].append(cpu)
            stages[name].append(recorded)
            print(
                f"  run {rep + 1}/{args.repeat} {name}: {wall:.2f} s, cpu {cpu:.2f} s",
                file=sys.stderr,
            )
    result: dict[str, dict[str, object]] = {}
    print(f"{'job':<10} {'median s':>9} {'min':>7} {'max':>7} {'cpu s':>7}")
    for name in names:
        w, c = walls[name], cpus[name]
        row: dict[str, object] = {
            "median_s": statistics.median(w),
            "runs_s": w,
            "cpu_median_s": statistics.median(c),
            "cpu_runs_s": c,
        }
        print(
            f"{name:<10} {statistics.median(w):9.2f} {min(w):7.2f} {max(w):7.2f} "
            f"{statistics.median(c):7.2f}"
        )
        if any(stages[name]):
            grouped = [group_stages(s) for s in stages[name]]
            totals = [s.get("total", 0.0) for s in stages[name]]
            breakdown = {k: statistics.median(g[k] for g in grouped) for k in grouped[0]}
            breakdown["report, figures, start"] = statistics.median(
                wi - ti for wi, ti in zip(w, totals, strict=True)
            )
            for k, v in breakdown.items():
                print(f"  {k:<26} {v:7.2f}")
            row["breakdown_s"] = breakdown
        result[name] = row
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
