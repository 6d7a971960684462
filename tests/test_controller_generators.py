"""The disturbance observer and the super-twisting observer as the controller's residual
(`residual="dob"` / `"super_twisting"`, docs/residuals.md): their response to a constant contact
torque against independent recursions, a closed-loop press detected and released, equality with
`phri.replay_residual` on the same signals, pickling, refused settings, and the linearised
stability the loop test gives (or refuses) for each."""

from __future__ import annotations

import math
import pickle

import numpy as np
import phri
import pytest
from phri import PhriError

DT = 1e-3
Q0 = np.array([0.3, 0.7, -0.5])


def three_link_arm() -> phri.PlanarArm:
    return phri.PlanarArm.uniform_rods([0.5, 0.4, 0.3], [8.0, 3.0, 1.5], 9.81)


def run(ctl: phri.Controller, plant: phri.Plant, steps: int, force, link, distance, t_on, t_off):
    """Steps the controller on the exact plant (a point force on `link` between t_on and t_off),
    recording what the controller saw and did: q, q̇, the torque applied over the next period,
    the residual in use, the true contact torque of each period and the detector's state."""
    n = len(plant.q)
    out = {k: np.empty((steps, n)) for k in ("q", "qd", "tau", "r", "tau_ext")}
    out["active"] = np.empty(steps, dtype=bool)
    out["link"] = np.empty(steps, dtype=np.int64)
    out["est_normal_force"] = np.empty(steps)
    zero = np.zeros(2)
    for k in range(steps):
        q, qd = np.asarray(plant.q), np.asarray(plant.qd)
        tau = np.asarray(ctl.step(q, qd))
        out["q"][k], out["qd"][k], out["tau"][k] = q, qd, tau
        out["r"][k] = ctl.residual
        out["active"][k] = ctl.active
        out["link"][k] = -1 if ctl.link is None else ctl.link
        out["est_normal_force"][k] = ctl.estimate.normal_force
        on = t_on <= k * DT < t_off
        plant.step(tau, np.asarray(force) if on else zero, link, distance)
        out["tau_ext"][k] = plant.external_torque
    return out


def holding(residual: str, **settings) -> tuple[phri.Controller, phri.Plant]:
    arm = three_link_arm()
    settings.setdefault("threshold", 1e9)
    ctl = phri.Controller(arm, residual=residual, **settings)
    ctl.set_reference(Q0)
    plant = phri.Plant(arm, DT)
    plant.set_state(Q0, np.zeros(3))
    return ctl, plant


def dob_response(tau_ext: np.ndarray, w: float) -> np.ndarray:
    """The disturbance observer's discrete filter of the contact torque of each period: with
    p_k − p_{k−1} = dt (ū_k + τ_ext), the state (v, r) obeys v_k = v + dt (ω² (τ_ext − r) − 2ω v),
    r_k = r + dt v_k (docs/residuals.md), r_0 = 0."""
    r, v = np.zeros_like(tau_ext), np.zeros(tau_ext.shape[1])
    for k in range(1, len(tau_ext)):
        v = v + DT * (w * w * (tau_ext[k - 1] - r[k - 1]) - 2.0 * w * v)
        r[k] = r[k - 1] + DT * v
    return r


def sta_response(tau_ext: np.ndarray, k1, k2, t1, t2) -> np.ndarray:
    """The super-twisting observer's recursion on the momentum error: e_k = e + dt (τ_ext − r),
    σ_k = σ + dt (T₂ sgn e_k + K₂ e_k), r_k = K₁ e_k + T₁ √|e_k| sgn e_k + σ_k, r_0 = 0."""
    r = np.zeros_like(tau_ext)
    e, s = np.zeros(tau_ext.shape[1]), np.zeros(tau_ext.shape[1])
    for k in range(1, len(tau_ext)):
        e = e + DT * (tau_ext[k - 1] - r[k - 1])
        sg = np.sign(e)
        s = s + DT * (t2 * sg + k2 * e)
        r[k] = k1 * e + t1 * np.sqrt(np.abs(e)) * sg + s
    return r


FORCE, LINK, DIST = np.array([4.0, -9.0]), 2, 0.2


