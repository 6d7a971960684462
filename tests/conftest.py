"""Shared pytest configuration: hypothesis profiles chosen by the HYPOTHESIS_PROFILE variable.

- ``dev`` (the default): 50 examples per property, no deadline (the first call of a test may
  pay for imports and numpy warm-up, and a deadline would make that flaky).
- ``ci``: 200 examples, no deadline, ``derandomize=True`` so that a CI run draws the same
  examples every time (a red CI is reproducible; a green one does not depend on luck).

Select one with e.g. ``HYPOTHESIS_PROFILE=ci pytest``. A test that needs a different number of
examples (because one example is expensive) sets it with its own ``@settings``; the profile
still supplies everything else.

A shell that starts a command in the background (``bash .ci/run &``) starts it with Ctrl-C
ignored, and every process it starts inherits that, so the tests that press Ctrl-C on a child
would see nothing happen. The session therefore puts Python's own Ctrl-C handler back when it
finds SIGINT ignored: a child then starts with the default disposition, as from a terminal.
"""

from __future__ import annotations

import os
import signal

import pytest
from hypothesis import settings

settings.register_profile("dev", max_examples=50, deadline=None)
settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True)

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "dev")
settings.load_profile(PROFILE)

if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_report_header(config: pytest.Config) -> str:
    return f"hypothesis profile: {PROFILE} (set HYPOTHESIS_PROFILE to change)"


# -------------------------------------------------------------------------------------------
# `worst`: a session-wide record of the largest error each check saw, so that the numbers
# behind a tolerance can be read off a run (`pytest --report-errors`). Session-scoped, so it
# is safe to use from hypothesis tests.
# -------------------------------------------------------------------------------------------


class WorstErrors:
    """``worst(name, value)`` keeps the largest value seen under ``name`` and returns value."""

    def __init__(self) -> None:
        self.values: dict[str, float] = {}

    def __call__(self, name: str, value: float) -> float:
        value = float(value)
        self.values[name] = max(self.values.get(name, value), value)
        return value


_WORST = WorstErrors()


@pytest.fixture(scope="session")
def worst() -> WorstErrors:
    return _WORST


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--report-errors",
        action="store_true",
        help="print the largest error each numerical check measured",
    )


def pytest_terminal_summary(terminalreporter, exitstatus, config: pytest.Config) -> None:
    if not config.getoption("--report-errors") or not _WORST.values:
        return
    terminalreporter.section("largest errors measured")
    width = max(len(k) for k in _WORST.values)
    for name in sorted(_WORST.values):
        terminalreporter.write_line(f"{name:<{width}}  {_WORST.values[name]:.3e}")
