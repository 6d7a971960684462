"""One list of residual names: the core's, which every place that takes a residual accepts."""

from __future__ import annotations

import numpy as np
import phri
import pytest
from phri.replay import ResidualSpec
from phri.safety.collisions import REACTIONS
from phri.safety.sweep import SweepSpec, reactions_for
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
        spec = SweepSpec(n=1, residual=name, reactions=reactions_for(name)).validate()
        assert spec.residual == name
    with pytest.raises(phri.PhriError) as err:
        SweepSpec(n=1, residual="kalman").validate()
    assert err.value.arg == "residual" and err.value.value == "kalman"


def test_the_sweep_cli_offers_the_core_names() -> None:
    from phri.cli import build_parser

    args = build_parser().parse_args(["sweep", "--n", "1", "--residual", "super_twisting"])
    assert args.residual == "super_twisting"


def test_a_sweep_draws_only_the_reactions_that_can_act_on_its_residual() -> None:
    # The core refuses "strategy" on a generator without a derived stability bound; the
    # others act on any residual.
    for name in ("momentum", "error"):
        assert reactions_for(name) == REACTIONS
    for name in ("dob", "super_twisting"):
        assert reactions_for(name) == tuple(r for r in REACTIONS if r != "strategy")
        with pytest.raises(phri.PhriError) as err:
            SweepSpec(n=1, residual=name).validate()  # the default: every reaction
        assert err.value.arg == "reactions" and err.value.value == ["strategy"]
    from phri.cli import build_parser

    args = build_parser().parse_args(["sweep", "--n", "1", "--residual", "dob"])
    assert args.residual == "dob"


def test_the_sweep_judges_a_generator_on_its_own_residual() -> None:
    # The ROC's ratios of a run read the residual in use: a generator the log does not record
    # is replayed (as the calibration replays it), not read from the error residual.
    from phri import sim
    from phri.replay import ResidualSpec, replay_residuals
    from phri.safety.sweep.runs import _ratios

    sc = sim.free_motion(1.0, sensors="paper", friction="lugre", residual="dob", seed=3)
    log = sim.run(sc, progress=False)
    arm, thr = sc.robot.build(), np.array([0.7, 0.3])
    want = replay_residuals(arm, log, (ResidualSpec("dob", "dob"),))["dob"]
    peak = float(np.max(np.abs(want) / thr))
    assert _ratios(log, arm, "dob", thr, -1)["peak_ratio_free"] == peak
    assert not np.allclose(want, log.r_error, atol=1e-6)
    assert _ratios(log, arm, "error", thr, -1)["peak_ratio_free"] == float(
        np.max(np.abs(log.r_error) / thr)
    )
