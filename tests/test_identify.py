"""Identification from free motion (`phri.identify`), the exciting trajectory
(`phri.fourier_trajectory`) and the base parameters, in Python; the acceptance on the simulated
world with a hidden model mismatch, LuGre friction and paper-like sensors.

The acceptance figures are recorded with the `worst` fixture (`pytest --report-errors` prints
them); ``python tests/test_identify.py [seeds]`` prints the whole table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import phri
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import junk, maybe_valid

ARM = phri.PlanarArm.default()
LIMITS = {
    "position_limits": ([-1.5, 0.3], [1.5, 2.6]),
    "velocity_limits": [2.5, 3.5],
    "acceleration_limits": [15.0, 25.0],
}


# ------------------------------------------------------------------------------ base parameters
def test_base_parameters_are_the_closed_form_mass_matrix_terms():
    """For n = 2: M11 = diag[1], M01 = diag[1] + l0 G[1] cos q1,
    M00 = diag[0] + diag[1] + 2 l0 G[1] cos q1, g = g0 [G[0] cos q0 + G[1] cos(q0+q1), ...]."""
    arm = phri.PlanarArm([0.5, 0.4], [7.0, 2.5], [0.22, 0.17], [0.2, 0.03], gravity=9.81)
    b = phri.base_parameters(arm)
    assert list(b) == ["diag[0]", "diag[1]", "G[0]", "G[1]"]
    l0 = 0.5
    for q1 in (-2.0, 0.0, 0.7, 3.0):
        q = np.array([0.3, q1])
        m = arm.mass_matrix(q)
        c = math.cos(q1)
        assert m[1, 1] == pytest.approx(b["diag[1]"], rel=1e-14)
        assert m[0, 1] == pytest.approx(b["diag[1]"] + l0 * b["G[1]"] * c, rel=1e-14)
        assert m[0, 0] == pytest.approx(b["diag[0]"] + b["diag[1]"] + 2 * l0 * b["G[1]"] * c)
        g = arm.gravity_torque(q)
        c01 = math.cos(0.3 + q1)
        assert g[1] == pytest.approx(9.81 * b["G[1]"] * c01, rel=1e-13)
        assert g[0] == pytest.approx(9.81 * (b["G[0]"] * math.cos(0.3) + b["G[1]"] * c01))
    horizontal = phri.base_parameters(ARM)
    assert list(horizontal) == ["diag[0]", "diag[1]", "G[1]"]
    assert horizontal["G[1]"] == pytest.approx(3.0 * 0.2)


# ------------------------------------------------------------------------ exciting trajectory
def test_fourier_trajectory_within_limits_and_at_rest_at_both_ends():
    tr = phri.fourier_trajectory(ARM, **LIMITS, seed=3)
    assert tr.t.shape == (10_001,) and tr.q.shape == tr.qd.shape == tr.qdd.shape == (10_001, 2)
    assert tr.duration == pytest.approx(10.0) and tr.t[-1] == pytest.approx(10.0)
    lo, hi = (np.array(v) for v in LIMITS["position_limits"])
    assert np.all(tr.q >= lo - 1e-12) and np.all(tr.q <= hi + 1e-12)
    assert np.all(np.abs(tr.qd) <= np.array(LIMITS["velocity_limits"]) + 1e-12)
    assert np.all(np.abs(tr.qdd) <= np.array(LIMITS["acceleration_limits"]) + 1e-12)
    # Each joint uses its whole position range or hits its speed or acceleration limit.
    used = np.maximum.reduce(
        [
            (tr.q.max(0) - tr.q.min(0)) / (hi - lo),
            np.abs(tr.qd).max(0) / LIMITS["velocity_limits"],
            np.abs(tr.qdd).max(0) / LIMITS["acceleration_limits"],
        ]
    )
    assert np.allclose(used, 1.0, atol=1e-6)
    for k in (0, -1):
        assert np.abs(tr.qd[k]).max() < 1e-9 and np.abs(tr.qdd[k]).max() < 1e-9
    assert np.allclose(tr.q[0], tr.q[-1], atol=1e-9)
    # Derivatives are consistent; sample() agrees with the arrays.
    assert np.allclose(np.gradient(tr.q, 1e-3, axis=0)[1:-1], tr.qd[1:-1], atol=1e-4)
    q, qd, _ = tr.sample(tr.t[1234])
    assert np.allclose(q, tr.q[1234]) and np.allclose(qd, tr.qd[1234])
    q, _, _ = tr.sample(tr.t[:5])
    assert q.shape == (5, 2)
    assert tr.cos_coefficients.shape == tr.sin_coefficients.shape == (2, 5)
    # The kept draw is the best-conditioned: no better one among the first 20.
    for k in range(1, 4):
        assert phri.fourier_trajectory(ARM, **LIMITS, seed=3, candidates=k).condition_number >= (
            tr.condition_number
        )


def test_fourier_trajectory_is_seeded():
    a = phri.fourier_trajectory(ARM, **LIMITS, candidates=2)
    b = phri.fourier_trajectory(ARM, **LIMITS, candidates=2)
    c = phri.fourier_trajectory(ARM, **LIMITS, candidates=2, seed=1)
    assert np.array_equal(a.q, b.q) and not np.array_equal(a.q, c.q)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"harmonics": 1}, phri.PhriError, r"^harmonics: at least 2 are needed"),
        ({"base_frequency": 0.3}, phri.PhriError, r"^base_frequency: the period 1/f"),
        ({"base_frequency": -1.0}, phri.DomainError, r"^base_frequency: must be > 0"),
        (
            {"harmonics": 40, "base_frequency": 2.0},
            phri.PhriError,
            r"^harmonics: the highest harmonic",
        ),
        ({"candidates": 0}, phri.DomainError, r"^candidates: must be > 0"),
        ({"periods": 0}, phri.DomainError, r"^periods: must be > 0"),
        (
            {"position_limits": ([0.0, 1.0], [0.0, 2.0])},
            phri.PhriError,
            r"^position_limits: joint 0: the upper limit",
        ),
        (
            {"position_limits": [1.0]},
            phri.PhriError,
            r"^position_limits: expected \(lower, upper\)",
        ),
        ({"velocity_limits": [1.0, 0.0]}, phri.DomainError, r"^velocity_limits\[1\]: must be > 0"),
        (
            {"acceleration_limits": [1.0, 2.0, 3.0]},
            phri.ShapeError,
            r"^acceleration_limits: expected 1 value",
        ),
        ({"seed": -1}, phri.DomainError, r"^seed: must be >= 0"),
    ],
)
def test_fourier_trajectory_refuses_bad_settings(kwargs, error, message):
    with pytest.raises(error, match=message):
        phri.fourier_trajectory(ARM, **{**LIMITS, "candidates": 1, **kwargs})


# ------------------------------------------------------------------------ input validation
def _log(steps: int = 4000):
    """A short valid-looking log (a sinusoid and the exact inverse dynamics)."""
    t = np.arange(steps) * 1e-3
    q = np.stack([0.8 * np.sin(2.0 * t), 1.2 + 0.6 * np.sin(3.0 * t)], axis=1)
    qd = np.stack([1.6 * np.cos(2.0 * t), 1.8 * np.cos(3.0 * t)], axis=1)
    qdd = np.stack([-3.2 * np.sin(2.0 * t), -5.4 * np.sin(3.0 * t)], axis=1)
    tau = np.array([ARM.inverse_dynamics(*row) for row in zip(q, qd, qdd, strict=True)])
    return t, q, qd, tau


def test_exact_log_gives_the_arms_base_parameters():
    t, q, qd, tau = _log()
    r = phri.identify(ARM, t, q, qd, tau, torque="sampled")
    truth = phri.base_parameters(ARM)
    for k, v in r.base_parameters.items():
        assert v == pytest.approx(truth[k], rel=2e-3), k
    assert all(abs(v) < 5e-3 for v in r.friction_parameters.values())
    # Friction-free: estimates below 0 are clamped in the model and reported.
    for k, v in r.friction_parameters.items():
        i = int(k[-2])
        model = (r.friction.viscous if k.startswith("viscous") else r.friction.coulomb)[i]
        assert model == max(v, 0.0)
        assert (v < 0) == any(
            w.startswith(f"{k} = ") and "below its bound 0" in w for w in r.warnings
        )
    assert r.arm.n == 2 and r.friction.n == 2 and not r.resampled
    assert r.decimation == 50 and r.dt == pytest.approx(1e-3)
    assert "Identification(diag[0]=" in repr(r)


@pytest.mark.parametrize(
    ("change", "error", "message"),
    [
        (
            {"torque": "measured"},
            phri.PhriError,
            r'^torque: expected "held" or "sampled", got "measured"$',
        ),
        ({"torque": 1}, phri.PhriError, r"^torque: expected a string, got int"),
        ({"velocity": "tracking"}, phri.PhriError, r'^velocity: expected "position" or "measured"'),
        (
            {"velocity": "measured", "qd": None},
            phri.PhriError,
            r'^qd: required with velocity = "measured"$',
        ),
        (
            {"t": "t[:-1]"},
            phri.ShapeError,
            r"^q: expected 3999 rows \(the length of t\), got 4000$",
        ),
        ({"q": "q[:, :1]"}, phri.ShapeError, r"^q: expected an array of shape \(T, 2\)"),
        ({"t": "t_back"}, phri.PhriError, r"^t: must be strictly increasing: t\[10\]"),
        ({"t": "t_nan"}, phri.DomainError, r"^t\[3\]: must be finite, got NaN$"),
        ({"tau": "tau_inf"}, phri.DomainError, r"^tau\[5\]: must be finite, got inf$"),
        ({"cutoff_hz": 0.0}, phri.DomainError, r"^cutoff_hz: must be > 0"),
        ({"cutoff_hz": 800.0}, phri.DomainError, r"^cutoff_hz: must be in \[0.0, 500"),
        (
            {"filter_order": 5},
            phri.PhriError,
            r"^filter_order: expected an even order from 2 to 8, got 5$",
        ),
        ({"min_speed": -1.0}, phri.DomainError, r"^min_speed: must be in \[0.0, inf\]"),
        ({"decimation": 0}, phri.DomainError, r"^decimation: must be > 0"),
        ({"masses": [1.0]}, phri.ShapeError, r"^masses: expected 2 values, got 1$"),
        (
            {"smoothing_velocity": [0.1, 0.2, 0.3]},
            phri.ShapeError,
            r"^smoothing_velocity: expected 1 value",
        ),
        ({"t": "t_short"}, phri.PhriError, r"^t: expected at least 3 samples, got 2$"),
        ({"q": "q_still"}, phri.PhriError, r"^q: the log does not excite"),
    ],
)
def test_identify_refuses_bad_input(change, error, message):
    t, q, qd, tau = _log()
    t_back = t.copy()
    t_back[10] = t_back[9] - 1e-4
    t_nan, tau_inf = t.copy(), tau.copy()
    t_nan[3] = math.nan
    tau_inf.flat[5] = math.inf
    q_still = q.copy()
    q_still[:, 1] = 1.0
    named = {
        "t[:-1]": t[:-1],
        "q[:, :1]": q[:, :1],
        "t_back": t_back,
        "t_nan": t_nan,
        "tau_inf": tau_inf,
        "t_short": t[:2],
        "q_still": q_still,
    }
    args = {"t": t, "q": q, "qd": qd, "tau": tau, "torque": "held"}
    for k, v in change.items():
        args[k] = named.get(v, v) if isinstance(v, str) and k in ("t", "q", "tau") else v
    if len(args["t"]) == 2:
        args.update(q=q[:2], qd=qd[:2], tau=tau[:2])
    with pytest.raises(error, match=message):
        phri.identify(ARM, args.pop("t"), args.pop("q"), args.pop("qd"), args.pop("tau"), **args)


@settings(max_examples=40)
@given(
    t=maybe_valid(st.just(np.arange(3000) * 1e-3)),
    q=maybe_valid(st.just(np.zeros((3000, 2)))),
    tau=maybe_valid(st.just(np.zeros((3000, 2)))),
    torque=st.one_of(st.sampled_from(["held", "sampled"]), junk()),
    cutoff=st.one_of(st.just(10.0), junk()),
)
def test_identify_junk_raises_phri_errors_only(t, q, tau, torque, cutoff):
    try:
        phri.identify(ARM, t, q, None, tau, torque=torque, cutoff_hz=cutoff)
    except phri.PhriError:
        pass


# ========================================================================= the acceptance
#: Joint friction of the simulated world ("lugre" preset): viscous and Coulomb levels.
WORLD_FRICTION = {"viscous[0]": 0.5, "viscous[1]": 0.1, "coulomb[0]": 0.5, "coulomb[1]": 0.2}
#: The package's threshold rule: this factor times the peak |r| of a free-motion run.
THRESHOLD_FACTOR = 1.25


@dataclass
class Case:
    """One world (hidden mismatch, LuGre, paper-like sensors), its identification run along an
    exciting trajectory and a validation run along the package's validation trajectory."""

    seed: int
    mismatch_mass: tuple[float, float]
    mismatch_inertia: tuple[float, float]
    true_arm: phri.PlanarArm
    ident: phri.Identification
    ident_log: object
    validation_log: object


