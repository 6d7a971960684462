"""The C and C++ examples (examples/c), compiled against the C ABI (crates/phri-c), give the
same closed loop as the Python API with the same settings, to 1e-12: hold_push.c,
strategy_push.cpp, and the ros2_control-style controller class of ros2_control_style.cpp.

Builds the static library with cargo and the examples with the system's C and C++ compilers;
without them the tests are skipped, unless PHRI_REQUIRE_C_ABI=1 (as in CI), when that is a
failure.
"""

import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import phri
import pytest

ROOT = Path(__file__).resolve().parent.parent
TOLERANCE = 1e-12


def _tools():
    tools = {name: shutil.which(name) for name in ("cargo", "cc", "c++")}
    missing = [name for name, path in tools.items() if path is None]
    if missing:
        message = f"needs {', '.join(missing)} on PATH"
        if os.environ.get("PHRI_REQUIRE_C_ABI") == "1":
            pytest.fail(message)
        pytest.skip(message)
    return tools


@pytest.fixture(scope="module")
def examples(tmp_path_factory):
    """The compiled examples: {"c": path, "cpp": path}."""
    tools = _tools()
    subprocess.run(
        [tools["cargo"], "build", "--release", "-p", "phri-c", "--quiet"], cwd=ROOT, check=True
    )
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    lib = target / "release" / "libphri_c.a"
    include = ROOT / "crates" / "phri-c" / "include"
    out = tmp_path_factory.mktemp("c_examples")
    src = ROOT / "examples" / "c"
    built = {
        "c": out / "hold_push",
        "cpp": out / "strategy_push",
        "ros2_control": out / "ros2_control_style",
    }
    common = ["-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{include}"]
    libs = [str(lib), "-lm", "-lpthread", "-ldl"]
    subprocess.run(
        [tools["cc"], "-std=c99", *common, str(src / "hold_push.c"), *libs, "-o", built["c"]],
        check=True,
    )
    for name, source in (("cpp", "strategy_push.cpp"), ("ros2_control", "ros2_control_style.cpp")):
        subprocess.run(
            [tools["c++"], "-std=c++17", *common, str(src / source), *libs, "-o", built[name]],
            check=True,
        )
    return built


def _run_csv(exe):
    """The example's --csv output by column (`exe`: a path, or a command with its arguments)."""
    cmd = list(exe) if isinstance(exe, list) else [exe, "--csv"]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    header, *rows = out.strip().splitlines()
    data = np.array([[float(x) for x in row.split(",")] for row in rows])
    return dict(zip(header.split(","), data.T, strict=True))


def _max_difference(c, expected):
    """The largest |C − Python| over every column, and the column it is in."""
    worst = max(expected, key=lambda k: np.max(np.abs(c[k] - expected[k])))
    return float(np.max(np.abs(c[worst] - expected[worst]))), worst


def _hold_push_log():
    """The Python run of hold_push.c's loop (and of the ros2_control-style controller's)."""
    arm = phri.PlanarArm.default()
    ctl = phri.Controller(arm, dt=1e-3, residual="momentum", threshold=0.2)
    ctl.set_reference([0.0, 0.6])
    plant = phri.Plant(arm, dt=1e-3, integrator="rk4")
    plant.set_state([0.0, 0.6], [0.0, 0.0])
    theta = 0.6  # normal to link 1 at the held pose, as the examples build it
    push = [10.0 * math.sin(theta), -10.0 * math.cos(theta)]
    return phri.simulate(ctl, plant, 2000, force=push, link=1, distance=0.3, t_on=0.5)


def test_c_example_matches_python(examples):
    c = _run_csv(examples["c"])
    log = _hold_push_log()
    expected = {
        "t": log["time"],
        "tau0": log["tau"][:, 0],
        "tau1": log["tau"][:, 1],
        "r0": log["r_momentum"][:, 0],
        "r1": log["r_momentum"][:, 1],
        "active": log["active"].astype(float),
        "link": log["link"].astype(float),
        "fx": log["est_force"][:, 0],
        "fy": log["est_force"][:, 1],
        "distance": log["est_distance"],
        "valid": log["est_valid"].astype(float),
    }
    assert set(c) == set(expected)
    diff, column = _max_difference(c, expected)
    assert diff <= TOLERANCE, f"{column}: C and Python differ by {diff}"
    # The run is the one the example describes: detected on link 1 just after the push.
    first = int(np.argmax(c["active"] > 0))
    assert c["t"][first] == pytest.approx(0.501) and c["link"][-1] == 1.0
    assert c["valid"][-1] == 1.0


