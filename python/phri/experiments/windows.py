"""The time windows of a hand press in a log of the simulated world (`press_windows`): its
contact, its hold and the steady part of the hold the experiments measure on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from phri import PhriError, sim

__all__ = ["PressWindows", "press_windows"]


@dataclass(frozen=True)
class PressWindows:
    """Tick indices of one hand press (from the force sensor and the hand script).

    Attributes:
        onset: first tick with the hand touching the arm.
        contact_end: one past the last tick the hand touched the arm.
        hold_start, hold_end: the hand's hold phase [hold_start, hold_end).
        settled: `hold_start` + the settle time (the steady part of the hold starts here).
        end: start of the last 100 ms of the hold.
        release: first tick of the hand's release phase.
    """

    onset: int
    contact_end: int
    hold_start: int
    hold_end: int
    settled: int
    end: int
    release: int

    @property
    def hold(self) -> slice:
        """The steady hold [settled, hold_end)."""
        return slice(self.settled, self.hold_end)

    @property
    def contact(self) -> slice:
        """The whole contact [onset, contact_end)."""
        return slice(self.onset, self.contact_end)

    @property
    def final(self) -> slice:
        """The last 100 ms of the hold."""
        return slice(self.end, self.hold_end)


def press_windows(log: sim.Log, *, settle: float = 0.5, final: float = 0.1) -> PressWindows:
    """The windows of the first hand press in `log` (see `PressWindows`); `settle` and `final`
    in s. Raises PhriError if the hand never touched the arm or never held."""
    dt = float(log.meta["dt"])
    touching = np.asarray(log.contact_link) >= 0
    if not touching.any():
        raise PhriError(
            "log: the hand never touched the arm (no contact in the force sensor)", arg="log"
        )
    onset = int(np.argmax(touching))
    phase = np.asarray(log.hand_phase)
    hold = np.flatnonzero(phase == sim.PHASES.index("hold"))
    if hold.size == 0:
        raise PhriError("log: the hand never reached its hold phase", arg="log")
    hold_start, hold_end = int(hold[0]), int(hold[-1]) + 1
    contact_end = int(np.flatnonzero(touching)[-1]) + 1
    settled = min(hold_start + round(settle / dt), hold_end - 1)
    end = max(hold_end - round(final / dt), settled)
    rel = np.flatnonzero(phase >= sim.PHASES.index("release"))
    release = int(rel[0]) if rel.size else len(phase)
    return PressWindows(onset, contact_end, hold_start, hold_end, settled, end, release)