def make_case(seed: int) -> Case:
    from phri import sim

    rng = np.random.default_rng(1000 + seed)
    mm = tuple(float(x) for x in rng.uniform(0.8, 1.2, 2))
    mi = tuple(float(x) for x in rng.uniform(0.8, 1.2, 2))
    world = sim.WorldConfig(mismatch_mass=mm, mismatch_inertia=mi)
    tr = phri.fourier_trajectory(ARM, **LIMITS, seed=seed)
    excite = sim.Scenario(
        name="identification",
        duration=len(tr.t) * tr.dt,
        seed=seed,
        world=world,
        friction=sim.friction_preset("lugre"),
        sensors=sim.sensor_preset("paper"),
        controller=sim.ControllerConfig(residual="momentum", threshold=1e9),
        initial_q=tuple(tr.q[0]),
        initial_qd=(0.0, 0.0),
    )
    log = sim.Simulation(excite).run(reference=(tr.q, tr.qd, tr.qdd))
    ident = phri.identify(ARM, log.time, log.q_meas, log.qd_meas, log.tau_applied, torque="held")
    w = log.meta["world"]
    true_arm = phri.PlanarArm(ARM.lengths, w["masses"], w["com"], w["inertias"])
    validation = sim.free_motion(
        10.0, sensors="paper", friction="lugre", trajectory="validation", seed=seed + 500
    ).replace(world=world)
    return Case(seed, mm, mi, true_arm, ident, log, sim.run(validation))