@pytest.mark.parametrize("w", [400.0, 100.0])
def test_dob_recovers_a_constant_contact_torque_with_its_second_order_response(w) -> None:
    """A constant force from t = 0.2 s: the residual is the discrete critically damped filter of
    τ_ext within 0.1 % of max |τ_ext| at every tick, within 0.35·ω·dt + 1 % of the continuous step
    response τ (1 − (1 + ω t) e^{−ωt}) (the discrete step's lag, docs/residuals.md), and equal to
    τ_ext at the end (1e-4 relative)."""
    ctl, plant = holding("dob", bandwidth=w)
    log = run(ctl, plant, 1500, FORCE, LINK, DIST, 0.2, math.inf)
    tau_ext, r = log["tau_ext"], log["r"]
    scale = np.abs(tau_ext).max()
    assert scale > 1.0
    assert np.abs(r - dob_response(tau_ext, w)).max() < 1e-3 * scale
    t = (np.arange(len(r)) - 200) * DT
    step = np.where(t > 0, 1.0 - (1.0 + w * t) * np.exp(-w * np.maximum(t, 0.0)), 0.0)
    continuous = step[:, None] * tau_ext[-1]
    assert np.abs(r - continuous).max() < (0.35 * w * DT + 0.01) * scale
    np.testing.assert_allclose(r[-1], tau_ext[-1], rtol=1e-4, atol=1e-6 * scale)


def test_super_twisting_recovers_a_constant_contact_torque() -> None:
    """The same press: the residual is the observer's recursion on τ_ext within 1.5 % of
    max |τ_ext| at every tick, and on the sliding surface its mean over the last 0.3 s equals
    τ_ext within 0.5 % (the sliding term moves σ by T₂·dt = 0.02 N·m a tick)."""
    gains = dict(k1=400.0, k2=40_000.0, t1=5.0, t2=20.0)
    ctl, plant = holding("super_twisting", **gains)
    assert {k: ctl.settings[k] for k in gains} == {k: [v] * 3 for k, v in gains.items()}
    log = run(ctl, plant, 1500, FORCE, LINK, DIST, 0.2, math.inf)
    tau_ext, r = log["tau_ext"], log["r"]
    scale = np.abs(tau_ext).max()
    assert scale > 1.0
    expected = sta_response(tau_ext, *gains.values())
    assert np.abs(r - expected).max() < 0.015 * scale
    np.testing.assert_allclose(r[-300:].mean(axis=0), tau_ext[-1], rtol=0, atol=5e-3 * scale)


@pytest.mark.parametrize("residual", ["dob", "super_twisting"])
def test_closed_loop_press_is_detected_isolated_estimated_and_released(residual) -> None:
    """A 10 N press on link 2 for 0.4 s at a 1 N·m threshold: detected within 5 ms, isolated on
    link 2 from the confirmed tick (5 ms after the detection) while it lasts, its normal force
    estimated within 5 % after 0.2 s, released within the release delay + 50 ms after the press
    ends, and no detection before it."""
    ctl, plant = holding(residual, threshold=1.0)
    force = np.array([0.0, -10.0])
    log = run(ctl, plant, 1200, force, LINK, DIST, 0.3, 0.7)
    active = log["active"]
    on = np.flatnonzero(active)
    assert on.size and not active[:300].any()
    assert on[0] - 300 <= 5, on[0]
    pressed = on[(on < 700) & (on > on[0] + 5)]
    assert (log["link"][pressed] == LINK).mean() > 0.99, log["link"][pressed]
    # The force normal to link 2 at q0: the estimate's magnitude.
    est = log["est_normal_force"][500:700]
    assert np.all(np.isfinite(est))
    assert np.abs(np.abs(est) - 10.0).max() < 0.5, est
    off = on[-1] + 1
    assert 700 < off <= 700 + 50 + 50, off
    assert not active[off:].any()


