"""The calibration of a log's window refuses what is not a log's times, residual, contacts or
settings, by name, instead of calibrating on it: a release level above its threshold, a NaN
release, times that run backwards or flags of another length."""

from __future__ import annotations

import math

import numpy as np
import pytest
from phri import PhriError
from phri.calibration import calibrate_window, choose_window, contact_free

T = np.arange(1000) * 0.001
R = np.random.default_rng(0).normal(size=(1000, 2))


def test_a_window_of_a_valid_log_is_calibrated_by_the_rule() -> None:
    cal = calibrate_window(T, R, (0.1, 0.9), factor=1.25, release_fraction=0.5)
    inside = (T >= 0.1) & (T < 0.9)
    np.testing.assert_array_equal(cal.bias, R[inside].mean(axis=0))
    peaks = np.abs(R[inside] - cal.bias).max(axis=0)
    np.testing.assert_array_equal(cal.thresholds, 1.25 * peaks)
    np.testing.assert_array_equal(cal.release, 0.5 * cal.thresholds)


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"release_fraction": 2.0}, "release_fraction"),
        ({"release_fraction": math.nan}, "release_fraction"),
        ({"release_fraction": 0.0}, "release_fraction"),
        ({"release_fraction": True}, "release_fraction"),
        ({"skip": -1.0}, "skip"),
        ({"factor": math.nan}, "factor"),
        ({"t": T[::-1].copy()}, "t"),
        ({"t": T[:10]}, "r"),
        ({"t": np.where(T > 0.5, np.nan, T)}, "t"),
        ({"r": np.where(R > 2.0, np.inf, R)}, "r"),
        ({"r": R[:, 0]}, "r"),
    ],
)
def test_calibrate_window_refuses_bad_input_by_name(kw, name) -> None:
    args = {"t": T, "r": R, "factor": 1.25, "release_fraction": 0.5, **kw}
    with pytest.raises(PhriError, match=rf"^{name}"):
        calibrate_window(args.pop("t"), args.pop("r"), (0.1, 0.9), **args)


def test_the_window_choice_refuses_bad_flags_margins_and_fractions() -> None:
    free = np.zeros(1000, dtype=bool)
    with pytest.raises(PhriError, match=r"^contact"):
        choose_window(T, free[:5])
    with pytest.raises(PhriError, match=r"^margin"):
        choose_window(T, free, margin=math.nan)
    with pytest.raises(PhriError, match=r"^fraction"):
        choose_window(T, None, fraction=0.0)
    with pytest.raises(PhriError, match=r"^margin"):
        contact_free(T, free, margin=-1.0)
    # valid: the first half of a contact-free log; a contact 0.5 s away bounds the stretch
    assert choose_window(T, free)[0] == (0.0, 0.4995)
    flags = free.copy()
    flags[900] = True
    mask = contact_free(T, flags, margin=0.2)
    assert mask[:700].all() and not mask[701:].any()