def _edges(log, settle: float = 0.5) -> slice:
    """The run without its first and last `settle` s (velocity-estimator start-up, filter ends)."""
    k = round(settle / log.meta["dt"])
    return slice(k, len(log.time) - k)


def residuals(case: Case, gain: float, velocity: str, model: str) -> tuple[np.ndarray, np.ndarray]:
    """Momentum residuals (N·m) of the identification run and of the validation run, replayed
    with the nominal model or the identified model and friction (subtracted from the torque),
    with the logged velocity ("logged"), the zero-phase derivative of q ("zero-phase") or the
    simulator's true state ("true")."""
    out = []
    for log in (case.ident_log, case.validation_log):
        q = log.q_true if velocity == "true" else log.q_meas
        qd = {
            "logged": log.qd_meas,
            "zero-phase": phri.zero_phase_velocity(log.time, log.q_meas),
            "true": log.qd_true,
        }[velocity]
        if model == "nominal":
            r = phri.replay_observer(ARM, q, qd, log.tau_applied, gain)
        else:
            tau = log.tau_applied - case.ident.friction.torque(qd)
            r = phri.replay_observer(case.ident.arm, q, qd, tau, gain)
        out.append(r[_edges(log)])
    return out[0], out[1]


def rms(r: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(r**2, axis=0))


