"""What a collision run measures (`collision_metrics`): detection, isolation, forces, impulse,
penetration, separation and the ISO/TS 15066 verdict, from its `phri.sim` log."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

import phri
from phri import PhriError
from phri._checks import flags, number, numbers
from phri.safety.limits import DEFAULT_TRANSIENT_WINDOW_S, LimitTable, default_limits

if TYPE_CHECKING:  # phri.sim imports pymunk: only when a run is made
    from phri.sim import Log, Scenario

__all__ = [
    "CONTACT_FORCE_N",
    "DETECTABILITY",
    "DETECTABILITY_WINDOW_S",
    "DETECTABLE_FACTOR",
    "REIMPACT_FORCE_N",
    "REIMPACT_GAP_S",
    "collision_metrics",
    "contact_count",
    "detectability",
]


#: A tick counts as contact when the force sensor reads more than this (N).
CONTACT_FORCE_N = 0.1
#: Two contacts separated by at least this long without contact (s) are separate contacts (a
#: re-impact): the shortest bounce of the arm against a part lasts several ticks.
REIMPACT_GAP_S = 0.005
#: A separate contact counts as an impact only if its force reaches this (N): a part resting
#: against a stopped arm flickers in and out of contact at 0.1–1 N with noisy sensors (the
#: arm's jitter), which is no impact; a reaction that hammers a part does so at tens of N.
REIMPACT_FORCE_N = 5.0
#: A contact is "detectable" when its true joint torque J^T F exceeds this many times the
#: detection threshold on some joint, "marginal" above 1× (and at most this), "below" else.
DETECTABLE_FACTOR = 2.0
#: The true torque is judged over its causal moving mean over this long (s): the residuals
#: filter it (the momentum observer's time constant 1/K_I is 5 ms at the default gain), so an
#: impact spike of a tick or two is no torque a residual can show.
DETECTABILITY_WINDOW_S = 0.01
#: The detectability classes of a contact (`detectability`), strongest first.
DETECTABILITY = ("detectable", "marginal", "below")
#: From this long after the first contact (s) the quasi-static limit applies to what follows
#: (the ISO/TS 15066 transient phase, `phri.safety.limits.DEFAULT_TRANSIENT_WINDOW_S`).
QUASI_STATIC_AFTER_S = DEFAULT_TRANSIENT_WINDOW_S


def contact_count(
    contact: np.ndarray,
    dt: float,
    force: np.ndarray | None = None,
    *,
    gap_s: float = REIMPACT_GAP_S,
    min_force_n: float = REIMPACT_FORCE_N,
) -> int:
    """The number of separate impacts in a contact history: runs of contact ticks separated by
    at least `gap_s` (s) without contact whose peak `force` (N, per tick) reaches
    `min_force_n` — the first contact always counts (0 without contact; without `force` every
    run counts)."""
    c = flags("contact", contact)
    dt = number("dt", dt, low=0.0, low_open=True)
    gap_s = number("gap_s", gap_s, low=0.0)
    min_force_n = number("min_force_n", min_force_n, low=0.0)
    if force is not None:
        force = np.asarray(force, dtype=np.float64)
        if force.shape != c.shape or not np.all(np.isfinite(force)):
            raise PhriError(
                f"force: expected one finite force (N) per tick, shape {c.shape}, got shape "
                f"{force.shape}",
                arg="force",
            )
    idx = np.flatnonzero(c)
    if idx.size == 0:
        return 0
    gap = max(round(gap_s / dt), 1)
    new = np.concatenate(([True], np.diff(idx) > gap))
    if force is None:
        return int(np.count_nonzero(new))
    starts = np.flatnonzero(new)
    peaks = np.maximum.reduceat(np.asarray(force, dtype=np.float64)[idx], starts)
    return int(1 + np.count_nonzero(peaks[1:] >= min_force_n))


def _penetration(
    arm: phri.PlanarArm,
    q: np.ndarray,
    link_width: float,
    centre: Sequence[float],
    radius: float,
) -> np.ndarray:
    """Per tick, how deep the arm's links reach into a circle of `radius` (m) at `centre` (m):
    radius − distance from the centre to the nearest link box (m; negative: clear). `q` (T, n)
    in rad; the links are boxes `link_width` (m) thick."""
    from phri.sim.geometry import link_frames

    origins, angles = link_frames(arm, q)
    c, s = np.cos(angles), np.sin(angles)
    lengths = np.asarray(arm.lengths)
    best = np.full(angles.shape[0], -np.inf)
    half = 0.5 * link_width
    for k in range(angles.shape[1]):
        rx, ry = centre[0] - origins[:, k, 0], centre[1] - origins[:, k, 1]
        x = rx * c[:, k] + ry * s[:, k]
        y = -rx * s[:, k] + ry * c[:, k]
        dx = np.maximum(np.maximum(-x, x - lengths[k]), 0.0)
        dy = np.maximum(np.abs(y) - half, 0.0)
        outside = np.hypot(dx, dy)
        inside = np.minimum(np.minimum(half - np.abs(y), x), lengths[k] - x)
        dist = np.where((dx > 0.0) | (dy > 0.0), outside, -inside)
        best = np.maximum(best, radius - dist)
    return best


def _hold_force(log: Log, t_end: float, window_s: float = 0.3) -> float:
    """Mean contact force (N) over the `window_s` (s) before `t_end` (s): the force the task
    still applies at the end of its dwell."""

    dt = float(log.meta["dt"])
    f = np.asarray(log.contact_normal_force, dtype=np.float64)
    end = min(round(t_end / dt), f.size)
    start = max(end - round(window_s / dt), 0)
    return float(f[start:end].mean()) if end > start else math.nan


def detectability(ratio: float) -> str:
    """The class of a contact whose true torque peaks at `ratio` × the threshold (the largest
    over joints of |J^T F|_i / threshold_i): "detectable", "marginal" or "below"."""
    if ratio > DETECTABLE_FACTOR:
        return "detectable"
    return "marginal" if ratio > 1.0 else "below"


def _torque_ratio(tau: np.ndarray, contact: np.ndarray, thr: np.ndarray, window: int) -> np.ndarray:
    """Per tick, max_i |mean of τ_i over the last `window` ticks| / thr_i, τ the true contact
    torque (N·m, 0 off contact)."""
    t = np.where(contact[:, None], np.asarray(tau, dtype=np.float64), 0.0)
    w = max(int(window), 1)
    c = np.cumsum(np.vstack([np.zeros((1, t.shape[1])), t]), axis=0)
    lo = np.maximum(np.arange(1, t.shape[0] + 1) - w, 0)
    mean = (c[1:] - c[lo]) / w
    return np.max(np.abs(mean) / thr[None, :], axis=1)


def _threshold(scenario: Scenario, n: int) -> np.ndarray | None:
    """The detection threshold of a run (N·m, per joint), from its scenario; None if unset."""
    thr = scenario.controller.threshold
    if thr is None:
        return None
    return np.broadcast_to(np.asarray(thr, dtype=np.float64), (n,)).copy()


def _onsets(flags: np.ndarray) -> np.ndarray:
    f = np.asarray(flags, dtype=bool)
    if f.size == 0:
        return np.array([], dtype=int)
    rising = np.concatenate(([f[0]], f[1:] & ~f[:-1]))
    return np.flatnonzero(rising)


def collision_metrics(
    log: Log,
    *,
    region: str,
    clamped: bool = False,
    limits: LimitTable | None = None,
    centre: Sequence[float] | None = None,
    radius_m: float | None = None,
    post_window_s: float = 0.02,
    separation_gap_s: float = 0.02,
    guard_s: float = 0.005,
    transient_window_s: float = DEFAULT_TRANSIENT_WINDOW_S,
    threshold: Sequence[float] | None = None,
    scenario: Scenario | None = None,
) -> dict[str, Any]:
    """The metrics of one collision run from its phri.sim `Log` (`scenario`: the scenario the
    log ran, when the caller has it; otherwise it is parsed from the log's metadata).

    A tick is in contact when the force sensor reads more than `CONTACT_FORCE_N`; the first
    such tick is the first true contact (k0). Returned keys (NaN where not applicable):

    - ``contact`` (bool), ``true_link`` (the highest link touched between k0 and the
      detection, −1 without contact), ``first_contact_s``;
    - ``detected`` (a detection at or after k0), ``detection_delay_ms`` (from k0; the
      earliest possible is 1 ms: the controller sees a tick's contact at the next tick),
      ``isolated_link`` (the controller's link at the detection tick, docs/detection.md) and
      ``isolation_correct``. The link is decided by consistency (the highest joint above its
      noise level, half its threshold), held for the confirmation delay, then updated while
      the collision lasts; ``isolated_link_confirmed`` (the controller's ``confirmed_link``
      of that detection, −1 if it ended before the confirmation or the log has no such
      signal) and ``isolation_confirmed_correct``;
    - ``false_alarms``: detections that started more than `guard_s` before k0 (all of them
      without contact), ``free_time_s`` (time before k0 − guard, or the whole run);
    - ``impact_speed_m_s``: normal speed of the contact point at k0 (true state);
    - forces (N): ``peak_force_n``, ``peak_force_after_n`` (after the first `post_window_s`
      of contact: what a reaction can change), ``mean_force_n`` (over contact ticks),
      ``final_force_n`` (mean of the last 0.1 s); ``impulse_ns`` (N·s), ``contact_duration_s``;
    - ``contacts``: separate impacts (`contact_count`: 1 is one collision, more are
      re-impacts of at least `REIMPACT_FORCE_N`); ``onsets``: detections that started from
      the contact on (1 is one detection per contact; more: it toggled);
      ``first_impact_n``: the peak of the first `post_window_s` of contact (the passive impact,
      over before a reaction acts); ``peak_force_late_n``: the peak from
      `QUASI_STATIC_AFTER_S` after the first contact on (what the quasi-static limit judges);
    - ``max_penetration_m``: deepest reach of the arm into the part's undeformed (rest) shape,
      i.e. the part's compression (needs `centre` and `radius_m`, else NaN);
    - ``time_to_separation_s``: from k0 to the end of the last contact, the part free from
      then on (NaN if it is still touched within the last `separation_gap_s` of the run);
    - ``contact_flag_delay_ms``: from k0 to the controller's `contact` flag (its lower,
      flag-only level when one is set, else the detection itself);
    - ``torque_ratio``: the largest |J^T F|_i / threshold_i of the true contact torque
      (``contact_tau``, its causal mean over `DETECTABILITY_WINDOW_S`) over the run, against
      the run's detection thresholds (or `threshold`, N·m per joint); ``detectability`` its
      class (`detectability`: "detectable" above `DETECTABLE_FACTOR` × the threshold on
      some joint, "marginal" above 1×, "below");
      ``through_noise``: detected although the contact is "below", or although its true
      torque (tick by tick) stayed below the threshold on every joint from k0 to the
      detection (the residual's noise crossed it, not the contact: its estimates are no
      measure of the estimator);
      ``detectable_delay_ms``: the detection delay counted from the first tick from k0 on at
      which the contact is detectable (that causal mean above `DETECTABLE_FACTOR` × the
      threshold on some joint) instead of from k0 — NaN if it never is or is not detected,
      negative if the detector fired before (on the way up, at 1× the threshold). A torque
      that builds up as the part is compressed takes tens to hundreds of ms after the first
      touch to get there; the delay from k0 counts that rise, this one only the detector;
    - ``iso_*``: `phri.safety.LimitTable.judge` against `region` (``clamped``: quasi-static
      limit throughout).
    """
    from phri.sim.geometry import normal_velocity

    for name, value in (
        ("post_window_s", post_window_s),
        ("separation_gap_s", separation_gap_s),
        ("guard_s", guard_s),
        ("transient_window_s", transient_window_s),
    ):
        number(name, value, low=0.0)
    if radius_m is not None:
        number("radius_m", radius_m, low=0.0, low_open=True)
    if centre is not None and len(numbers("centre", centre)) != 2:
        raise PhriError(f"centre: expected (x, y) in m, got {centre!r}", arg="centre")
    if threshold is not None:
        numbers("threshold", threshold, low=0.0, low_open=True)
    dt = float(log.meta["dt"])
    f = np.asarray(log.contact_normal_force, dtype=np.float64)
    clink = np.asarray(log.contact_link)
    contact = (clink >= 0) & (f > CONTACT_FORCE_N)
    det = np.asarray(log.detected, dtype=bool)
    dlink = np.asarray(log.detected_link)
    onsets = _onsets(det)
    ticks = f.size
    nan = math.nan
    out: dict[str, Any] = {"region": region, "clamped": bool(clamped)}
    if not contact.any():
        out.update(
            contact=False,
            true_link=-1,
            first_contact_s=nan,
            detected=False,
            detection_delay_ms=nan,
            isolated_link=-1,
            isolation_correct=False,
            isolated_link_confirmed=-1,
            isolation_confirmed_correct=False,
            false_alarms=int(onsets.size),
            free_time_s=ticks * dt,
            impact_speed_m_s=nan,
            peak_force_n=0.0,
            peak_force_after_n=0.0,
            mean_force_n=0.0,
            final_force_n=0.0,
            impulse_ns=0.0,
            contact_duration_s=0.0,
            max_penetration_m=nan,
            time_to_separation_s=nan,
            contact_flag_delay_ms=nan,
            contacts=0,
            onsets=0,
            first_impact_n=0.0,
            peak_force_late_n=0.0,
            torque_ratio=nan,
            detectability="",
            through_noise=False,
            detectable_delay_ms=nan,
        )
    else:
        k0 = int(np.argmax(contact))
        guard = round(guard_s / dt)
        early = onsets[onsets < k0 - guard]
        after = onsets[onsets >= k0 - guard]
        # A detection latched since before the contact (no new onset) is a false alarm, not a
        # detection of this contact.
        k_det = int(after[0]) if after.size else -1
        window = clink[k0 : (k_det if k_det >= k0 else k0) + 1]
        true_link = int(window.max())
        iso = int(dlink[k_det]) if k_det >= 0 else -1
        confirmed = _confirmed_link(log, k_det, onsets)
        link = int(clink[k0])
        d = float(log.contact_distance[k0])
        q, qd = log.q_true[k0], log.qd_true[k0]
        sc = scenario if scenario is not None else _scenario(log)
        arm = sc.true_arm()
        length = float(arm.lengths[link])
        speed = abs(normal_velocity(arm, q, qd, link, min(max(d, 0.0), length)))
        in_f = f[contact]
        post = round(post_window_s / dt)
        gap = max(round(separation_gap_s / dt), 1)
        sep = _separation(contact, k0, gap)
        fc = np.where(contact, f, 0.0)  # the sensor's force at contact ticks, 0 elsewhere
        out.update(
            contact=True,
            true_link=true_link,
            first_contact_s=k0 * dt,
            detected=k_det >= 0,
            detection_delay_ms=round((k_det - k0) * dt * 1e3, 9) if k_det >= 0 else nan,
            isolated_link=iso,
            isolation_correct=bool(k_det >= 0 and iso == true_link),
            isolated_link_confirmed=confirmed,
            isolation_confirmed_correct=bool(confirmed >= 0 and confirmed == true_link),
            false_alarms=int(early.size),
            free_time_s=max(k0 - guard, 0) * dt,
            impact_speed_m_s=speed,
            peak_force_n=float(in_f.max()),
            peak_force_after_n=float(fc[k0 + post :].max(initial=0.0)),
            mean_force_n=float(in_f.mean()),
            final_force_n=float(fc[-max(round(0.1 / dt), 1) :].mean()),
            impulse_ns=float(in_f.sum() * dt),
            contact_duration_s=float(contact.sum() * dt),
            time_to_separation_s=(sep - k0) * dt if sep >= 0 else nan,
            contact_flag_delay_ms=_flag_delay_ms(log, k0, dt),
            contacts=contact_count(contact, dt, f),
            onsets=int(after.size),
            first_impact_n=float(fc[k0 : k0 + post].max(initial=0.0)),
            peak_force_late_n=float(fc[k0 + round(QUASI_STATIC_AFTER_S / dt) :].max(initial=0.0)),
        )
        thr = (
            np.asarray(threshold, dtype=np.float64)
            if threshold is not None
            else _threshold(sc, int(arm.n))
        )
        if thr is not None:
            ratio = _torque_ratio(log.contact_tau, contact, thr, round(DETECTABILITY_WINDOW_S / dt))
            # through noise: before the detection the raw torque never reached the threshold
            # (the mean lags a step; a detection in the guard before k0 is noise too)
            raw = _torque_ratio(log.contact_tau, contact, thr, 1)
            upto = raw[k0 : max(k_det, k0) + 1]
            strong = np.flatnonzero(ratio[k0:] > DETECTABLE_FACTOR)
            out.update(
                torque_ratio=float(ratio.max()),
                detectability=detectability(float(ratio.max())),
                through_noise=bool(k_det >= 0 and min(upto.max(), ratio.max()) <= 1.0),
                detectable_delay_ms=(
                    round((k_det - k0 - int(strong[0])) * dt * 1e3, 9)
                    if k_det >= 0 and strong.size
                    else nan
                ),
            )
        else:
            out.update(
                torque_ratio=nan, detectability="", through_noise=False, detectable_delay_ms=nan
            )
        if centre is not None and radius_m is not None:
            width = sc.world.link_width
            pen = _penetration(arm, log.q_true, width, centre, radius_m)
            out["max_penetration_m"] = float(max(pen.max(), 0.0))
        else:
            out["max_penetration_m"] = nan
    judged = (limits or default_limits()).judge(
        f, contact, dt, region, clamped=clamped, transient_window_s=transient_window_s
    )
    out.update(judged.as_dict())
    return out


def _scenario(log: Log) -> Scenario:
    """The scenario a log ran (its robot is the controller's model, without mismatch)."""
    from phri.sim import Scenario

    return Scenario.from_dict(log.meta["scenario"])


def _confirmed_link(log: Log, k_det: int, onsets: np.ndarray) -> int:
    """The link the controller confirmed for the detection that started at tick `k_det` (its
    ``confirmed_link`` from that tick until the next onset; −1: not confirmed, e.g. a
    detection over before the confirmation delay, no detection, or a log without the
    signal)."""
    if k_det < 0 or "confirmed_link" not in log:
        return -1
    later = onsets[onsets > k_det]
    end = int(later[0]) if later.size else None
    held = np.asarray(log.confirmed_link)[k_det:end]
    held = held[held >= 0]
    return int(held[0]) if held.size else -1


def _flag_delay_ms(log: Log, k0: int, dt: float) -> float:
    """From the first true contact (tick k0) to the first tick at or after it with the
    controller's `contact` flag up (ms; NaN if it never rises)."""
    onset = np.flatnonzero(np.asarray(log.contact, dtype=bool)[k0:])
    return round(float(onset[0]) * 1e3 * dt, 9) if onset.size else math.nan


def _separation(contact: np.ndarray, k0: int, gap: int) -> int:
    """The tick after the last contact, if the run then stays free for at least `gap` ticks
    (to its end); −1 if the part is still touched within the last `gap` ticks."""
    last = int(np.flatnonzero(contact)[-1])
    if contact.size - (last + 1) < gap:
        return -1
    return last + 1
