"""The residual generators' gains in a scenario (`[controller] bandwidth`, `k1`, `k2`, `t1`,
`t2`): they round-trip through the dict and TOML forms, reach `phri.Controller` as given, drive
the simulated run (its logged residual is the replay at those gains, and differs from the
default gains'), are refused by field when the core would refuse them, and travel with a
sweep's `SweepSpec.controller`."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import phri
import pytest
from phri import PhriError, sim
from phri.sim.validation import GENERATOR_GAINS

GAINS = {
    "dob": {"bandwidth": (250.0, 300.0)},
    "super_twisting": {"k1": 300.0, "k2": (20_000.0, 15_000.0), "t1": 3.0, "t2": 10.0},
}


def _with(residual: str | None, **gains) -> dict:
    data = sim.Scenario().to_dict()
    if residual is not None:
        data["controller"]["residual"] = residual
    data["controller"].update({k: list(v) if isinstance(v, tuple) else v for k, v in gains.items()})
    return data


@pytest.mark.parametrize("residual", sorted(GAINS))
def test_gains_round_trip_and_reach_the_controller(residual) -> None:
    gains = GAINS[residual]
    sc = sim.Scenario.from_dict(_with(residual, **gains))
    for name, value in gains.items():
        assert getattr(sc.controller, name) == value
    again = sim.Scenario.from_dict(sc.to_dict())
    assert again == sc
    arm = sc.robot.build()
    settings = phri.Controller(arm, **sc.controller.kwargs(arm.n)).settings
    for name, value in gains.items():
        want = np.broadcast_to(np.asarray(value, dtype=np.float64), (arm.n,))
        assert np.array_equal(np.asarray(settings[name], dtype=np.float64), want), name
    # A gain left out is the core's default, read from the controller with no gains.
    defaults = phri.Controller(arm).settings
    for name in set(GENERATOR_GAINS) - set(gains):
        assert list(settings[name]) == list(defaults[name]), name


def test_gains_from_toml() -> None:
    text = (
        "[controller]\nresidual = 'super_twisting'\nk1 = [300.0, 350.0]\nk2 = 0.0\nt1 = 0.0\n"
        "t2 = 12.5\n"
    )
    sc = sim.Scenario.from_toml(text)
    assert (sc.controller.k1, sc.controller.k2, sc.controller.t2) == ((300.0, 350.0), 0.0, 12.5)
    assert sc.controller.bandwidth is None
    assert "bandwidth" not in sc.to_dict()["controller"]


@pytest.mark.parametrize("residual", sorted(GAINS))
def test_the_run_uses_the_scenarios_gains(residual) -> None:
    """The residual a press logs (the one in use) is the replay of the measured signals at the
    scenario's gains, to 1e-9 N·m; at the default gains the replay differs by more than
    0.05 N·m, so the gains did change the run."""
    gains = GAINS[residual]
    base = sim.held_contact(force=15.0, distance=0.2, link=1, hold_time=0.3, settle=0.2, seed=1)
    data = base.to_dict()
    data["controller"]["residual"] = residual
    data["controller"].update({k: list(v) if isinstance(v, tuple) else v for k, v in gains.items()})
    sc = sim.Scenario.from_dict(data)
    log = sim.Simulation(sc).run(progress=False)
    arm = sc.robot.build()
    signals = (arm, residual, log.q_meas, log.qd_meas, log.tau_applied, sc.dt)
    kw = {k: np.asarray(v, dtype=np.float64) for k, v in gains.items()}
    replay = np.asarray(phri.replay_residual(*signals, **kw))
    default = np.asarray(phri.replay_residual(*signals))
    r = np.asarray(log.r_reaction)
    assert np.abs(r).max() > 1.0
    np.testing.assert_allclose(replay[1:], r[1:], rtol=0, atol=1e-9)
    assert np.abs(default[1:] - r[1:]).max() > 0.05


@pytest.mark.parametrize(
    ("gains", "field", "text"),
    [
        ({"bandwidth": -1.0}, "controller.bandwidth", "must be finite and > 0"),
        ({"bandwidth": [300.0, math.nan]}, "controller.bandwidth[1]", "must be finite and > 0"),
        ({"bandwidth": [300.0]}, "controller.bandwidth", "must be a scalar or have 2 entries"),
        ({"k1": 0.0}, "controller.k1", "must be finite and > 0"),
        ({"k2": -1.0}, "controller.k2", "must be finite and ≥ 0"),
        ({"t1": math.inf}, "controller.t1", "must be finite and ≥ 0"),
        ({"t2": [1.0, -2.0]}, "controller.t2[1]", "must be finite and ≥ 0"),
        # The discrete observers' stability bounds at the scenario's dt, as the core states them.
        ({"bandwidth": 1500.0}, "controller.bandwidth", "ω·dt = 1.5 on joint 0 must be ≤ 1"),
        ({"k1": [100.0, 2500.0]}, "controller.k1", "K_I·dt = 2.5 on joint 1 must be < 2"),
    ],
)
def test_bad_gains_are_refused_by_field(gains, field, text) -> None:
    """`validate()` on a config built in Python (a file cannot even hold NaN or inf: its parser
    refuses them first, also naming the field)."""
    controller = sim.ControllerConfig(
        residual="super_twisting",
        **{k: tuple(v) if isinstance(v, list) else v for k, v in gains.items()},
    )
    with pytest.raises(PhriError) as info:
        sim.Scenario(controller=controller).validate()
    assert info.value.field == field
    assert str(info.value).startswith(field)
    assert text in str(info.value)
    if all(math.isfinite(x) for v in gains.values() for x in np.atleast_1d(v)):
        with pytest.raises(PhriError) as info:
            sim.Scenario.from_dict(_with("super_twisting", **gains))
        assert info.value.field == field


def test_the_bound_follows_the_scenarios_dt() -> None:
    """ω = 1500 s⁻¹ is refused at dt = 1 ms (ω·dt = 1.5) and accepted at 0.5 ms (0.75)."""
    data = _with("dob", bandwidth=1500.0)
    with pytest.raises(PhriError):
        sim.Scenario.from_dict(data)
    data["dt"] = 5e-4
    assert sim.Scenario.from_dict(data).controller.bandwidth == 1500.0


def test_a_gain_for_another_residual_is_checked_and_unused() -> None:
    """As in `phri.Controller`: a gain the residual in use does not read is accepted when valid,
    refused by field when not, and leaves the run's residual as it was."""
    ok = sim.Scenario.from_dict(_with("error", bandwidth=300.0, k1=200.0))
    assert ok.controller.bandwidth == 300.0
    with pytest.raises(PhriError) as info:
        sim.Scenario.from_dict(_with("momentum", k2=-3.0))
    assert info.value.field == "controller.k2"
    plain = sim.Scenario(duration=0.05).validate()
    extra = plain.replace(controller=replace(plain.controller, bandwidth=300.0, k1=200.0))
    extra.validate()
    a = sim.Simulation(plain).run(progress=False)
    b = sim.Simulation(extra).run(progress=False)
    assert np.array_equal(np.asarray(a.r_reaction), np.asarray(b.r_reaction))