@pytest.mark.parametrize(
    ("residual", "gains"),
    [("dob", {"bandwidth": [400.0, 250.0, 600.0]}), ("super_twisting", {"k1": 300.0, "t2": 30.0})],
)
def test_controller_residual_equals_the_replay_of_its_log(residual, gains) -> None:
    """A sinusoid with a press, friction in the controller's model: replaying the generator on
    the recorded q, q̇ and held torque with the same gains and friction gives the controller's
    residual to 1e-12 N·m."""
    friction = phri.JointFriction(viscous=[0.5, 0.3, 0.1], coulomb=[0.4, 0.2, 0.1])
    ctl, plant = holding(residual, friction=friction, **gains)
    ctl.set_sinusoid(Q0, [0.2, 0.3, 0.1], [0.5, 0.7, 1.1])
    log = run(ctl, plant, 800, [3.0, 2.0], 1, 0.1, 0.3, 0.6)
    assert np.abs(log["r"]).max() > 0.5
    replay = phri.replay_residual(
        three_link_arm(), residual, log["q"], log["qd"], log["tau"], DT, friction=friction, **gains
    )
    np.testing.assert_allclose(replay, log["r"], rtol=0, atol=1e-12)


@pytest.mark.parametrize("residual", ["dob", "super_twisting"])
def test_pickled_controller_continues_bit_for_bit(residual) -> None:
    ctl, plant = holding(residual, threshold=1.0, reaction="brake")
    run(ctl, plant, 350, [0.0, -10.0], LINK, DIST, 0.3, 0.6)
    assert ctl.active
    ctl2, plant2 = pickle.loads(pickle.dumps(ctl)), pickle.loads(pickle.dumps(plant))
    assert ctl2.residual_kind == residual and ctl2.settings == ctl.settings
    a = run(ctl, plant, 300, [0.0, -10.0], LINK, DIST, 0.0, 0.25)
    b = run(ctl2, plant2, 300, [0.0, -10.0], LINK, DIST, 0.0, 0.25)
    for key in a:
        assert np.array_equal(a[key], b[key]), key
    # The generator's state matters: a fresh controller on a copy of the plant differs.
    fresh = phri.Controller(three_link_arm(), residual=residual, threshold=1.0, reaction="brake")
    fresh.set_reference(Q0)
    c = run(fresh, pickle.loads(pickle.dumps(plant2)), 50, [0.0, -10.0], LINK, DIST, 0.0, 0.25)
    assert not np.array_equal(c["r"], b["r"][:50])


def test_bad_generator_settings_are_refused_by_name() -> None:
    arm = three_link_arm()
    for residual, kwargs, name in [
        ("dob", {"bandwidth": 2000.0}, "bandwidth"),  # ω·dt > 1
        ("dob", {"bandwidth": -1.0}, "bandwidth"),
        ("dob", {"bandwidth": [400.0, 400.0]}, "bandwidth"),
        ("super_twisting", {"k1": -1.0}, "k1"),
        ("super_twisting", {"k1": 2500.0}, "k1"),  # K₁·dt ≥ 2
        ("super_twisting", {"k2": math.nan}, "k2"),
        ("super_twisting", {"t1": -0.5}, "t1"),
        ("super_twisting", {"t2": math.inf}, "t2"),
        ("kalman", {}, "residual"),
        ("dob", {"reaction": "strategy"}, "residual"),
        ("super_twisting", {"reaction": "strategy"}, "residual"),
    ]:
        with pytest.raises(PhriError, match=name):
            phri.Controller(arm, residual=residual, **kwargs)
    # Another residual's controller checks them too: a bad gain is never accepted.
    with pytest.raises(PhriError, match="bandwidth"):
        phri.Controller(arm, residual="momentum", bandwidth=math.nan)


def test_fault_hold_and_restart_with_a_generator() -> None:
    """A state far outside the model's range makes the tick's terms non-finite: the fault hold
    (gravity compensation within the limits), a non-finite estimate, and the generator restarts
    at the next finite sample (its residual zero there)."""
    arm = phri.PlanarArm.default()
    ctl = phri.Controller(arm, residual="dob", threshold=1.0, torque_limit=[250.0, 40.0])
    ctl.reset([0.0, 0.6], [0.0, 0.0])
    ctl.step([0.0, 0.6], [0.0, 0.0])
    tau = np.asarray(ctl.step([0.0, 0.6], [1e200, 1e200]))
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= [250.0, 40.0])
    assert ctl.estimate.status == "non_finite"
    ctl.step([0.0, 0.6], [0.0, 0.0])
    np.testing.assert_array_equal(ctl.residual, [0.0, 0.0])