def false_alarms(r: np.ndarray, threshold: np.ndarray) -> tuple[float, int]:
    """Fraction of ticks with some |r_i| above its threshold, and the number of alarms (rising
    edges)."""
    above = np.any(np.abs(r) > threshold, axis=1)
    return float(above.mean()), int(above[0]) + int(np.count_nonzero(above[1:] & ~above[:-1]))


@pytest.fixture(scope="module")
def case() -> Case:
    return make_case(0)


def test_base_parameters_within_2_percent(case, worst):
    truth = phri.base_parameters(case.true_arm)
    for k, v in case.ident.base_parameters.items():
        err = abs(v / truth[k] - 1.0)
        worst(f"identify: base parameter {k} relative error", err)
        assert err < 0.02, f"{k}: {v} vs {truth[k]}"
        # The standard errors are small and honest enough: the error within 10 of them.
        assert abs(v - truth[k]) < 10 * case.ident.base_standard_errors[k] + 1e-3 * abs(truth[k])
    assert case.ident.condition_number < 10.0


def test_friction_within_10_percent(case, worst):
    for k, v in case.ident.friction_parameters.items():
        err = abs(v / WORLD_FRICTION[k] - 1.0)
        worst(f"identify: friction {k} relative error", err)
        assert err < 0.10, f"{k}: {v} vs {WORLD_FRICTION[k]}"


