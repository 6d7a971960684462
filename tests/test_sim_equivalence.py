"""The world computed in Rust (`phri-world`, docs/simulation.md) against the same world computed
in Python (`tests/python_world.py`: every formula in Python, pymunk through its public API, the
contacts from a post_solve callback) on the standard scenarios: free motion, a held
contact, a collision and a clamping, all with the paper-like sensors and LuGre friction.

The tolerance of each quantity is 1 % of its seed-to-seed spread in the Python world: how much
the quantity moves when only the random sequences change (encoder jitter, motor noise; seeds 0
and 1), so a difference within it is far below anything a result can depend on. The measured
differences (`pytest --report-errors` prints them) are 0 for the physics, the sensors and the
controller, and at rounding (~1e-16 relative) for the force sensor's point and J_cᵀF, whose
sums the Rust side associates differently.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from phri import PlanarArm, sim
from phri.safety.collisions import build_case, clamping
from python_world import friction_of, run_in_python


def _scenario(name: str, seed: int) -> tuple[sim.Scenario, tuple | None]:
    if name == "free motion":
        return sim.free_motion(2.0, sensors="paper", friction="lugre", seed=seed), None
    if name == "held contact":
        sc = sim.held_contact(sensors="paper", friction="lugre", hold_time=1.0, seed=seed)
        return sc, None
    if name == "collision":
        sc = sim.obstacle_collision(
            reaction="none", sensors="paper", friction="lugre", duration=2.3, seed=seed
        )
        return sc, None
    built = build_case(clamping(sensors="paper", friction="lugre", seed=seed))
    return built.scenario, built.reference


def _summaries(log) -> dict[str, np.ndarray]:
    """The compared quantities of one run: trajectories, friction, residuals and their noise,
    contact force and torque, and the stiction signature (the final positions, held in the
    dead band, and the fraction of ticks each joint sticks)."""
    get = log.get if isinstance(log, dict) else lambda k: getattr(log, k)
    q, qd = np.asarray(get("q_true")), np.asarray(get("qd_true"))
    quiet = np.linalg.norm(np.asarray(get("contact_force")), axis=1) == 0.0
    r_m, r_e = np.asarray(get("r_momentum")), np.asarray(get("r_error"))
    out = {
        "q_true (rad)": q,
        "qd_true (rad/s)": qd,
        "tau_friction (N·m)": np.asarray(get("tau_friction")),
        "r_momentum (N·m)": r_m,
        "r_error (N·m)": r_e,
        "residual noise without contact, std r_momentum (N·m)": r_m[quiet].std(axis=0),
        "contact_force (N)": np.asarray(get("contact_force")),
        "contact_tau (N·m)": np.asarray(get("contact_tau")),
        "peak contact force (N)": np.array([np.abs(np.asarray(get("contact_force"))).max()]),
        "final joint positions (rad)": q[-1],
        "sticking fraction": (np.abs(qd) < 1e-4).mean(axis=0),
    }
    return out


CASES = ("free motion", "held contact", "collision", "clamping")


@pytest.mark.parametrize("case", CASES)
def test_the_rust_world_reproduces_the_python_world(case, worst):
    runs = []
    for seed in (0, 1):
        sc, ref = _scenario(case, seed)
        runs.append(_summaries(run_in_python(sc, ref)))
    sc, ref = _scenario(case, 0)
    new = _summaries(sim.Simulation(sc).run(progress=False, reference=ref))
    old, other = runs
    assert old["peak contact force (N)"][0] > 0.0 or case == "free motion"
    for name, value in new.items():
        spread = float(np.max(np.abs(other[name] - old[name])))
        tol = 0.01 * spread
        diff = float(np.max(np.abs(value - old[name])))
        worst(f"{case}: {name}: |Rust − Python| (tolerance {tol:.3g})", diff)
        assert diff <= tol, (name, diff, tol)
    assert np.any(runs[0]["q_true (rad)"] != runs[1]["q_true (rad)"])  # the seed matters


def test_stiction_breakaway_and_stick_slip_are_the_python_worlds():
    """One joint under a slowly rising torque: LuGre holds it below breakaway, it breaks away
    at F_s and, with the torque then held between F_c and F_s, sticks and slips. The Rust world
    and the Python substep loop (the same pymunk scene, LuGre in Python) give the same
    joint trajectory, breakaway tick and stick–slip pattern, bit for bit (deterministic: no
    random sequence, so no seed spread; the tolerance is 0)."""
    arm = PlanarArm.uniform_rods([0.5], [4.0], gravity=0.0)
    inertia = float(arm.mass_matrix([0.0])[0, 0])

    def friction() -> sim.LuGre:
        return sim.LuGre(1, viscous=0.05, coulomb=0.5, inertia=inertia)

    def torque(i: int) -> float:  # a ramp to 1.3 F_c, then a slow wave between F_c and F_s
        return min(0.65, 0.65 * i / 800) + (0.04 * math.sin(i / 60) if i > 800 else 0.0)

    rust = sim.World(arm, substeps=10, friction=friction())
    python = sim.World(arm, substeps=10, friction=friction())
    torques = friction_of(python.friction)
    traj = {"rust": [], "python": []}
    for i in range(2000):
        rust.step([torque(i)])
        traj["rust"].append(rust.state())
        body = python.bodies[0]
        for _ in range(python.substeps):
            tf = torques([body.angular_velocity], python.h)
            body.torque = torque(i) - tf[0]
            python.space.step(python.h)
        traj["python"].append(([body.angle], [body.angular_velocity]))
    qd = {k: np.array([v[1][0] for v in t]) for k, t in traj.items()}
    q = {k: np.array([v[0][0] for v in t]) for k, t in traj.items()}
    moving = {k: np.abs(v) > 1e-3 for k, v in qd.items()}
    breakaway = {k: int(np.argmax(m)) for k, m in moving.items()}
    assert 0 < breakaway["python"] < 800  # breaks away on the ramp, above F_c
    assert torque(breakaway["python"]) > 0.5
    np.testing.assert_array_equal(q["rust"], q["python"])
    np.testing.assert_array_equal(qd["rust"], qd["python"])
    assert breakaway["rust"] == breakaway["python"]
    np.testing.assert_array_equal(moving["rust"], moving["python"])
