"""Wall time of the jobs a user waits for, each run as a whole process.

Run from the repository root (with phri installed)::

    python benches/jobs.py                     # every job, medians of 3 (~5 min on 2 cores)
    python benches/jobs.py --jobs quick,sweep  # a subset
    python benches/jobs.py --repeat 5 --json out.json

Each job is a fresh ``python -m phri …`` process writing into a new temporary directory, so
process start, imports, the world, logging, the report and the figures are all in the figure.
The jobs are timed round-robin (job A, job B, …, then again), so a machine that slows down
slows them alike. For every job the table gives the median wall time and its spread; for
``phri reproduce`` it also gives the breakdown the run records itself (``timing_s`` of its
``metrics.json``: the simulation stages), the rest being the report and the figures; the
``startup`` row is a bare ``import phri`` (the floor every job pays).

Targets (2 cores, medians of 3): ``reproduce`` ≤ 20 s, ``quick`` ≤ 10 s, ``sweep`` (1,000 runs
on 2 workers) ≤ 20 s. Timings on a shared machine are noisy: compare rows of one run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

Command = Callable[[Path], list[str]]

PHRI = [sys.executable, "-m", "phri"]

JOBS: dict[str, Command] = {
    "startup": lambda out: [sys.executable, "-c", "import phri"],
    "quick": lambda out: [*PHRI, "reproduce", "--quick", "--out", str(out / "r")],
    "reproduce": lambda out: [*PHRI, "reproduce", "--out", str(out / "r")],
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
}


def run_once(name: str) -> tuple[float, dict[str, float]]:
    """Wall time (s) of one run of job `name`, and the stage breakdown it recorded, if any."""
    with tempfile.TemporaryDirectory(prefix=f"phri-job-{name}-") as tmp:
        out = Path(tmp)
        t0 = time.perf_counter()
        done = subprocess.run(JOBS[name](out), capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            raise SystemExit(f"job {name!r} failed ({done.returncode}): {done.stderr.strip()}")
        metrics = out / "r" / "metrics.json"
        stages = json.loads(metrics.read_text()).get("timing_s", {}) if metrics.exists() else {}
    return wall, stages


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
    args = p.parse_args(argv)
    names = [j.strip() for j in args.jobs.split(",") if j.strip()]
    unknown = [j for j in names if j not in JOBS]
    if unknown or args.repeat < 1:
        p.error(f"unknown jobs {unknown} (known: {', '.join(JOBS)})" if unknown else "--repeat")
    walls: dict[str, list[float]] = {j: [] for j in names}
    stages: dict[str, list[dict[str, float]]] = {j: [] for j in names}
    for rep in range(args.repeat):
        for name in names:
            wall, recorded = run_once(name)
            walls[name].append(wall)
            stages[name].append(recorded)
            print(f"  run {rep + 1}/{args.repeat} {name}: {wall:.2f} s", file=sys.stderr)
    result: dict[str, dict[str, object]] = {}
    print(f"{'job':<10} {'median s':>9} {'min':>7} {'max':>7}")
    for name in names:
        w = walls[name]
        row: dict[str, object] = {"median_s": statistics.median(w), "runs_s": w}
        print(f"{name:<10} {statistics.median(w):9.2f} {min(w):7.2f} {max(w):7.2f}")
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