K, C = 20e3, 2 * 0.3 * math.sqrt(20e3 * 0.05)
Q_STAR = np.array([0.0, 0.6])


def test_dob_reflex_stability_is_its_own_loop_and_super_twisting_is_refused() -> None:
    """The reflex reads the residual: the disturbance observer's loop has its own states (a
    different verdict from the momentum observer's), the super-twisting observer's is refused
    naming `residual`; a law that does not read the residual gets the same verdict whichever
    residual runs beside it."""
    arm = phri.PlanarArm.default()

    def verdict(residual, reaction, **kw):
        ctl = phri.Controller(arm, residual=residual, reaction=reaction, threshold=0.5, **kw)
        return phri.reaction_stability(ctl, Q_STAR, 1, 0.15, K, C)

    dob = verdict("dob", "reflex", reflex_gain=1.0)
    mom = verdict("momentum", "reflex", reflex_gain=1.0)
    assert math.isfinite(dob["spectral_radius"]) and dob["spectral_radius"] != pytest.approx(
        mom["spectral_radius"], abs=1e-9
    )
    with pytest.raises(PhriError, match="residual"):
        verdict("super_twisting", "reflex")
    brake = {r: verdict(r, "brake") for r in ("momentum", "dob", "super_twisting")}
    assert brake["dob"] == brake["momentum"] == brake["super_twisting"]


def test_dob_reflex_bound_agrees_with_the_nonlinear_loop_on_both_sides() -> None:
    """At 75 N/mm a reflex on the disturbance observer's residual is stable up to the gain the
    linearised loop (with the filter's states) gives: at 0.6 of it the contact force's ripple
    decays over 0.4 s in the nonlinear controller and plant, at 1.6 of it it grows by > 2×."""
    from test_reaction_stability import ARM, DIST, LINK, _run_contact
    from test_reaction_stability import Q_STAR as Q

    k = 75e3
    c = 2 * 0.3 * math.sqrt(k * 0.05)

    def reflex(gain: float) -> phri.Controller:
        return phri.Controller(
            ARM,
            residual="dob",
            reaction="reflex",
            reflex_gain=gain,
            reflex_duration=100.0,
            threshold=0.5,
        )

    bound = phri.reaction_stability(reflex(1.0), Q, LINK, DIST, k, c)["gain_margin"]
    assert 0.01 < bound < 10.0, bound
    ripple = {}
    for factor in (0.6, 1.6):
        ctl = reflex(factor * bound)
        rho = phri.reaction_stability(ctl, Q, LINK, DIST, k, c)["spectral_radius"]
        assert (rho < 1.0 + 1e-6) == (factor < 1.0), (factor, rho)
        force, _ = _run_contact(ctl, k=k, c=c, seconds=1.0, unilateral=False, preload_m=2e-4, q_d=Q)
        assert ctl.active
        ripple[factor] = np.std(force[400:600]) / np.std(force[0:200])
    assert ripple[0.6] < 0.8, ripple
    assert ripple[1.6] > 2.0, ripple


@pytest.mark.parametrize("residual", ["dob", "super_twisting"])
def test_scenario_selects_the_generator_and_logs_its_residual(residual) -> None:
    """`[controller] residual` of a scenario: the simulated press is detected, and the residual
    the run logs (`r_reaction`: the one in use) is the replay of the measured signals and the
    torque applied, to 1e-9 N·m."""
    import dataclasses

    from phri import sim

    sc = sim.held_contact(force=15.0, distance=0.2, link=1, hold_time=0.3, settle=0.2, seed=1)
    data = sc.to_dict()
    data["controller"]["residual"] = residual
    sc = sim.Scenario.from_dict(data)
    assert sc.controller.residual == residual
    log = sim.Simulation(dataclasses.replace(sc)).run(progress=False)
    assert log.meta["residual"] == residual
    assert np.asarray(log.detected).any()
    arm = sc.robot.build()
    replay = phri.replay_residual(arm, residual, log.q_meas, log.qd_meas, log.tau_applied, sc.dt)
    r = np.asarray(log.r_reaction)
    assert np.abs(r).max() > 1.0
    np.testing.assert_allclose(replay[1:], r[1:], rtol=0, atol=1e-9)
