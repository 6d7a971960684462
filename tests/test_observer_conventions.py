"""The observer's torque conventions (held, sampled), irregular sampling, and friction in the
observer, the error residual and the controller (`phri.replay_observer`,
`phri.MomentumObserver`, `phri.error_residual`, `phri.Controller`; docs/residuals.md).

The acceptance case is ext_observer's double-link test, written here from its description:
m = 1, 1 kg; l = 0.5, 0.5 m; c = 0.25 m; I = 0.3, 0.2 kg·m²; g = 9.81 m/s² along −y;
q_i = sin(ω_i t), ω = 1.3, 0.8 rad/s; tau from the exact inverse dynamics, 0.5 N·m less on both
joints for 1 < t < 2 s; observer gain 30 1/s. `pytest --report-errors` prints the errors.
"""

from __future__ import annotations

import numpy as np
import phri
import pytest

ARM = phri.PlanarArm([0.5, 0.5], [1.0, 1.0], [0.25, 0.25], [0.3, 0.2], gravity=9.81)
OMEGA = np.array([1.3, 0.8])
GAIN = 30.0
#: Seconds after each step of the contact torque left to the observer's own response: 12 time
#: constants of the 30 1/s observer (what remains of the step is 0.5·e⁻¹² = 3e-6 N·m).
SETTLE = 0.4


