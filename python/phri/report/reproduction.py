"""The reproduction report: `report.md`, a self-contained `report.html` (figures embedded as
base64), `metrics.json`, the figures and the raw `.npz` logs, written from a
`phri.experiments.Reproduction`.

Layout of the output directory::

    report.md  report.html  metrics.json
    figures/   fig05_joint1_torque.png … fig15_exp2_moment.png, fig_sensitivity.png,
               fig_detection.png, animation_experiment1.gif
    logs/      experiment1_<setup>.npz, experiment2_<setup>_<residual>.npz (phri.sim format;
               `phri plot LOG.npz` redraws a log's figures)
    logs/robustness/<setup>/  press_<case>.npz and validation_<arm>_<mismatch>.npz: every
               robustness run, with the signals its metrics are computed from
               (`phri.experiments.robustness.analyse_robustness_case` recomputes the rows)

The report is built once as a list of blocks (headings, paragraphs, tables, images) and
rendered to both Markdown and HTML, so the two cannot disagree.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import tempfile
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from phri import PhriError
from phri._files import write_text
from phri._parallel import JobPool

from .document import (
    Block,
    Bullets,
    Heading,
    Image,
    Paragraph,
    Table,
    render_html,
    render_markdown,
)
from .experiment_figures import figure_jobs, result_figures
from .text import fmt

if TYPE_CHECKING:  # pragma: no cover
    from phri._log import Log
    from phri.experiments import (
        Check,
        Claim,
        Experiment1Result,
        Experiment2Result,
        Reproduction,
    )

__all__ = ["ensure_writable", "report_blocks", "write_experiment", "write_report"]


# ========================================================================================= blocks


# ====================================================================================== formatting


def _check_text(c: Check) -> str:
    unit = f" {c.unit}" if c.unit else ""
    limit = "" if c.limit is None else f" (limit {c.op} {fmt(c.limit)})"
    mark = {True: " ✓", False: " ✗", None: ""}[c.holds]
    return f"{c.name}: {fmt(c.value)}{unit}{limit}{mark}"


def _verdict(claim: Claim) -> str:
    limited = [c for c in claim.checks if c.holds is not None]
    ok = sum(1 for c in limited if c.holds)
    if claim.holds:
        return f"✓ holds ({ok} of {len(limited)} checks)"
    return f"✗ **does not hold** ({ok} of {len(limited)} checks)"


def claims_table(claims: Sequence[Claim]) -> list[Block]:
    """The claims table: one line per claim (its verdict and the decisive number against its
    limit, `Claim.decisive`), the detail being each claim's own section."""
    from phri.experiments import FIGURES

    rows = []
    for c in claims:
        decisive = c.decisive
        rows.append(
            [
                c.key,
                c.statement,
                _verdict(c),
                "—" if decisive is None else _check_text(decisive),
                ", ".join(FIGURES.get(f, (f,))[0] for f in c.figures),
            ]
        )
    return [
        Heading("Claims", 2),
        Paragraph(
            "One line per claim of the paper: its verdict (✓ holds when every number checked "
            "against an acceptance limit is within it, ✗ does not) and the decisive number — "
            "the one furthest over its limit when the claim fails, else the one closest to its "
            "limit. Every check of a claim, the numbers only reported, how they compare with "
            "the paper and the figures are in the claim's section below and in metrics.json."
        ),
        Table(["#", "claim", "verdict", "decisive number (limit)", "figures"], rows),
    ]