def test_ros2_control_style_controller_matches_python(examples):
    """The controller_interface-shaped class, driven through its life cycle and loaned
    interfaces, commands the torques of the Python loop with the same settings."""
    c = _run_csv(examples["ros2_control"])
    log = _hold_push_log()
    expected = {
        "t": log["time"],
        "tau0": log["tau"][:, 0],
        "tau1": log["tau"][:, 1],
        "active": log["active"].astype(float),
        "link": log["link"].astype(float),
    }
    assert set(c) == set(expected)
    diff, column = _max_difference(c, expected)
    assert diff <= TOLERANCE, f"{column}: the controller and Python differ by {diff}"
    assert np.max(np.abs(c["tau0"])) > 1.0  # the hold pushes back: the comparison has content
    out = subprocess.run(
        [examples["ros2_control"]], check=True, capture_output=True, text=True
    ).stdout
    assert "claimed joint0/position, joint0/velocity" in out
    assert "detected at t = 0.501 s on link 1" in out


def test_cpp_example_matches_python(examples):
    c = _run_csv(examples["cpp"])
    arm = phri.PlanarArm.uniform_rods([0.5, 0.4, 0.3], [8.0, 3.0, 1.5], gravity=9.81)
    first, rest = phri._core.PAPER_TORQUE_LIMIT
    ctl = phri.Controller(
        arm,
        dt=1e-3,
        residual="momentum",
        threshold=0.5,
        reaction="strategy",
        torque_limit=[first, rest, rest],
    )
    q0 = [0.2, 0.6, -0.4]
    ctl.set_reference(q0)
    plant = phri.Plant(arm, dt=1e-3, integrator="rk4")
    plant.set_state(q0, [0.0, 0.0, 0.0])
    log = phri.simulate(
        ctl, plant, 3000, force=[6.0, -8.0], link=2, distance=0.2, t_on=0.5, t_off=1.5
    )
    expected = {"t": log["time"]}
    for name, key in (("tau", "tau"), ("r", "r_momentum"), ("qref", "q_ref")):
        for i in range(3):
            expected[f"{name}{i}"] = log[key][:, i]
    expected |= {
        "active": log["active"].astype(float),
        "link": log["link"].astype(float),
        "fx": log["est_force"][:, 0],
        "fy": log["est_force"][:, 1],
        "distance": log["est_distance"],
        "valid": log["est_valid"].astype(float),
    }
    assert set(c) == set(expected)
    diff, column = _max_difference(c, expected)
    assert diff <= TOLERANCE, f"{column}: C++ and Python differ by {diff}"
    # The reaction engaged on link 2 and moved the reference while the hand pushed.
    assert c["link"][1000] == 2.0
    assert np.max(np.abs(c["qref2"] - q0[2])) > 0.01


def test_examples_print_their_summary(examples):
    out = subprocess.run([examples["c"]], check=True, capture_output=True, text=True).stdout
    assert "detected at t = 0.501 s on link 1" in out
    out = subprocess.run([examples["cpp"]], check=True, capture_output=True, text=True).stdout
    assert "detected at t = 0.501 s" in out


#: The generators' gains hold_push.c gives with --residual (its comment states them).
HOLD_PUSH_GAINS = {"bandwidth": 300.0, "k1": 300.0, "k2": 22500.0, "t1": 3.0, "t2": 10.0}


@pytest.mark.parametrize("residual", ["dob", "super_twisting"])
def test_c_example_with_a_generator_is_the_python_controller_bit_for_bit(examples, residual):
    """hold_push.c with `--residual dob|super_twisting` (gains through PhriGeneratorGains and
    phri_controller_new_with_gains): every printed number equal to the Python controller's with
    the same gains, stepped on the same exact plant (printed with 17 digits: exact)."""
    c = _run_csv([examples["c"], "--csv", "--residual", residual])
    arm = phri.PlanarArm.default()
    ctl = phri.Controller(arm, dt=1e-3, residual=residual, threshold=0.2, **HOLD_PUSH_GAINS)
    assert ctl.residual_kind == residual
    q0 = [0.0, 0.6]
    ctl.set_reference(q0)
    plant = phri.Plant(arm, dt=1e-3, integrator="rk4")
    plant.set_state(q0, [0.0, 0.0])
    ctl.reset(q0, [0.0, 0.0])
    push = np.array([10.0 * math.sin(0.6), -10.0 * math.cos(0.6)])
    rows = {k: [] for k in ("tau0", "tau1", "r0", "r1", "active", "link", "fx", "fy")}
    for k in range(2000):
        tau = np.asarray(ctl.step(plant.q, plant.qd))
        if k * 1e-3 >= 0.5:
            plant.step(tau, push, 1, 0.3)
        else:
            plant.step(tau)
        r, est = ctl.residual, ctl.estimate
        for name, value in (
            ("tau0", tau[0]),
            ("tau1", tau[1]),
            ("r0", r[0]),
            ("r1", r[1]),
            ("active", float(ctl.active)),
            ("link", -1.0 if ctl.link is None else float(ctl.link)),
            ("fx", est.force[0]),
            ("fy", est.force[1]),
        ):
            rows[name].append(value)
    for name, values in rows.items():
        assert np.array_equal(c[name], np.asarray(values)), name
    # The generator detects the push on link 1, a few ticks after it starts.
    first = int(np.argmax(c["active"] > 0))
    assert 0.5 < c["t"][first] < 0.52 and c["link"][-1] == 1.0
