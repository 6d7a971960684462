"""The configurations the experiments run in: sensor and friction settings, and the residuals.

A `Setup` names one sensor set and one joint-friction model of the simulated world
(docs/simulation.md):

* ``clean``: no joint friction, 19,200 ppr encoder decoded ×4, 50 Hz tracking-loop velocity,
  no jitter;
* ``paper``: paper-like, LuGre friction with stiction and 0.5 count of encoder jitter;
* ``ideal``, ``x1``, ``lpf50``: the sensitivity variants (exact sensors; ×1 decoding; a 50 Hz
  first-order low-pass of the backward difference instead of the tracking loop), no friction.

The residuals the experiments compare are `residual_specs` (`phri.replay`): the error-based
residual (paper eq. 7, K_P term only) and the momentum observer at gains K_I (1/s).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from phri import PhriError
from phri.replay import PAPER_GAIN, ResidualSpec, residual_specs
from phri.sim import FrictionConfig, SensorConfig, friction_preset, sensor_preset

__all__ = [
    "MATCHED_GAIN",
    "PAPER_GAIN",
    "REPORT_GAINS",
    "SETUPS",
    "ResidualSpec",
    "Setup",
    "residual_specs",
    "setup",
]

#: The observer gain K_I (1/s) matched to the error residual's bandwidth: under computed torque
#: the error residual is tau_ext filtered by K_P/(s² + K_D s + K_P), 10 rad/s on joint 2
#: (K_P = 100, K_D = 10) and 10 rad/s on joint 1 (500, 50: a pole pair at 10 and 40 rad/s);
#: the observer is the first-order K_I/(s + K_I). At equal bandwidth the two compare as
#: estimators, not as filters.
MATCHED_GAIN = 10.0
#: The momentum observers of the reproduction: the paper's, a 4× slower one, the matched one.
REPORT_GAINS = (PAPER_GAIN, 50.0, MATCHED_GAIN)


@dataclass(frozen=True)
class Setup:
    """One sensor set and friction model of the simulated world.

    Attributes:
        name: short identifier used in file names and metrics keys.
        label: a one-line description for people.
        sensors: the `phri.sim.SensorConfig`.
        friction: the `phri.sim.FrictionConfig`.
        short: a few words for table rows and axis ticks.
    """

    name: str
    label: str
    sensors: SensorConfig
    friction: FrictionConfig
    short: str = ""


def _setups() -> dict[str, Setup]:
    x4 = sensor_preset("x4")
    none = friction_preset("none")
    return {
        "clean": Setup(
            "clean",
            "clean: no friction, ×4 encoder, 50 Hz tracking loop, no jitter",
            x4,
            none,
            "×4, tracking loop (clean)",
        ),
        "paper": Setup(
            "paper",
            "paper-like: LuGre stiction, ×4 encoder with 0.5-count jitter, 50 Hz tracking loop",
            sensor_preset("paper"),
            friction_preset("lugre"),
            "paper-like (stiction, jitter)",
        ),
        "ideal": Setup(
            "ideal",
            "ideal sensors (exact q, qd), no friction",
            sensor_preset("ideal"),
            none,
            "ideal",
        ),
        "x1": Setup(
            "x1",
            "×1 decoding (2π/19,200), 50 Hz tracking loop, no friction",
            sensor_preset("x1"),
            none,
            "×1, tracking loop",
        ),
        "lpf50": Setup(
            "lpf50",
            "×4 encoder, 50 Hz low-pass of the backward difference, no friction",
            replace(x4, velocity="lowpass", velocity_hz=50.0),
            none,
            "×4, 50 Hz low-pass",
        ),
    }


#: Every named setup, in report order.
SETUPS: dict[str, Setup] = _setups()


def setup(name: str | Setup) -> Setup:
    """The setup called `name` (one of `SETUPS`), or `name` itself if it is a `Setup`."""
    if isinstance(name, Setup):
        return name
    try:
        return SETUPS[name]
    except KeyError:
        raise PhriError(
            f"setup: unknown setup {name!r}; expected one of {list(SETUPS)}", arg="setup"
        ) from None
