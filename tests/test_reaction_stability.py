"""`phri.reaction_stability`: the linearised loop of a reaction against a compliant contact,
checked against the nonlinear controller and plant on both sides of its bound, and the
recommended reaction's margin over every contact a body has, at every pose."""

from __future__ import annotations

import math

import numpy as np
import phri
import pytest
from phri.safety.stability import robot_mass

ARM = phri.PlanarArm.default()
Q_STAR = np.array([0.0, 0.6])
LINK, DIST = 1, 0.15


def _normal(q: np.ndarray, link: int) -> np.ndarray:
    a = float(np.sum(q[: link + 1]))
    return np.array([-math.sin(a), math.cos(a)])


def _point(arm: phri.PlanarArm, q: np.ndarray, link: int, d: float) -> np.ndarray:
    joints = np.asarray(arm.joint_positions(q))
    a = float(np.sum(q[: link + 1]))
    return joints[link] + d * np.array([math.cos(a), math.sin(a)])


def _run_contact(
    ctl: phri.Controller,
    *,
    k: float,
    c: float,
    seconds: float,
    unilateral: bool,
    preload_m: float,
    q_d: np.ndarray,
    substeps: int = 10,
) -> tuple[np.ndarray, np.ndarray]:
    """The controller against a spring-damper wall at the contact point (force recomputed every
    substep of the exact plant). Returns the normal force (N) and |q̇| per tick."""
    dt = ctl.settings["dt"]
    plant = phri.Plant(ARM, dt=dt / substeps)
    plant.set_state(Q_STAR, [0.0, 0.0])
    ctl.set_reference(q_d)
    ctl.reset(Q_STAR, [0.0, 0.0])
    n = _normal(Q_STAR, LINK)
    wall = _point(ARM, Q_STAR, LINK, DIST) - preload_m * n  # compressed by preload at rest
    jac = lambda q: np.asarray(ARM.point_jacobian(q, LINK, DIST))[:2]  # noqa: E731
    ticks = round(seconds / dt)
    force = np.empty(ticks)
    speed = np.empty(ticks)
    for t in range(ticks):
        tau = np.asarray(ctl.step(plant.q, plant.qd))
        for _ in range(substeps):
            q, qd = plant.q, plant.qd
            depth = float(n @ (wall - _point(ARM, q, LINK, DIST)))
            rate = -float(n @ (jac(q) @ qd))
            f = k * depth + c * rate
            if unilateral:
                f = max(f, 0.0) if depth > 0.0 else 0.0
            plant.step(tau, f * n, LINK, DIST)
        force[t] = f
        speed[t] = float(np.abs(plant.qd).max())
    return force, speed


def test_strategy_bound_agrees_with_simulation_on_both_sides() -> None:
    """At 75 N/mm the filtered momentum strategy's stable K_C is where the linear model puts it:
    0.6 of it settles, 1.6 of it grows, in the nonlinear controller and plant."""
    k = 75e3
    c = 2 * 0.3 * math.sqrt(k * 0.05)
    base = phri.Controller(ARM, residual="momentum", reaction="strategy", kc=1.0, threshold=0.5)
    verdict = phri.reaction_stability(base, Q_STAR, LINK, DIST, k, c)
    kc_star = verdict["gain_margin"] * 1.0
    assert 0.2 < kc_star < 5.0, kc_star
    ripple = {}
    for factor in (0.6, 1.6):
        ctl = phri.Controller(
            ARM, residual="momentum", reaction="strategy", kc=factor * kc_star, threshold=0.5
        )
        rho = phri.reaction_stability(ctl, Q_STAR, LINK, DIST, k, c)["spectral_radius"]
        assert (rho < 1.0) == (factor < 1.0), (factor, rho)
        force, _ = _run_contact(
            ctl, k=k, c=c, seconds=2.0, unilateral=False, preload_m=2e-4, q_d=Q_STAR
        )
        # Before the unstable loop's growth is bounded by the controller's engagement logic.
        early, late = np.std(force[0:200]), np.std(force[400:600])
        ripple[factor] = late / early
    # Stable: the force's ripple decays by > 10× in 0.4 s; unstable: it grows by > 10×.
    assert ripple[0.6] < 0.1, ripple
    assert ripple[1.6] > 10.0, ripple


