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