# ===================================================================================== the report
def report_blocks(rep: Reproduction, figures: dict[str, Path], out: Path) -> list[Block]:
    """The report as blocks; `figures` maps figure ids to files under `out`."""
    from phri import __version__
    from phri.experiments import FIGURES

    def rel(fid: str) -> str | None:
        p = figures.get(fid)
        return None if p is None else os.path.relpath(p, out)

    from phri import Controller, PlanarArm
    from phri._core import PAPER_TORQUE_LIMIT
    from phri.sim import SensorConfig

    settings = Controller(PlanarArm.default()).settings
    blocks: list[Block] = [
        Heading(
            "phri — reproduction of “Contact Estimation in Robot Interaction” "
            "(D'Ippolito, Alonge, Cucco, 2014)",
            1,
        ),
        Paragraph(
            "Both experiments of the paper (§5) rerun in phri's simulated world (pymunk arm, "
            "scripted hand, quantized encoder, joint friction), on the default robot (two links, "
            "0.5 m and 0.4 m, 8 kg and 3 kg) with the paper's gains "
            f"(K_P = {_slashed(settings['kp'])} s⁻², K_D = {_slashed(settings['kd'])} s⁻¹), "
            f"torque limits ({_slashed(PAPER_TORQUE_LIMIT)} N·m) and encoder "
            f"({SensorConfig.encoder_ppr:,} ppr). The estimators see only the sensors; the force "
            "sensor is ground truth. Joints and links are numbered as in the paper (1, 2) in the "
            "text and figures; the code counts from 0."
        ),
        Bullets(
            [
                f"generated {_dt.datetime.now().isoformat(timespec='seconds')} by "
                f"`phri reproduce{' --quick' if rep.quick else ''}` (phri {__version__}); "
                f"simulation and analysis {rep.timing.get('total', float('nan')):.1f} s wall time",
                "clean: no joint friction, ×4 decoding, 50 Hz tracking-loop velocity, no jitter",
                "paper-like: LuGre friction with stiction + 0.5 count of encoder jitter, "
                "otherwise as clean",
                "residuals: error-based M K_P (q − q_d) (paper eq. 7, K_P term only), momentum "
                "observer at K_I = 200 s⁻¹ (the paper's), K_I = 50 s⁻¹ and K_I = 10 s⁻¹ (matched "
                "to the error residual's closed-loop bandwidth)",
                "Experiment 1: 15 N press near the tip of link 2 (0.30 m of 0.40 m), 2.5 s hold, "
                "no reaction; Experiment 2: 10 N press, 8 s hold, reaction strategy with "
                + ", ".join(
                    f"K_C = {fmt(r.kc)} ({r.residual} residual"
                    + (
                        f", reaction filter {fmt(r.metrics['reaction_filter'])} s⁻¹)"
                        if r.residual == "momentum" and r.metrics["reaction_filter"] > 0
                        else ")"
                    )
                    for k, r in rep.experiment2.items()
                    if k.startswith("clean/")
                ),
                "contact point: the adaptive point with the paper's ratio law (eq. 23) and with "
                "the normalised law (docs/contact-estimation.md), which the claims table "
                "recommends and judges claim 3 on",
            ]
            + (
                ["**quick mode**: shorter calibration and validation runs (10 s instead of 60 s)"]
                if rep.quick
                else []
            )
        ),
    ]
    blocks += claims_table(rep.claims)
    failed = [(c, x) for c in rep.claims for x in c.failed]
    if not failed:
        blocks.append(Paragraph("Every acceptance limit of the claims table is met."))
    else:
        blocks.append(Heading("Where the acceptance limits are not met", 3))
        blocks.append(
            Bullets(
                [f"claim {c.key}: {_check_text(x)}" for c, x in failed]
                + [n for c in rep.claims if not c.holds for n in c.notes]
            )
        )

    for c in rep.claims:
        blocks.append(Heading(f"Claim {c.key}: {c.statement}", 3))
        decisive = c.decisive
        blocks.append(
            Paragraph(
                f"**Verdict:** {_verdict(c)}"
                + ("" if decisive is None else f"; decisive: {_check_text(decisive)}")
                + "."
            )
        )
        blocks.append(
            Table(
                ["measured", "value", "limit", "holds"],
                [
                    [
                        x.name,
                        f"{fmt(x.value)} {x.unit}".strip(),
                        "—" if x.limit is None else f"{x.op} {fmt(x.limit)}",
                        {True: "✓", False: "✗", None: "reported"}[x.holds],
                    ]
                    for x in c.checks
                ],
            )
        )
        if c.paper_note:
            blocks.append(Paragraph(f"**vs the paper.** {c.paper_note}"))
        if c.notes:
            blocks.append(Bullets(c.notes))
        for fid in c.figures:
            path = rel(fid)
            if path is not None:
                number, what = FIGURES.get(fid, ("", fid))
                blocks.append(Image(path, f"{number}: {what}"))

    blocks += _experiment2_section(rep)
    blocks += _sensitivity_section(rep, rel("fig_sensitivity"))
    blocks += _robustness_section(rep, rel("fig_robustness"))
    blocks += _thresholds_section(rep)
    if "animation_experiment1" in figures:
        blocks.append(Heading("Animation", 2))
        blocks.append(
            Image(
                os.path.relpath(figures["animation_experiment1"], out),
                "Experiment 1, paper-like: arm, hand, true contact point and force (black, "
                "dashed) and the adaptive estimate from the error residual",
            )
        )
    blocks += _method_section(rep)
    return blocks


