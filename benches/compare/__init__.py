"""The 1 kHz cycle of phri side by side with what users would otherwise use.

Run from the repository root::

    python -m benches.compare            # full run (< 3 min on 2 cores)
    python -m benches.compare --quick    # smoke run (< 30 s)
    python -m benches.compare --json results.json

One process, the same seeded inputs for everybody. The cycle is what ``phri.Controller`` does
per tick with ``residual="momentum"`` and no reaction: kinematics, ``M qd``, ``C qd``,
``Cᵀ qd``, ``g``, the momentum-observer update (trapezoid on β), the error residual (phri
computes both residuals every tick, so the references do too), detection and isolation, the
adaptive contact-force/point estimate on the isolated link (link 1 for the 2-link arm),
computed torque and saturation. Inputs are the states of a recorded closed-loop run of phri with
the exact plant and a seeded noisy push (:mod:`benches.compare.scenario`); every implementation
replays them and must reproduce phri's torques, residuals and estimates (to 1e-9) before it is
timed.

Implementations (rows of the table):

- ``phri per call``: ``Controller.step_scalars(q0, q1, qd0, qd1)`` from a Python loop, the
  fastest honest per-tick call (plain floats in, a tuple out); ``phri step(arrays)`` for
  reference;
- ``phri batch``: ``phri.simulate`` (controller + exact RK4 plant, N ticks in one call), with
  and without the recorded log;
- plain Python floats, pure NumPy, numba ``@njit`` (per step with arrays, per step with
  scalars, and whole loops inside one jitted call), Pinocchio (``pin``; the dynamics terms,
  with NumPy glue for the rest);
- the native limit (:mod:`benches.compare.native`): phri's algorithm written by hand in plain C
  (``benches/native/``), built here at -O3 — the cycle over the recorded states and both closed
  loops in one C call each, and the thinnest CPython extension around it per call. It must
  agree with phri to 1e-15.

**The NumPy, plain-Python, numba and Pinocchio cycles in this package are reference
implementations for benchmarking only**: they exist to be compared against phri, not to be
used (phri is the implementation; these carry no input validation and only the settings the
benchmark uses).

Timing: each per-call figure is the mean over a batch of back-to-back calls (a pair of
``perf_counter_ns`` calls costs 60–100 ns, more than some of the calls), with the median over
repeats; implementations are timed round-robin within each repeat so that a busy machine
slows them alike. Ratios are to phri per call.
"""
