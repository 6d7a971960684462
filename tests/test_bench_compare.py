"""Smoke test of the benchmark harness (``python -m benches.compare``): with tiny sizes it
completes, and every implementation agrees with phri. No timing is asserted."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # `benches` is a package at the repository root
    sys.path.insert(0, str(ROOT))

from benches.compare import general, harness  # noqa: E402
from benches.compare.scenario import make_scenario, reference_rows  # noqa: E402

TINY = harness.Settings(
    quick=True,
    replay_steps=120,
    repeats=1,
    batch_steps=200,
    scaling_repeats=1,
    scaling_steps=120,
    world_duration=0.05,
    world_repeats=1,
    sizes=(2, 3, 7),
)


def test_cycle_section_checks_every_implementation():
    out = harness.cycle_section(TINY, log=lambda _: None)
    names = {r["name"] for r in out["rows"]}
    assert "plain Python floats" in names and "NumPy" in names
    assert any(n.startswith("phri per call") for n in names)
    assert any(n.startswith("phri batch") for n in names)
    if importlib.util.find_spec("numba") is not None:
        assert any(n.startswith("numba") for n in names)
    for name, err in out["checks"].items():
        assert err <= harness.TOLERANCE, name
    assert all(np.isfinite(r["ns"]) and r["ns"] > 0 for r in out["rows"])


@pytest.mark.parametrize("n", [3, 7])
def test_general_numpy_cycle_agrees_with_phri(n):
    sc = make_scenario(n, steps=150)
    impls = [harness.PerCall("NumPy", *_numpy_parts(general.NumpyCycle(sc.params), sc))]
    if general.pinocchio_available():
        impls.append(harness.pinocchio_per_call(sc))
    for impl in impls:
        harness.check_rows(impl.name, impl.replay(), reference_rows(sc.log))


def _numpy_parts(impl, sc):
    q, qd = sc.states()
    args = [(q[k].copy(), qd[k].copy()) for k in range(len(q))]
    return impl.step, args, lambda: impl.reset(q[0], qd[0]), impl.outputs


def test_check_rows_catches_a_disagreement():
    sc = make_scenario(2, steps=50)
    ref = reference_rows(sc.log)
    bad = ref.copy()
    bad[20, 0] += 1e-6
    with pytest.raises(AssertionError, match="tick 20, column 0"):
        harness.check_rows("perturbed", bad, ref)


def test_fit_exponent():
    ns = [2, 3, 7, 20, 50]
    assert harness.fit_exponent(ns, [5.0 * n**2 for n in ns]) == pytest.approx(2.0)


def test_cli_completes_and_writes_json(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(harness.Settings, "make", classmethod(lambda cls, quick: TINY))
    path = tmp_path / "bench.json"
    assert harness.main(["--quick", "--json", str(path)]) == 0
    text = capsys.readouterr().out
    assert "| implementation |" in text and "exponent" in text
    data = json.loads(path.read_text())
    assert set(data) >= {"machine", "cycle", "scaling", "world", "command"}
    assert data["scaling"]["sizes"] == list(TINY.sizes)
    assert dataclasses.asdict(TINY)["sizes"] == (2, 3, 7)


def test_pair_times_the_batch_loops_side_by_side(capsys):
    from benches.compare import pair

    ns = pair.run(repeats=1, steps=200)
    simulate = "phri batch: simulate(record=False)"
    assert {simulate, f"{simulate}, Euler plant"} <= set(ns)
    assert all(np.isfinite(t) and t > 0 for t in ns.values())
    assert pair.main(["--repeats", "1", "--steps", "200"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in ns)
    assert "simulate RK4 / numba closed loop RK4" in out
    assert "simulate Euler / C closed loop Euler" in out