def _slashed(values) -> str:
    """Per-joint values as the report writes them: 500/100."""
    return "/".join(f"{v:g}" for v in values)


def _experiment2_section(rep: Reproduction) -> list[Block]:
    rows = []
    for key, r in rep.experiment2.items():
        m = r.metrics
        rows.append(
            [
                key,
                fmt(m["kc"]),
                fmt(m["force_n"]) + " ± " + fmt(m["force_std_n"], 2),
                fmt(m["deflection_rad"]),
                fmt(m["predicted_rad"]),
                fmt(m["ratio_pct"]),
                fmt(m["ratio_incl_friction_pct"]),
                fmt(m["yield_cos"], 4),
                fmt(m["return_time_s"]),
                fmt(m["final_offset_mrad"]),
                str(m["detections"]),
                fmt(m["force_rmse_reaction_pct"]) + " / " + fmt(m["force_corr_reaction"], 3),
            ]
        )
    return [
        Heading("Experiment 2 in numbers", 2),
        Paragraph(
            "Deflection q − q_d (rad, joints 1 / 2) at the end of the hold (100 ms mean) against "
            "the assigned (M K_P)⁻¹ (I + M K_C) J_cᵀF; the same with the joint friction torque "
            "added to J_cᵀF (what a residual sees at rest); the cosine between the contact "
            "point's displacement and the force; the time from the end of the contact until "
            "every joint stays within 1 mrad of q_d; the offset at the end of the run; the "
            "number of detections (more than one: the reaction toggled); and, paper Fig. 14, the "
            "RMS error (% of the hold's peak) and correlation of the estimated |F| against the "
            "force sensor's, over every tick in contact with the reaction engaged, on the "
            "estimate the controller reports (the momentum residual low-passed by the reaction "
            "filter, which the momentum reaction acts on; the error-based estimate with the "
            "damping force, while the error-based reaction acts on the solved estimate without "
            "it: see the claims table for that one and for each estimate's lag)."
        ),
        Table(
            [
                "run",
                "K_C",
                "|F| in hold (N)",
                "deflection (rad)",
                "assigned (rad)",
                "ratio (%)",
                "ratio incl. friction (%)",
                "yield cos",
                "return (s)",
                "final offset (mrad)",
                "detections",
                "Fig. 14 RMSE (%) / corr",
            ],
            rows,
        ),
    ]


def _sensitivity_section(rep: Reproduction, fig: str | None) -> list[Block]:
    rows = []
    for r in rep.sensitivity:
        det = r["detected"]
        rows.append(
            [
                r["setup_label"],
                r["residual_label"],
                fmt(r["hold_std_nm"]),
                fmt(r["std_ratio_error"]) if r["residual"] != "error" else "1",
                fmt(r["corr_with_error"]) if r["residual"] != "error" else "1",
                fmt(r["force_rmse_pct"]) if det else "not detected",
                fmt(r["point_end_offset_cm"]) if det else "—",
                fmt(r["point_max_offset_cm"]) if det else "—",
                fmt(r["moment_end_pct"]) if det else "—",
                fmt(r["detection_delay_ms"]),
            ]
        )
    out: list[Block] = [
        Heading("Sensitivity: what sensor quality buys", 2),
        Paragraph(
            "Experiment 1 (15 N) per sensor set, each with its own calibrated thresholds: hold "
            "std (N·m, joints 1 / 2), hold-std ratio error / this residual, correlation with the "
            "error residual over the contact, force RMSE over the hold (% of the peak), adaptive "
            "point − sensor at the end of the hold and its max from 1 s after the touch (cm), "
            "moment at the adaptive point at the end (% of |F|·l) and the detection delay (ms). "
            "A residual whose threshold is above the contact torque never detects the press and "
            "gives no estimate."
        ),
        Table(
            [
                "sensors",
                "residual",
                "hold std (N·m)",
                "std ratio err/this",
                "corr with err",
                "force RMSE (%)",
                "point end (cm)",
                "point max (cm)",
                "moment (%)",
                "delay (ms)",
            ],
            rows,
        ),
    ]
    if fig is not None:
        out.append(Image(fig, "Sensitivity of the claims 1–4 figures to the sensors and K_I"))
    return out