def double_link(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """q, qd, tau at the times `t` and the true contact torque.

    The logged torque is the exact inverse dynamics minus 0.5 N·m on both joints for
    1 < t < 2 s. The arm still moves as prescribed, so M q̈ + C q̇ + g = tau + tau_ext gives
    tau_ext = +0.5 N·m there: in phri's convention (tau_ext positive in the sense of tau) the
    residual reads +0.5 N·m.
    """
    q = np.sin(OMEGA * t[:, None])
    qd = OMEGA * np.cos(OMEGA * t[:, None])
    qdd = -(OMEGA**2) * np.sin(OMEGA * t[:, None])
    tau = np.array([ARM.inverse_dynamics(a, b, c) for a, b, c in zip(q, qd, qdd, strict=True)])
    contact = (t > 1.0) & (t < 2.0)
    tau[contact] -= 0.5
    tau_ext = np.where(contact[:, None], 0.5, 0.0) * np.ones(2)
    return q, qd, tau, tau_ext


def settled_error(t: np.ndarray, r: np.ndarray, tau_ext: np.ndarray) -> tuple[float, float]:
    """max |r − tau_ext| (N·m) in free motion and in contact, outside the `SETTLE` s from each
    step of tau_ext."""
    settling = ((t >= 1.0) & (t < 1.0 + SETTLE)) | ((t >= 2.0) & (t < 2.0 + SETTLE))
    contact = (t > 1.0) & (t < 2.0)
    err = np.abs(r - tau_ext).max(axis=1)
    return float(err[~settling & ~contact].max()), float(err[~settling & contact].max())


def jittered_times(rng: np.random.Generator, mean: float = 2e-3, jitter: float = 0.4) -> np.ndarray:
    """Sample times over 3 s with periods uniform in mean·(1 ± jitter)."""
    steps = mean * (1.0 + rng.uniform(-jitter, jitter, int(3.0 / mean * 1.2)))
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return t[t < 3.0]


@pytest.mark.parametrize("dt", [0.01, 0.001])
def test_sampled_torque_on_ext_observers_double_link(dt, worst):
    """The sampled form is within 1e-3 N·m of the truth at 100 Hz and 1 kHz (measured: 3e-5 and
    2e-5); the held form, the wrong convention for this log, is 0.05 N·m off at 100 Hz and
    5e-3 at 1 kHz (its error is half a period of the torque's slope)."""
    t = np.arange(0.0, 3.0, dt)
    q, qd, tau, tau_ext = double_link(t)
    errors = {}
    for torque in ("held", "sampled"):
        r = phri.replay_observer(ARM, q, qd, tau, GAIN, dt, torque=torque)
        errors[torque] = settled_error(t, r, tau_ext)
        for part, e in zip(("free motion", "contact"), errors[torque], strict=True):
            worst(f"ext_observer double link, {1 / dt:g} Hz, {torque}, {part}", e)
    assert max(errors["sampled"]) <= 1e-3, errors
    assert max(errors["sampled"]) <= 1e-4, errors
    # The held form is wrong by about dt/2 times the torque's slope: 0.04–0.05 N·m at 100 Hz.
    assert min(errors["held"]) > 3.0 * dt, errors


def test_sampled_torque_with_jittered_time_stamps(worst):
    """Periods of 2 ms ± 40 %, given as time stamps: the sampled form within 1e-3 N·m
    (measured 2e-5); the same samples with a fixed 2 ms period are far off."""
    t = jittered_times(np.random.default_rng(7))
    assert np.ptp(np.diff(t)) > 1.5e-3
    q, qd, tau, tau_ext = double_link(t)
    r = phri.replay_observer(ARM, q, qd, tau, GAIN, time=t, torque="sampled")
    free, contact = settled_error(t, r, tau_ext)
    worst("ext_observer double link, jittered 2 ms ± 40 %, sampled, free motion", free)
    worst("ext_observer double link, jittered 2 ms ± 40 %, sampled, contact", contact)
    assert max(free, contact) <= 1e-3
    held = settled_error(t, phri.replay_observer(ARM, q, qd, tau, GAIN, time=t), tau_ext)
    worst("ext_observer double link, jittered 2 ms ± 40 %, held, worst", max(held))
    assert max(held) > 10 * max(free, contact)
    fixed = settled_error(
        t, phri.replay_observer(ARM, q, qd, tau, GAIN, 2e-3, torque="sampled"), tau_ext
    )
    assert max(fixed) > 0.05


def test_online_observer_with_its_own_periods_equals_the_replay():
    t = jittered_times(np.random.default_rng(3))[:400]
    q, qd, tau, _ = double_link(t)
    replay = phri.replay_observer(ARM, q, qd, tau, GAIN, time=t, torque="sampled")
    obs = phri.MomentumObserver(ARM, GAIN, torque="sampled")
    assert obs.torque == "sampled" and obs.friction is None
    obs.reset(q[0], qd[0], tau[0])
    for k in range(1, len(t)):
        r = obs.update(q[k], qd[k], tau[k], dt=t[k] - t[k - 1])
        assert np.array_equal(r, replay[k])


def test_friction_in_the_observer_and_the_error_residual():
    """A sampled torque: friction= is the friction subtracted from every torque sample (the
    trapezoid is linear). The error residual adds tau_f(qd)."""
    t = np.arange(0.0, 1.5, 2e-3)
    q, qd, tau, _ = double_link(t)
    f = phri.JointFriction(viscous=[0.5, 0.1], coulomb=[0.5, 0.2])
    a = phri.replay_observer(ARM, q, qd, tau, GAIN, 2e-3, torque="sampled", friction=f)
    b = phri.replay_observer(ARM, q, qd, tau - f.torque(qd), GAIN, 2e-3, torque="sampled")
    assert np.allclose(a, b, rtol=0, atol=1e-12)
    obs = phri.MomentumObserver(ARM, GAIN, 2e-3, friction=f)
    assert obs.friction == f
    kp = np.array([500.0, 100.0])
    r0 = phri.error_residual(ARM, q[5], qd[5], q[5] + 0.01, qd[5], kp)
    r1 = phri.error_residual(ARM, q[5], qd[5], q[5] + 0.01, qd[5], kp, friction=f)
    assert np.allclose(r1 - r0, f.torque(qd[5]), rtol=0, atol=1e-12)


def test_controller_takes_friction_and_reports_it():
    arm = phri.PlanarArm.default()
    f = phri.JointFriction(viscous=[0.5, 0.1], coulomb=[0.5, 0.2])
    ctl = phri.Controller(arm, residual="momentum", friction=f)
    assert ctl.settings["friction"] == f
    again = phri.Controller(arm, **ctl.settings)
    assert again.settings == ctl.settings
    assert phri.Controller(arm).settings["friction"] is None
    # The feed-forward compensates the friction at the measured velocity.
    q, qd = np.array([0.0, 0.6]), np.array([0.4, -0.3])
    plain = phri.Controller(arm)
    for c in (plain, ctl):
        c.reset(q, qd)
        c.set_reference(q)
    tau0, tau1 = plain.step(q, qd), ctl.step(q, qd)
    assert np.allclose(tau1 - tau0, f.torque(qd), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: phri.MomentumObserver(ARM, 30.0, torque="measured"), r'^torque: expected "held"'),
        (lambda: phri.MomentumObserver(ARM, 30.0, friction=3), r"^friction: expected a phri"),
        (
            lambda: phri.MomentumObserver(
                ARM, 30.0, friction=phri.JointFriction(viscous=0.1, coulomb=0.1, n=3)
            ),
            r"^friction: has 3 joints, the arm 2$",
        ),
        (
            lambda: phri.MomentumObserver(ARM, 30.0, torque="sampled").reset([0, 0], [0, 0]),
            r"^tau: required",
        ),
        (
            lambda: phri.replay_observer(
                ARM,
                np.zeros((3, 2)),
                np.zeros((3, 2)),
                np.zeros((3, 2)),
                30.0,
                time=[0.0, 0.1, 0.1],
            ),
            r"^time: must be strictly increasing: time\[2\] = 0.1 after time\[1\] = 0.1$",
        ),
        (
            lambda: phri.replay_observer(
                ARM, np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2)), 30.0, time=[0.0, 0.1]
            ),
            r"^time: expected 3 values",
        ),
        (
            lambda: phri.replay_observer(
                ARM,
                np.zeros((3, 2)),
                np.zeros((3, 2)),
                np.zeros((3, 2)),
                30.0,
                0.01,
                time=[0.0, 0.1, 0.2],
            ),
            r"^dt: give dt .* or time",
        ),
        (
            lambda: phri.MomentumObserver(ARM, 30.0).update([0, 0], [0, 0], [0, 0], dt=-1.0),
            r"^dt: must be > 0",
        ),
        (
            lambda: phri.Controller(phri.PlanarArm.default(), friction="viscous"),
            r"^friction: expected a phri.JointFriction or None, got str$",
        ),
    ],
)
def test_bad_input_names_the_argument(call, message):
    with pytest.raises(phri.PhriError, match=message):
        call()


