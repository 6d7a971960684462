"""Experiment 1 of the paper (§5.1; docs/simulation.md): the arm holds q_d = (0, 0.6) rad with
computed torque and no reaction; the hand presses ~15 N normal to the second link near its tip, at a
point the estimators do not know. Compared: momentum vs error-based residuals (paper Figs. 5–6),
estimated vs measured force (Fig. 7), adaptive contact point vs the force sensor's (Fig. 8), moment
at the estimated point (Fig. 9), direct vs adaptive point and moment (Figs. 11–12).

One world run serves every residual: without a reaction the control law uses no residual, so
the momentum observers are replayed over the logged sensors (`phri.replay.replay_residuals`), and
detection and contact estimation are re-run offline on each residual with phri's Rust code.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

import phri
from phri import PhriError, sim
from phri.calibration import Calibration, calibrate
from phri.replay import (
    RELEASE_FRACTION,
    ContactTrack,
    Detection,
    detect,
    estimate_contact,
    replay_residuals,
)

from .setups import REPORT_GAINS, ResidualSpec, Setup, residual_specs
from .setups import setup as get_setup
from .windows import PressWindows, press_windows

__all__ = ["Experiment1Result", "analyse_experiment_1", "experiment_1", "experiment_1_scenario"]

#: Claim 3 is judged from this long after the first touch (s).
CONVERGENCE_DELAY = 1.0
#: The contact estimates compared, by name: (method, adaptive law). "adaptive" is the paper's
#: eqs. 22–23 (the ratio law μ/F_n), "normalised" the adaptive point with μ divided by the
#: low-passed normal force (docs/contact-estimation.md), "direct" the point μ_0/F_n.
ESTIMATES: dict[str, tuple[str, str]] = {
    "adaptive": ("adaptive", "ratio"),
    "normalised": ("adaptive", "normalised"),
    "direct": ("direct", "ratio"),
}


def check_press(force: float, distance: float, link_length: float) -> None:
    """Raises PhriError unless 0 < force (N) ≤ 100 and 0 < distance (m) ≤ the link length."""
    if not (math.isfinite(force) and 0.0 < force <= 100.0):
        raise PhriError(f"force: must be a press of 0 to 100 N, got {force} N", arg="force")
    if not (math.isfinite(distance) and 0.0 < distance <= link_length):
        raise PhriError(
            f"contact distance: must be on the second link, in (0, {link_length:g}] m, "
            f"got {distance} m"
        )


def experiment_1_scenario(
    setup: str | Setup = "paper",
    *,
    force: float = 15.0,
    distance: float = 0.30,
    hold_time: float = 2.5,
    threshold: Sequence[float] | None = None,
    estimator_gain: float = 10.0,
    min_force: float = 0.5,
    seed: int = 0,
) -> sim.Scenario:
    """The world of Experiment 1: `phri.sim.held_contact` with a `force` (N) press normal to the
    second link at `distance` (m) for `hold_time` (s), the hand's line placed for the deflected
    pose. The controller runs the error-based residual with `threshold` (N·m, release at half)
    and the adaptive estimator (`estimator_gain` 1/s, `min_force` N); it does not react."""
    st = get_setup(setup)
    check_press(force, distance, float(phri.PlanarArm.default().lengths[1]))
    sc = sim.held_contact(
        force=force,
        distance=distance,
        sensors=st.sensors,
        friction=st.friction,
        residual="error",
        threshold=tuple(threshold) if threshold is not None else 1e9,
        hold_time=hold_time,
        seed=seed,
    )
    ctl = replace(
        sc.controller,
        release=(
            tuple(RELEASE_FRACTION * np.asarray(threshold, dtype=float))
            if threshold is not None
            else None
        ),
        estimator_gain=estimator_gain,
        min_force=min_force,
    )
    return sc.replace(name=f"experiment1 {st.name}", controller=ctl).validate()


@dataclass
class Experiment1Result:
    """Everything Experiment 1 produced (no figures: see `phri.report`).

    Attributes:
        setup: the sensor/friction configuration.
        log: the world run (`phri.sim.Log`; signals in SI units).
        specs: the residuals compared.
        thresholds: detection thresholds per residual key (N·m).
        windows: tick indices of the press.
        residuals: per key, the (T, n) estimate of tau_ext (N·m).
        detections: per key, the offline detection at its threshold.
        estimates: per key, {"adaptive": ContactTrack, "direct": ContactTrack}.
        metrics: the claim 1–4 and detection numbers, JSON-ready (see `_metrics`).
    """

    setup: Setup
    log: sim.Log
    specs: tuple[ResidualSpec, ...]
    thresholds: dict[str, np.ndarray]
    windows: PressWindows
    residuals: dict[str, np.ndarray]
    detections: dict[str, Detection]
    estimates: dict[str, dict[str, ContactTrack]]
    metrics: dict[str, Any] = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        """Tick times (s)."""
        return np.asarray(self.log.time)

    @property
    def link_length(self) -> float:
        """Length of the pressed link (m)."""
        return _link_length(self.log)

    def spec(self, key: str) -> ResidualSpec:
        """The residual spec of `key`."""
        for s in self.specs:
            if s.key == key:
                return s
        raise KeyError(key)


def _link_length(log: sim.Log) -> float:
    arm = sim.Scenario.from_dict(log.meta["scenario"]).robot.build()
    return float(arm.lengths[int(log.meta["hand"]["link"])])


def _kept(specs: tuple[ResidualSpec, ...], residuals: Sequence[str] | None) -> tuple:
    """The `specs` named in `residuals` by key or kind (all for None); a name that is neither
    is refused, so that a misspelt residual is not silently left out of the comparison."""
    if residuals is None:
        return specs
    if isinstance(residuals, str):
        residuals = (residuals,)
    known = {s.key for s in specs} | {s.kind for s in specs}
    unknown = [r for r in residuals if r not in known]
    if unknown or not residuals:
        raise PhriError(
            f"residuals: expected keys or kinds of {sorted(known)}, got {list(residuals)!r}",
            arg="residuals",
        )
    return tuple(s for s in specs if s.key in residuals or s.kind in residuals)


def experiment_1(
    setup: str | Setup = "paper",
    *,
    force: float = 15.0,
    distance: float = 0.30,
    hold_time: float = 2.5,
    observer_gains: Sequence[float] = REPORT_GAINS,
    residuals: Sequence[str] | None = None,
    calibration: Calibration | None = None,
    calibration_duration: float = 60.0,
    estimator_gain: float = 10.0,
    min_force: float = 0.5,
    seed: int = 0,
) -> Experiment1Result:
    """Runs Experiment 1 in `setup` and analyses it.

    Args:
        setup: a `Setup` or its name ("paper", "clean", "ideal", "x1", "lpf50").
        force: the hand's press (N).
        distance: where it presses on the second link (m).
        hold_time: how long the hand holds the press (s).
        observer_gains: the momentum observers compared with the error residual (K_I, 1/s).
        residuals: residuals to keep, by key ("momentum50") or kind ("error", "momentum");
            None keeps all.
        calibration: thresholds of this setup; None calibrates (`calibration_duration` s).
        calibration_duration: free-motion length of that calibration (s).
        estimator_gain: adaptive gain k_a (1/s).
        min_force: the estimator's F_min (N).
        seed: seed of the sensor noise.
    """
    st = get_setup(setup)
    specs = _kept(residual_specs(tuple(observer_gains)), residuals)
    if calibration is None:
        calibration = calibrate(
            st, duration=calibration_duration, observer_gains=observer_gains, seed=seed
        )
    sc = experiment_1_scenario(
        st,
        force=force,
        distance=distance,
        hold_time=hold_time,
        threshold=calibration.thresholds["error"].tolist(),
        estimator_gain=estimator_gain,
        min_force=min_force,
        seed=seed,
    )
    log = sim.run(sc, progress=False)
    meta = {
        "experiment": 1,
        "setup": st.name,
        "force": float(force),
        "distance": float(distance),
        "observer_gains": [s.gain for s in specs if s.kind == "momentum"],
        "residuals": [s.key for s in specs],
        "thresholds": {s.key: calibration.thresholds[s.key].tolist() for s in specs},
        "estimator_gain": float(estimator_gain),
        "min_force": float(min_force),
    }
    log = sim.Log(log.signals, {**log.meta, "phri_experiment": meta})
    return analyse_experiment_1(log, setup=st)


def analyse_experiment_1(
    log: sim.Log, *, setup: Setup | None = None, estimates: Sequence[str] | None = None
) -> Experiment1Result:
    """Rebuilds an `Experiment1Result` from a run's log (as saved by `phri reproduce`): replays
    the residuals, detects, estimates and measures. The settings are read from
    `log.meta["phri_experiment"]`. `estimates`: the names of `ESTIMATES` to run (default all;
    the metrics of the others are left out; "adaptive" is always run, the force metrics read
    it)."""
    names = list(ESTIMATES) if estimates is None else ["adaptive", *estimates]
    unknown = [k for k in names if k not in ESTIMATES]
    if unknown:
        raise PhriError(f"estimates: unknown {unknown} (known: {list(ESTIMATES)})", arg="estimates")
    chosen = {k: ESTIMATES[k] for k in dict.fromkeys(names)}
    meta = _experiment_meta(log, 1)
    st = setup if setup is not None else _setup_of(meta)
    arm = sim.Scenario.from_dict(log.meta["scenario"]).robot.build()
    gains = tuple(float(g) for g in meta["observer_gains"])
    keys = list(meta["residuals"])
    specs = tuple(s for s in residual_specs(gains) if s.key in keys)
    thresholds = {k: np.asarray(v, dtype=np.float64) for k, v in meta["thresholds"].items()}
    windows = press_windows(log)
    dt = float(log.meta["dt"])
    residuals = replay_residuals(arm, log, specs)
    detections: dict[str, Detection] = {}
    estimates: dict[str, dict[str, ContactTrack]] = {}
    for s in specs:
        det = detect(residuals[s.key], thresholds[s.key])
        detections[s.key] = det
        estimates[s.key] = {
            name: estimate_contact(
                arm,
                log.q_meas,
                residuals[s.key],
                det.link,
                method=method,
                gain=float(meta["estimator_gain"]),
                dt=dt,
                min_force=float(meta["min_force"]),
                law=law,
            )
            for name, (method, law) in chosen.items()
        }
    result = Experiment1Result(
        st, log, specs, thresholds, windows, residuals, detections, estimates
    )
    result.metrics = _metrics(result, arm)
    return result


# ========================================================================================= metrics
def _metrics(res: Experiment1Result, arm: phri.PlanarArm) -> dict[str, Any]:
    """Claims 1–4 and detection, per residual key.

    * ``hold_std_nm``: std of the residual over the steady hold (N·m, per joint): from
      `press_windows`' settle time (0.5 s) after the hand reaches its hold force to the end of
      the hold, so that the error residual's closed-loop transient (~0.4 s at 10 rad/s) is not
      counted as noise.
    * ``std_ratio_error``: hold std of the error residual / this residual's (per joint);
      ``std_ratio_error_whole_hold`` the same over the whole hold phase (transients included).
    * ``error_std_ratio_error``: std of the error residual's error r − J_cᵀF (the measured
      contact torque) / this residual's, over the steady hold (per joint): accuracy, not only
      smoothness.
    * ``corr_with_error``: correlation with the error residual over the contact (per joint).
    * ``force_rmse_pct``, ``force_bias_pct``: |F| estimate − measured |F| over the steady hold,
      RMS and mean, % of the peak measured |F| over the hold.
    * ``point_end_offset_cm``: adaptive point − the force sensor's point, mean of the last
      100 ms of the hold (signed, cm); ``point_max_offset_cm``: max |adaptive − sensor| from 1 s
      after the first touch to the end of the hold (cm; inf if not estimated somewhere there).
    * ``point_normalised_*``, ``point_direct_*``: the same for the normalised adaptive law and
      the direct method (`ESTIMATES`); ``point_*_std_cm`` over the hold.
    * ``moment_adaptive_end_pct``, ``moment_normalised_end_pct``, ``moment_direct_end_pct``:
      |mean moment| over the last 100 ms at the adaptive point / at the joint (direct), % of
      |F|·l (l: link length).
    * ``detection_delay_ms``: first detection after the first touch (ms; None if never);
      ``false_before_contact``: detections before the first touch;
      ``detections_after_contact``: detections that start after the hand has left (the arm
      settling back; false alarms too).
    """
    log, w = res.log, res.windows
    dt = float(log.meta["dt"])
    f_meas = np.hypot(log.contact_force[:, 0], log.contact_force[:, 1])
    d_meas = np.where(np.asarray(log.contact_link) >= 0, log.contact_distance, np.nan)
    hold, fin = w.hold, w.final
    peak = float(f_meas[hold].max())
    f_end = float(f_meas[fin].mean())
    length = float(arm.lengths[int(log.meta["hand"]["link"])])
    conv = slice(min(w.onset + round(CONVERGENCE_DELAY / dt), w.hold_end - 1), w.hold_end)
    out: dict[str, Any] = {
        "setup": res.setup.name,
        "force_n": float(res.log.meta["phri_experiment"]["force"]),
        "peak_force_n": peak,
        "hold_force_n": float(f_meas[hold].mean()),
        "true_distance_m": float(np.nanmean(d_meas[fin])),
        "onset_s": w.onset * dt,
        "hold_s": [w.hold_start * dt, w.hold_end * dt],
        "residuals": {},
    }
    r_err = res.residuals.get("error")
    tau_c = np.asarray(log.contact_tau, dtype=np.float64)
    for s in res.specs:
        r = res.residuals[s.key]
        det = res.detections[s.key]
        ad = res.estimates[s.key]["adaptive"]
        m: dict[str, Any] = {"label": s.label, "threshold_nm": res.thresholds[s.key].tolist()}
        m["hold_std_nm"] = r[hold].std(axis=0).tolist()
        if r_err is not None:
            std_e = r_err[hold].std(axis=0)
            std_s = r[hold].std(axis=0)
            m["std_ratio_error"] = _ratio(std_e, std_s)
            whole = slice(w.hold_start, w.hold_end)
            m["std_ratio_error_whole_hold"] = _ratio(r_err[whole].std(axis=0), r[whole].std(axis=0))
            m["error_std_ratio_error"] = _ratio(
                (r_err[hold] - tau_c[hold]).std(axis=0), (r[hold] - tau_c[hold]).std(axis=0)
            )
            m["corr_with_error"] = [
                _corr(r[w.contact, j], r_err[w.contact, j]) for j in range(r.shape[1])
            ]
        err_f = ad.force_magnitude[hold] - f_meas[hold]
        m["force_rmse_pct"] = float(100.0 * np.sqrt(np.mean(err_f**2)) / peak)
        m["force_bias_pct"] = float(100.0 * np.mean(err_f) / peak)
        for name, track in res.estimates[s.key].items():
            off = track.distance - d_meas
            m[f"point_{name}_end_offset_cm"] = float(100.0 * np.mean(off[fin]))
            win = off[conv]
            m[f"point_{name}_max_offset_cm"] = (
                float(100.0 * np.max(np.abs(win))) if np.all(np.isfinite(win)) else math.inf
            )
            m[f"point_{name}_std_cm"] = float(100.0 * np.nanstd(track.distance[hold]))
            m[f"moment_{name}_end_pct"] = float(
                100.0 * abs(np.mean(track.moment[fin])) / (f_end * length)
            )
        first = det.first_after(w.onset)
        m["detection_delay_ms"] = None if first is None else 1000.0 * (first - w.onset) * dt
        m["detected_link"] = None if first is None else int(det.link[first])
        m["false_before_contact"] = det.count(0, w.onset)
        m["detections_after_contact"] = det.count(w.contact_end)
        m["detections"] = det.count()
        out["residuals"][s.key] = m
    return out


def _ratio(a: np.ndarray, b: np.ndarray) -> list[float]:
    return [
        float(x / y) if y > 0.0 else (0.0 if x == 0.0 else math.inf)
        for x, y in zip(a, b, strict=True)
    ]


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    if a.std() == 0.0 or b.std() == 0.0:
        return math.nan
    return float(np.corrcoef(a, b)[0, 1])


def _experiment_meta(log: sim.Log, number: int) -> Mapping[str, Any]:
    meta = log.meta.get("phri_experiment")
    if not isinstance(meta, dict) or meta.get("experiment") != number:
        raise PhriError(
            f"log: not an Experiment {number} log (no phri_experiment metadata)", arg="log"
        )
    return meta


def _setup_of(meta: Mapping[str, Any]) -> Setup:
    try:
        return get_setup(str(meta["setup"]))
    except PhriError:
        from .setups import SETUPS

        raise PhriError(
            f"log: unknown setup {meta.get('setup')!r} (expected one of {list(SETUPS)})",
            arg="log",
        ) from None
