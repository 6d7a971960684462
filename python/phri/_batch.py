"""`phri.simulate`: the core's batch loop (`phri._core.simulate`, which returns a dict of
arrays) with its signals in a `phri.Log`, the type `phri.sim.run` returns."""

from __future__ import annotations

import inspect
from typing import Any

from phri import _core
from phri._log import Log

__all__ = ["simulate"]


def simulate(controller: _core.Controller, plant: _core.Plant, steps: int, **options: Any) -> Log:
    """Runs ``controller`` in closed loop with the exact ``plant`` for ``steps`` ticks (same dt)
    and returns every signal as a `phri.Log` (``log.q``, ``log["q"]``): time (T,), q, qd, tau,
    r_momentum, r_error, tau_ext (true J[:2]ᵀF), q_ref (T, n), active and contact (T,) bool,
    link (T,) int (−1: none), est_force (T, 2), est_normal_force, est_distance, est_moment
    (T,), est_valid (T,) bool. ``log.meta`` holds ``dt`` (s) and ``n`` (the joints).

    The contact: a constant base-frame ``force`` (N) at ``distance`` (m) on ``link``, on for
    ``t_on ≤ t < t_off`` (s); or ``forces`` (T, 2), one row per tick. With ``reset`` the
    controller starts over at the plant's state; with ``record=False`` only the final states
    are kept (the bare loop, for benchmarks: every signal then has 0 ticks). The options and
    their defaults are the binding's, `phri._core.simulate`."""
    signals = _core.simulate(controller, plant, steps, **options)
    n = int(signals["q"].shape[1])
    return Log(signals, {"dt": controller.dt, "n": n, "source": "phri.simulate"})


# The binding's signature, with its real defaults, is the wrapper's.
simulate.__signature__ = inspect.signature(_core.simulate).replace(  # type: ignore[attr-defined]
    return_annotation="Log"
)
