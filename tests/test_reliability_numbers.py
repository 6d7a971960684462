"""Numbers that are finite but too large for what they feed: an observer period beyond the
K_I·dt < 2 bound, a plant step whose state overflows, settings of a reaction that is not the
one chosen, a spring constant whose unit conversion overflows, a log whose arrays do not fit in
memory. Each is refused with the class and the name of the culprit; a refused call changes
nothing."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import phri
import pytest

A = phri.PlanarArm.default()


def raises(cls: type[BaseException], call, *words: str) -> str:
    with pytest.raises(BaseException) as info:
        call()
    assert type(info.value) is cls, f"{type(info.value).__name__}: {info.value}"
    message = str(info.value)
    for w in words:
        assert w in message, message
    return message


# ----------------------------------------------------------------- the observer's own period
@pytest.mark.parametrize("dt", [0.01, 0.02, 0.051, 1.0, 1e308])
def test_an_update_period_beyond_the_bound_is_refused_naming_dt(dt):
    obs = phri.MomentumObserver(A, 200.0)
    obs.reset([0.1, 0.2], [0.0, 0.0])
    r0 = obs.update([0.1, 0.2], [0.0, 0.0], [1.0, -1.0])
    message = raises(
        phri.PhriError, lambda: obs.update([0.1, 0.2], [0.0, 0.0], [1.0, -1.0], dt=dt), "dt"
    )
    assert message.startswith("dt:") and "K_I·dt" in message and "tau" not in message
    # refused: nothing changed, the next good update continues from the same state
    again = phri.MomentumObserver(A, 200.0)
    again.reset([0.1, 0.2], [0.0, 0.0])
    again.update([0.1, 0.2], [0.0, 0.0], [1.0, -1.0])
    assert np.array_equal(r0, again.residual)
    assert np.array_equal(
        obs.update([0.1, 0.2], [0.0, 0.0], [1.0, -1.0]),
        again.update([0.1, 0.2], [0.0, 0.0], [1.0, -1.0]),
    )


def test_a_hundred_long_updates_can_no_longer_diverge():
    obs = phri.MomentumObserver(A, 200.0)
    obs.reset([0.0, 0.0], [0.0, 0.0])
    refused = 0
    for _ in range(100):
        try:
            r = obs.update([0.1, 0.2], [0.0, 0.0], [1.0, -1.0], dt=0.02)
        except phri.PhriError:
            refused += 1
        else:
            assert np.all(np.abs(r) < 1e3)
    assert refused == 100
    for _ in range(100):  # at a period within the bound it tracks the torque
        r = obs.update([0.1, 0.2], [0.0, 0.0], [1.0, -1.0], dt=0.009)
    assert np.all(np.isfinite(r)) and np.all(np.abs(r) < 100.0)


def test_updates_just_inside_the_bound_are_accepted():
    obs = phri.MomentumObserver(A, 200.0)
    obs.reset([0.0, 0.0], [0.0, 0.0])
    for _ in range(200):
        r = obs.update([0.0, 0.0], [0.0, 0.0], [1.0, -1.0], dt=0.0099)
    assert np.all(np.isfinite(r))


def test_the_replay_over_a_51_ms_gap_stays_right():
    t = np.concatenate([np.arange(0, 0.5, 1e-3), 0.551 + np.arange(0, 0.5, 1e-3)])
    q = np.zeros((len(t), 2))
    r = phri.replay_observer(A, q, q, np.zeros_like(q), 200.0, time=t)
    assert np.all(np.isfinite(r)) and np.abs(r).max() < 1e-9


# ------------------------------------------------------------------------------ the plant
@pytest.mark.parametrize("tau", [[1e308, 1e308], [1e200, -1e200], [1e300, 0.0]])
def test_a_plant_step_that_overflows_is_a_domain_error_naming_tau(tau):
    plant = phri.Plant(A, 1e-3)
    plant.set_state([0.1, 0.2], [0.3, 0.4])
    q, qd, t = plant.q, plant.qd, plant.time
    message = raises(phri.DomainError, lambda: plant.step(tau), "tau", "overflows")
    assert message.startswith("tau:")
    assert np.array_equal(plant.q, q) and np.array_equal(plant.qd, qd) and plant.time == t


@pytest.mark.parametrize("force", [[1e308, 1e308], [0.0, 1e300], [-1e200, 0.0]])
def test_a_plant_step_with_an_overflowing_force_blames_the_force(force):
    plant = phri.Plant(A, 1e-3)
    plant.set_state([0.1, 0.2], [0.0, 0.0])
    q = plant.q
    message = raises(
        phri.DomainError,
        lambda: plant.step([1.0, 1.0], force=force, link=1, distance=0.1),
        "force",
        "overflows",
    )
    assert message.startswith("force:")
    assert np.array_equal(plant.q, q)


# ------------------------------------------------------------------- settings of other kinds
@pytest.mark.parametrize("reaction", ["none", "stop", "strategy", "impedance"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -1.0, 0.0])
def test_reflex_duration_is_checked_whatever_the_reaction(reaction, value):
    raises(
        phri.DomainError,
        lambda: phri.Controller(A, reaction=reaction, reflex_duration=value),
        "reflex_duration",
    )


@pytest.mark.parametrize("name", ["kc", "stiffness", "damping", "reflex_gain"])
def test_a_nan_setting_of_another_reaction_is_refused(name):
    raises(phri.DomainError, lambda: phri.Controller(A, reaction="none", **{name: math.nan}), name)


def test_a_spring_constant_that_overflows_in_n_per_m_is_refused(tmp_path):
    from phri.safety import load_limits

    data = json.loads((Path(phri.__file__).parent / "data" / "iso_ts_15066.json").read_text())
    region = next(k for k, v in data["regions"].items() if "spring_constant_n_per_mm" in v)
    data["regions"][region]["spring_constant_n_per_mm"] = 1e308
    p = tmp_path / "limits.json"
    p.write_text(json.dumps(data))
    raises(
        phri.PhriError,
        lambda: load_limits(p),
        "limits.json",
        f"regions.{region}.spring_constant_n_per_mm",
        "overflows",
    )


# ----------------------------------------------------------------------- out of memory
def test_a_log_that_does_not_fit_in_memory_is_a_domain_error(tmp_path, monkeypatch, capsys):
    from phri import _log as log_module
    from phri import io, sim
    from phri.cli import main

    signals = {"time": np.arange(100) * 1e-3, "q_true": np.zeros((100, 2))}
    path = sim.Log(signals, {"dt": 1e-3, "n": 2}).save(tmp_path / "run.npz")

    def no_memory(*a, **k):
        raise MemoryError

    monkeypatch.setattr(log_module, "_read_array", no_memory)
    raises(phri.DomainError, lambda: io.load(path), "run.npz", "out of memory")
    code = main(["plot", str(path), "--out", str(tmp_path / "figs")])
    err = capsys.readouterr().err
    assert code == 2 and "run.npz" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "figs").exists()


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs POSIX resource limits")
def test_a_real_deflate_bomb_under_an_address_space_cap_is_one_refusal(tmp_path):
    """A log honestly 3 GiB of zeros inside (below the 4 GiB cap, its sizes consistent, 3 MB
    compressed), read by a process that may allocate 2 GiB: a DomainError from the API and
    one line from `phri plot`, no MemoryError traceback."""
    import subprocess
    import sys
    import zipfile

    from phri import sim

    ticks = (3 << 30) // 24  # time (8 bytes) and q_true (16 bytes) per tick
    meta_src = sim.Log({"time": np.zeros(2), "q_true": np.zeros((2, 2))}, {"dt": 1e-3, "n": 2})
    small = meta_src.save(tmp_path / "small.npz")
    with np.load(small, allow_pickle=False) as npz:
        meta = json.loads(str(npz["__meta__"]))
    meta["ticks"] = ticks
    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(bomb, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for name, shape in (("time", (ticks,)), ("q_true", (ticks, 2))):
            header = np.lib.format.header_data_from_array_1_0(np.zeros(1))
            header["shape"] = shape
            with zf.open(f"{name}.npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array_header_1_0(fh, header)
                chunk = bytes(64 << 20)
                left = int(np.prod(shape)) * 8
                while left:
                    fh.write(chunk[: min(left, len(chunk))])
                    left -= min(left, len(chunk))
        import io as _io

        buf = _io.BytesIO()
        np.save(buf, np.array(json.dumps(meta)))
        zf.writestr("__meta__.npy", buf.getvalue())
    script = (
        "import resource, sys\n"
        "resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))\n"
        "import phri\n"
        "from phri import io\n"
        "from phri.cli import main\n"
        "try:\n"
        "    io.load(sys.argv[1])\n"
        "except phri.DomainError as exc:\n"
        "    print('API', type(exc).__name__, exc)\n"
        "sys.exit(main(['plot', sys.argv[1], '--out', sys.argv[2]]))\n"
    )
    env = {**__import__("os").environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", script, str(bomb), str(tmp_path / "figs")],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert "Traceback" not in out.stderr, out.stderr
    assert out.stdout.startswith("API DomainError") and "bomb.npz" in out.stdout, out.stdout
    assert out.returncode == 2, (out.returncode, out.stderr)
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "bomb.npz" in lines[0] and "memory" in lines[0], lines
    assert not (tmp_path / "figs").exists()


@pytest.mark.skipif(not hasattr(__import__("os"), "mkfifo"), reason="needs FIFOs")
def test_a_fifo_as_the_limits_file_is_refused_without_blocking(tmp_path):
    import os
    import threading

    from phri.safety import load_limits

    fifo = tmp_path / "limits.json"
    os.mkfifo(fifo)
    out: list = []

    def read():
        try:
            load_limits(fifo)
        except phri.PhriError as exc:
            out.append(str(exc))

    t = threading.Thread(target=read, daemon=True)
    t.start()
    t.join(30)
    if t.is_alive():
        with open(fifo, "wb"):
            pass
        pytest.fail("reading a FIFO limits file blocked")
    assert out and "limits.json" in out[0] and "regular file" in out[0]


def test_simulate_that_diverges_names_the_force_row_and_rolls_back():
    """The closed loop recognises its plant's overflow and names what was applied over that
    period (here the row of the force table), leaving both objects as they were."""
    c = phri.Controller(A)
    c.reset([0.1, 0.2], [0.0, 0.0])
    p = phri.Plant(A)
    p.set_state([0.1, 0.2], [0.0, 0.0])
    forces = np.zeros((200, 2))
    forces[150] = [1e300, 1e300]
    message = raises(
        phri.DomainError,
        lambda: phri.simulate(c, p, 200, forces=forces, link=1, distance=0.2, reset=False),
        "forces[150]",
        "non-finite",
    )
    assert "left as they were" in message
    assert c.steps == 0 and p.time == 0.0
    np.testing.assert_array_equal(p.q, [0.1, 0.2])
    message = raises(
        phri.DomainError,
        lambda: phri.simulate(
            c, p, 200, force=[1e300, 1e300], link=1, distance=0.2, t_on=0.1, reset=False
        ),
        "force",
        "non-finite",
    )
    assert c.steps == 0 and p.time == 0.0
