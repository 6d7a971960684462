"""The claims table: each claim of the paper (docs/index.md), the figures it rests on, the measured
numbers checked against their acceptance limits, and where the reproduction disagrees with the
paper. Pure bookkeeping over the results of `reproduce()`; no simulation here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

from phri import RECOMMENDED_ESTIMATOR_LAW

if TYPE_CHECKING:  # pragma: no cover
    from .reproduce import Reproduction

__all__ = ["FIGURES", "Check", "Claim", "evaluate_claims"]

#: Figure id → (paper figure, what it shows). `phri.report` writes `<id>.png`.
FIGURES: dict[str, tuple[str, str]] = {
    "fig05_joint1_torque": (
        "Fig. 5",
        "Experiment 1: tau_ext on joint 1 (code: joint 0), every residual vs the true J_cᵀF",
    ),
    "fig06_joint2_torque": ("Fig. 6", "Experiment 1: tau_ext on joint 2 (code: joint 1)"),
    "fig07_force": ("Fig. 7", "Experiment 1: estimated vs measured contact force"),
    "fig08_point": (
        "Fig. 8",
        "Experiment 1: adaptive contact point, every residual, vs the force sensor's",
    ),
    "fig09_moment": ("Fig. 9", "Experiment 1: moment at the adaptive point"),
    "fig10_exp2_point": ("Fig. 10", "Experiment 2: contact point, direct vs adaptive"),
    "fig11_point_direct_adaptive": ("Fig. 11", "Experiment 1: contact point, direct vs adaptive"),
    "fig12_moment_direct_adaptive": (
        "Fig. 12",
        "Experiment 1: moment, direct (at the joint) vs adaptive (at the point)",
    ),
    "fig13_exp2_joint_errors": (
        "Fig. 13",
        "Experiment 2: joint position errors vs the assigned compliance",
    ),
    "fig14_exp2_force": ("Fig. 14", "Experiment 2: estimated vs measured contact force"),
    "fig15_exp2_moment": ("Fig. 15", "Experiment 2: moment, direct vs adaptive"),
    "fig_sensitivity": ("—", "Sensitivity: claims 1–4 figures per sensor set and K_I"),
    "fig_detection": ("—", "Detection: residuals against the calibrated thresholds"),
    "fig_robustness": (
        "—",
        "Robustness: model mismatch and a sliding hand with friction, per residual",
    ),
}


@dataclass
class Check:
    """One measured number against its acceptance limit.

    Attributes:
        name: what is measured, for people.
        value: the measured number (None: not measurable, e.g. never detected).
        limit: the acceptance limit, or None for a number that is only reported.
        op: "<=" or ">=" (ignored without a limit).
        unit: unit of value and limit ("%", "cm", "N·m", "s", "", ...).
    """

    name: str
    value: float | None
    limit: float | None = None
    op: str = "<="
    unit: str = ""

    @property
    def holds(self) -> bool | None:
        """True/False against the limit; None when only reported."""
        if self.limit is None:
            return None
        if self.value is None or math.isnan(self.value):
            return False
        return self.value <= self.limit if self.op == "<=" else self.value >= self.limit

    @property
    def margin(self) -> float | None:
        """How far the value is inside its limit, as a fraction of the limit (> 0 holds, < 0
        fails; −inf when not measurable); None when only reported. A limit of 0 counts the
        margin in the value's own unit."""
        if self.limit is None:
            return None
        if self.value is None or math.isnan(self.value):
            return -math.inf
        room = self.limit - self.value if self.op == "<=" else self.value - self.limit
        return room / abs(self.limit) if self.limit != 0 else room

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (inf/NaN as None)."""
        d = asdict(self)
        v = d["value"]
        d["value"] = v if v is None or math.isfinite(v) else None
        d["holds"] = self.holds
        return d


@dataclass
class Claim:
    """One row of the claims table.

    Attributes:
        key: "1" … "5" (the paper's claims, docs/index.md) or "detection".
        statement: the claim as the paper makes it.
        figures: figure ids (see `FIGURES`).
        checks: the measured numbers.
        paper_note: how the measured numbers compare with the paper's figures, in words; the
            verdict itself follows from the checks (`paper`).
        notes: explanations of every check that does not hold, and of reported numbers.
    """

    key: str
    statement: str
    figures: list[str]
    checks: list[Check]
    paper_note: str
    notes: list[str] = field(default_factory=list)

    @property
    def paper(self) -> str:
        """The "vs the paper" text: the verdict of the checks with a limit (agrees when every
        one holds), then `paper_note`."""
        judged = [c for c in self.checks if c.holds is not None]
        failed = self.failed
        if not failed:
            verdict = f"Agrees: {len(judged)} of {len(judged)} checks within their limits."
        else:
            verdict = (
                f"Disagrees on {len(failed)} of {len(judged)} checks ("
                + "; ".join(c.name for c in failed)
                + ")."
            )
        return f"{verdict} {self.paper_note}".strip()

    @property
    def holds(self) -> bool:
        """Whether every check with a limit holds."""
        return all(c.holds is not False for c in self.checks)

    @property
    def failed(self) -> list[Check]:
        """The checks that do not hold."""
        return [c for c in self.checks if c.holds is False]

    @property
    def decisive(self) -> Check | None:
        """The check that decides the verdict: the one furthest over its limit when some
        fail, else the one closest to its limit (the smallest `Check.margin`); None without
        a check with a limit."""
        judged = [c for c in self.checks if c.margin is not None]
        if not judged:
            return None
        return min(judged, key=lambda c: c.margin if c.margin is not None else math.inf)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "key": self.key,
            "statement": self.statement,
            "figures": self.figures,
            "holds": self.holds,
            "checks": [c.to_dict() for c in self.checks],
            "decisive": None if self.decisive is None else self.decisive.name,
            "paper": self.paper,
            "notes": self.notes,
        }


JOINTS = ("joint 1", "joint 2")  # the paper's names of code joints 0 and 1
LABEL = {
    "error": "error",
    "momentum200": "K_I=200",
    "momentum50": "K_I=50",
    "momentum10": "K_I=10 (matched)",
}
SETUP_LABEL = {"clean": "clean", "paper": "paper-like"}


def _r(rep: Reproduction, setup: str, key: str) -> dict[str, Any]:
    return rep.experiment1[setup].metrics["residuals"][key]


def _per_joint(name: str, values: Sequence[float] | None, **kw: Any) -> list[Check]:
    if values is None:
        return [Check(f"{name}, {j}", None, **kw) for j in JOINTS]
    return [Check(f"{name}, {j}", float(v), **kw) for j, v in zip(JOINTS, values, strict=True)]


def evaluate_claims(rep: Reproduction) -> list[Claim]:
    """The claims table of a `Reproduction` (the paper's claims and their acceptance
    limits, docs/index.md)."""
    return [_claim1(rep), _claim2(rep), _claim3(rep), _claim4(rep), _claim5(rep), _detection(rep)]


def _claim1(rep: Reproduction) -> Claim:
    checks: list[Check] = []
    for setup, limits in (("paper", True), ("clean", False)):
        s = SETUP_LABEL[setup]
        for key, ratio_lim, corr_lim in (("momentum200", 0.1, 0.7), ("momentum50", 0.3, 0.93)):
            m = _r(rep, setup, key)
            checks += _per_joint(
                f"hold std error / {LABEL[key]} ({s})",
                m["std_ratio_error"],
                limit=ratio_lim if limits else None,
            )
            checks += _per_joint(
                f"correlation {LABEL[key]} with error over the contact ({s})",
                m["corr_with_error"],
                limit=corr_lim if limits else None,
                op=">=",
            )
        for key in ("error", "momentum200", "momentum50", "momentum10"):
            checks += _per_joint(
                f"hold std {LABEL[key]} ({s})", _r(rep, setup, key)["hold_std_nm"], unit="N·m"
            )
        for key in ("momentum200", "momentum50"):
            checks += _per_joint(
                f"whole-hold std error / {LABEL[key]} ({s})",
                _r(rep, setup, key)["std_ratio_error_whole_hold"],
            )
        m10 = _r(rep, setup, "momentum10")
        checks += _per_joint(
            f"matched bandwidth: hold std error / {LABEL['momentum10']} ({s})",
            m10["std_ratio_error"],
        )
        checks += _per_joint(
            f"matched bandwidth: std of (r − J_cᵀF), error / {LABEL['momentum10']} ({s})",
            m10["error_std_ratio_error"],
        )
    delays = {
        (setup, key): _r(rep, setup, key)["detection_delay_ms"]
        for setup in ("clean", "paper")
        for key in ("error", "momentum200", "momentum50", "momentum10")
    }

    def span(keys: Sequence[str]) -> str:
        v = [d for (s, k), d in delays.items() if k in keys and d is not None]
        return f"{min(v):.0f}–{max(v):.0f} ms" if v else "never"

    notes = [
        "Window: the hold std is taken from 0.5 s after the hand reaches its hold force to the "
        "end of the hold, so that the error residual's closed-loop transient (~0.4 s at "
        "10 rad/s) is not counted as noise; the whole-hold ratios (transient included) are "
        "reported beside it.",
        "Trade-off: under computed torque the error residual is tau_ext filtered by "
        "K_P/(s² + K_D s + K_P), ~10 rad/s, while the K_I = 200 observer is a 200 rad/s filter; "
        "claim 1 compares bandwidths as much as estimators. At the matched K_I = 10 the observer "
        "is about as smooth (std ratio above) and as accurate (std of r − J_cᵀF above). The "
        "price of the error residual's smoothness is its detection delay: "
        + span(["error"])
        + " against "
        + span(["momentum200", "momentum50", "momentum10"])
        + " for the observers (Experiment 1, both setups).",
    ]
    return Claim(
        "1",
        "Both residuals give the same shape of tau_ext during contact; the error-based one is "
        "less noisy (paper Figs. 5–6).",
        ["fig05_joint1_torque", "fig06_joint2_torque"],
        checks,
        "The momentum observer's noise is a sensor effect here, about K_I·M·σ(qd) from the "
        "quantized encoder and the velocity estimate; K_I = 50 cuts it ~4× and tracks the error "
        "residual more closely, at 4× the lag; at the matched bandwidth the two are alike.",
        notes,
    )


def _claim2(rep: Reproduction) -> Claim:
    checks: list[Check] = []
    for setup, limits in (
        ("clean", {"error": 4.0, "momentum50": 10.0, "momentum200": 35.0}),
        ("paper", {"error": 10.0, "momentum50": 12.0, "momentum200": None}),
    ):
        s = SETUP_LABEL[setup]
        for key in ("error", "momentum50", "momentum200"):
            m = _r(rep, setup, key)
            checks.append(
                Check(
                    f"force RMSE {LABEL[key]} ({s})",
                    m["force_rmse_pct"],
                    limits[key],
                    unit="% of peak",
                )
            )
        for key in ("error", "momentum50", "momentum200"):
            checks.append(
                Check(
                    f"force bias {LABEL[key]} ({s})",
                    _r(rep, setup, key)["force_bias_pct"],
                    unit="% of peak",
                )
            )
    return Claim(
        "2",
        "The estimated contact force follows the measured one for both residuals (Fig. 7).",
        ["fig07_force"],
        checks,
        "The error residual and K_I = 50 follow the measured force closely. With K_I = 200 the "
        "force follows it on average but with an RMS error of tens of % (the observer noise). "
        "With "
        "friction every residual reads the force a few % high alike: at rest a residual equals "
        "the contact torque plus the friction torque that helps hold the arm.",
    )


def _claim3(rep: Reproduction) -> Claim:
    checks: list[Check] = []
    rec = RECOMMENDED_ESTIMATOR_LAW  # claim 3's law; the paper's ratio law is reported too
    for key, lim_max, lim_end in (
        ("error", 1.0, 0.5),
        ("momentum50", 1.0, 0.5),
        ("momentum200", 3.0, None),
    ):
        m = _r(rep, "clean", key)
        checks.append(
            Check(
                f"max |point − sensor| from 1 s to end of hold, {rec} law, {LABEL[key]} (clean)",
                m[f"point_{rec}_max_offset_cm"],
                lim_max,
                unit="cm",
            )
        )
        checks.append(
            Check(
                f"|point − sensor| at end of hold, {rec} law, {LABEL[key]} (clean)",
                abs(m[f"point_{rec}_end_offset_cm"]),
                lim_end,
                unit="cm",
            )
        )
        checks.append(
            Check(
                f"max |point − sensor| from 1 s to end of hold, paper's law (eq. 23), "
                f"{LABEL[key]} (clean)",
                m["point_adaptive_max_offset_cm"],
                unit="cm",
            )
        )
    friction = []
    for key in ("error", "momentum50", "momentum200"):
        m = _r(rep, "paper", key)
        checks.append(
            Check(
                f"max |point − sensor| from 1 s to end of hold, {rec} law, {LABEL[key]} "
                "(paper-like)",
                m[f"point_{rec}_max_offset_cm"],
                5.0,
                unit="cm",
            )
        )
        checks.append(
            Check(
                f"max |point − sensor| from 1 s to end of hold, paper's law, {LABEL[key]} "
                "(paper-like)",
                m["point_adaptive_max_offset_cm"],
                unit="cm",
            )
        )
        checks.append(
            Check(
                f"friction offset: point − sensor at end of hold, {rec} law, {LABEL[key]} "
                "(paper-like)",
                m[f"point_{rec}_end_offset_cm"],
                unit="cm",
            )
        )
        friction.append(f"{LABEL[key]} {m[f'point_{rec}_end_offset_cm']:+.2f} cm")
    notes = [
        "Friction offset at the end of the hold (paper-like): "
        + ", ".join(friction)
        + ". At rest each residual equals J_cᵀF plus the stiction torque holding the arm, so "
        "every residual is offset alike.",
    ]
    m200 = _r(rep, "clean", "momentum200")
    notes.append(
        f"K_I = 200 (clean), the paper's law: max {m200['point_adaptive_max_offset_cm']:.2f} cm, "
        f"end {m200['point_adaptive_end_offset_cm']:+.2f} cm. The paper's law integrates μ/F_n, "
        f"and with the observer's noise on F_n (hold std {m200['hold_std_nm'][0]:.2f} N·m on "
        "joint 1) the ratio is biased (E[1/F] ≠ 1/E[F]). The normalised law divides μ by the "
        "low-passed normal force instead; μ is linear in the residual, so zero-mean noise "
        f"averages out: max {m200[f'point_{rec}_max_offset_cm']:.2f} cm, end "
        f"{m200[f'point_{rec}_end_offset_cm']:+.2f} cm. The report recommends the normalised "
        "law; the claim is judged on it (docs/contact-estimation.md).",
    )
    notes.append(
        "For a two-link arm with a normal force these numbers test less than they seem: with the "
        "paper's law d̂ is exactly an exponential average (rate k_a) of the direct estimate "
        "μ_0/F_n, because the moment at d̂ is F_n·(d_direct − d̂). Convergence here means the "
        "direct estimate is unbiased over the hold. The robustness section judges the point "
        "where the premises fail: a sliding hand with surface friction on the 2-link arm "
        "(the normal-force premise reads the tangential force as a shift of the point) and on "
        "the last link of a 3-link arm (k = 2: the full force vector is estimated).",
    )
    return Claim(
        "3",
        "The adaptive contact point converges to the true point; with friction in the joints a "
        "small constant error remains (Fig. 8; the paper sees it with the error-based residual).",
        ["fig08_point", "fig11_point_direct_adaptive"],
        checks,
        "The paper attributes the constant error to the error-based method; here the friction "
        "offset affects every residual alike, because at rest any residual sees the friction "
        "torque.",
        notes,
    )


def _claim4(rep: Reproduction) -> Claim:
    checks: list[Check] = []
    for setup, limits in (
        ("clean", {"error": 1.0, "momentum50": 1.0, "momentum200": 10.0}),
        ("paper", {}),
    ):
        s = SETUP_LABEL[setup]
        for key in ("error", "momentum50", "momentum200"):
            m = _r(rep, setup, key)
            checks.append(
                Check(
                    f"moment at the adaptive point, end of hold, {LABEL[key]} ({s})",
                    m["moment_adaptive_end_pct"],
                    limits.get(key),
                    unit="% of |F|·l",
                )
            )
            checks.append(
                Check(
                    f"moment at the point, {RECOMMENDED_ESTIMATOR_LAW} law, end of hold, "
                    f"{LABEL[key]} ({s})",
                    m[f"moment_{RECOMMENDED_ESTIMATOR_LAW}_end_pct"],
                    unit="% of |F|·l",
                )
            )
            checks.append(
                Check(
                    f"moment at the joint (direct), end of hold, {LABEL[key]} ({s})",
                    m["moment_direct_end_pct"],
                    unit="% of |F|·l",
                )
            )
        for key in ("error", "momentum50", "momentum200"):
            m = _r(rep, setup, key)
            checks.append(
                Check(
                    f"direct point std over the hold, {LABEL[key]} ({s})",
                    m["point_direct_std_cm"],
                    unit="cm",
                )
            )
            checks.append(
                Check(
                    f"adaptive point std over the hold, {LABEL[key]} ({s})",
                    m["point_adaptive_std_cm"],
                    unit="cm",
                )
            )
    return Claim(
        "4",
        "The adaptive method drives the moment at the estimated point to zero; the direct method "
        "does not converge in the same way (Figs. 9–12).",
        [
            "fig09_moment",
            "fig10_exp2_point",
            "fig11_point_direct_adaptive",
            "fig12_moment_direct_adaptive",
            "fig15_exp2_moment",
        ],
        checks,
        "The direct method computes the moment at the joint (it stays at |F|·d, ~75 % of |F|·l "
        "here) and its point is the noisy instantaneous ratio μ/F_n; the adaptive point filters "
        "it (rate k_a) and its moment goes to zero.",
        [
            "Partly tautological for two links: the moment at the adaptive point is "
            "F_n·(d_direct − d̂), which any steady input drives to zero whether d̂ is right or "
            "not; claim 3 (the point against the force sensor's) is the real test.",
        ],
    )


def _claim5(rep: Reproduction) -> Claim:
    checks: list[Check] = []
    notes: list[str] = []
    for res_key, ret_lim in (("error", 3.5), ("momentum", 1.0)):
        m = rep.experiment2[f"clean/{res_key}"].metrics
        name = f"{res_key} reaction K_C={m['kc']:.3g} (clean)"
        checks += _per_joint(
            f"|deflection / (M K_P)⁻¹(I + M K_C) tau_ext − 1|, {name}",
            [abs(v - 100.0) for v in m["ratio_pct"]],
            limit=3.0,
            unit="%",
        )
        checks.append(
            Check(f"yield direction cosine with the force, {name}", m["yield_cos"], 0.99, ">=")
        )
        checks.append(
            Check(
                f"back within 1 mrad of q_d after the contact ends, {name}",
                m["return_time_s"],
                ret_lim,
                unit="s",
            )
        )
    for res_key in ("error", "momentum"):
        m = rep.experiment2[f"paper/{res_key}"].metrics
        name = f"{res_key} reaction (paper-like)"
        checks += _per_joint(f"deflection / assigned compliance, {name}", m["ratio_pct"], unit="%")
        checks += _per_joint(
            f"final offset after release, {name}", m["final_offset_mrad"], unit="mrad"
        )
    # One engagement per press, the force ripple over the hold, and paper Fig. 14: the estimated
    # force against the measured one while the reaction acts.
    for setup, rmse_lim in (("clean", 10.0), ("paper", 15.0)):
        s = SETUP_LABEL[setup]
        for res_key in ("error", "momentum"):
            m = rep.experiment2[f"{setup}/{res_key}"].metrics
            name = f"{res_key} reaction ({s})"
            checks.append(
                Check(f"engagements per press, {name}", float(m["detections"]), 1.0, "<=")
            )
            checks.append(Check(f"reaction engaged, {name}", float(m["engaged"]), 1.0, ">="))
            checks.append(
                Check(
                    f"engagements starting inside the steady hold, {name}",
                    float(m["hold_detections"]),
                )
            )
            checks.append(
                Check(f"force ripple (std) over the hold, {name}", m["force_std_n"], unit="N")
            )
            checks.append(
                Check(
                    f"force RMSE during the reaction (Fig. 14), {name}",
                    m["force_rmse_reaction_pct"],
                    rmse_lim,
                    unit="% of peak",
                )
            )
            checks.append(
                Check(
                    f"force correlation during the reaction (Fig. 14), {name}",
                    m["force_corr_reaction"],
                )
            )
            checks.append(
                Check(
                    f"lag of the reported estimate behind the force sensor (Fig. 14), {name}",
                    m["lag_reported_ms"],
                    unit="ms",
                )
            )
            if res_key == "error":
                checks.append(
                    Check(
                        f"force RMSE of the estimate the reaction acts on (solved, no damping "
                        f"force), {name}",
                        m["force_rmse_acted_pct"],
                        unit="% of peak",
                    )
                )
                checks.append(
                    Check(
                        f"lag of the estimate the reaction acts on behind the force sensor, {name}",
                        m["lag_acted_ms"],
                        unit="ms",
                    )
                )
        e = rep.experiment2[f"{setup}/error"].metrics
        mo = rep.experiment2[f"{setup}/momentum"].metrics
        ratio = mo["force_std_n"] / e["force_std_n"] if e["force_std_n"] > 0 else math.inf
        checks.append(
            Check(
                f"force ripple over the hold, momentum / error reaction ({s})",
                ratio,
                3.0,
            )
        )
        checks.append(
            Check(
                f"force RMSE during the reaction, momentum residual before the reaction "
                f"filter ({s})",
                mo["force_rmse_residual_pct"],
                unit="% of peak",
            )
        )
    notes.append(
        "Engagements: the momentum reaction changes the residual that triggers it. Through the "
        "velocity estimate's lag the observer reads a step of the reaction's own torque as an "
        "external torque of the opposite sign, and the residual's noise under contact crosses "
        "the release level; acting on the residual itself, the reaction released and re-engaged "
        "at most ticks of a press. The reaction now acts on the residual low-passed at "
        f"{rep.experiment2['clean/momentum'].metrics['reaction_filter']:g} 1/s, and the "
        "engagement is decided on the residual low-passed alike (docs/reaction.md)."
    )
    notes.append(
        "Fig. 14 compares, at the same ticks, the force sensor's |F| with the adaptive estimate "
        "on the estimate the controller reports: the low-passed momentum residual τ̄ (which is "
        "also what the momentum reaction acts on), or the error-based estimate with the "
        "damping force M K_D (q̇_f − q̇_d) added (under the reaction the arm yields on a slow "
        "mode and the damping carries part of the contact torque). The error-based reaction "
        "itself acts on the solved estimate without the damping force, drawn dashed and "
        "measured on its own line: it is exact at rest only. The window is every tick in "
        "contact with the reaction engaged; the RMSE is in % of the hold's peak force. The "
        "lag is measured on the press's rise into the hold (after the touch's impact), from "
        "the force sensor reaching half the hold's force to the estimate first reaching it: an "
        "RMSE over the steady hold does not see it."
    )
    e = rep.experiment2["clean/error"].metrics
    if not math.isfinite(e["return_time_s"]) or e["return_time_s"] > 3.5:
        notes.append(
            f"Error-based reaction (clean): back within 1 mrad {e['return_time_s']:.2f} s after "
            "the contact ends. With the error residual the reaction stays engaged while the arm "
            "returns (the solved estimate (I + M K_C)⁻¹ M K_P (q − q_d) stays above the release "
            "level), so the arm creeps back on the reaction's slow mode (stiffness reduced by "
            "I + M K_C, time constant ~1.1 s) until it is a few mrad from q_d."
        )
    notes.append(
        "Paper-like: stiction holds the arm inside a dead band after the release (the "
        "computed-torque law has no integral action), so it does not come back within 1 mrad; "
        "the compliance ratio departs from 100 % by the friction torque, which the residual "
        "sees as contact."
    )
    return Claim(
        "5",
        "With the reaction strategy the force/deflection ratio equals the assigned compliance, and "
        "the arm returns to its pre-contact motion after release (Figs. 13–15).",
        ["fig13_exp2_joint_errors", "fig14_exp2_force", "fig10_exp2_point", "fig15_exp2_moment"],
        checks,
        "Judged in the clean setup once eq. 10's sign is corrected (docs/paper-differences.md: "
        "q_r = q_d + K_P⁻¹ K_C tau_c makes the arm yield, the printed minus makes it stiffer). "
        "With joint friction the arm does not return exactly: a constant offset of several mrad "
        "remains.",
        notes,
    )


def _detection(rep: Reproduction) -> Claim:
    checks: list[Check] = []
    for setup in ("paper", "clean"):
        s = SETUP_LABEL[setup]
        v = rep.validations[setup]
        for key in ("error", "momentum200", "momentum50", "momentum10"):
            checks.append(
                Check(
                    f"false detections, {v.duration_s:g} s free motion (validation "
                    f"trajectory), {LABEL[key]} ({s})",
                    float(v.false_detections[key]),
                    0.0 if setup == "paper" else None,
                )
            )
        for key in ("error", "momentum200", "momentum50", "momentum10"):
            m = _r(rep, setup, key)
            checks.append(
                Check(
                    f"false detections before the contact (Experiment 1), {LABEL[key]} ({s})",
                    float(m["false_before_contact"]),
                    0.0,
                )
            )
            checks.append(
                Check(
                    f"detections after the hand has left (Experiment 1, arm settling), "
                    f"{LABEL[key]} ({s})",
                    float(m["detections_after_contact"]),
                )
            )
        for key in ("error", "momentum200", "momentum50", "momentum10"):
            m = _r(rep, setup, key)
            checks.append(
                Check(
                    f"detection delay after the first touch, 15 N press, {LABEL[key]} ({s})",
                    m["detection_delay_ms"],
                    unit="ms",
                )
            )
    clean = rep.validations["clean"]
    notes = []
    bad = {k: n for k, n in clean.false_detections.items() if n}
    if bad:
        ratio = {k: max(clean.peak_ratio[k]) for k in bad}
        notes.append(
            "Clean setup: false detections on the validation trajectory "
            + ", ".join(f"{LABEL[k]} {n} (peak {ratio[k]:.2f}× threshold)" for k, n in bad.items())
            + ". The peaks come near the top speed of joint 1 (code joint 0). Without "
            "jitter the quantization error is deterministic and depends on the trajectory "
            "(a likely cause: the count rate beating with the 1 kHz sampling below the "
            "velocity loop's bandwidth), so a 1.25 margin over one trajectory does not cover "
            "another. The paper-like setup (jitter) has none; the limit is checked there."
        )
    after = {
        (setup, key): _r(rep, setup, key)["detections_after_contact"]
        for setup in ("clean", "paper")
        for key in ("error", "momentum200", "momentum50", "momentum10")
    }
    if any(after.values()):
        notes.append(
            "After the hand has left (Experiment 1): "
            + ", ".join(f"{LABEL[k]} ({SETUP_LABEL[s]}) {n}" for (s, k), n in after.items() if n)
            + " detection(s) while the arm settles back; without jitter a joint that comes "
            "to rest toggles between two counts, and the velocity pulses of those toggles "
            "reach the threshold of the fast observer."
        )
    cal = rep.calibrations["clean"]
    notes.append(
        f"Out of sample: the thresholds are calibrated on a free motion along the calibration "
        f"trajectory and on static holds at {len(cal.hold_poses)} poses away from the "
        f"experiment pose, with noise seed {cal.seed}; the false detections are counted on the "
        "validation trajectory (its own seed) and on Experiment 1's pre-contact hold (the "
        "experiments' seed, a pose the calibration never held): data the calibration never saw."
    )
    notes.append(
        "Delays: the hand's touch starts with a short impact (the hand arrives at 0.1 m/s), "
        "which a fast observer catches within milliseconds; the error residual follows the "
        "closed loop (joint-2 bandwidth 10 rad/s) and detects the press late."
    )
    return Claim(
        "detection",
        "At calibrated thresholds (docs/calibration.md) no false detection in free motion; the "
        "delay from first contact to detection is reported per residual.",
        ["fig_detection"],
        checks,
        "The paper gives no detection figures; the threshold rule (1.25 × the peak without "
        "contact, docs/calibration.md) is this package's.",
        notes,
    )
