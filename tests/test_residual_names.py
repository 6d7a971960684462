"""One list of residual names: the core's, which every place that takes a residual accepts."""

from __future__ import annotations

import phri
import pytest
from phri.replay import ResidualSpec
from phri.safety.sweep import SweepSpec
from phri.sim import validation


def test_every_listed_residual_builds_a_controller_and_no_other_does() -> None:
    arm = phri.PlanarArm.default()
    for name in phri.RESIDUALS:
        assert phri.Controller(arm, residual=name).settings["residual"] == name
    with pytest.raises(phri.PhriError, match="residual"):
        phri.Controller(arm, residual="kalman")


def test_the_scenario_the_replay_and_the_sweep_take_the_same_names() -> None:
    assert validation.RESIDUALS is phri.RESIDUALS
    for name in phri.RESIDUALS:
        assert ResidualSpec(name, name).kind == name
        assert SweepSpec(n=1, residual=name).validate().residual == name
    with pytest.raises(phri.PhriError) as err:
        SweepSpec(n=1, residual="kalman").validate()
    assert err.value.arg == "residual" and err.value.value == "kalman"


def test_the_sweep_cli_offers_the_core_names() -> None:
    from phri.cli import build_parser

    args = build_parser().parse_args(["sweep", "--n", "1", "--residual", "super_twisting"])
    assert args.residual == "super_twisting"