def test_recommended_reaction_is_stable_with_margin_everywhere() -> None:
    """The recommended reaction (the brake), both residuals: ρ < 1 with ≥ 6 dB gain margin for
    every contact of 1–150 N/mm, damping ratio 0–1 (on the arm's effective mass and on the
    world's 0.05 kg surface), on both links, at every elbow angle; also in the vertical plane."""
    assert phri.RECOMMENDED_REACTION == "brake"
    arms = [ARM, phri.PlanarArm.uniform_rods([0.5, 0.4], [8.0, 3.0], gravity=9.81)]
    worst = (math.inf, math.inf)
    for arm in arms:
        for residual in ("momentum", "error"):
            ctl = phri.Controller(arm, residual=residual, reaction=phri.RECOMMENDED_REACTION)
            for q0 in (0.0, 1.0, -2.0):
                for q1 in np.linspace(-3.0, 3.0, 9):
                    q = np.array([q0, q1])
                    for link in (0, 1):
                        for frac in (0.4, 1.0):
                            d = frac * float(arm.lengths[link])
                            m_r = robot_mass(arm, q, link, d)
                            for k in (1e3, 10e3, 75e3, 150e3):
                                for zeta in (0.0, 0.1, 1.0):
                                    for m in (m_r, 0.05):
                                        c = 2 * zeta * math.sqrt(k * m)
                                        v = phri.reaction_stability(ctl, q, link, d, k, c)
                                        assert v["spectral_radius"] < 1.0, (q, link, k, c, v)
                                        assert v["gain_margin_db"] >= 6.0, (q, link, k, c, v)
                                        worst = min(
                                            worst, (v["gain_margin_db"], v["spectral_radius"])
                                        )
    assert worst[0] > 20.0, worst  # measured 26 dB: the sampled damping's own limit


def test_paper_strategy_is_reported_unstable_against_tissue() -> None:
    """The paper's K_C = 5 with the filtered momentum residual is unstable against a hand's
    75 N/mm (what the rigid-contact bound missed), and stable against a soft 1 N/mm spring."""
    ctl = phri.Controller(ARM, residual="momentum", reaction="strategy")
    assert ctl.kc == pytest.approx([5.0, 5.0])
    stiff = phri.reaction_stability(ctl, Q_STAR, LINK, DIST, 75e3, 2 * 0.3 * math.sqrt(75e3 * 0.05))
    assert stiff["spectral_radius"] > 1.0 and stiff["gain_margin_db"] < 0.0
    soft = phri.reaction_stability(ctl, Q_STAR, LINK, DIST, 1e3, 2 * 0.3 * math.sqrt(1e3 * 0.05))
    assert soft["spectral_radius"] < 1.0


def test_brake_against_a_clamped_stiff_contact_stays_bounded_and_lets_go() -> None:
    """The recommended reaction against a clamp of 150 N/mm for 5 s: the force stays bounded,
    below "none"'s after the detection, and the arm lets go (it is pushed clear)."""
    k = 150e3
    c = 2 * 0.3 * math.sqrt(k * 0.05)
    q_d = Q_STAR - np.array([0.05, 0.0])  # the task reaches ~2 cm past the wall
    out = {}
    for reaction in ("none", phri.RECOMMENDED_REACTION):
        ctl = phri.Controller(ARM, residual="momentum", reaction=reaction, threshold=[2.0, 0.5])
        force, speed = _run_contact(
            ctl, k=k, c=c, seconds=5.0, unilateral=True, preload_m=0.0, q_d=q_d
        )
        assert np.all(np.isfinite(force)) and np.all(np.isfinite(speed))
        out[reaction] = (force, speed)
    f_none, _ = out["none"]
    f_brake, s_brake = out[phri.RECOMMENDED_REACTION]
    assert f_none[-1000:].min() > 20.0  # without a reaction the (soft) servo keeps pressing
    assert f_brake.max() <= f_none.max()
    assert f_brake[-4000:].max() < 1.0  # clear of the wall after the first second
    assert s_brake[-1000:].max() < 1e-2  # and at rest


