"""Wall time of the simulated world's 1 kHz loop `phri.sim.Simulation.run`.

Run from the repository root::

    python benches/world_bench.py                 # ~1 min on 2 cores
    python benches/world_bench.py --quick         # smoke run (~10 s)
    python benches/world_bench.py --json out.json

For each scenario and substep count (physics steps per 1 ms control period) it reports the wall
time per simulated second (ms/s), the real-time factor (simulated s per wall s; targets ≥ 60× at
1 substep and ≥ 25× at 10), the same from the process's CPU time (on a shared machine the wall
time also counts the time spent waiting for a core), and the split of one tick (µs) into:

- pymunk: the C physics step itself (``cpSpaceStep``), timed per substep;
- substep Python: the rest of the substep loop (joint friction, torque writes, force-sensor
  batch reads after each substep);
- Rust step: ``phri.Controller.step_scalars`` (the whole cycle: residuals, detection,
  estimation, control law);
- Rust read-out: reading the controller's state for the log (residuals, reference, estimate);
- glue: everything else in Python (encoder, velocity loop, motors, hand script, J_cᵀF, log row).

The real-time factor comes from runs without instrumentation; the split from separate runs with
it (``Simulation.run(profile=True)`` plus a timer around each ``cpSpaceStep``; the timers add
~0.1 µs per call, charged to the part they wrap). Every figure is the median over the repeats;
scenarios are timed round-robin within each repeat so that a busy machine slows them alike.

Scenarios:

- ``default``: ``sim.Scenario()`` with every default: the arm holds the paper's experiment pose
  (0, 0.6) with LuGre joint friction and a ×4 encoder with the 50 Hz tracking loop, no human;
- ``free motion``: ``sim.free_motion()``: the sinusoid of the first acceptance line, ideal
  sensors, no friction;
- ``held contact``: ``sim.held_contact(sensors="paper", friction="lugre")``: experiment 1 with
  the paper-like sensors and friction, the hand pressing 10 N (the heaviest path: hand script,
  contact every substep).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from dataclasses import replace

from phri import sim
from phri.sim import chipmunk

SCENARIOS = {
    "default": lambda: sim.Scenario(name="default"),
    "free motion": lambda: sim.free_motion(),
    "held contact": lambda: sim.held_contact(sensors="paper", friction="lugre"),
}
TARGETS = {1: 60.0, 10: 25.0}


def scenario(name: str, substeps: int, duration: float) -> sim.Scenario:
    """The named scenario with `substeps` physics steps per period, cut to `duration` (s)."""
    sc = SCENARIOS[name]()
    return replace(sc, duration=duration, world=replace(sc.world, substeps=substeps))


def time_plain(sc: sim.Scenario) -> tuple[float, float]:
    """Wall and CPU time (s) of one uninstrumented run (the Simulation is built outside the
    timers). On a shared machine the CPU time is the cost of the code alone; the wall time
    also counts the time the process waited for a core."""
    s = sim.Simulation(sc)
    c0, t0 = time.process_time(), time.perf_counter()
    s.run(progress=False)
    return time.perf_counter() - t0, time.process_time() - c0


def time_split(sc: sim.Scenario) -> dict[str, float]:
    """µs per tick of each part, from one instrumented run."""
    s = sim.Simulation(sc)
    step = chipmunk.space_step  # the world's one call into pymunk's step
    engine = [0.0]
    perf = time.perf_counter

    def timed_step(space, h):
        t0 = perf()
        step(space, h)
        engine[0] += perf() - t0

    chipmunk.space_step = timed_step
    try:
        s.run(progress=False, profile=True)
    finally:
        chipmunk.space_step = step
    t = s.timing
    assert t is not None
    per = 1e6 / t["ticks"]
    return {
        "pymunk": engine[0] * per,
        "substep Python": (t["physics"] - engine[0]) * per,
        "Rust step": t["controller"] * per,
        "Rust read-out": t["readout"] * per,
        "glue": t["glue"] * per,
        "total (instrumented)": t["total"] * per,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="2 s runs, 2 repeats")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated s per run")
    parser.add_argument("--repeats", type=int, default=5, help="runs per figure (median)")
    parser.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    args = parser.parse_args(argv)
    duration, repeats = (2.0, 2) if args.quick else (args.duration, args.repeats)

    cases = [(name, sub) for name in SCENARIOS for sub in (1, 10)]
    plain: dict[tuple[str, int], list[tuple[float, float]]] = {c: [] for c in cases}
    split: dict[tuple[str, int], list[dict[str, float]]] = {c: [] for c in cases}
    for case in cases:  # warm-up (imports, first-call costs)
        time_plain(scenario(*case, duration=0.2))
    for _ in range(repeats):
        for case in cases:
            sc = scenario(*case, duration=duration)
            plain[case].append(time_plain(sc))
            split[case].append(time_split(sc))

    parts = list(split[cases[0]][0])
    rows = []
    for name, sub in cases:
        wall = statistics.median(w for w, _ in plain[(name, sub)])
        cpu = statistics.median(c for _, c in plain[(name, sub)])
        row = {
            "scenario": name,
            "substeps": sub,
            "wall_ms_per_sim_s": 1e3 * wall / duration,
            "cpu_ms_per_sim_s": 1e3 * cpu / duration,
            "real_time_factor": duration / wall,
            "real_time_factor_cpu": duration / cpu,
            "target": TARGETS[sub],
            "split_us_per_tick": {
                p: statistics.median(d[p] for d in split[(name, sub)]) for p in parts
            },
        }
        rows.append(row)

    head = (
        "| scenario | substeps | wall ms per sim. s | real-time × (target) | CPU ms per sim. s "
        "| real-time × by CPU | " + " | ".join(parts)
    )
    print(f"phri.sim loop, {duration:g} s simulated, median of {repeats}; split in µs per tick")
    print(head + " |")
    print("|---|---|" + "---:|" * (4 + len(parts)))
    for r in rows:
        ok = "ok" if r["real_time_factor"] >= r["target"] else "below"
        cells = " | ".join(f"{r['split_us_per_tick'][p]:.1f}" for p in parts)
        print(
            f"| {r['scenario']} | {r['substeps']} | {r['wall_ms_per_sim_s']:.1f} | "
            f"{r['real_time_factor']:.0f}× (≥ {r['target']:.0f}, {ok}) | "
            f"{r['cpu_ms_per_sim_s']:.1f} | {r['real_time_factor_cpu']:.0f}× | {cells} |"
        )
    if args.json:
        meta = {"python": sys.version.split()[0], "machine": platform.machine()}
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(
                {"duration_s": duration, "repeats": repeats, "rows": rows, **meta}, fh, indent=2
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