def _robustness_section(rep: Reproduction, fig: str | None) -> list[Block]:
    from phri.experiments.robustness import BREAK_FORCE_RMSE_PCT, BREAK_POINT_CM

    if not rep.robustness:
        return []
    out: list[Block] = [
        Heading("Robustness: where the world breaks the estimators' assumptions", 2),
        Paragraph(
            "The Experiment 1 press (15 N, no reaction) with the thresholds calibrated on the "
            "nominal model, in worlds the calibration never saw: the simulated arm's masses, "
            "inertias and centres of mass all scaled by 1 + m while the controller keeps the "
            "nominal model, and a hand with surface friction μ sliding 6 cm along the link "
            "during the hold (a moving contact; while it slides the tangential force reaches "
            "μ × the normal force, which the two-link estimator's normal-force premise leaves "
            "out). The 3-link cases press the last link of a 3-link arm (0.5, 0.4, 0.3 m; its "
            "own calibrated thresholds): k = 2, the general least squares of eq. 17 estimates "
            "the full force vector, tangential part included. The 'identified' cases are the "
            "same mismatched worlds handled as a user would "
            "(phri.experiments.robustness.identified_controller): the model and the joint "
            "friction identified from 10 s of free motion on the mismatched arm (an exciting "
            "Fourier trajectory, phri.identify), put in the controller, and every threshold "
            "recalibrated on that arm with the same runs as the nominal calibration; without "
            "that step the mismatch rows show the failure."
        ),
        Bullets(
            [
                "delay: first detection after the first tick the force sensor reports a touch "
                "(ms);",
                "false alarms / h: detections in the validation free motion of the same "
                "perturbed world (no hand; the controller's nominal model; noise seed of its "
                "own) after its first 0.5 s, per hour of the counted time;",
                "force error: the adaptive estimate of the force (the same for both laws) against "
                "the force sensor's, "
                "RMS over the steady hold (from 0.5 s after the hand reaches its hold force to "
                "the end of the hold), in % of the peak measured |F| there. Compared (column "
                "'compared'): the base-frame vector F̂ − F where the estimator estimates the full "
                "vector (k ≥ 2: the 3-link arm's last link); only the component along the link "
                "normal y_k where it estimates the normal force (k = 1: link 2 of the two-link "
                "arm). 'vector error' is the base-frame vector error in every case: on the "
                "two-link arm it includes the tangential force the estimator cannot see;",
                "point max: the normalised-law adaptive point against the force sensor's point "
                "(distance along the link), max |error| from 1 s after the touch to the end of "
                "the hold (cm); the paper's law beside it;",
                f"a method breaks in a case when it raises a false alarm, never detects, or its "
                f"force error exceeds {fmt(BREAK_FORCE_RMSE_PCT)} % or its point error "
                f"{fmt(BREAK_POINT_CM)} cm;",
                "every run is saved under logs/robustness/<setup>/ (press_<case>.npz, "
                "validation_<arm>_<mismatch>.npz, float64, undecimated, with the thresholds, "
                "release levels, gains, windows, the mismatch and the nominal and true arm "
                "parameters in the metadata); the rows are recomputed from them alone.",
            ]
        ),
    ]
    for setup, res in rep.robustness.items():
        rows = [
            [
                r["label"],
                r["residual"],
                fmt(r["detection_delay_ms"]),
                fmt(r["false_alarms_per_hour"]),
                fmt(r["force_error_pct"]),
                r["force_compared"],
                fmt(r["force_vector_error_pct"]),
                fmt(r["point_max_cm"]),
                fmt(r["point_paper_law_max_cm"]),
                fmt(r["tangential_ratio"], 2),
                "✗ " + ", ".join(r["reasons"]) if r["breaks"] else "✓",
            ]
            for r in res.rows
        ]
        out.append(Heading({"clean": "clean", "paper": "paper-like"}.get(setup, setup), 3))
        out.append(
            Table(
                [
                    "case",
                    "residual",
                    "delay (ms)",
                    "false alarms / h",
                    "force error (%)",
                    "compared",
                    "vector error (%)",
                    "point max (cm)",
                    "paper's law (cm)",
                    "max F_t/F_n",
                    "holds",
                ],
                rows,
            )
        )
        if res.identifications:
            out.append(
                Table(
                    [
                        "identified case",
                        "diag / G identified",
                        "true",
                        "viscous (N·m·s/rad)",
                        "Coulomb (N·m)",
                        "condition",
                        "error thresholds (N·m)",
                    ],
                    [
                        [
                            slug.removeprefix("press_"),
                            fmt(list(v["identified"].values()), 4),
                            fmt(list(v["true"].values()), 4),
                            fmt(v["viscous"], 3),
                            fmt(v["coulomb"], 3),
                            fmt(v["condition_number"], 3),
                            fmt(v["thresholds"]["error"], 3),
                        ]
                        for slug, v in res.identifications.items()
                    ],
                )
            )
        out.append(
            Bullets(
                [
                    f"{family}, {key}: "
                    + ("holds in every case" if first is None else f"breaks first at {first}")
                    + (
                        " — already in the nominal world"
                        if first is not None and first.startswith("+0%")
                        else ""
                    )
                    for family, per in res.breaks.items()
                    for key, first in per.items()
                ]
            )
        )
    if fig is not None:
        out.append(Image(fig, "Robustness per residual: mismatch and sliding hand"))
    return out