def test_observer_residual_with_the_identified_model(case, worst):
    """≥ 5× less free-motion residual RMS than with the nominal model. With the logged
    (50 Hz tracking-loop) velocity that holds at K_I = 20 s⁻¹; at K_I = 200 s⁻¹ the velocity
    estimate's noise and lag dominate every model's residual (the identified model is then as
    good as the true one, and both are ~1.9 N·m RMS on joint 0). With the offline zero-phase
    velocity it holds at K_I = 200 s⁻¹ as well."""
    ratio = {}
    for velocity, gain in (("logged", 20.0), ("logged", 200.0), ("zero-phase", 200.0)):
        nominal = rms(residuals(case, gain, velocity, "nominal")[1])
        ident = rms(residuals(case, gain, velocity, "identified")[1])
        ratio[velocity, gain] = nominal / ident
        for j in range(2):
            worst(
                f"identify: residual RMS identified / nominal, {velocity} qd, K_I {gain:g}, "
                f"joint {j}",
                1.0 / ratio[velocity, gain][j],
            )
    assert np.all(ratio["logged", 20.0] >= 5.0), ratio
    assert np.all(ratio["zero-phase", 200.0] >= 5.0), ratio
    # At K_I = 200 with the logged velocity: the identified model is the true model's equal,
    # and on the true state its residual is at the simulator's floor.
    ident = rms(residuals(case, 200.0, "logged", "identified")[1])
    true_model = rms(
        phri.replay_observer(
            case.true_arm,
            case.validation_log.q_meas,
            case.validation_log.qd_meas,
            case.validation_log.tau_applied
            - case.ident.friction.torque(case.validation_log.qd_meas),
            200.0,
        )[_edges(case.validation_log)]
    )
    assert np.allclose(ident, true_model, rtol=0.01), (ident, true_model)
    on_true_state = rms(residuals(case, 200.0, "true", "identified")[1])
    assert np.all(on_true_state < 0.02), on_true_state
    assert np.all(on_true_state < 0.01 * ident), (on_true_state, ident)


