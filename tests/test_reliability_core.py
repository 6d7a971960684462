"""The core and its binding under bad input, faults and interruptions: every case refused with the
exact exception class and a message naming the argument, or a finite result; a refused call
changes nothing; no Rust panic reaches Python; Ctrl-C stops a long run at a consistent state."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import phri
import pytest

A = phri.PlanarArm.default()


def raises(cls: type[BaseException], call, *words: str) -> str:
    with pytest.raises(BaseException) as info:
        call()
    assert type(info.value) is cls, f"{type(info.value).__name__}: {info.value}"
    message = str(info.value)
    for w in words:
        assert w in message, message
    return message


def controller(**kw) -> phri.Controller:
    c = phri.Controller(A, **kw)
    c.reset([0.0, 0.0], [0.0, 0.0])
    return c


# ---------------------------------------------------------------- 1. unstable observer gains


@pytest.mark.parametrize("gain", [2000.0, 1e4, 1e308, [100.0, 2000.0]])
def test_momentum_observer_refuses_ki_dt_of_two_or_more(gain):
    raises(phri.PhriError, lambda: phri.MomentumObserver(A, gain), "gain", "K_I·dt", "< 2")


def test_momentum_observer_just_below_the_bound_is_accepted_and_stays_finite():
    o = phri.MomentumObserver(A, 1999.0)
    o.reset([0, 0], [0, 0])
    for _ in range(2000):
        r = o.update([0.1, 0.2], [0.0, 0.0], [1.0, -1.0])
    assert np.all(np.isfinite(r))


@pytest.mark.parametrize("gain", [2000.0, 5000.0, 1e308])
def test_controller_refuses_an_unstable_observer_gain_naming_observer_gain(gain):
    raises(
        phri.PhriError,
        lambda: phri.Controller(A, residual="momentum", observer_gain=gain),
        "observer_gain",
        "K_I·dt",
    )
    raises(
        phri.PhriError,
        lambda: phri.Controller(A, residual="momentum", observer_gain=gain / 10, dt=0.01),
        "observer_gain",
    )


def test_a_non_finite_intermediate_invalidates_the_estimate_and_holds_a_finite_torque():
    reasons = phri.Controller.estimate_reasons()
    code = reasons.index("non-finite intermediate (input far outside the model's range)")
    for residual in ("momentum", "error"):
        c = controller(residual=residual, torque_limit=[10.0, 5.0])
        tau = c.step([0.0, 0.6], [1e200, 0.0])
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= [10.0, 5.0])
        e = c.estimate
        assert not e.valid and e.status == "non_finite" and "non-finite" in e.reason
        assert all(math.isfinite(v) for v in (*e.force, e.normal_force, e.distance, e.moment))
        row = c.state_row()
        assert int(row[c.state_layout.index("est_status")]) == code
        assert row[c.state_layout.index("est_valid")] == 0.0
        # the next ordinary sample: finite, and the residual starts over
        tau = c.step([0.0, 0.0], [0.0, 0.0])
        assert np.all(np.isfinite(tau)) and np.all(np.isfinite(c.residual))
        assert c.estimate.status != "non_finite"


def test_the_fault_hold_is_gravity_compensation_within_the_limits():
    arm = phri.PlanarArm.uniform_rods([0.5, 0.4], [8.0, 3.0], gravity=9.81)
    c = phri.Controller(arm, torque_limit=[100.0, 100.0])
    c.reset([0.3, 0.2], [0.0, 0.0])
    tau = c.step([0.3, 0.2], [1e200, 0.0])
    assert c.estimate.status == "non_finite"
    np.testing.assert_allclose(tau, arm.gravity_torque([0.3, 0.2]), rtol=1e-12)
    tight = phri.Controller(arm, torque_limit=[1.0, 1.0])
    tight.reset([0.3, 0.2], [0.0, 0.0])
    tau = tight.step([0.3, 0.2], [1e200, 0.0])
    np.testing.assert_allclose(tau, np.clip(arm.gravity_torque([0.3, 0.2]), -1, 1), rtol=1e-12)


# -------------------------------------------------------------- 2. finite inputs that overflow


def test_a_state_of_1e308_gives_a_finite_torque_within_the_limit():
    c = controller(torque_limit=10.0)
    tau = c.step([1e308, 1e308], [0.0, 0.0])
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= 10.0)


def test_overflowing_finite_arguments_are_refused_by_name():
    c = controller()
    raises(phri.DomainError, lambda: c.set_sinusoid(0, 1, 1e308), "frequency")
    raises(phri.DomainError, lambda: c.set_sinusoid(0, 1e308, 100.0), "amplitude")
    raises(phri.DomainError, lambda: A.kinetic_energy([0, 0], [1e155] * 2), "qd")
    raises(phri.DomainError, lambda: phri.max_stable_kc(A, dt=5e-324), "dt")
    raises(phri.DomainError, lambda: A.inverse_dynamics([0, 0.5], [1e308, 0], [0, 0]), "qd")
    raises(phri.DomainError, lambda: A.forward_dynamics([0, 0], [0, 0], [1e308, -1e308]), "tau")


def test_arms_whose_dynamics_overflow_are_refused():
    raises(phri.PhriError, lambda: phri.PlanarArm.uniform_rods([1e200, 1.0], [1.0, 1.0]), "lengths")
    raises(
        phri.DomainError,
        lambda: phri.PlanarArm.uniform_rods([1.0, 1.0], [1e308, 1e308]),
        "masses",
        "overflows",
    )


# --------------------------------------------------------------------- 4. sizes and panics


@pytest.mark.parametrize("steps", [10**12, 2**60, 2**64, 2**70])
def test_simulate_of_too_many_recorded_ticks_is_refused_before_allocating(steps):
    c, p = controller(), phri.Plant(A)
    message = raises(phri.DomainError, lambda: phri.simulate(c, p, steps), "steps")
    assert str(phri.MAX_BUFFER_BYTES) in message or "too large" in message
    assert c.steps == 0 and p.time == 0.0


def test_negative_steps_are_refused():
    raises(phri.DomainError, lambda: phri.simulate(controller(), phri.Plant(A), -1), "steps")


def test_a_million_link_arm_is_refused_stating_the_limit():
    big = [0.1] * 10**6
    message = raises(
        phri.DomainError, lambda: phri.PlanarArm.uniform_rods(big, big), "lengths", "1000000"
    )
    assert str(phri.MAX_LINKS) in message
    raises(phri.DomainError, lambda: phri.PlanarArm(big, big, [0.05] * 10**6, big), "lengths")


def test_the_largest_allowed_arm_works_everywhere():
    n = phri.MAX_LINKS
    arm = phri.PlanarArm.uniform_rods([0.001] * n, [0.01] * n)
    q = np.zeros(n)
    assert arm.mass_matrix(q).shape == (n, n)
    assert math.isfinite(phri.max_stable_kc(arm))
    p = phri.Plant(arm)
    p.step(np.zeros(n))
    c = phri.Controller(arm)
    c.reset(q, q)
    assert np.all(np.isfinite(c.step(q, q)))


def test_plant_run_of_a_huge_log_is_refused_before_allocating():
    p = phri.Plant(A)
    tau = np.lib.stride_tricks.as_strided(np.zeros(2), shape=(10**12, 2), strides=(0, 8))
    raises(phri.DomainError, lambda: p.run(tau), "tau", str(phri.MAX_BUFFER_BYTES))
    assert p.time == 0.0
    # a vector that claims 10^12 elements: refused, not copied
    huge = np.lib.stride_tricks.as_strided(np.zeros(1), shape=(10**12,), strides=(0,))
    raises(phri.DomainError, lambda: A.mass_matrix(huge), "q")
    raises(phri.DomainError, lambda: phri.zero_phase_velocity(huge, tau), "t")


def test_no_panic_reaches_python_from_odd_calls():
    # pyo3 turns a panic into PanicException (a BaseException, not an Exception): these are
    # the calls most likely to hit an unchecked index or arithmetic.
    calls = [
        lambda: A.point_jacobian([0, 0], 2**63, 0.1),
        lambda: A.point_jacobian([0, 0], -(2**63), 0.1),
        lambda: phri.CollisionDetector([1.0] * 3).update([0.5, 2.0]),
        lambda: phri.ContactEstimator(A).update([0, 0], [1, 1], 2**40),
        lambda: phri.Controller(A).step_scalars(*[0.0] * 7),
        lambda: phri.Controller(A).step_scalars(),
        lambda: phri.replay_observer(A, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), 1.0),
        lambda: phri.zero_phase_velocity(np.zeros(1), np.zeros((1, 2))),
        lambda: phri.JointFriction(viscous=[], coulomb=[]),
        lambda: phri.JointFriction.none(2**62),
    ]
    for call in calls:
        try:
            call()
        except phri.PhriError:
            pass


# --------------------------------------------------------------------------- 5. Ctrl-C


def test_ctrl_c_stops_a_long_unrecorded_simulate_at_a_consistent_state(tmp_path):
    script = tmp_path / "long.py"
    script.write_text(
        textwrap.dedent(
            """
            import sys, time, phri
            A = phri.PlanarArm.default()
            c, p = phri.Controller(A), phri.Plant(A)
            c.reset([0, 0], [0, 0])
            print("ready", flush=True)
            t0 = time.perf_counter()
            try:
                phri.simulate(c, p, 10**10, record=False, reset=False)
            except KeyboardInterrupt:
                # controller and plant at the same, last completed tick
                ok = c.steps > 0 and abs(p.time - c.steps * p.dt) < 1e-6 * max(1.0, p.time)
                print("interrupted", time.perf_counter() - t0, c.steps, ok, flush=True)
                c.step(p.q, p.qd)  # and both still usable
                p.step(c.torque)
                sys.exit(0 if ok else 3)
            sys.exit(4)
            """
        )
    )
    proc = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(1.0)
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        # a child that missed the Ctrl-C would simulate 10^10 ticks: it goes with the test
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert time.monotonic() - sent < 5.0
    assert proc.returncode == 0, (out, err)
    assert out.startswith("interrupted"), (out, err)


# ---------------------------------------------------------- 12. a refused call changes nothing


def test_plant_run_with_a_bad_row_in_the_middle_changes_nothing_and_names_the_row():
    p = phri.Plant(A)
    p.set_state([0.1, 0.2], [0.3, -0.4])
    tau = np.zeros((100, 2))
    tau[57, 1] = np.nan
    raises(phri.DomainError, lambda: p.run(tau), "tau[57, 1]")
    assert p.time == 0.0
    np.testing.assert_array_equal(p.q, [0.1, 0.2])
    np.testing.assert_array_equal(p.qd, [0.3, -0.4])
    forces = np.zeros((100, 2))
    forces[12, 0] = np.inf
    raises(phri.DomainError, lambda: p.run(np.zeros((100, 2)), forces, 1, 0.2), "forces[12, 0]")
    assert p.time == 0.0


def test_plant_run_that_diverges_mid_log_rolls_back():
    p = phri.Plant(A)
    p.set_state([0.1, 0.2], [0.0, 0.0])
    tau = np.zeros((50, 2))
    tau[30] = [1e300, -1e300]
    with pytest.raises(phri.PhriError, match=r"tau"):
        p.run(tau)
    assert p.time == 0.0
    np.testing.assert_array_equal(p.q, [0.1, 0.2])


def test_simulate_with_bad_forces_changes_nothing_and_blames_forces():
    c, p = controller(), phri.Plant(A)
    p.set_state([0.1, 0.2], [0.0, 0.0])
    forces = np.zeros((200, 2))
    forces[150, 1] = np.nan
    raises(
        phri.DomainError,
        lambda: phri.simulate(c, p, 200, forces=forces, link=1, distance=0.2, reset=False),
        "forces[150, 1]",
    )
    assert c.steps == 0 and p.time == 0.0
    raises(
        phri.ShapeError,
        lambda: phri.simulate(c, p, 200, forces=np.zeros((199, 2)), link=1, distance=0.2),
        "forces",
    )
    assert c.steps == 0 and p.time == 0.0


# -------------------------------------------------------------------- 13. empty residual


def test_collision_detector_refuses_an_empty_residual_and_keeps_its_size_open():
    d = phri.CollisionDetector(1.0)
    raises(phri.ShapeError, lambda: d.update([]), "r")
    assert d.update([0.5, 2.0]) is True and d.link == 1


# ---------------------------------------------------- 14. unknown keywords, another thread


@pytest.mark.parametrize(
    ("call", "words"),
    [
        (lambda: phri.Controller(A, observer_gian=50.0), ("observer_gian", "Controller")),
        (lambda: phri.Plant(A, dtt=0.001), ("dtt", "Plant")),
        (lambda: A.mass_matrix([0, 0], qq=1), ("qq", "mass_matrix")),
        (lambda: phri.simulate(controller(), phri.Plant(A), 10, forse=[1, 2]), ("forse",)),
        (lambda: phri.MomentumObserver(A, 50.0, gian=1), ("gian", "MomentumObserver")),
        (lambda: phri.CollisionDetector(1.0, relase=0.5), ("relase", "CollisionDetector")),
        (lambda: phri.ContactEstimator(A, methd="direct"), ("methd", "ContactEstimator")),
        (lambda: controller().step([0, 0], [0, 0], tau=[0, 0]), ("tau", "step")),
        (lambda: phri.max_stable_kc(A, gain=50.0), ("gain", "max_stable_kc")),
        (lambda: controller().step_scalars(0.0, 0.0, 0.0, 0.0, q=1), ("q", "step_scalars")),
    ],
)
def test_unknown_keyword_arguments_are_a_phri_type_error_naming_them(call, words):
    raises(phri.PhriTypeError, call, "unknown keyword argument", *words)


def test_a_controller_or_plant_in_use_by_another_thread_is_a_phri_error():
    c, p = controller(), phri.Plant(A)
    started = threading.Event()
    done: list[BaseException | None] = []

    def run() -> None:
        started.set()
        try:
            phri.simulate(c, p, 3_000_000, record=False, reset=False)
            done.append(None)
        except BaseException as e:  # pragma: no cover - reported below
            done.append(e)

    t = threading.Thread(target=run)
    t.start()
    started.wait()
    deadline = time.monotonic() + 10
    seen_c = seen_p = ""
    while t.is_alive() and time.monotonic() < deadline and not (seen_c and seen_p):
        try:
            c.step([0, 0], [0, 0])
        except phri.PhriError as e:
            seen_c = str(e)
        try:
            _ = p.q
        except phri.PhriError as e:
            seen_p = str(e)
        time.sleep(0.01)
    t.join()
    assert done == [None]
    assert "Controller" in seen_c and "another thread" in seen_c
    assert "Plant" in seen_p and "another thread" in seen_p
    assert c.steps == 3_000_000 and abs(p.time - 3000.0) < 1e-6
