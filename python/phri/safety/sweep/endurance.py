"""Free-motion endurance: hours of contact-free motion per sensors/friction setting, for a
false-alarm rate with a confidence bound.

`endurance_spec` is a `SweepSpec` of free runs only: each run is one chunk of `chunk_s` seconds
of a *varied* trajectory (`varied_reference`: a sum of sinusoids per joint drawn from the run's
seed, inside the speed and acceleration envelope of the validation trajectory, itself inside
the calibration trajectory's), the
sensors/friction settings taken in turn (run i has setting i mod the number of settings), no
reaction (a latched reaction would hide the false alarms after the first). Every chunk is a row
of the sweep database, committed on its own, so an interrupted endurance run resumes where it
stopped; the rows are those of any sweep, and `summarize` reports the false alarms per setting
with the exact Poisson bound (`poisson_upper_bound`).

Each chunk runs in the simulated world's Rust loop (`phri.sim.Simulation` without a human: the
pymunk arm stepped from Rust with the sweep's joint friction, encoder, velocity estimate and
motors; the reference rows handed to Rust at once), so no Python runs per tick.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from phri import PhriError
from phri._checks import number, numbers, whole

from .spec import MAX_RUNS, SweepSpec

__all__ = [
    "CHUNK_S",
    "ENDURANCE_HOURS",
    "endurance_spec",
    "poisson_upper_bound",
    "varied_reference",
]

#: Simulated free motion per setting the endurance preset aims at (h).
ENDURANCE_HOURS = 50.0
#: Length of one endurance chunk, one row of the database (s of simulated motion).
CHUNK_S = 60.0
#: Sinusoids summed per joint in a varied trajectory.
_COMPONENTS = 3


def endurance_spec(
    hours: float = ENDURANCE_HOURS,
    *,
    chunk_s: float = CHUNK_S,
    sensors: Sequence[str] | None = None,
    friction: Sequence[str] | None = None,
    seed: int = 0,
    residual: str = SweepSpec.residual,
    mismatch: float = SweepSpec.mismatch,
    controller: tuple[tuple[str, object], ...] = (),
) -> SweepSpec:
    """The endurance sweep: at least `hours` (h) of free motion for each sensors/friction pair
    (default: every sensor preset and every friction model of `phri.sim`), in chunks of
    `chunk_s` (s). The thresholds are calibrated as for any sweep (`calibrate`)."""
    from phri.sim import FRICTION_PRESETS, SENSOR_PRESETS

    if not (isinstance(hours, (int, float)) and math.isfinite(hours) and hours > 0):
        raise PhriError(f"hours: must be a finite number > 0, got {hours!r}")
    spec = SweepSpec(
        n=1,
        seed=seed,
        kinds=(("free", 1.0),),
        reactions=("none",),
        sensors=tuple(sensors) if sensors is not None else tuple(SENSOR_PRESETS),
        friction=tuple(friction) if friction is not None else tuple(FRICTION_PRESETS),
        mismatch=mismatch,
        residual=residual,
        controller=controller,
        free_s=float(chunk_s),
        trajectory="varied",
        assign="cycle",
    ).validate()
    per_setting = max(math.ceil(round(hours * 3600.0 / float(chunk_s), 9)), 1)
    pairs = len(spec.sensors) * len(spec.friction)
    if pairs * per_setting > MAX_RUNS:
        raise PhriError(
            f"hours, chunk_s: {hours} h per setting in chunks of {chunk_s} s is "
            f"{pairs * per_setting} runs for {pairs} settings; a sweep holds at most {MAX_RUNS}",
            arg="hours",
        )
    return replace(spec, n=pairs * per_setting).validate()


def varied_reference(
    seed: int,
    ticks: int,
    dt: float,
    *,
    offset: Sequence[float],
    amplitude: Sequence[float],
    omega: Sequence[float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A varied free-motion reference: per joint j, q_j = offset_j + Σ_k a_jk sin(ω_jk t + φ_jk)
    over `_COMPONENTS` sinusoids, with ω_jk uniform in [0.3, 1] × `omega`_j, phases uniform,
    and the amplitudes scaled so that the motion stays inside the envelope of the sinusoid
    (`offset`, `amplitude`, `omega`): Σ_k a_jk ≤ A_j, Σ_k a_jk ω_jk ≤ A_j Ω_j (peak speed) and
    Σ_k a_jk ω_jk² ≤ A_j Ω_j² (peak acceleration), times an intensity uniform in [0.5, 1].
    Returns (q_d, qd_d, qdd_d), each (ticks, n) in rad, rad/s, rad/s²; drawn from `seed`
    alone."""
    seed = whole("seed", seed)
    ticks = whole("ticks", ticks)
    dt = number("dt", dt, low=0.0, low_open=True)
    envelope = {
        "offset": numbers("offset", offset),
        "amplitude": numbers("amplitude", amplitude, low=0.0),
        "omega": numbers("omega", omega, low=0.0, low_open=True),
    }
    n = len(envelope["offset"])
    if any(len(v) != n for v in envelope.values()):
        raise PhriError(
            "offset, amplitude, omega: one value per joint each, got "
            + ", ".join(str(len(v)) for v in envelope.values()),
            arg="offset",
        )
    rng = np.random.default_rng(np.random.SeedSequence((int(seed), 0x5EED)))
    a_env = envelope["amplitude"]
    w_env = envelope["omega"]
    w = w_env[:, None] * rng.uniform(0.3, 1.0, size=(n, _COMPONENTS))
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(n, _COMPONENTS))
    weight = rng.uniform(0.2, 1.0, size=(n, _COMPONENTS))
    intensity = rng.uniform(0.5, 1.0, size=n)
    scale = np.min(
        np.stack(
            [
                a_env / weight.sum(axis=1),
                a_env * w_env / (weight * w).sum(axis=1),
                a_env * w_env**2 / (weight * w**2).sum(axis=1),
            ]
        ),
        axis=0,
    )
    amp = weight * (scale * intensity)[:, None]
    # Laid out (joint, component, tick), so that every operation runs along the ticks; the
    # values are those of offset + Σ a sin, Σ a ω cos and −Σ a ω² sin, each sine and cosine
    # evaluated once and the components added in order, a_1 + a_2 + a_3.
    t = np.arange(int(ticks), dtype=np.float64) * float(dt)
    arg = w[:, :, None] * t + phase[:, :, None]
    trig = np.sin(arg)
    term = np.multiply(amp[:, :, None], trig)
    q = _components_sum(term)
    np.add(np.asarray(offset, dtype=np.float64)[:, None], q, out=q)
    np.multiply((amp * w**2)[:, :, None], trig, out=term)
    qdd = _components_sum(term)
    np.negative(qdd, out=qdd)
    np.cos(arg, out=trig)
    np.multiply((amp * w)[:, :, None], trig, out=term)
    qd = _components_sum(term)
    q, qd, qdd = (np.ascontiguousarray(x.T) for x in (q, qd, qdd))  # (tick, joint)
    return q, qd, qdd


