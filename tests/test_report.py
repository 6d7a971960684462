"""`phri reproduce --quick --out DIR` end to end: every file is written, each PNG opens and is
not blank, the HTML is self-contained, the claims table has a row per claim and says where the
reproduction disagrees with the paper, metrics.json and the logs load."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from phri import cli, sim

pytestmark = pytest.mark.slow

FIGURE_IDS = [
    "fig05_joint1_torque",
    "fig06_joint2_torque",
    "fig07_force",
    "fig08_point",
    "fig09_moment",
    "fig10_exp2_point",
    "fig11_point_direct_adaptive",
    "fig12_moment_direct_adaptive",
    "fig13_exp2_joint_errors",
    "fig14_exp2_force",
    "fig15_exp2_moment",
    "fig_sensitivity",
    "fig_detection",
]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("reproduce") / "results"
    code = cli.main(["reproduce", "--quick", "--out", str(d)])
    assert code == 0
    return d


def test_every_file_is_written(out):
    for name in ("report.md", "report.html", "metrics.json"):
        assert (out / name).is_file(), name
    for fid in FIGURE_IDS:
        assert (out / "figures" / f"{fid}.png").is_file(), fid
    assert (out / "figures" / "animation_experiment1.gif").is_file()
    logs = sorted(p.name for p in (out / "logs").glob("*.npz"))
    assert "experiment1_clean.npz" in logs and "experiment1_paper.npz" in logs
    assert {
        f"experiment2_{s}_{r}.npz" for s in ("clean", "paper") for r in ("error", "momentum")
    } <= set(logs)


def test_pngs_open_and_are_not_blank(out):
    from PIL import Image

    for fid in FIGURE_IDS:
        with Image.open(out / "figures" / f"{fid}.png") as im:
            a = np.asarray(im.convert("L"), dtype=float)
        assert a.shape[0] > 300 and a.shape[1] > 500, fid
        # mostly white paper with a fair amount of ink (axes, curves, text)
        ink = np.mean(a < 200)
        assert 0.01 < ink < 0.6, (fid, ink)
        assert a.std() > 10, fid
    with Image.open(out / "figures" / "animation_experiment1.gif") as gif:
        assert gif.n_frames > 20


def test_html_is_self_contained(out):
    page = (out / "report.html").read_text(encoding="utf-8")
    srcs = re.findall(r'src="([^"]*)"', page)
    assert len(srcs) >= len(FIGURE_IDS)
    assert all(s.startswith("data:image/") for s in srcs)
    assert "<table>" in page and "http://" not in page.replace("http://www.w3.org", "")


def test_claims_table_has_a_row_per_claim_and_the_disagreements(out):
    md = (out / "report.md").read_text(encoding="utf-8")
    start = md.index("## Claims")
    table = [ln for ln in md[start:].splitlines() if ln.startswith("| ")][1:]  # skip header
    keys = [row.split("|")[1].strip() for row in table[:6]]
    assert keys == ["1", "2", "3", "4", "5", "detection"]
    # where this reproduction disagrees with the paper, plainly
    assert "friction offset affects every residual alike" in md
    failed = [c for c in json.loads((out / "metrics.json").read_text())["claims"] if not c["holds"]]
    if failed:
        assert "does not hold" in md
        assert "Where the acceptance limits are not met" in md
    else:
        assert "Every acceptance limit of the claims table is met." in md
        assert "does not hold" not in md
    assert "Fig. 14 RMSE" in md and "matched" in md
    assert "Sensitivity: what sensor quality buys" in md
    for label in ("ideal", "×1, tracking loop", "×4, 50 Hz low-pass", "paper-like"):
        assert label in md, label


def test_metrics_json(out):
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert [c["key"] for c in m["claims"]] == ["1", "2", "3", "4", "5", "detection"]
    assert set(m["experiment1"]) == {"ideal", "clean", "x1", "lpf50", "paper"}
    assert set(m["experiment2"]) == {
        "clean/error",
        "clean/momentum",
        "paper/error",
        "paper/momentum",
    }
    assert "report.html" in m["files"]
    for c in m["claims"]:
        for check in c["checks"]:
            assert check["holds"] in (True, False, None)


def test_logs_are_in_the_world_format(out):
    log = sim.load(out / "logs" / "experiment1_paper.npz")
    assert log.meta["phri_experiment"]["experiment"] == 1
    assert {"q_meas", "qd_meas", "tau_applied", "contact_force"} <= set(log.names)


# ================================================================ robustness, from its saved logs
#: The recomputed robustness numbers agree with metrics.json to this (relative and absolute; the
#: same float64 arithmetic on the same saved signals, so the agreement is to rounding).
RECOMPUTE_TOL = 1e-9


def _recompute_press(press, validation):
    """The robustness metrics of one case from its two saved logs, per residual, with the
    package's replay functions (residuals, detector, estimator, windows) and the metric
    definitions of the report's text written out here."""
    from phri.experiments import press_windows
    from phri.replay import detect, estimate_contact, replay_residuals, residual_specs

    pe, pm = press.meta["phri_experiment"], press.meta["phri_robustness"]
    arm = sim.Scenario.from_dict(press.meta["scenario"]).robot.build()
    dt = float(press.meta["dt"])
    specs = [s for s in residual_specs(tuple(pe["observer_gains"])) if s.key in pm["residuals"]]
    res = replay_residuals(arm, press, specs)
    w = press_windows(press, settle=pm["windows"]["settle_s"], final=pm["windows"]["end_s"])
    hold = w.hold
    link = int(press.meta["hand"]["link"])
    theta = np.cumsum(press.q_true, axis=1)[hold, link]
    normal = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
    f = press.contact_force[hold]
    peak = np.max(np.linalg.norm(f, axis=1))
    d_meas = np.where(press.contact_link >= 0, press.contact_distance, np.nan)
    conv = slice(w.onset + round(pm["windows"]["point_from_touch_s"] / dt), w.hold_end)

    vm = validation.meta["phri_robustness"]
    vspecs = [s for s in residual_specs(tuple(vm["observer_gains"])) if s.key in vm["residuals"]]
    varm = sim.Scenario.from_dict(validation.meta["scenario"]).robot.build()
    vres = replay_residuals(varm, validation, vspecs)
    skip = round(vm["startup_s"] / float(validation.meta["dt"]))
    hours = (vm["duration_s"] - vm["startup_s"]) / 3600.0

    out = {}
    for s in specs:
        det = detect(res[s.key], np.asarray(pe["thresholds"][s.key]))
        first = det.first_after(w.onset)
        false = (
            detect(
                vres[s.key], np.asarray(vm["thresholds"][s.key]), np.asarray(vm["release"][s.key])
            ).count(skip)
            / hours
        )
        m = {"false_alarms_per_hour": false}
        m["detection_delay_ms"] = None if first is None else 1000.0 * (first - w.onset) * dt
        if first is not None:
            track = {
                law: estimate_contact(
                    arm,
                    press.q_meas,
                    res[s.key],
                    det.link,
                    method="adaptive",
                    gain=pe["estimator_gain"],
                    dt=dt,
                    min_force=pe["min_force"],
                    law=law,
                )
                for law in ("ratio", "normalised")
            }
            e = track["ratio"].force[hold] - f
            m["force_vector_error_pct"] = 100 * np.sqrt(np.mean(np.sum(e**2, axis=1))) / peak
            m["force_normal_error_pct"] = (
                100 * np.sqrt(np.mean(np.sum(e * normal, axis=1) ** 2)) / peak
            )
            m["force_error_pct"] = m[f"force_{pm['force_compared']}_error_pct"]
            off = track["normalised"].distance - d_meas
            m["point_max_cm"] = 100 * np.max(np.abs(off[conv]))
        out[s.key] = m
    return out


