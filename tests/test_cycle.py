"""The 1 kHz path through the Python bindings, on the exact plant (docs/residuals.md to
docs/contact-estimation.md).

Every check compares against an independent formula computed here with numpy from the model's
matrices (mass matrix, Jacobian), never against a stored output.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import phri
import pytest

KP, KD = np.array([500.0, 100.0]), np.array([50.0, 10.0])
Q_D = np.array([0.0, 0.6])


def normal_push(force: float, q1: float = 0.6) -> np.ndarray:
    """A base-frame force of magnitude `force` along +y of link 1 at absolute angle q1."""
    return force * np.array([-math.sin(q1), math.cos(q1)])


def three_link_arm(gravity: float = 9.81) -> phri.PlanarArm:
    return phri.PlanarArm.uniform_rods([0.5, 0.4, 0.3], [8.0, 3.0, 1.5], gravity)


def holding(arm: phri.PlanarArm, q0, **settings) -> tuple[phri.Controller, phri.Plant]:
    """A controller holding q0 and a plant at rest there."""
    settings.setdefault("threshold", 1e9)
    ctl = phri.Controller(arm, **settings)
    ctl.set_reference(q0)
    plant = phri.Plant(arm, 1e-3)
    plant.set_state(q0, np.zeros(arm.n))
    return ctl, plant


def test_momentum_residual_is_the_observers_first_order_filter_of_tau_ext(worst):
    """Constant force on the last link from t = 0.2 s: r_i(k) = filter(tau_ext)_i with the
    discrete pole 1 − K_I dt, within 1 % of max |tau_ext| at every step; then r → tau_ext."""
    arm = three_link_arm()
    q0 = [0.3, 0.7, -0.5]
    ctl, plant = holding(arm, q0, residual="momentum", observer_gain=200.0)
    log = phri.simulate(ctl, plant, 1500, force=[4.0, -9.0], link=2, distance=0.2, t_on=0.2)
    tau_ext, r = log["tau_ext"], log["r_momentum"]
    a = 200.0 * 1e-3
    y = np.zeros(3)
    err = 0.0
    for k in range(1, len(r)):
        y = (1 - a) * y + a * tau_ext[k - 1]
        err = max(err, np.abs(r[k] - y).max())
    scale = np.abs(tau_ext).max()
    assert scale > 1.0
    worst("python: momentum residual vs its discrete filter / max|tau_ext|", err / scale)
    assert err < 0.01 * scale
    np.testing.assert_allclose(r[-1], tau_ext[-1], rtol=1e-4, atol=1e-9 * scale)


def test_replay_observer_equals_the_online_observer():
    arm = three_link_arm()
    q0 = [0.3, 0.7, -0.5]
    ctl, plant = holding(arm, q0, residual="momentum", observer_gain=80.0)
    ctl.set_sinusoid(q0, [0.2, 0.3, 0.1], [0.5, 0.7, 1.1])
    log = phri.simulate(ctl, plant, 600, force=[3.0, 2.0], link=1, distance=0.1, t_on=0.3)
    # tau[k] is applied from sample k to k+1; the log's rows are the samples the controller saw.
    r = phri.replay_observer(arm, log["q"], log["qd"], log["tau"], 80.0, 1e-3)
    np.testing.assert_allclose(r[1:], log["r_momentum"][1:], atol=1e-9)
    obs = phri.MomentumObserver(arm, 80.0, 1e-3)
    obs.reset(log["q"][0], log["qd"][0])
    for k in range(1, 50):
        out = obs.update(log["q"][k], log["qd"][k], log["tau"][k - 1])
        np.testing.assert_allclose(out, r[k], atol=1e-12)


def test_observer_is_quiet_in_free_motion(worst):
    arm = three_link_arm()
    ctl, plant = holding(arm, [0.2, 0.5, -0.3], residual="momentum")
    ctl.set_sinusoid([0.2, 0.5, -0.3], [0.4, 0.5, 0.6], [0.5, 0.8, 1.2])
    log = phri.simulate(ctl, plant, 3000)
    peak = np.abs(log["r_momentum"]).max()
    worst("python: free-motion max|r_momentum| (N·m)", peak)
    assert peak < 1e-3
    assert not log["active"].any()


def test_error_residual_equals_tau_ext_at_rest_and_has_the_corrected_sign(worst):
    """Static push under computed torque: M K_P (q − q_d) = tau_ext to 1e-6 (relative), and a
    push that makes q exceed q_d gives a positive estimate (docs/paper-differences.md)."""
    arm = phri.PlanarArm.default()
    ctl, plant = holding(arm, Q_D, residual="error", kp=KP, kd=KD)
    log = phri.simulate(ctl, plant, 6000, force=normal_push(10.0), link=1, distance=0.3)
    q, tau_ext = log["q"][-1], log["tau_ext"][-1]
    est = phri.error_residual(arm, q, log["qd"][-1], Q_D, [0, 0], KP)
    rel = np.abs(est - tau_ext).max() / np.abs(tau_ext).max()
    worst("python: error residual vs tau_ext at rest (rel)", rel)
    assert rel < 1e-6
    np.testing.assert_allclose(log["r_error"][-1], est, rtol=1e-9, atol=1e-12)
    # Independent formula, and the sign: q − q_d > 0 on a joint ⇒ that component of M K_P e > 0.
    e = q - Q_D
    np.testing.assert_allclose(est, arm.mass_matrix(q) @ (KP * e), rtol=1e-12)
    single = phri.error_residual(arm, Q_D + np.array([0.01, 0.0]), [0, 0], Q_D, [0, 0], KP)
    assert single[0] > 0


def deflection_prediction(arm, q, tau_ext, kc):
    m = arm.mass_matrix(q)
    return np.linalg.solve(m @ np.diag(KP), (np.eye(2) + m @ np.diag(kc)) @ tau_ext)


@pytest.mark.parametrize(
    ("residual", "reaction", "kc", "hold"),
    [
        ("error", "none", 0.0, 4.0),
        ("error", "strategy", 5.0, 7.0),
        ("momentum", "strategy", 3.0, 4.0),
    ],
)
def test_reaction_deflection_is_the_assigned_compliance(worst, residual, reaction, kc, hold):
    """q − q_d = (M K_P)⁻¹ (I + M K_C) tau_ext within 1 %, yielding along the push."""
    arm = phri.PlanarArm.default()
    settings = dict(residual=residual, reaction=reaction, kp=KP, kd=KD)
    if reaction == "strategy":
        settings["kc"] = kc
    ctl, plant = holding(arm, Q_D, threshold=[1.4, 0.32], release=[0.7, 0.16], **settings)
    force = normal_push(10.0)
    steps = int((0.2 + hold) / 1e-3)
    log = phri.simulate(ctl, plant, steps, force=force, link=1, distance=0.3, t_on=0.2)
    q, tau_ext = log["q"][-1], log["tau_ext"][-1]
    pred = deflection_prediction(arm, q, tau_ext, [kc, kc])
    rel = np.abs((q - Q_D - pred) / pred).max()
    worst(f"python: deflection vs compliance, {residual} {reaction} K_C={kc} (rel)", rel)
    assert rel < 0.01
    if reaction == "strategy":
        assert log["active"][-1] and log["link"][-1] == 1

    # The contact point moved along the force (positive work: the arm yields).
    def point(qq):
        return arm.joint_positions(qq)[1] + 0.3 * np.array([math.cos(qq.sum()), math.sin(qq.sum())])

    dp = point(q) - point(Q_D)
    assert dp @ force / (np.linalg.norm(dp) * 10.0) > 0.99


def test_momentum_reaction_beyond_the_bound_is_refused_with_the_bound():
    arm = phri.PlanarArm.default()
    bound = phri.max_stable_kc(arm, 200.0, 1e-3)
    np.testing.assert_allclose(bound, 9.0 / np.linalg.eigvalsh(arm.mass_matrix([0, 0])).max())
    # The reaction acting on the residual itself (no reaction filter, docs/reaction.md).
    unfiltered = {"residual": "momentum", "reaction": "strategy", "reaction_filter": 0.0}
    with pytest.raises(phri.StabilityError, match=r"kc: .*largest stable uniform K_C is") as e:
        phri.Controller(arm, kc=5.0, observer_gain=200.0, **unfiltered)
    assert f"{bound:.4f}" in str(e.value)
    ctl = phri.Controller(arm, **unfiltered)
    np.testing.assert_allclose(ctl.kc, [0.8 * bound] * 2)


def test_detector_isolates_each_link_of_a_five_link_arm():
    arm = phri.PlanarArm.uniform_rods([0.4, 0.35, 0.3, 0.25, 0.2], [6, 5, 4, 3, 2], 0.0)
    q0 = np.array([0.3, 0.4, -0.5, 0.6, -0.4])
    for link in range(5):
        ctl, plant = holding(arm, q0, residual="momentum", threshold=0.2)
        log = phri.simulate(ctl, plant, 400, force=[5.0, -8.0], link=link, distance=0.1, t_on=0.1)
        active = log["active"]
        assert active[250:].all(), link
        assert set(log["link"][250:]) == {link}, (link, set(log["link"][250:]))
        assert not active[:100].any()


def test_collision_detector_hysteresis_and_timing():
    # The level hysteresis alone (no release delay): the first update below release ends it.
    det = phri.CollisionDetector([1.0, 0.5], release=[0.5, 0.25], dt=0.01, release_delay=0.0)
    seq = [[0.2, 0.1], [1.2, 0.1], [0.7, 0.3], [0.4, 0.1], [0.1, 0.6]]
    active = [det.update(r) for r in seq]
    assert active == [False, True, True, False, True]
    assert det.link == 1 and det.detections == 2
    assert det.detection_time == pytest.approx(0.04)
    assert det.release_time == pytest.approx(0.03)
    with pytest.raises(phri.PhriError, match=r"release"):
        phri.CollisionDetector(1.0, release=2.0)


def test_collision_detector_defaults_to_half_the_threshold_for_50_ms():
    """By default a collision ends only after every residual has stayed below half its
    threshold for 50 ms: a shorter dip keeps it (one detection), a longer one ends it."""
    dt = 0.001
    det = phri.CollisionDetector([1.0, 0.5], dt=dt)
    assert det.release == [0.5, 0.25]
    below = round(0.05 / dt)
    seq = [[1.2, 0.0]] + [[0.3, 0.1]] * (below - 1) + [[0.7, 0.0]] + [[0.3, 0.1]] * below
    active = [det.update(r) for r in seq]
    assert all(active[: 2 * below]) and not active[-1]
    assert det.detections == 1
    with pytest.raises(phri.PhriError, match="release_delay"):
        phri.CollisionDetector(1.0, release_delay=-1.0)


def test_stop_reaction_latches_until_resume():
    arm = phri.PlanarArm.default()
    ctl, plant = holding(arm, Q_D, residual="momentum", reaction="stop", threshold=[1.4, 0.32])
    log = phri.simulate(
        ctl, plant, 1500, force=normal_push(15.0), link=1, distance=0.3, t_on=0.2, t_off=0.6
    )
    k = int(np.argmax(log["active"]))
    hold = log["q_ref"][k]
    assert not log["active"][-1] and ctl.latched  # released, still stopped
    np.testing.assert_allclose(log["q_ref"][k:], np.tile(hold, (1500 - k, 1)))
    # A second contact during the latched hold does not move the held position.
    t = plant.time  # the window is in plant time, which runs on without reset
    again = phri.simulate(
        ctl,
        plant,
        1500,
        force=normal_push(25.0),
        link=1,
        distance=0.3,
        t_on=t + 0.1,
        t_off=t + 0.3,
        reset=False,
    )
    assert again["active"].any() and not again["active"][-1]
    np.testing.assert_array_equal(again["q_ref"], np.tile(hold, (1500, 1)))
    ctl.resume()
    assert not ctl.latched
    phri.simulate(ctl, plant, 1500, reset=False)
    np.testing.assert_allclose(ctl.reference, Q_D)


def test_controller_runs_are_deterministic():
    arm = phri.PlanarArm.default()
    a = phri.simulate(
        *holding(arm, Q_D, residual="momentum"), 500, force=[1, 5], link=1, distance=0.2
    )
    b = phri.simulate(
        *holding(arm, Q_D, residual="momentum"), 500, force=[1, 5], link=1, distance=0.2
    )
    for key in a:
        assert np.array_equal(a[key], b[key]), key


def test_step_and_step_scalars_agree():
    arm = phri.PlanarArm.default()
    one = phri.Controller(arm, residual="momentum")
    two = phri.Controller(arm, residual="momentum")
    for c in (one, two):
        c.set_sinusoid([0.0, 0.6], [0.2, 0.2], [0.5, 0.5])
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, qd = rng.normal(size=2), rng.normal(size=2)
        t1 = one.step(q, qd)
        t2 = two.step_scalars(*q, *qd)
        assert tuple(t1) == t2
    np.testing.assert_array_equal(one.momentum_residual, two.momentum_residual)


# ---------------------------------------------------------------------------------------------
# Detector options: contact level, velocity-scaled levels, bias capture
# ---------------------------------------------------------------------------------------------


def test_contact_level_flags_without_reacting():
    arm = phri.PlanarArm.default()
    settings = dict(residual="momentum", reaction="stop", threshold=[4.0, 2.0])
    ctl, plant = holding(arm, Q_D, contact_threshold=[0.5, 0.25], **settings)
    log = phri.simulate(ctl, plant, 1200, force=normal_push(3.0), link=1, distance=0.3, t_on=0.2)
    # 3 N at 0.3 m: |tau_ext| ≈ (1.5, 0.9) N·m, between the two levels.
    assert np.all(np.abs(log["tau_ext"][-1]) > [0.5, 0.25])
    assert np.all(np.abs(log["tau_ext"][-1]) < [4.0, 2.0])
    assert log["contact"][400:].all() and not log["contact"][:200].any()
    assert not log["active"].any() and not ctl.latched
    with pytest.raises(phri.PhriError, match=r"^contact_threshold: .*must not exceed"):
        phri.Controller(arm, threshold=1.0, contact_threshold=2.0)


def run_with_viscous_friction(ctl, arm, b, steps, q0, qd0):
    """A Python loop (the exact plant has no friction): the plant receives tau − b·qd while the
    controller's observer assumes tau was applied, so r_momentum ≈ −b·qd (a speed-dependent
    model error, like unmodelled viscous friction)."""
    plant = phri.Plant(arm, 1e-3)
    plant.set_state(q0, qd0)
    ctl.reset(q0, qd0)
    active, r = [], []
    for _ in range(steps):
        tau = ctl.step(plant.q, plant.qd)
        active.append(ctl.active)
        r.append(ctl.momentum_residual)
        plant.step(tau - b * plant.qd)
    return np.array(active), np.array(r)


def test_velocity_scaled_levels_suppress_speed_dependent_model_errors():
    """Unmodelled viscous friction b = (1.0, 0.3) N·m·s/rad: in fast free motion |r| reaches
    b·|qd|, above a fixed level that a light push at rest exceeds. Scaled by |qd| the levels
    stay quiet in motion, and the push at rest is still detected."""
    arm = phri.PlanarArm.default()
    b = np.array([1.0, 0.3])
    amp, freq = np.array([0.8, 0.8]), np.array([0.5, 0.5])
    qd0 = 2 * np.pi * freq * amp
    for gain, expect_alarm in ((None, True), (1.3 * b, False)):
        ctl = phri.Controller(
            arm, residual="momentum", threshold=[1.0, 0.3], threshold_velocity_gain=gain
        )
        ctl.set_sinusoid(Q_D, amp, freq)
        active, r = run_with_viscous_friction(ctl, arm, b, 3000, Q_D, qd0)
        assert np.abs(r).max(axis=0)[0] > 1.0  # the model error exceeds the fixed level
        assert active.any() == expect_alarm
    ctl, plant = holding(
        arm, Q_D, residual="momentum", threshold=[1.0, 0.3], threshold_velocity_gain=1.3 * b
    )
    log = phri.simulate(ctl, plant, 1500, force=normal_push(5.0), link=1, distance=0.3, t_on=0.5)
    assert log["active"][800:].all() and log["link"][-1] == 1


def test_bias_capture_removes_a_static_model_offset():
    """Under gravity with a 5 % mass error the error residual at rest is offset by the gravity
    mismatch; a 0.3 s capture at rest removes it, so a later push is estimated from zero."""
    truth = phri.PlanarArm.uniform_rods([0.5, 0.4], [8.0, 3.0], 9.81)
    model = phri.PlanarArm.uniform_rods([0.5, 0.4], [8.4, 3.15], 9.81)
    q0 = np.array([0.3, 0.6])
    results = {}
    for window in (0.0, 0.3):
        ctl = phri.Controller(model, residual="momentum", threshold=[1.0, 0.5], bias_window=window)
        ctl.set_reference(q0)
        plant = phri.Plant(truth, 1e-3)
        plant.set_state(q0, [0, 0])
        log = phri.simulate(
            ctl, plant, 2500, force=normal_push(8.0, 0.9), link=1, distance=0.3, t_on=1.0
        )
        results[window] = (log, ctl.bias.copy())
    raw, _ = results[0.0]
    fixed, bias = results[0.3]
    offset = raw["r_momentum"][900]  # before the push, settled
    assert np.abs(offset).max() > 0.5  # the mismatch is visible
    np.testing.assert_allclose(bias, offset, rtol=0.05, atol=0.02)
    est = fixed["r_momentum"][-1] - bias
    true = fixed["tau_ext"][-1]
    assert np.abs(est - true).max() < 0.1 * np.abs(true).max()
    assert np.abs(raw["r_momentum"][-1] - raw["tau_ext"][-1]).max() > 0.5
    assert not fixed["active"][:1000].any() and fixed["active"][-1]


def test_state_row_matches_the_getters():
    arm = phri.PlanarArm.default()
    ctl, plant = holding(arm, Q_D, residual="momentum", threshold=[0.5, 0.2])
    phri.simulate(ctl, plant, 400, force=normal_push(6.0), link=1, distance=0.3, t_on=0.1)
    row = dict(zip(ctl.state_layout, ctl.state_row(), strict=True))
    e = ctl.estimate
    assert len(row) == 4 * 2 + 14
    assert row["confirmed_link"] == float(ctl.confirmed_link)
    np.testing.assert_array_equal(
        [row["r_momentum[0]"], row["r_momentum[1]"]], ctl.momentum_residual
    )
    # No reaction filter: the estimate a reaction would act on is the residual in use.
    np.testing.assert_array_equal([row["r_reaction[0]"], row["r_reaction[1]"]], ctl.residual)
    np.testing.assert_array_equal([row["r_error[0]"], row["r_error[1]"]], ctl.error_residual)
    np.testing.assert_array_equal([row["reference[0]"], row["reference[1]"]], ctl.reference)
    assert row["active"] == 1.0 and row["link"] == 1.0 == row["est_link"]
    assert row["contact"] == 1.0
    np.testing.assert_array_equal([row["est_force[0]"], row["est_force[1]"]], e.force)
    np.testing.assert_array_equal([row["est_point[0]"], row["est_point[1]"]], e.point)
    assert (row["est_distance"], row["est_moment"], row["est_normal_force"]) == (
        e.distance,
        e.moment,
        e.normal_force,
    )
    assert phri.Controller.estimate_reasons()[int(row["est_status"])] == e.reason
    assert row["est_valid"] == float(e.valid)


def test_step_scalars_with_the_applied_torque_feeds_the_observer():
    arm = phri.PlanarArm.default()
    a = phri.Controller(arm, residual="momentum")
    b = phri.Controller(arm, residual="momentum")
    q, qd = np.array([0.1, 0.5]), np.array([0.2, -0.1])
    for k in range(5):
        applied = [1.0 + k, -0.5]
        ta = a.step(q, qd, tau_applied=applied)
        tb = b.step_scalars(*q, *qd, *applied)
        assert tuple(ta) == tb
    np.testing.assert_array_equal(a.momentum_residual, b.momentum_residual)
    with pytest.raises(phri.ShapeError, match=r"^step_scalars: expected 4 values .* or 6"):
        b.step_scalars(1.0, 2.0, 3.0)


@pytest.mark.parametrize("n", [1, 2, 3, 7])
def test_step_scalars_equals_step_for_every_split_of_its_values(n):
    """The first four values take a different path from the rest: every arm size splits them
    differently (n = 1 with the applied torque uses three slots, n = 3 spills over)."""
    arm = phri.PlanarArm.uniform_rods([0.3] * n, [2.0] * n)
    rng = np.random.default_rng(n)
    for applied in (False, True):
        a = phri.Controller(arm, residual="momentum")
        b = phri.Controller(arm, residual="momentum")
        for _ in range(5):
            q, qd, tau = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
            if applied:
                ta, tb = a.step(q, qd, tau_applied=tau), b.step_scalars(*q, *qd, *tau)
            else:
                ta, tb = a.step(q, qd), b.step_scalars(*q, *qd)
            assert tuple(ta) == tb
        np.testing.assert_array_equal(a.momentum_residual, b.momentum_residual)


@pytest.mark.parametrize(
    ("values", "error", "message"),
    [
        ((), phri.ShapeError, "got 0"),
        ((1.0, None, 0.0, 0.0), phri.PhriError, "value 1 is not a number"),
        ((None, 0.0, 0.0, 0.0), phri.PhriError, "value 0 is not a number"),
        ((None, None, None, None, 0.0), phri.ShapeError, "got 5"),
        ((0.0, 0.0, 0.0, "x"), phri.PhriError, "value 3 is not a number"),
        ((0.0, 0.0, 0.0, 0.0, 0.0, "x"), phri.PhriError, "value 5 is not a number"),
        ((0.0,) * 7, phri.ShapeError, "got 7"),
    ],
)
def test_step_scalars_refuses_bad_values_and_changes_nothing(values, error, message):
    ctl = phri.Controller(phri.PlanarArm.default(), residual="momentum")
    ctl.step_scalars(0.1, 0.2, 0.0, 0.0)
    before = ctl.momentum_residual.copy(), ctl.time
    with pytest.raises(error, match=message):
        ctl.step_scalars(*values)
    np.testing.assert_array_equal(ctl.momentum_residual, before[0])
    assert ctl.time == before[1]


def test_step_scalars_refuses_a_controller_busy_in_simulate_on_another_thread():
    arm = phri.PlanarArm.default()
    ctl = phri.Controller(arm, residual="momentum")
    plant = phri.Plant(arm, dt=1e-3)
    worker = threading.Thread(target=phri.simulate, args=(ctl, plant, 3_000_000))
    worker.start()
    refused = None
    while worker.is_alive() and refused is None:
        try:
            ctl.step_scalars(0.0, 0.0, 0.0, 0.0)
        except phri.PhriError as e:
            refused = e
    worker.join()
    assert refused is not None, "simulate finished before a concurrent call was tried"
    assert "busy" in str(refused)


def test_a_controller_reentered_while_it_reads_its_arguments_is_busy_and_stays_usable():
    # `step` holds the controller while it reads q; an argument whose conversion calls back
    # into the same controller must be refused, not see it half-updated, and the controller
    # must work normally afterwards (the busy flag released).
    arm = phri.PlanarArm.default()
    ctl = phri.Controller(arm, residual="momentum")
    twin = phri.Controller(arm, residual="momentum")
    refused = []

    class Reentrant:
        def __float__(self):
            try:
                ctl.step_scalars(0.0, 0.0, 0.0, 0.0)
            except phri.PhriError as e:
                refused.append(str(e))
            return 0.1

    tau = ctl.step([Reentrant(), 0.2], [0.0, 0.0])
    assert len(refused) == 1 and "busy" in refused[0]
    np.testing.assert_array_equal(tau, twin.step([0.1, 0.2], [0.0, 0.0]))
    assert ctl.step_scalars(0.1, 0.2, 0.0, 0.0) == twin.step_scalars(0.1, 0.2, 0.0, 0.0)
    assert ctl.steps == twin.steps == 2


def test_an_infinite_torque_limit_leaves_that_joint_unlimited():
    arm = phri.PlanarArm.default()
    ct = phri.ComputedTorque(arm, 500.0, 50.0, torque_limit=[np.inf, 1.0])
    tau = ct.torque([0.0, 0.0], [0.0, 0.0], [1.0, 1.0])
    assert abs(tau[0]) > 100 and abs(tau[1]) == 1.0
    phri.Controller(arm, torque_limit=[np.inf, 40.0])
    for bad in (np.nan, -np.inf, 0.0):
        with pytest.raises(phri.PhriError, match=r"^torque_limit\[0\]"):
            phri.Controller(arm, torque_limit=[bad, 40.0])


@pytest.mark.parametrize(
    ("residual", "kc", "limit"), [("error", 5.0, 3.5), ("momentum", 3.0, 1.25)]
)
def test_reaction_engages_once_and_returns_after_release(worst, residual, kc, limit):
    """A 10 N push held until the arm has settled, then released: one detection (no toggling
    between the solved estimate and the raw residual), and back within 1 mrad of q_d within
    `limit` s. The momentum bound is the joint-0 computed-torque mode (ζ = 0.5, decay 5 /s:
    1.155 · 0.3 · e^(−5t) < 1e-3 needs ~1.17 s), not 1 s; the error-based reaction's solved
    loop has a slow ~1.1 s mode, hence its 3.5 s."""
    arm = phri.PlanarArm.default()
    ctl, plant = holding(
        arm,
        Q_D,
        residual=residual,
        reaction="strategy",
        kc=kc,
        threshold=[1.4, 0.32],
        release=[0.7, 0.16],
        kp=KP,
        kd=KD,
    )
    hold = 7.0 if residual == "error" else 4.0
    steps = int((0.2 + hold + 5.0) / 1e-3)
    log = phri.simulate(
        ctl,
        plant,
        steps,
        force=normal_push(10.0),
        link=1,
        distance=0.3,
        t_on=0.2,
        t_off=0.2 + hold,
    )
    assert ctl.detections == 1
    k_off = int((0.2 + hold) / 1e-3)
    far = np.nonzero(np.abs(log["q"][k_off:] - Q_D).max(axis=1) >= 1e-3)[0]
    back = (far[-1] + 1) * 1e-3 if far.size else 0.0
    worst(f"python: return to 1 mrad after release, {residual} (s)", back)
    assert 0.5 < back < limit


def test_assigned_deflection_is_the_spec_compliance():
    arm = phri.PlanarArm.default()
    rng = np.random.default_rng(7)
    q = rng.normal(size=(5, 2))
    tau = rng.normal(size=(5, 2))
    out = phri.assigned_deflection(arm, q, tau, KP, 3.0)
    for k in range(5):
        m = arm.mass_matrix(q[k])
        expected = np.linalg.solve(m @ np.diag(KP), (np.eye(2) + 3.0 * m) @ tau[k])
        np.testing.assert_allclose(out[k], expected, rtol=1e-12)
        np.testing.assert_allclose(phri.assigned_deflection(arm, q[k], tau[k], KP, 3.0), out[k])
    plain = phri.assigned_deflection(arm, q[0], tau[0], KP)
    np.testing.assert_allclose(plain, np.linalg.solve(arm.mass_matrix(q[0]) @ np.diag(KP), tau[0]))
    with pytest.raises(phri.PhriError, match=r"^kp"):
        phri.assigned_deflection(arm, q[0], tau[0], 0.0)
    with pytest.raises(phri.ShapeError, match=r"^tau_ext: expected 5 rows"):
        phri.assigned_deflection(arm, q, tau[:3], KP)


@pytest.mark.parametrize(
    ("residual", "reaction"),
    [
        ("error", "strategy"),
        ("momentum", "strategy"),
        ("error", "impedance"),
        ("momentum", "reflex"),
    ],
)
def test_settings_round_trip_and_defaults(residual, reaction):
    """`settings` lists every setting in use; building from it gives the same controller, and
    the defaults are the documented ones (paper gains, K_C rule, 0.7-critical damping)."""
    arm = phri.PlanarArm.default()
    ctl = phri.Controller(arm, residual=residual, reaction=reaction, threshold=2.0)
    s = ctl.settings
    assert s["kp"] == [500.0, 100.0] and s["kd"] == [50.0, 10.0]
    assert s["observer_gain"] == [200.0, 200.0] and s["dt"] == 0.001
    assert s["torque_limit"] is None and s["estimator"] == "adaptive"
    if reaction == "strategy":
        # The paper's K_C, or 80 % of the (reaction-filtered) momentum bound where that is lower.
        bound = phri.max_stable_kc(arm, 200.0, 0.001, s["reaction_filter"])
        expected = 5.0 if residual == "error" else min(5.0, 0.8 * bound)
        np.testing.assert_allclose(s["kc"], [expected, expected], rtol=1e-15)
    if reaction == "impedance":
        m0 = arm.mass_matrix([0.0, 0.0])
        np.testing.assert_allclose(s["damping"], 2 * 0.7 * np.sqrt(2.0 * np.diag(m0)), rtol=1e-15)
    again = phri.Controller(arm, **{k: v for k, v in s.items() if v is not None})
    assert again.settings == s


@pytest.mark.parametrize("mismatched", [False, True])
def test_simulate_equals_stepping_the_controller_and_the_plant_by_hand(mismatched):
    """`simulate` reuses the controller's kinematics for the plant's first RK stage only when
    both arms have the same links: with a mismatched model (other lengths) the plant still
    applies the force at its own contact point. Either way the loop equals the two stepped by
    hand, bit for bit."""
    plant_arm = phri.PlanarArm.default()
    ctl_arm = phri.PlanarArm.uniform_rods([0.7, 0.2], [8.0, 3.0]) if mismatched else plant_arm
    force, link, distance, steps = [2.0, 10.0], 1, 0.1, 50

    def fresh():
        ctl = phri.Controller(ctl_arm, residual="momentum", threshold=1e9)
        ctl.set_reference([0.3, 0.6])
        plant = phri.Plant(plant_arm, 1e-3)
        plant.set_state([0.3, 0.6], [0.0, 0.0])
        return ctl, plant

    ctl, plant = fresh()
    log = phri.simulate(ctl, plant, steps, force=force, link=link, distance=distance)
    ctl2, plant2 = fresh()
    np.testing.assert_array_equal(
        log["tau_ext"][0], plant_arm.contact_torque([0.3, 0.6], link, distance, force)
    )
    ctl2.reset(plant2.q, plant2.qd)
    for k in range(steps):
        tau = ctl2.step(plant2.q, plant2.qd)
        np.testing.assert_array_equal(log["tau"][k], tau)
        plant2.step(tau, force, link, distance)
        np.testing.assert_array_equal(log["tau_ext"][k], plant2.external_torque)
    np.testing.assert_array_equal(plant.q, plant2.q)
    np.testing.assert_array_equal(plant.qd, plant2.qd)