def _thresholds_section(rep: Reproduction) -> list[Block]:
    rows = []
    for name, cal in rep.calibrations.items():
        for key, thr in cal.thresholds.items():
            rows.append(
                [
                    name,
                    key,
                    fmt(thr.tolist()),
                    "hold" if cal.set_by_hold[key].any() else "free motion",
                ]
            )
    return [
        Heading("Calibrated detection thresholds", 2),
        Paragraph(
            "1.25 × the largest |residual| per joint (N·m, joints 1 / 2) over a "
            f"{fmt(next(iter(rep.calibrations.values())).duration_s)} s free-motion run "
            "(sinusoids, peak speeds 2.5 and 3.5 rad/s) and static holds at four poses away from "
            "the experiment pose, on a noise seed of their own (docs/calibration.md: false "
            "alarms are judged only on data the calibration never saw), leaving out the first "
            "0.5 s of each run; release at half the threshold."
        ),
        Table(["setup", "residual", "threshold (N·m)", "set by"], rows),
    ]


def _method_section(rep: Reproduction) -> list[Block]:
    return [
        Heading("How the numbers are measured", 2),
        Bullets(
            [
                "Experiment 1 uses ONE world run per setup for every residual: without a "
                "reaction the computed-torque law uses no residual, so the momentum observers "
                "are replayed offline (phri.replay_observer) over the logged measured q, qd and "
                "the applied torque. The replay at K_I = 200 equals the controller's own "
                "observer in the same run bit for bit (checked by the tests). Detection "
                "(phri.CollisionDetector) and contact estimation (phri.ContactEstimator, "
                "adaptive and direct, k_a = 10 s⁻¹, F_min = 0.5 N) are re-run offline on each "
                "residual, as the controller runs them: only while a collision is detected, "
                "the adaptive point restarting mid-link at each new detection.",
                "Experiment 2 needs one run per reacting residual (the residual drives the "
                "reaction). The hand's line is normal to link 2 at the mid-deflection pose.",
                "Claim 1's matched row: the K_I = 10 observer has the error residual's "
                "bandwidth (K_P/(s² + K_D s + K_P), ~10 rad/s), so the two compare as "
                "estimators; 'std of r − J_cᵀF' is the accuracy against the measured contact "
                "torque, over the steady hold.",
                "Windows: the steady hold is the hand's hold phase from 0.5 s after its start; "
                "'end of hold' is its last 100 ms; the contact runs from the first to the last "
                "tick the force sensor reports a touch. Force errors of Experiment 1 compare |F̂| "
                "with the sensor's |F| and are in % of the peak |F| over the steady hold (the "
                "robustness table compares the vector or the normal component: see its "
                "section); moments are in % of |F|·l with l = 0.40 m (link 2).",
                "Error-residual reaction: the solved estimate (I + M K_C)⁻¹ M K_P (q − q_d) "
                "starts near the raw residual divided by 1 + K_C λ_max(M) (the arm has not "
                "yielded yet), so phri.Controller tests the release on the raw residual until "
                "the solved estimate has risen above release, and after a release re-arms "
                "detection once the raw residual is below it: one press, one detection.",
                "False detections are counted on a second free-motion run (other frequencies, "
                "phases and jitter seed) after its first 0.5 s, and in Experiment 1 before the "
                "first touch.",
            ]
        ),
    ]


# ===================================================================================== renderers


# ======================================================================================== writing
def ensure_writable(out: str | os.PathLike) -> Path:
    """Creates `out` (and parents) and checks a file can be written in it; raises PhriError
    with one clear line otherwise. Returns the path."""
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise PhriError(f"{p}: --out must be a directory, and this is a file")
    try:
        p.mkdir(parents=True, exist_ok=True)
        # An anonymous temporary file: no name a user's file could have is touched.
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as exc:
        raise PhriError(f"{p}: cannot write there ({exc.strerror or exc})") from exc
    return p