def test_a_sweep_carries_the_gains_to_its_runs() -> None:
    """`SweepSpec.controller` takes the gains (its names are the config's fields) and refuses a
    bad one when the controllers are built, naming it."""
    from phri.safety.sweep import SweepSpec, reactions_for
    from phri.safety.sweep.execution import check_controller

    common = {"n": 1, "residual": "dob", "reactions": reactions_for("dob")}
    spec = SweepSpec(**common, controller=(("bandwidth", 300.0),)).validate()
    check_controller(spec, {"paper/lugre": [0.5, 0.5]})
    bad = SweepSpec(**common, controller=(("bandwidth", 5000.0),)).validate()
    with pytest.raises(PhriError, match="bandwidth"):
        check_controller(bad, {"paper/lugre": [0.5, 0.5]})


@pytest.mark.parametrize("residual", sorted(GAINS))
def test_the_replay_reads_the_runs_gains(residual) -> None:
    """`replay_residuals` replays a generator at the gains the run's controller was given (the
    residual in use, as logged, to 1e-9 N·m); `gains=None` replays the core's defaults, and a
    gain that is not a generator's is refused by name."""
    from phri.replay import ResidualSpec, controller_gains, replay_residuals

    gains = GAINS[residual]
    data = sim.held_contact(force=15.0, distance=0.2, hold_time=0.3, settle=0.2).to_dict()
    data["controller"]["residual"] = residual
    data["controller"].update({k: list(v) if isinstance(v, tuple) else v for k, v in gains.items()})
    sc = sim.Scenario.from_dict(data)
    log = sim.Simulation(sc).run(progress=False)
    arm = sc.robot.build()
    spec = (ResidualSpec(residual, residual),)
    assert set(controller_gains(log)) == set(GAINS[residual])
    own = replay_residuals(arm, log, spec)[residual]
    default = replay_residuals(arm, log, spec, gains=None)[residual]
    r = np.asarray(log.r_reaction)
    np.testing.assert_allclose(own[1:], r[1:], rtol=0, atol=1e-9)
    assert np.abs(default[1:] - r[1:]).max() > 0.05
    with pytest.raises(PhriError, match="gains: unknown") as err:
        replay_residuals(arm, log, spec, gains={"kp": 1.0})
    assert err.value.arg == "gains"
