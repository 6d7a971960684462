"""The scenario parameters of one sweep run, drawn from its own seeded generator."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import phri
from phri._checks import whole
from phri.safety.collisions import BODY_PARTS

from .spec import SweepSpec

__all__ = ["sample"]


def sample(spec: SweepSpec, index: int) -> dict[str, Any]:
    """The scenario parameters of run `index` (a dict of `ROW_FIELDS` inputs), drawn from
    SeedSequence((spec.seed, index)): the same (spec, index) always gives the same draw."""
    whole("index", index)
    lengths = [float(v) for v in phri.PlanarArm.default().lengths]
    rng = np.random.default_rng(np.random.SeedSequence((spec.seed, index)))
    kinds = [k for k, _ in spec.kinds]
    probs = np.array([p for _, p in spec.kinds], dtype=np.float64)
    kind = kinds[int(rng.choice(len(kinds), p=probs / probs.sum()))]
    m = spec.mismatch
    mm = rng.uniform(1.0 - m, 1.0 + m, size=6) if m > 0 else np.ones(6)
    s: dict[str, Any] = {
        "index": int(index),
        "kind": kind,
        "reaction": spec.reactions[int(rng.integers(len(spec.reactions)))],
        "sensors": spec.sensors[int(rng.integers(len(spec.sensors)))],
        "friction": spec.friction[int(rng.integers(len(spec.friction)))],
        "mismatch_mass_0": float(mm[0]),
        "mismatch_mass_1": float(mm[1]),
        "mismatch_inertia_0": float(mm[2]),
        "mismatch_inertia_1": float(mm[3]),
        "mismatch_com_0": float(mm[4]),
        "mismatch_com_1": float(mm[5]),
        "run_seed": int(rng.integers(0, 2**31 - 1)),
        "part": "",
        "region": "",
        "clamped": False,
        "link": -1,
        "distance_m": math.nan,
        "elbow_rad": math.nan,
        "speed_m_s": math.nan,
        "depth_m": math.nan,
        "press_force_n": math.nan,
    }
    # Every kind draws the same number of values below, so adding a kind's field never
    # shifts another kind's draws.
    u = rng.uniform(size=6)
    if kind == "collision":
        part = spec.parts[int(u[0] * len(spec.parts)) % len(spec.parts)]
        link = int(u[1] < 0.5)
        length = lengths[link]
        s.update(
            part=part,
            region=BODY_PARTS[part].region,
            clamped=bool(u[2] < spec.clamp_probability),
            link=link,
            distance_m=float(length * (0.3 + 0.6 * u[3])),
            # link 1: elbow bent forwards (it leads the motion); link 0: folded back, so that
            # the second link trails and the part meets link 0 first.
            elbow_rad=float(0.4 + 0.6 * u[4]) if link == 1 else float(-0.6 - 0.6 * u[4]),
            speed_m_s=float(spec.speed_m_s[0] + (spec.speed_m_s[1] - spec.speed_m_s[0]) * u[5]),
            depth_m=float(spec.depth_m[0] + (spec.depth_m[1] - spec.depth_m[0]) * rng.uniform()),
        )
    elif kind == "press":
        lo, hi = spec.press_force_n
        s.update(
            reaction="none",  # the paper's experiment 1: estimation, no reaction
            part="hand",
            region="hand",
            link=1,
            distance_m=float(lengths[1] * (0.3 + 0.6 * u[3])),
            elbow_rad=0.6,
            press_force_n=float(lo + (hi - lo) * u[5]),
        )
        rng.uniform()
    else:
        rng.uniform()
    if spec.assign == "cycle":  # after every draw: the other fields stay those of "random"
        pairs = [(a, b) for a in spec.sensors for b in spec.friction]
        s["sensors"], s["friction"] = pairs[index % len(pairs)]
    return s