def test_robustness_logs_are_saved_small_and_complete(out):
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    for setup, res in m["robustness"].items():
        stems = {r["press_log"] for r in res["rows"]} | {r["validation_log"] for r in res["rows"]}
        for stem in stems:
            path = out / "logs" / "robustness" / setup / f"{stem}.npz"
            assert f"logs/robustness/{setup}/{stem}.npz" in m["files"]
            log = sim.load(path)
            meta = log.meta["phri_robustness"]
            assert meta["role"] == ("press" if stem.startswith("press") else "validation")
            assert {"nominal_arm", "true_arm", "mismatch", "residuals"} <= set(meta)
            # The true arm is the nominal one scaled by the mismatch.
            factor = meta["case"]["mismatch"]
            np.testing.assert_allclose(
                meta["true_arm"]["masses"], np.multiply(meta["nominal_arm"]["masses"], factor)
            )
            # The error residual follows from the saved signals and the nominal model:
            # M(q) K_P (q − q_ref), q measured (checked every 50th tick).
            sc = sim.Scenario.from_dict(log.meta["scenario"])
            arm, kp = sc.robot.build(), np.asarray(sc.controller.kp)
            for k in range(0, len(log), 50):
                q = log.q_meas[k]
                r = np.asarray(arm.mass_matrix(q)) @ (kp * (q - log.q_ref[k]))
                np.testing.assert_allclose(r, log.r_error[k], rtol=0, atol=1e-9)
            for name in log.names:
                if log[name].dtype.kind == "f":
                    assert log[name].dtype == np.float64, (path, name)
            # Quick mode: 10 s of validation and ~7–9 s presses, a few hundred kB to ~1 MB.
            assert path.stat().st_size < 1.5e6, (path, path.stat().st_size)


def test_robustness_table_recomputes_from_the_saved_logs(out, worst):
    """Every number of the robustness table (delay, false alarms per hour, force error, point
    error) recomputed from the saved logs alone agrees with metrics.json."""
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    checked = 0
    for setup, res in m["robustness"].items():
        logs = out / "logs" / "robustness" / setup
        cache = {}
        for row in res["rows"]:
            key = (row["press_log"], row["validation_log"])
            if key not in cache:
                cache[key] = _recompute_press(
                    sim.load(logs / f"{key[0]}.npz"), sim.load(logs / f"{key[1]}.npz")
                )
            got = cache[key][row["residual"]]
            for metric, value in got.items():
                want = row[metric]
                if value is None or want is None:
                    assert value is want is None, (setup, row["case"], metric, value, want)
                    continue
                worst(f"robustness recompute |Δ| {metric}", abs(value - want))
                assert value == pytest.approx(want, rel=RECOMPUTE_TOL, abs=RECOMPUTE_TOL), (
                    setup,
                    row["case"],
                    row["residual"],
                    metric,
                )
                checked += 1
    assert checked > 100


def test_report_package_loads_figure_modules_on_first_use():
    """`phri.report`'s text helpers (what `phri sweep` prints) import no matplotlib; a figure
    function loads its module when first used, and the names are the functions (not the
    submodule of the same name)."""
    import subprocess
    import sys

    code = (
        "import sys; from phri import report; "
        "print(report.fmt(1.5), 'matplotlib' in sys.modules); "
        "print(callable(report.log_figures), report.log_figures.__name__, "
        "'matplotlib' in sys.modules, 'write_report' in dir(report))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["1.5", "False", "True", "log_figures", "True", "True"], (
        out.stdout + out.stderr
    )
    from phri import report

    with pytest.raises(AttributeError, match="no_such_name"):
        report.no_such_name  # noqa: B018
