"""The harness: checks every implementation against phri, times them side by side, fits the
growth with n, times the simulated world, prints Markdown and writes JSON.

Entry point: ``python -m benches.compare [--quick] [--json PATH]`` (see the package docstring).
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import phri

from . import cycle2, general, native
from .scenario import DT, Scenario, make_scenario, reference_rows

SIZES = (2, 3, 7, 20, 50)
TOLERANCE = 1e-9
NATIVE_TOLERANCE = 1e-15  # the C reference is the same algorithm: it must agree to rounding
WARM_CALLS = 50  # untimed calls before each timed batch
CHEAP_NS = 5000.0  # per-call implementations below this warm their whole batch first


@dataclass(frozen=True)
class Settings:
    """How much to measure. `quick` is the CI smoke form (< 30 s)."""

    quick: bool = False
    replay_steps: int = 1000  # ticks per per-call batch (the recorded run)
    repeats: int = 31  # batches per implementation (median taken)
    batch_steps: int = 20000  # ticks per phri.simulate call at n = 2
    scaling_repeats: int = 15
    scaling_steps: int = 1000
    world_duration: float = 2.0  # simulated seconds per world run
    world_repeats: int = 5
    sizes: tuple[int, ...] = SIZES

    @classmethod
    def make(cls, quick: bool) -> Settings:
        if not quick:
            return cls()
        return cls(
            quick=True,
            replay_steps=300,
            repeats=5,
            batch_steps=3000,
            scaling_repeats=3,
            scaling_steps=300,
            world_duration=0.5,
            world_repeats=1,
        )


# ============================================================================ implementations
@dataclass
class PerCall:
    """An implementation called once per tick from a Python loop."""

    name: str
    func: Callable[..., Any]
    args: list[tuple]  # one argument tuple per tick
    reset: Callable[[], None]  # back to tick 0 (not timed)
    outputs: Callable[[], Sequence[float]]  # the last tick's outputs (scenario.COLUMNS order)
    note: str = ""
    samples: list[float] = field(default_factory=list)
    warm_calls: int = WARM_CALLS

    def replay(self) -> np.ndarray:
        self.reset()
        rows = []
        for a in self.args:
            self.func(*a)
            rows.append(list(self.outputs()))
        return np.asarray(rows, dtype=float)

    def time_batch(self) -> float:
        """Mean ns per call over one batch of back-to-back calls, after an untimed pass over
        `warm_calls` ticks: the implementations before it in the round-robin evict its code,
        its argument objects and its state from the caches and branch predictors."""
        func, args = self.func, self.args
        self.reset()
        for a in args[: self.warm_calls]:
            func(*a)
        self.reset()
        t0 = time.perf_counter_ns()
        for a in args:
            func(*a)
        t1 = time.perf_counter_ns()
        return (t1 - t0) / len(args)


@dataclass
class Batch:
    """An implementation that runs many ticks in one call: `run()` returns ticks done."""

    name: str
    run: Callable[[], int]
    note: str = ""
    samples: list[float] = field(default_factory=list)

    def time_batch(self) -> float:
        t0 = time.perf_counter_ns()
        steps = self.run()
        t1 = time.perf_counter_ns()
        return (t1 - t0) / steps


def _noop(*args: float) -> None:
    return None


def _floats(q: np.ndarray, qd: np.ndarray) -> list[tuple]:
    return [tuple(a) + tuple(b) for a, b in zip(q.tolist(), qd.tolist(), strict=True)]


def _rows(q: np.ndarray, qd: np.ndarray) -> list[tuple]:
    return [(q[k].copy(), qd[k].copy()) for k in range(len(q))]


def _phri_outputs(ctl: phri.Controller) -> Callable[[], list[float]]:
    def outputs() -> list[float]:
        e = ctl.estimate
        return [
            *ctl.torque,
            *ctl.momentum_residual,
            *ctl.error_residual,
            *e.force,
            e.distance,
            e.moment,
        ]

    return outputs


def phri_per_call(sc: Scenario) -> list[PerCall]:
    q, qd = sc.states()
    ctl = sc.params.controller()
    ctl_arrays = sc.params.controller()
    first = (q[0].copy(), qd[0].copy())
    return [
        PerCall(
            "phri per call: step_scalars(4 floats) -> tuple",
            ctl.step_scalars,
            _floats(q, qd),
            lambda: ctl.reset(*first),
            _phri_outputs(ctl),
            "the fast path for plain floats",
        ),
        PerCall(
            "phri per call: step(q, qd arrays) -> array",
            ctl_arrays.step,
            _rows(q, qd),
            lambda: ctl_arrays.reset(*first),
            _phri_outputs(ctl_arrays),
            "numpy arrays in and out",
        ),
    ]


def python_per_call(sc: Scenario) -> PerCall:
    q, qd = sc.states()
    impl = cycle2.PythonCycle(sc.params)
    first = (*q[0].tolist(), *qd[0].tolist())
    return PerCall(
        "plain Python floats",
        impl.step,
        _floats(q, qd),
        lambda: impl.reset(*first),
        impl.outputs,
        "closed forms, math.sin/cos",
    )


def numpy_per_call(sc: Scenario) -> PerCall:
    q, qd = sc.states()
    impl = cycle2.NumpyCycle2(sc.params)
    return PerCall(
        "NumPy",
        impl.step,
        _rows(q, qd),
        lambda: impl.reset(q[0], qd[0]),
        impl.outputs,
        "2×2 arrays, @, np.linalg.solve",
    )


def pinocchio_per_call(sc: Scenario) -> PerCall:
    q, qd = sc.states()
    impl = general.PinocchioCycle(sc.params)
    return PerCall(
        "Pinocchio + NumPy glue",
        impl.step,
        _rows(q, qd),
        lambda: impl.reset(q[0], qd[0]),
        impl.outputs,
        "crba, computeCoriolisMatrix, computeGeneralizedGravity, forwardKinematics",
    )


def numba_per_call(sc: Scenario) -> list[PerCall]:
    from . import jit

    q, qd = sc.states()
    p = jit.params(sc.params)
    s_arr = np.zeros(jit.N_STATE)
    s_sc = np.zeros(jit.N_STATE)
    out = np.zeros(2)
    first = (*q[0].tolist(), *qd[0].tolist())

    columns = (jit._T0, jit._T1, jit._R0, jit._R1, jit._E0, jit._E1)
    columns += (jit._FX, jit._FY, jit._DIST, jit._MOM)

    def outputs(s: np.ndarray) -> Callable[[], list[float]]:
        return lambda: [float(s[c]) for c in columns]

    return [
        PerCall(
            "numba @njit per step: arrays in/out",
            jit.step_arrays,
            [(p, s_arr, a, b, out) for a, b in _rows(q, qd)],
            lambda: jit.reset(p, s_arr, *first),
            outputs(s_arr),
            "state and parameter arrays, q and qd rows",
        ),
        PerCall(
            "numba @njit per step: 4 floats -> tuple",
            jit.step_scalars,
            [(p, s_sc, *f) for f in _floats(q, qd)],
            lambda: jit.reset(p, s_sc, *first),
            outputs(s_sc),
            "state and parameter arrays, plain floats",
        ),
    ]


def phri_batches(sc: Scenario, steps: int, euler: bool = False) -> list[Batch]:
    reps = -(-steps // sc.steps)
    forces = np.ascontiguousarray(np.tile(sc.forces, (reps, 1))[:steps])
    ctl = sc.params.controller()

    def run(record: bool, integrator: str | None = None) -> Callable[[], int]:
        def go() -> int:
            plant = sc.plant(integrator)
            phri.simulate(
                ctl,
                plant,
                steps,
                forces=forces,
                link=sc.link,
                distance=sc.distance,
                record=record,
            )
            return steps

        return go

    out = [
        Batch(
            "phri batch: simulate(record=False)",
            run(False),
            "controller + exact RK4 plant in Rust, no log",
        ),
        Batch(
            "phri batch: simulate(record=True)",
            run(True),
            "the same with every signal returned as arrays",
        ),
    ]
    if euler and plant_has_integrator():
        out.append(
            Batch(
                "phri batch: simulate(record=False), Euler plant",
                run(False, "euler"),
                "semi-implicit Euler plant (one dynamics evaluation per tick)",
            )
        )
    return out


def plant_has_integrator() -> bool:
    """Whether this build of phri has `Plant(..., integrator=...)`."""
    try:
        phri.Plant(phri.PlanarArm.default(), DT, integrator="euler")
    except TypeError:
        return False
    return True


def numba_batches(sc: Scenario, steps: int) -> list[Batch]:
    from . import jit

    p = jit.params(sc.params)
    s = np.zeros(jit.N_STATE)
    reps = -(-steps // sc.steps)
    forces = np.ascontiguousarray(np.tile(sc.forces, (reps, 1))[:steps])
    x0 = np.array([*sc.params.q_d, 0.0, 0.0])
    out_q = np.zeros((steps, 2))
    q, qd = sc.states()
    out = np.zeros((len(q), jit.N_OUT))
    first = (*q[0].tolist(), *qd[0].tolist())

    def closed() -> int:
        jit.closed_loop(p, s, x0.copy(), forces, sc.link, sc.distance, out_q)
        return steps

    def replay() -> int:
        jit.reset(p, s, *first)
        jit.replay(p, s, q, qd, out)
        return len(q)

    return [
        Batch(
            "numba @njit closed loop (cycle + RK4 plant in one call)",
            closed,
            "the counterpart of phri.simulate(record=False)",
        ),
        Batch(
            "numba @njit replay (cycle only, whole log in one call)",
            replay,
            "no plant: the cycle's native cost",
        ),
    ]


NATIVE_STEP = "native limit: C extension step(4 floats) -> tuple"
NATIVE_RK4 = "native limit: C closed loop (cycle + RK4 plant in one call)"
NATIVE_EULER = "native limit: C closed loop (cycle + Euler plant in one call)"


def native_per_call(sc: Scenario, nat: native.Native) -> PerCall:
    q, qd = sc.states()
    first = (*q[0].tolist(), *qd[0].tolist())
    return PerCall(
        NATIVE_STEP,
        nat.step,
        _floats(q, qd),
        lambda: nat.reset(*first),
        nat.outputs,
        "the thinnest hand-written extension around the C cycle (vectorcall)",
    )


def native_batches(sc: Scenario, nat: native.Native, steps: int) -> list[Batch]:
    reps = -(-steps // sc.steps)
    forces = np.ascontiguousarray(np.tile(sc.forces, (reps, 1))[:steps])
    x0 = np.array([*sc.params.q_d, 0.0, 0.0])
    q, qd = sc.states()
    first = (*q[0].tolist(), *qd[0].tolist())

    def loop(euler: bool) -> Callable[[], int]:
        def go() -> int:
            return nat.closed_loop(x0, forces, sc.link, sc.distance, euler)

        return go

    def replay() -> int:
        nat.reset(*first)
        nat.replay(q, qd)
        return len(q)

    return [
        Batch(NATIVE_RK4, loop(False), "plain C -O3 (benches/native): phri's algorithm by hand"),
        Batch(NATIVE_EULER, loop(True), "the same with the semi-implicit Euler plant"),
        Batch(
            "native limit: C replay (cycle only, whole log in one call)",
            replay,
            "the cycle's native cost",
        ),
    ]


def check_native(sc: Scenario, nat: native.Native) -> dict[str, float]:
    """The C reference against phri's recorded run: the cycle's outputs, and q of both closed
    loops, to NATIVE_TOLERANCE."""
    q, qd = sc.states()
    out = np.zeros((len(q), native.OUT))
    nat.reset(*q[0].tolist(), *qd[0].tolist())
    nat.replay(q, qd, out)
    tol = NATIVE_TOLERANCE
    errs = {"native replay": check_rows("native replay", out, reference_rows(sc.log), tol)}
    x0 = np.array([*sc.params.q_d, 0.0, 0.0])
    for name, integrator in (("rk4", None), ("euler", "euler")):
        log = phri.simulate(
            sc.params.controller(),
            sc.plant(integrator),
            sc.steps,
            forces=sc.forces,
            link=sc.link,
            distance=sc.distance,
        )
        q_log = np.zeros((sc.steps, 2))
        done = nat.closed_loop(x0, sc.forces, sc.link, sc.distance, integrator is not None, q_log)
        if done != sc.steps:
            raise AssertionError(f"native {name} closed loop stopped at tick {done}")
        key = f"native closed loop {name} (q)"
        errs[key] = check_rows(key, q_log, log["q"], tol)
    return errs


# ================================================================================== checking
def check_rows(name: str, rows: np.ndarray, ref: np.ndarray, tol: float = TOLERANCE) -> float:
    """Max of |a − b| / (1 + |b|) over every output and tick; raises if above `tol`."""
    if rows.shape != ref.shape:
        raise AssertionError(f"{name}: outputs of shape {rows.shape}, phri's {ref.shape}")
    err = np.abs(rows - ref) / (1.0 + np.abs(ref))
    worst = float(np.max(err)) if err.size else 0.0
    if not worst <= tol:
        k, j = np.unravel_index(int(np.argmax(err)), err.shape)
        raise AssertionError(
            f"{name}: disagrees with phri at tick {k}, column {j}: "
            f"{rows[k, j]!r} vs {ref[k, j]!r} (relative {worst:.3g} > {tol:g})"
        )
    return worst


def check_numba_batches(sc: Scenario) -> dict[str, float]:
    """numba's replay and closed loop against phri's recorded run."""
    from . import jit

    p = jit.params(sc.params)
    s = np.zeros(jit.N_STATE)
    q, qd = sc.states()
    out = np.zeros((len(q), jit.N_OUT))
    jit.reset(p, s, *q[0].tolist(), *qd[0].tolist())
    jit.replay(p, s, q, qd, out)
    ref = reference_rows(sc.log)
    errs = {"numba replay": check_rows("numba replay", out, ref)}
    out_q = np.zeros((sc.steps, 2))
    x0 = np.array([*sc.params.q_d, 0.0, 0.0])
    jit.closed_loop(p, s, x0, sc.forces, sc.link, sc.distance, out_q)
    errs["numba closed loop (q)"] = check_rows("numba closed loop", out_q, sc.log["q"])
    return errs


# =================================================================================== timing
def measure(impls: Sequence[PerCall | Batch], repeats: int) -> None:
    """Round-robin: every implementation once per repeat, `repeats` times (GC off)."""
    for impl in impls:  # warm-up (caches, branch predictors, lazy imports)
        ns = impl.time_batch()
        if isinstance(impl, PerCall) and ns < CHEAP_NS:
            # Cheap calls: warm every argument before each timed batch (a cold batch costs
            # a few cache misses per call, ~60 ns, as much as some of the calls).
            impl.warm_calls = len(impl.args)
    enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(repeats):
            for impl in impls:
                impl.samples.append(impl.time_batch())
    finally:
        if enabled:
            gc.enable()


def median(samples: Sequence[float]) -> float:
    return statistics.median(samples) if samples else math.nan


def fit_exponent(ns: Sequence[int], times: Sequence[float]) -> float:
    """Slope of log(time) against log(n), least squares."""
    x = np.log(np.asarray(ns, dtype=float))
    y = np.log(np.asarray(times, dtype=float))
    return float(np.polyfit(x, y, 1)[0])


def _fmt_ns(ns: float) -> str:
    if not math.isfinite(ns):
        return "–"
    if ns >= 1e6:
        return f"{ns / 1e6:.2f} ms"
    if ns >= 1e4:
        return f"{ns / 1e3:.1f} µs"
    if ns >= 1e3:
        return f"{ns / 1e3:.2f} µs"
    return f"{ns:.0f} ns"


# ================================================================================ sections
def optional(module: str) -> bool:
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def cycle_section(settings: Settings, log: Callable[[str], None]) -> dict[str, Any]:
    """The 2-link cycle: every implementation checked, then timed side by side."""
    sc = make_scenario(2, steps=settings.replay_steps)
    ref = reference_rows(sc.log)
    per_call: list[PerCall] = [*phri_per_call(sc), python_per_call(sc), numpy_per_call(sc)]
    batches: list[Batch] = phri_batches(sc, settings.batch_steps, euler=True)
    skipped: dict[str, str] = {}
    errors: dict[str, float] = {}
    if optional("numba"):
        from . import jit

        t0 = time.perf_counter()
        jit.compile_all()
        log(f"numba: compiled in {time.perf_counter() - t0:.1f} s (not timed)")
        per_call += numba_per_call(sc)
        batches += numba_batches(sc, settings.batch_steps)
        errors.update(check_numba_batches(sc))
    else:
        skipped["numba"] = "not installed (pip install numba, or the `bench` extra)"
    if general.pinocchio_available():
        per_call.append(pinocchio_per_call(sc))
    else:
        skipped["Pinocchio"] = "not installed (pip install pin)"
    try:
        nat = native.Native(sc.params)
    except native.NativeUnavailable as exc:
        skipped["native limit (C)"] = str(exc)
    else:
        per_call.append(native_per_call(sc, nat))
        batches += native_batches(sc, nat, settings.batch_steps)
        errors.update(check_native(sc, nat))
    for impl in per_call:
        tol = NATIVE_TOLERANCE if impl.name == NATIVE_STEP else TOLERANCE
        errors[impl.name] = check_rows(impl.name, impl.replay(), ref, tol)
    log(f"checked {len(errors)} implementations against phri (worst {max(errors.values()):.1e})")
    floor = PerCall(
        "(floor: the same Python loop calling a no-op function)",
        _noop,
        per_call[0].args,
        lambda: None,
        lambda: (),
        "included in every per-call row",
    )
    measure([*per_call, floor, *batches], settings.repeats)
    per_call.append(floor)
    base = median(per_call[0].samples)
    base_batch = median(batches[0].samples)
    rows = []
    for impl in per_call:
        t = median(impl.samples)
        rows.append(
            {
                "name": impl.name,
                "kind": "per call",
                "ns": t,
                "ratio": t / base,
                "note": impl.note,
                "check": errors.get(impl.name),  # None: not an implementation
            }
        )
    for b in batches:
        t = median(b.samples)
        rows.append(
            {
                "name": b.name,
                "kind": "batch",
                "ns": t,
                "ratio": t / base,
                "ratio_batch": t / base_batch,
                "note": b.note,
            }
        )
    return {
        "steps_per_batch": settings.replay_steps,
        "batch_steps": settings.batch_steps,
        "repeats": settings.repeats,
        "rows": rows,
        "skipped": skipped,
        "checks": errors,
        "ratios": target_ratios(rows),
    }


def target_ratios(rows: list[dict[str, Any]]) -> dict[str, float]:
    """The ratios the core is held to, from one run's medians (missing rows: NaN)."""
    ns = {r["name"]: r["ns"] for r in rows}

    def ratio(a: str, b: str) -> float:
        return ns.get(a, math.nan) / ns.get(b, math.nan)

    simulate = "phri batch: simulate(record=False)"
    return {
        "step_scalars / C extension step": ratio(
            "phri per call: step_scalars(4 floats) -> tuple", NATIVE_STEP
        ),
        "simulate RK4 / numba closed loop RK4": ratio(
            simulate, "numba @njit closed loop (cycle + RK4 plant in one call)"
        ),
        "simulate RK4 / C closed loop RK4": ratio(simulate, NATIVE_RK4),
        "simulate Euler / C closed loop Euler": ratio(f"{simulate}, Euler plant", NATIVE_EULER),
    }