def _components_sum(term: np.ndarray) -> np.ndarray:
    """Σ_k term[:, k] of a (joint, component, tick) array, added in component order."""
    out = term[:, 0] + term[:, 1]
    for k in range(2, term.shape[1]):
        np.add(out, term[:, k], out=out)
    return out


#: Above this many events the bound is the Wilson–Hilferty form of the χ² quantile, whose
#: relative error there is below 1e-11 (against the exact sum: 2.5e-12 at 10⁶ events), in
#: constant time; at or below it, the exact Poisson sum.
_EXACT_EVENTS = 10**6


def poisson_upper_bound(events: int, hours: float, confidence: float = 0.95) -> float:
    """The exact one-sided upper confidence bound (per hour) of a Poisson rate from `events`
    counted over `hours`: the λ with P(X ≤ events; λ·hours) = 1 − `confidence`, i.e.
    χ²_confidence(2·events + 2) / (2·hours); for 0 events −ln(1 − confidence) / hours
    (2.996 / hours at 95 %). NaN without exposure. Above 10⁶ events the χ² quantile is the
    Wilson–Hilferty approximation (relative error below 1e-11 there)."""
    whole("events", events)
    number("confidence", confidence, low=0.0, high=1.0, low_open=True, high_open=True)
    if not (math.isfinite(hours) and hours > 0.0):
        return math.nan
    k = int(events)
    alpha = 1.0 - confidence
    if k == 0:
        return -math.log(alpha) / hours
    if k > _EXACT_EVENTS:
        nu = 2.0 * k + 2.0
        c = 2.0 / (9.0 * nu)
        z = statistics.NormalDist().inv_cdf(confidence)
        return nu * (1.0 - c + z * math.sqrt(c)) ** 3 / (2.0 * hours)
    # The terms of P(X ≤ k; λ) for λ near the bound: those more than 40 √k below k are below
    # e^-800 of the largest and add nothing to a double, so only the window is summed (every
    # term for k up to ~1,700).
    i0 = max(0, k - math.ceil(40.0 * math.sqrt(k + 1.0) + 40.0))
    i = np.arange(i0, k + 1, dtype=np.float64)
    log_fact = math.lgamma(i0 + 1.0) + np.concatenate([[0.0], np.cumsum(np.log(i[1:]))])

    def cdf(lam: float) -> float:
        terms = -lam + i * math.log(lam) - log_fact
        top = float(terms.max())
        return float(math.exp(top) * np.sum(np.exp(terms - top)))

    lo, hi = float(k), float(k) + 10.0 * math.sqrt(k + 1.0) + 10.0
    while cdf(hi) > alpha:  # pragma: no cover - the bracket above holds for every k
        hi *= 2.0
    for _ in range(200):  # bisection to the float resolution
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if cdf(mid) > alpha:
            lo = mid
        else:
            hi = mid
    return hi / hours
