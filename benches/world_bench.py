"""Wall time of the simulated world's 1 kHz loop against its physics engine's floor.

Run from the repository root::

    python benches/world_bench.py                 # ~1 min on 2 cores
    python benches/world_bench.py --quick         # smoke run (~10 s)
    python benches/world_bench.py --json out.json

For each scenario and substep count (physics steps per 1 ms control period) it reports the wall
and CPU time of `phri.sim.Simulation.run` per simulated second, and the **floor**: the same
pymunk space (the scenario's scene, built by `Simulation`, from the same initial state) stepped
`substeps` times per tick with nothing else — a Python loop calling pymunk's C step
(``cpSpaceStep``) directly, the cheapest way Python can drive it. The **ratio** run / floor is
what the world adds to the physics (target ≤ 2.5× at 10 substeps). Every figure is the median
over the repeats; within each repeat the scenarios and their floors are timed round-robin, so a
busy machine slows them alike, and each ratio is taken within one repeat.

The floor's scene is the run's at t = 0: without torques the arm drifts and the hand's wrist
stays put, so in the held-contact floor the hand never touches the arm; the contact the real
run has makes its physics a little dearer than this floor.

Scenarios:

- ``default``: ``sim.Scenario()`` with every default: the arm holds the experiment pose
  (0, 0.6) with LuGre joint friction and a ×4 encoder with the 50 Hz tracking loop, no human;
- ``free motion``: ``sim.free_motion()``: the calibration sinusoid, ideal sensors, no friction;
- ``held contact``: ``sim.held_contact(sensors="paper", friction="lugre")``: Experiment 1 with
  the paper-like sensors and LuGre friction, the hand pressing (the heaviest path: the hand
  script every tick, contact in every substep).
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
from pymunk._chipmunk import lib

SCENARIOS = {
    "default": lambda: sim.Scenario(name="default"),
    "free motion": lambda: sim.free_motion(),
    "held contact": lambda: sim.held_contact(sensors="paper", friction="lugre"),
}
#: Largest run / floor ratio aimed at, per substep count.
TARGETS = {10: 2.5}


def scenario(name: str, substeps: int, duration: float) -> sim.Scenario:
    """The named scenario with `substeps` physics steps per period, cut to `duration` (s)."""
    sc = SCENARIOS[name]()
    return replace(sc, duration=duration, world=replace(sc.world, substeps=substeps))


def time_plain(sc: sim.Scenario) -> tuple[float, float]:
    """Wall and CPU time (s) of one run (the Simulation is built outside the timers)."""
    s = sim.Simulation(sc)
    c0, t0 = time.process_time(), time.perf_counter()
    s.run(progress=False)
    return time.perf_counter() - t0, time.process_time() - c0


def time_split(sc: sim.Scenario) -> dict[str, float]:
    """µs per tick of one run with `profile=True`: inside the world's Rust calls, the Python
    around them, and the scenario's pymunk floor (`time_floor`) for comparison."""
    s = sim.Simulation(sc)
    s.run(progress=False, profile=True)
    t = s.timing
    assert t is not None
    per = 1e6 / t["ticks"]
    return {
        "world (Rust)": t["world"] * per,
        "python": t["python"] * per,
        "pymunk floor": time_floor(sc)[0] * per,
    }


def time_floor(sc: sim.Scenario) -> tuple[float, float]:
    """Wall and CPU time (s) of the scenario's pymunk space alone: stepped `substeps` times per
    tick for the run's ticks, from the run's initial state, nothing else."""
    s = sim.Simulation(sc)
    s.world.set_state(s.q0, s.qd0)
    step, space = lib.cpSpaceStep, s.world.space._space
    sub, h = s.world.substeps, s.world.h
    c0, t0 = time.process_time(), time.perf_counter()
    for _ in range(s.ticks):
        for _ in range(sub):
            step(space, h)
    return time.perf_counter() - t0, time.process_time() - c0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="2 s runs, 2 repeats")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated s per run")
    parser.add_argument("--repeats", type=int, default=5, help="runs per figure (median)")
    parser.add_argument("--json", metavar="PATH", help="also write the results as JSON")
    args = parser.parse_args(argv)
    duration, repeats = (2.0, 2) if args.quick else (args.duration, args.repeats)

    cases = [(name, sub) for name in SCENARIOS for sub in (1, 10)]
    samples: dict[tuple[str, int], list[dict[str, float]]] = {c: [] for c in cases}
    for case in cases:  # warm-up (imports, first-call costs)
        time_plain(scenario(*case, duration=0.2))
    for _ in range(repeats):
        for case in cases:
            sc = scenario(*case, duration=duration)
            wall, cpu = time_plain(sc)
            f_wall, f_cpu = time_floor(sc)
            samples[case].append(
                {"wall": wall, "cpu": cpu, "floor_wall": f_wall, "floor_cpu": f_cpu}
            )

    rows = []
    for name, sub in cases:
        s = samples[(name, sub)]

        def med(key: str, s=s) -> float:
            return statistics.median(d[key] for d in s)

        ticks = duration * 1000.0
        rows.append(
            {
                "scenario": name,
                "substeps": sub,
                "us_per_tick": 1e6 * med("wall") / ticks,
                "floor_us_per_tick": 1e6 * med("floor_wall") / ticks,
                "ratio": statistics.median(d["wall"] / d["floor_wall"] for d in s),
                "cpu_us_per_tick": 1e6 * med("cpu") / ticks,
                "floor_cpu_us_per_tick": 1e6 * med("floor_cpu") / ticks,
                "ratio_cpu": statistics.median(d["cpu"] / d["floor_cpu"] for d in s),
                "real_time_factor": duration / med("wall"),
                "target_ratio": TARGETS.get(sub),
            }
        )

    print(f"phri.sim loop vs its pymunk floor, {duration:g} s simulated, median of {repeats}")
    print(
        "| scenario | substeps | run µs/tick | floor µs/tick | run / floor (target) "
        "| CPU run µs/tick | CPU floor µs/tick | CPU run / floor | real-time × |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        target = r["target_ratio"]
        verdict = (
            "" if target is None else f" (≤ {target:g}, {'ok' if r['ratio'] <= target else 'over'})"
        )
        print(
            f"| {r['scenario']} | {r['substeps']} | {r['us_per_tick']:.1f} | "
            f"{r['floor_us_per_tick']:.1f} | {r['ratio']:.2f}×{verdict} | "
            f"{r['cpu_us_per_tick']:.1f} | {r['floor_cpu_us_per_tick']:.1f} | "
            f"{r['ratio_cpu']:.2f}× | {r['real_time_factor']:.0f}× |"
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