def _save(name: str, log: Log, path: Path) -> dict[str, Path]:
    return {name: log.save(path)}


def _log_jobs(rep: Reproduction, logs_dir: Path) -> dict[str, Callable[[], dict[str, Path]]]:
    """Every log of `rep` as a job writing its ``.npz`` under `logs_dir` (the directories are
    made here) and returning {name: path}."""
    jobs: dict[str, Callable[[], dict[str, Path]]] = {}

    def add(name: str, log: Log, path: Path) -> None:
        jobs[name] = partial(_save, name, log, path)

    for name, r in rep.experiment1.items():
        add(f"log experiment1 {name}", r.log, logs_dir / f"experiment1_{name}.npz")
    for key, r in rep.experiment2.items():
        setup, residual = key.split("/")
        add(f"log experiment2 {key}", r.log, logs_dir / f"experiment2_{setup}_{residual}.npz")
    for setup, res in rep.robustness.items():
        robust_dir = logs_dir / "robustness" / setup
        robust_dir.mkdir(parents=True, exist_ok=True)
        for stem, log in res.logs.items():
            add(f"log robustness {setup} {stem}", log, robust_dir / f"{stem}.npz")
    return jobs


def write_report(
    rep: Reproduction,
    out: str | os.PathLike,
    *,
    animation: bool = True,
    progress: Callable[[str], None] | None = None,
    workers: int = 1,
    pool: JobPool | None = None,
) -> dict[str, Path]:
    """Writes everything of `rep` into `out` (see the module docstring). `progress(stage)` is
    called before each stage. The figures (`figure_jobs`) and the logs are written as the
    jobs of one queue, by this process and, with ``workers > 1``, the workers of a pool
    (`phri._parallel.JobPool.run` with ``share``: the workers take the figures from the front,
    this process the logs, which it need not send anywhere, from the back); `pool`, when
    given, is used instead of starting one, e.g. the pool that ran
    `phri.experiments.reproduce`. The files are the same either way. Returns {name: path} of
    every file written."""

    base = ensure_writable(out)
    figs_dir = base / "figures"
    logs_dir = base / "logs"
    logs_dir.mkdir(exist_ok=True)
    figs_dir.mkdir(exist_ok=True)

    def stage(name: str) -> None:
        if progress is not None:
            progress(name)

    stage("logs")
    logs = _log_jobs(rep, logs_dir)
    stage("figures")
    with JobPool.given_or_new(pool, workers, preload=("phri.report",)) as jobs:
        done = jobs.run({**figure_jobs(rep, figs_dir, animation=animation), **logs}, share=True)
    written: dict[str, Path] = {}
    figures: dict[str, Path] = {}
    for name, part in done.items():
        (written if name in logs else figures).update(part)
    written.update(figures)
    stage("report")
    blocks = report_blocks(rep, figures, base)
    md = base / "report.md"
    write_text(md, render_markdown(blocks))
    page = base / "report.html"
    write_text(page, render_html(blocks, base))
    metrics = rep.metrics()
    metrics["files"] = [
        *sorted(os.path.relpath(p, base) for p in written.values()),
        "report.md",
        "report.html",
        "metrics.json",
    ]
    mj = base / "metrics.json"
    write_text(mj, json.dumps(metrics, indent=1, allow_nan=False) + "\n")
    written.update({"report.md": md, "report.html": page, "metrics.json": mj})
    return written


def write_experiment(
    result: Experiment1Result | Experiment2Result, out: str | os.PathLike
) -> dict[str, Path]:
    """Writes one experiment's log (``experiment1_<setup>.npz`` or
    ``experiment2_<setup>_<residual>.npz``), its paper figures and ``metrics.json`` into
    `out`. Returns {"log": path, figure id: path, ..., "metrics.json": path}."""
    from phri.experiments import Experiment1Result
    from phri.io import jsonable

    base = ensure_writable(out)
    setup = result.setup.name
    if isinstance(result, Experiment1Result):
        stem, name = f"experiment1_{setup}", setup
    else:
        stem, name = f"experiment2_{setup}_{result.residual}", f"{setup}/{result.residual}"
    written: dict[str, Path] = {"log": result.log.save(base / f"{stem}.npz")}
    written.update(result_figures(result, base, name=name))
    metrics = base / "metrics.json"
    write_text(metrics, json.dumps(jsonable(result.metrics), indent=1) + "\n")
    written["metrics.json"] = metrics
    return written