def test_false_alarms_at_calibrated_thresholds(case, worst):
    """Thresholds by the package's rule (1.25 × the peak |r| of a free-motion run: the
    identification run) for each model; false alarms counted on the validation run."""
    for velocity, gain in (("logged", 20.0), ("zero-phase", 50.0)):
        thr, rate = {}, {}
        for model in ("nominal", "identified"):
            calib, valid = residuals(case, gain, velocity, model)
            thr[model] = THRESHOLD_FACTOR * np.abs(calib).max(axis=0)
            rate[model], _ = false_alarms(valid, thr[model])
            worst(f"identify: false-alarm rate, {velocity} qd, K_I {gain:g}, {model}", rate[model])
        assert rate["identified"] == 0.0
        assert rate["identified"] <= rate["nominal"]
        # The identified model's thresholds are several times lower (more sensitive), and the
        # nominal model alarms most of the time at them.
        assert np.all(thr["nominal"] >= 2.0 * thr["identified"]), thr
        nominal_valid = residuals(case, gain, velocity, "nominal")[1]
        assert false_alarms(nominal_valid, thr["identified"])[0] > 0.5
    # With the zero-phase velocity the nominal model also alarms at its own thresholds: the
    # validation motion excites its mismatch differently from the calibration motion.
    assert rate["nominal"] > 0.0


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_acceptance_other_worlds(seed):
    c = make_case(seed)
    truth = phri.base_parameters(c.true_arm)
    assert all(abs(v / truth[k] - 1) < 0.02 for k, v in c.ident.base_parameters.items())
    assert all(abs(v / WORLD_FRICTION[k] - 1) < 0.1 for k, v in c.ident.friction_parameters.items())
    for velocity, gain in (("logged", 20.0), ("zero-phase", 200.0)):
        nominal = rms(residuals(c, gain, velocity, "nominal")[1])
        ident = rms(residuals(c, gain, velocity, "identified")[1])
        assert np.all(nominal >= 5.0 * ident), (velocity, gain, nominal, ident)


def _table(seeds: list[int]) -> str:
    lines = []
    for seed in seeds:
        c = make_case(seed)
        truth = phri.base_parameters(c.true_arm)
        lines.append(
            f"seed {seed}: mismatch mass {np.round(c.mismatch_mass, 3)}, inertia "
            f"{np.round(c.mismatch_inertia, 3)}; condition number {c.ident.condition_number:.2f};"
            f" mass scale {c.ident.mass_scale:.3f}; residual RMS "
            f"{np.round(c.ident.residual_rms, 4)} N·m"
        )
        for k, v in c.ident.base_parameters.items():
            se = c.ident.base_standard_errors[k]
            lines.append(
                f"  {k:11s} {v:9.5f} ± {se:.5f}  true {truth[k]:9.5f}  "
                f"error {100 * (v / truth[k] - 1):+.3f} %"
            )
        for k, v in c.ident.friction_parameters.items():
            se = c.ident.friction_standard_errors[k]
            w = WORLD_FRICTION[k]
            lines.append(
                f"  {k:11s} {v:9.5f} ± {se:.5f}  true {w:9.5f}  error {100 * (v / w - 1):+.3f} %"
            )
        for velocity in ("logged", "zero-phase", "true"):
            for gain in (20.0, 50.0, 200.0):
                rn = rms(residuals(c, gain, velocity, "nominal")[1])
                calib_i, valid_i = residuals(c, gain, velocity, "identified")
                calib_n, valid_n = residuals(c, gain, velocity, "nominal")
                ri = rms(valid_i)
                thr_n = THRESHOLD_FACTOR * np.abs(calib_n).max(axis=0)
                thr_i = THRESHOLD_FACTOR * np.abs(calib_i).max(axis=0)
                fa_n, ev_n = false_alarms(valid_n, thr_n)
                fa_i, ev_i = false_alarms(valid_i, thr_i)
                fa_x, _ = false_alarms(valid_n, thr_i)
                lines.append(
                    f"  {velocity:10s} K_I {gain:5.0f}: RMS nominal {np.round(rn, 4)} identified "
                    f"{np.round(ri, 4)} ratio {np.round(rn / ri, 1)} | thresholds nominal "
                    f"{np.round(thr_n, 3)} identified {np.round(thr_i, 3)} | false alarms nominal "
                    f"{100 * fa_n:.2f} % ({ev_n}) identified {100 * fa_i:.2f} % ({ev_i}); "
                    f"nominal at the identified thresholds {100 * fa_x:.1f} %"
                )
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover - the report's table
    import sys

    print(_table([int(s) for s in sys.argv[1:]] or [0]))
