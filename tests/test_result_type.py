"""One result type: `phri.simulate` (the core's batch loop) and `phri.sim.run` both return a
`phri.Log`, with attribute and item access, `to_dict`, and `to_pandas` / `to_polars` when the
package is installed (a `PhriError` naming it otherwise)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import phri
import pytest
from phri import _core


def _batch(steps: int = 200, **options: object) -> tuple[phri.Log, dict[str, np.ndarray]]:
    """The wrapper's Log and the binding's dict of the same closed-loop run."""
    arm = phri.PlanarArm.default()
    runs = []
    for call in (phri.simulate, _core.simulate):
        ctl = phri.Controller(arm, residual="momentum", threshold=[2.0, 1.0])
        ctl.set_reference([0.1, 0.6])
        plant = phri.Plant(arm, ctl.dt)
        plant.set_state([0.1, 0.6], [0.0, 0.0])
        runs.append(
            call(ctl, plant, steps, force=[0.0, -20.0], link=1, distance=0.3, t_on=0.05, **options)
        )
    log, raw = runs
    assert isinstance(log, phri.Log) and isinstance(raw, dict)
    return log, raw


def test_simulate_returns_a_log_of_the_bindings_signals():
    log, raw = _batch()
    assert list(log) == list(raw) == log.names
    for name, a in raw.items():
        assert np.array_equal(log[name], a) and log[name].dtype == a.dtype
        assert np.array_equal(getattr(log, name), a)
    assert len(log) == 200 == log.meta["ticks"]
    assert log.meta["dt"] == 1e-3 and log.meta["n"] == 2
    # The contact acts: the residual rises above the threshold after t_on.
    assert log.active[-1] and not log.active[:40].any()


def test_log_reads_like_the_dict_it_replaces():
    log, raw = _batch(50)
    assert set(log.keys()) == set(raw)
    assert [k for k, _ in log.items()] == list(raw)
    assert len(list(log.values())) == len(raw)
    assert "q" in log and "nothing" not in log
    assert log.get("nothing") is None and log.get("nothing", 3) == 3
    d = log.to_dict()
    assert d.keys() == raw.keys() and all(np.array_equal(d[k], raw[k]) for k in raw)
    d.pop("q")
    assert "q" in log  # a new dict: the log keeps its signals
    with pytest.raises(KeyError, match="no signal 'nothing'"):
        log["nothing"]


def test_columns_split_per_joint_signals():
    log, _ = _batch(30)
    cols = log.columns()
    assert np.array_equal(cols["q_0"], log.q[:, 0]) and np.array_equal(cols["q_1"], log.q[:, 1])
    assert np.array_equal(cols["est_force_1"], log.est_force[:, 1])
    assert np.array_equal(cols["time"], log.time)
    assert all(c.shape == (30,) for c in cols.values())
    # time, 7 (T, 2) joint signals, active, contact, link, est_force (2), 4 estimate scalars
    assert len(cols) == 1 + 7 * 2 + 3 + 2 + 4


def test_record_false_gives_an_empty_log():
    log, raw = _batch(20, record=False)
    assert len(log) == 0 and log.q.shape == (0, 2) and list(log) == list(raw)


def test_sim_run_and_simulate_return_one_type():
    from phri import sim

    log = sim.run(sim.held_contact(force=5.0, duration=0.05), progress=False)
    assert type(log) is type(_batch(5)[0]) is phri.Log is phri.io.Log
    assert np.array_equal(log.to_dict()["q_meas"], log.q_meas)


@pytest.mark.parametrize("method,package", [("to_pandas", "pandas"), ("to_polars", "polars")])
def test_dataframes_need_their_package(method, package, monkeypatch):
    log, _ = _batch(10)
    monkeypatch.setitem(sys.modules, package, None)  # as if not installed
    with pytest.raises(phri.PhriError, match=f"{method}: needs {package}") as info:
        getattr(log, method)()
    assert info.value.value == package


@pytest.mark.parametrize("method,package", [("to_pandas", "pandas"), ("to_polars", "polars")])
def test_dataframes_when_installed(method, package):
    pytest.importorskip(package)
    log, _ = _batch(10)
    frame = getattr(log, method)()
    assert frame.shape == (10, len(log.columns()))
    assert np.array_equal(np.asarray(frame["q_1"]), log.q[:, 1])


def test_import_phri_stays_light():
    code = (
        "import sys, phri; phri.Log; phri.simulate; "
        "bad = {'pymunk', 'matplotlib', 'dask', 'pandas', 'polars', 'phri.io', 'phri.sim'} "
        "& set(sys.modules); assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
