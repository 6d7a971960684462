"""Safety of contact with a person: the body-region limits (`limits`), collision cases and the
reactions compared on them (`collisions`), and Monte Carlo sweeps over randomized runs
(`sweep`).

Importing `phri.safety` reads only the limits; `phri.safety.collisions` and
`phri.safety.sweep` import the simulated world.
"""

from .limits import (
    DEFAULT_GAP_S,
    DEFAULT_TRANSIENT_WINDOW_S,
    Judgement,
    LimitTable,
    RegionLimits,
    default_limits,
    load_limits,
    transient_mask,
)

__all__ = [
    "DEFAULT_GAP_S",
    "DEFAULT_TRANSIENT_WINDOW_S",
    "Judgement",
    "LimitTable",
    "RegionLimits",
    "default_limits",
    "load_limits",
    "transient_mask",
]