def test_reaction_stability_refuses_bad_input_by_name() -> None:
    ctl = phri.Controller(ARM, reaction="brake")
    with pytest.raises(phri.PhriError, match="stiffness"):
        phri.reaction_stability(ctl, Q_STAR, LINK, DIST, -1.0, 0.0)
    with pytest.raises(phri.PhriError, match="damping"):
        phri.reaction_stability(ctl, Q_STAR, LINK, DIST, 1e3, math.nan)
    with pytest.raises(phri.PhriError, match="normal"):
        phri.reaction_stability(ctl, Q_STAR, LINK, DIST, 1e3, 0.0, normal=[1.0, 1.0])
    with pytest.raises(phri.PhriError, match="link"):
        phri.reaction_stability(ctl, Q_STAR, 5, DIST, 1e3, 0.0)
    with pytest.raises(phri.PhriError, match="q"):
        phri.reaction_stability(ctl, [0.0, math.inf], LINK, DIST, 1e3, 0.0)
    with pytest.raises(phri.PhriError, match="brake_rate"):
        phri.Controller(ARM, reaction="brake", brake_rate=2500.0)


def test_the_stable_gain_region_and_the_effective_mass_refuse_bad_input_by_name() -> None:
    from phri.safety.stability import stable_gain_region

    arm = phri.PlanarArm.default()
    ctl = phri.Controller(arm, residual="momentum", reaction="strategy")
    small = {"stiffness_n_per_mm": (10.0,), "damping_ratios": (0.1,), "elbows": (1.0,)}
    one = stable_gain_region(ctl, arm, gain=1.0, points=((1, 0.5),), **small)
    assert math.isfinite(one["stable_gain"][0][0]) and one["stable_gain"][0][0] > 0.0
    for kw, name in (
        ({"gain": math.nan}, "gain"),
        ({"gain": -1.0}, "gain"),
        ({"stiffness_n_per_mm": ()}, "stiffness_n_per_mm"),
        ({"stiffness_n_per_mm": (-5.0,)}, "stiffness_n_per_mm"),
        ({"damping_ratios": (-1.0,)}, "damping_ratios"),
        ({"elbows": (math.nan,)}, "elbows"),
        # a point beyond the arm was skipped, and a table of none reported an infinite gain
        ({"points": ((7, 0.5),)}, "points"),
        ({"points": ((1, 1.5),)}, "points"),
        ({"points": ()}, "points"),
    ):
        args = {"gain": 1.0, "points": ((1, 0.5),), **small, **kw}
        with pytest.raises(phri.PhriError, match=name):
            stable_gain_region(ctl, arm, **args)
    # generators are read once
    again = stable_gain_region(
        ctl,
        arm,
        gain=1.0,
        points=((1, 0.5),),
        stiffness_n_per_mm=(k for k in (10.0,)),
        damping_ratios=(0.1,),
        elbows=(1.0,),
    )
    assert again == one
    # the base joint's axis cannot move: refused, not an infinite mass
    with pytest.raises(phri.PhriError, match="distance"):
        robot_mass(arm, [0.3, 0.5], 0, 0.0)
    # angles of many turns: the mass of the same pose, no overflow of their sum
    turns = 2.0 * math.pi * 1e6
    assert robot_mass(arm, [0.3 + turns, 0.5], 1, 0.2) == pytest.approx(
        robot_mass(arm, [0.3, 0.5], 1, 0.2), rel=1e-6
    )