def scaling_section(settings: Settings, log: Callable[[str], None]) -> dict[str, Any]:
    """The full cycle for n = 2…50: phri per call, phri batch, Pinocchio per call."""
    have_pin = general.pinocchio_available()
    series: dict[str, list[float]] = {
        "phri per call (step_scalars)": [],
        "phri batch (simulate, no log)": [],
        "phri batch (simulate, log)": [],
    }
    if have_pin:
        series["Pinocchio + NumPy per call"] = []
    checks: dict[str, float] = {}
    for n in settings.sizes:
        sc = make_scenario(n, steps=settings.scaling_steps)
        ref = reference_rows(sc.log)
        ctl_impl = phri_per_call(sc)[0]
        impls: list[PerCall | Batch] = [ctl_impl]
        checks[f"phri per call n={n}"] = check_rows(f"phri n={n}", ctl_impl.replay(), ref)
        # Long enough batches at small n, no more than the scaling run at large n.
        steps = min(max(settings.batch_steps * 4 // (n * n), settings.scaling_steps), 20000)
        impls += phri_batches(sc, steps)
        if have_pin:
            pin_impl = pinocchio_per_call(sc)
            checks[f"Pinocchio n={n}"] = check_rows(f"Pinocchio n={n}", pin_impl.replay(), ref)
            impls.append(pin_impl)
        measure(impls, settings.scaling_repeats)
        for name, impl in zip(series, impls, strict=True):
            series[name].append(median(impl.samples))
        log(f"scaling n={n}: " + ", ".join(_fmt_ns(v[-1]) for v in series.values()))
    exponents = {name: fit_exponent(settings.sizes, v) for name, v in series.items()}
    return {"sizes": list(settings.sizes), "ns": series, "exponents": exponents, "checks": checks}


def world_section(settings: Settings, log: Callable[[str], None]) -> dict[str, Any]:
    """Wall time per simulated second of the pymunk world at 1 and 10 substeps: the scenarios
    of ``benches/world_bench.py`` when it is there (timed round-robin, with its per-part split
    of one tick in the full run), else ``phri.sim.free_motion``."""
    try:
        wb = importlib.import_module("benches.world_bench")
    except ImportError:
        wb = None
    if wb is not None and all(hasattr(wb, a) for a in ("SCENARIOS", "scenario", "time_plain")):
        cases = [(name, sub) for name in wb.SCENARIOS for sub in (1, 10)]
        source = "benches.world_bench (scenario, time_plain, time_split)"

        def make(name: str, sub: int, duration: float) -> Any:
            return wb.scenario(name, sub, duration)

        def timed(sc: Any) -> tuple[float, float]:
            return wb.time_plain(sc)

        split = getattr(wb, "time_split", None) if not settings.quick else None
    else:
        from phri import sim

        cases = [("free motion", 1), ("free motion", 10)]
        source = "phri.sim.run(phri.sim.free_motion(...))"

        def make(name: str, sub: int, duration: float) -> Any:
            return sim.free_motion(duration=duration, substeps=sub)

        def timed(sc: Any) -> tuple[float, float]:
            c0, t0 = time.process_time(), time.perf_counter()
            sim.run(sc, progress=False)
            return time.perf_counter() - t0, time.process_time() - c0

        split = None
    duration = settings.world_duration
    for case in cases:  # warm-up (imports, first-call costs)
        timed(make(*case, duration=min(0.2, duration)))
    samples: dict[tuple[str, int], list[tuple[float, float]]] = {c: [] for c in cases}
    for _ in range(settings.world_repeats):
        for case in cases:
            samples[case].append(timed(make(*case, duration=duration)))
    rows = []
    for name, sub in cases:
        wall = statistics.median(w for w, _ in samples[(name, sub)])
        cpu = statistics.median(c for _, c in samples[(name, sub)])
        row: dict[str, Any] = {
            "scenario": name,
            "substeps": sub,
            "duration_s": duration,
            "wall_s_per_sim_s": wall / duration,
            "cpu_s_per_sim_s": cpu / duration,
            "real_time_factor": duration / wall,
            "ns_per_tick": wall / (duration / DT) * 1e9,
        }
        if split is not None:
            row["split_us_per_tick"] = split(make(name, sub, duration))
        rows.append(row)
        log(f"world, {name}, {sub} substeps: {wall / duration:.3f} s per simulated s")
    return {"source": source, "rows": rows}


# ================================================================================== report
def machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    versions = {"python": platform.python_version(), "numpy": np.__version__}
    versions["phri"] = phri.__version__
    for mod in ("numba", "pinocchio"):
        try:
            versions[mod] = importlib.import_module(mod).__version__
        except ImportError:
            versions[mod] = None
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(), **versions}


def markdown(results: dict[str, Any]) -> str:
    cyc = results["cycle"]
    lines = [
        "### The 2-link cycle (observer + computed torque + contact estimate)",
        "",
        "| implementation | per tick | × phri per call | note |",
        "|---|---:|---:|---|",
    ]
    for r in cyc["rows"]:
        lines.append(f"| {r['name']} | {_fmt_ns(r['ns'])} | {r['ratio']:.2f} | {r['note']} |")
    for name, why in cyc["skipped"].items():
        lines.append(f"| {name} | – | – | {why} |")
    lines += ["", "| ratio (medians of this run) | value |", "|---|---:|"]
    lines += [f"| {k} | {v:.2f} |" for k, v in cyc["ratios"].items()]
    sca = results["scaling"]
    lines += [
        "",
        "### Full cycle vs number of links (per tick)",
        "",
        "| series | " + " | ".join(f"n = {n}" for n in sca["sizes"]) + " | exponent |",
        "|---|" + "---:|" * (len(sca["sizes"]) + 1),
    ]
    for name, values in sca["ns"].items():
        cells = " | ".join(_fmt_ns(v) for v in values)
        lines.append(f"| {name} | {cells} | {sca['exponents'][name]:.2f} |")
    world = results["world"]
    lines += [
        "",
        "### Simulated world (pymunk + phri's controller), wall time per simulated second",
        "",
        "| scenario | substeps | wall ms / simulated s | real-time × | per 1 ms tick |",
        "|---|---:|---:|---:|---:|",
    ]
    for r in world["rows"]:
        lines.append(
            f"| {r['scenario']} | {r['substeps']} | {1e3 * r['wall_s_per_sim_s']:.1f} | "
            f"{r['real_time_factor']:.0f} | {_fmt_ns(r['ns_per_tick'])} |"
        )
    lines.append(f"(source: {world['source']})")
    m = results["machine"]
    lines += [
        "",
        f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, NumPy {m['numpy']}, "
        f"numba {m['numba']}, Pinocchio {m['pinocchio']}. Command: `{results['command']}`. "
        f"Medians of {cyc['repeats']} batches of {cyc['steps_per_batch']} back-to-back calls "
        f"(batch rows: {cyc['batch_steps']} ticks per call).",
    ]
    return "\n".join(lines)


def run(
    quick: bool = False,
    log: Callable[[str], None] | None = None,
    settings: Settings | None = None,
) -> dict[str, Any]:
    """Runs every section and returns the results (what --json writes). `settings` overrides
    the sizes chosen by `quick` (the smoke test uses tiny ones)."""
    settings = settings or Settings.make(quick)
    quick = settings.quick
    say = log or (lambda s: print(s, file=sys.stderr, flush=True))
    t0 = time.perf_counter()
    results: dict[str, Any] = {
        "command": "python -m benches.compare" + (" --quick" if quick else ""),
        "machine": machine(),
        "settings": settings.__dict__,
    }
    results["cycle"] = cycle_section(settings, say)
    results["scaling"] = scaling_section(settings, say)
    results["world"] = world_section(settings, say)
    results["elapsed_s"] = time.perf_counter() - t0
    return results


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benches.compare",
        description="phri's 1 kHz cycle side by side with NumPy, plain Python, numba, Pinocchio.",
    )
    parser.add_argument("--quick", action="store_true", help="smoke form (< 30 s)")
    parser.add_argument("--json", metavar="PATH", help="write the results as JSON")
    args = parser.parse_args(argv)
    results = run(quick=args.quick)
    print(markdown(results))
    print(f"\n(total {results['elapsed_s']:.1f} s)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(results, f, indent=2, default=float)
            f.write("\n")
    return 0