def test_a_refused_update_changes_nothing():
    obs = phri.MomentumObserver(ARM, 30.0, 0.01, torque="sampled")
    obs.reset([0.1, 0.2], [0.0, 0.0], [1.0, 2.0])
    obs.update([0.1, 0.2], [0.0, 0.0], [1.0, 2.0])
    before = obs.residual.copy()
    with pytest.raises(phri.PhriError):
        obs.update([0.1, 0.2], [0.0, 0.0], [1.0, np.nan])
    with pytest.raises(phri.PhriError):
        obs.update([0.1, 0.2], [0.0, 0.0], [1.0, 2.0], dt=0.0)
    assert np.array_equal(obs.residual, before)


def test_a_scenario_passes_a_friction_model_to_the_controller(worst):
    """`sim.ControllerConfig(friction=…)` (here the world's own viscous + Coulomb friction, as
    `phri.identify` would return it): both residuals in free motion drop by ≥ 20×; the config
    survives the scenario's dict form and is validated like any field."""
    from phri import sim

    world = phri.JointFriction(viscous=[0.5, 0.1], coulomb=[0.5, 0.2], smoothing_velocity=0.01)
    base = sim.free_motion(2.0, sensors="ideal", friction="viscous_coulomb")
    model = sim.ControllerFriction.from_joint_friction(world)
    with_model = base.replace(
        controller=sim.ControllerConfig(residual="momentum", threshold=1e9, friction=model)
    )
    plain = base.replace(controller=sim.ControllerConfig(residual="momentum", threshold=1e9))
    logs = {k: sim.run(s) for k, s in (("model", with_model), ("plain", plain))}
    settled = slice(500, None)
    for key in ("r_momentum", "r_error"):
        a = np.abs(logs["model"][key][settled]).max(axis=0)
        b = np.abs(logs["plain"][key][settled]).max(axis=0)
        worst(f"controller friction model: {key} with / without", float(np.max(a / b)))
        assert np.all(a * 20 < b), (key, a, b)
    assert sim.Scenario.from_dict(with_model.to_dict()).controller.friction == model
    bad = base.replace(
        controller=sim.ControllerConfig(friction=sim.ControllerFriction(viscous=(-1.0, 0.0)))
    )
    with pytest.raises(phri.PhriError, match=r"^controller.friction.viscous\[0\]: must be in"):
        bad.validate()
