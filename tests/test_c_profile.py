"""The C ABI reads a robot profile that the Python `save_profile` wrote with every number the
Python `load_profile` reads, to the last bit (through ctypes on the shared library), and a
controller made from it detects at the profile's thresholds; the committed fixture of the Rust
tests (crates/phri-c/tests/data/profile.toml) is what `save_profile` writes today.

Builds the shared library with cargo; without cargo the C side is skipped, unless
PHRI_REQUIRE_C_ABI=1 (as in CI). Regenerate the fixture with PHRI_BLESS=1.
"""

import ctypes
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import phri
import pytest
from phri import io

ROOT = Path(__file__).resolve().parent.parent
FIXTURE = ROOT / "crates" / "phri-c" / "tests" / "data" / "profile.toml"

# PhriProfileValue and PhriProfileText (crates/phri-c/src/profile.rs).
VALUES = {
    "signs": 0,
    "offsets": 1,
    "torque_limits": 2,
    "bias": 3,
    "thresholds": 4,
    "release": 5,
    "viscous": 6,
    "coulomb": 7,
    "static": 8,
    "stribeck_velocity": 9,
    "smoothing_velocity": 10,
}


def _profile() -> io.RobotProfile:
    """A geared two-link arm with awkward numbers (none a short decimal)."""
    arm = phri.PlanarArm(
        np.array([0.3, 0.25]),
        np.array([0.9, 0.6]),
        np.array([0.1234567890123, 0.1 + 0.01]),
        np.array([0.0123, 1.0 / 300.0]),
        gravity=9.81,
        rotor_inertia=np.array([3.3e-5, 2.0 / 3.0 * 1e-5]),
        gear_ratio=np.array([6.0, -6.0]),
    )
    robot = io.PlanarRobot(
        arm=arm,
        joint_names=("shoulder", "elbow"),
        signs=(1.0, -1.0),
        offsets=(-math.pi / 2, 0.0),
    )
    friction = phri.JointFriction(
        viscous=[0.03, 0.02],
        coulomb=[0.06, 0.04],
        static=[0.08, 0.05],
        stribeck_velocity=[0.1, 1.0 / 7.0],
    )
    return io.RobotProfile(
        robot=robot,
        friction=friction,
        torque_limits=(5.0, math.inf),
        observer_gain=25.0,
        velocity="causal",
        torque="held",
        bias=(0.001, -0.002 / 3.0),
        thresholds=(0.21, 0.17),
        release=(0.105, 0.17 / 2.0),
        provenance={"log": "free_run.csv", "window": [0.5, 60.0], "model": "identified"},
    )


def test_the_rust_fixture_is_what_save_profile_writes(tmp_path):
    written = io.save_profile(_profile(), tmp_path / "profile.toml").read_text(encoding="utf-8")
    if os.environ.get("PHRI_BLESS") == "1":
        FIXTURE.parent.mkdir(parents=True, exist_ok=True)
        FIXTURE.write_text(written, encoding="utf-8")
    assert FIXTURE.read_text(encoding="utf-8") == written, "regenerate with PHRI_BLESS=1"


@pytest.fixture(scope="module")
def lib():
    """The C library (libphri_c.so), built with cargo, with the profile functions typed."""
    cargo = shutil.which("cargo")
    if cargo is None or os.name != "posix":
        if os.environ.get("PHRI_REQUIRE_C_ABI") == "1":
            pytest.fail("needs cargo on PATH (and a POSIX system)")
        pytest.skip("needs cargo on PATH (and a POSIX system)")
    subprocess.run([cargo, "build", "--release", "-p", "phri-c", "--quiet"], cwd=ROOT, check=True)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    suffix = "dylib" if os.uname().sysname == "Darwin" else "so"
    so = target / "release" / f"libphri_c.{suffix}"
    c = ctypes.CDLL(str(so))
    P = ctypes.c_void_p
    dbl = ctypes.POINTER(ctypes.c_double)
    c.phri_profile_load.argtypes = [ctypes.c_char_p, ctypes.POINTER(P)]
    c.phri_profile_destroy.argtypes = [ctypes.POINTER(P)]
    c.phri_profile_destroy.restype = None
    c.phri_profile_n.argtypes = [P, ctypes.POINTER(ctypes.c_size_t)]
    i32p = ctypes.POINTER(ctypes.c_int32)
    c.phri_profile_values.argtypes = [P, ctypes.c_int32, dbl, ctypes.c_size_t, i32p]
    c.phri_profile_observer_gain.argtypes = [P, dbl, ctypes.POINTER(ctypes.c_int32)]
    c.phri_profile_text.argtypes = [P, ctypes.c_int32, ctypes.POINTER(ctypes.c_char_p)]
    c.phri_profile_joint_name.argtypes = [P, ctypes.c_size_t, ctypes.POINTER(ctypes.c_char_p)]
    c.phri_profile_arm.argtypes = [P, ctypes.POINTER(P)]
    c.phri_arm_destroy.argtypes = [ctypes.POINTER(P)]
    c.phri_arm_destroy.restype = None
    c.phri_arm_mass_matrix.argtypes = [P, dbl, ctypes.c_size_t, dbl, ctypes.c_size_t]
    c.phri_arm_gravity_torque.argtypes = [P, dbl, ctypes.c_size_t, dbl]
    c.phri_last_error_message.restype = ctypes.c_char_p
    return c


def _load(c, path):
    handle = ctypes.c_void_p()
    status = c.phri_profile_load(str(path).encode(), ctypes.byref(handle))
    return status, handle


def _vector(c, handle, which, n):
    out = (ctypes.c_double * n)()
    given = ctypes.c_int32(-1)
    assert c.phri_profile_values(handle, VALUES[which], out, n, ctypes.byref(given)) == 0
    return list(out) if given.value == 1 else None


def _same_bits(a, b):
    """Equal to the last bit (as IEEE doubles; inf equal to inf)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all(a.view(np.int64) == b.view(np.int64)))


def test_c_reads_every_number_python_reads(lib, tmp_path):
    path = io.save_profile(_profile(), tmp_path / "robot profile.toml")
    py = io.load_profile(path)
    status, h = _load(lib, path)
    assert status == 0, lib.phri_last_error_message()
    try:
        n = ctypes.c_size_t()
        assert lib.phri_profile_n(h, ctypes.byref(n)) == 0 and n.value == py.robot.n == 2
        n = n.value
        expected = {
            "signs": py.robot.signs,
            "offsets": py.robot.offsets,
            "torque_limits": py.torque_limits,
            "bias": py.bias,
            "thresholds": py.thresholds,
            "release": py.release,
            **{
                k: getattr(py.friction, k)
                for k in ("viscous", "coulomb", "static", "stribeck_velocity")
            },
            "smoothing_velocity": py.friction.smoothing_velocity,
        }
        for key, want in expected.items():
            got = _vector(lib, h, key, n)
            assert got is not None and _same_bits(got, want), (key, got, want)
        gain, given = ctypes.c_double(), ctypes.c_int32()
        assert lib.phri_profile_observer_gain(h, ctypes.byref(gain), ctypes.byref(given)) == 0
        assert given.value == 1 and _same_bits(gain.value, py.observer_gain)
        text = ctypes.c_char_p()
        assert lib.phri_profile_text(h, 0, ctypes.byref(text)) == 0
        assert text.value.decode() == py.velocity
        assert lib.phri_profile_text(h, 1, ctypes.byref(text)) == 0
        assert text.value.decode() == py.torque
        names = []
        for j in range(n):
            assert lib.phri_profile_joint_name(h, j, ctypes.byref(text)) == 0
            names.append(text.value.decode())
        assert tuple(names) == py.robot.joint_names
        # The arm: its parameters reach M(q) and g(q), which must be Python's bit for bit.
        arm = ctypes.c_void_p()
        assert lib.phri_profile_arm(h, ctypes.byref(arm)) == 0
        rng = np.random.default_rng(7)
        for _ in range(20):
            q = rng.uniform(-np.pi, np.pi, n)
            qc = (ctypes.c_double * n)(*q)
            m = (ctypes.c_double * (n * n))()
            g = (ctypes.c_double * n)()
            assert lib.phri_arm_mass_matrix(arm, qc, n, m, n * n) == 0
            assert lib.phri_arm_gravity_torque(arm, qc, n, g) == 0
            assert _same_bits(np.reshape(list(m), (n, n)), py.robot.arm.mass_matrix(q))
            assert _same_bits(list(g), py.robot.arm.gravity_torque(q))
        lib.phri_arm_destroy(ctypes.byref(arm))
    finally:
        lib.phri_profile_destroy(ctypes.byref(h))
    assert h.value is None


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("version = 1", "version = 2"), "profile.version"),
        (('format = "phri-profile"', 'format = "other"'), "profile.format"),
        (("release = [0.105,", "release = [0.5,"), "detection.release"),
        (("thresholds = [0.21,", "thresholds = [-0.21,"), "detection.thresholds"),
        (("torque_limits = [5.0, inf]", "torque_limits = [5.0]"), "joints.torque_limits"),
        (("signs = [1.0, -1.0]", "signs = [1.0, 0.5]"), "joints.signs"),
        (("masses = [0.9, 0.6]", "masses = [0.9, -0.6]"), "robot.masses"),
        (("observer_gain = 25.0", "observer_gain = nan"), "detection.observer_gain"),
        (("observer_gain = 25.0", "observer_gain = 25.0\nthreshold = 1.0"), "threshold"),
        (("gravity = 9.81", 'gravity = "down"'), "robot.gravity"),
    ],
)
def test_c_and_python_refuse_the_same_files_naming_the_key(lib, tmp_path, edit, key):
    good = io.save_profile(_profile(), tmp_path / "good.toml").read_text(encoding="utf-8")
    assert edit[0] in good
    path = tmp_path / "bad.toml"
    path.write_text(good.replace(edit[0], edit[1], 1), encoding="utf-8")
    # Python names some keys without their table ("thresholds must be > 0").
    with pytest.raises(phri.PhriError, match=key.rsplit(".", 1)[-1]):
        io.load_profile(path)
    status, h = _load(lib, path)
    message = lib.phri_last_error_message().decode()
    assert status != 0 and h.value is None
    assert str(path) in message and key in message, message


def test_c_example_runs_the_controller_python_makes_from_the_profile(lib, tmp_path):
    """examples/c/profile_hold.c on the fixture: the controller `phri_profile_controller_new`
    makes is the Python controller with the profile's settings, tick for tick (1e-12)."""
    cc = shutil.which("cc")
    if cc is None:
        if os.environ.get("PHRI_REQUIRE_C_ABI") == "1":
            pytest.fail("needs cc on PATH")
        pytest.skip("needs cc on PATH")
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    exe = tmp_path / "profile_hold"
    subprocess.run(
        [
            cc,
            "-std=c99",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            f"-I{ROOT / 'crates' / 'phri-c' / 'include'}",
            str(ROOT / "examples" / "c" / "profile_hold.c"),
            str(target / "release" / "libphri_c.a"),
            "-lm",
            "-lpthread",
            "-ldl",
            "-o",
            str(exe),
        ],
        check=True,
    )
    out = subprocess.run(
        [str(exe), str(FIXTURE), "--csv"], check=True, capture_output=True, text=True
    ).stdout
    header, *rows = out.strip().splitlines()
    data = np.array([[float(x) for x in r.split(",")] for r in rows])
    c = dict(zip(header.split(","), data.T, strict=True))

    p = io.load_profile(FIXTURE)
    arm = p.robot.arm
    ctl = phri.Controller(
        arm,
        dt=1e-3,
        residual="momentum",
        observer_gain=p.observer_gain,
        threshold=list(p.thresholds),
        release=list(p.release),
        torque_limit=list(p.torque_limits),
        friction=p.friction,
    )
    q0 = [0.3] * arm.n
    ctl.set_reference(q0)
    plant = phri.Plant(arm, dt=1e-3, integrator="rk4")
    plant.set_state(q0, [0.0] * arm.n)
    xy = arm.joint_positions(np.array(q0))
    d = xy[-1] - xy[-2]
    length = float(np.hypot(*d))
    push = [5.0 * d[1] / length, -5.0 * d[0] / length]
    log = phri.simulate(
        ctl, plant, 1500, force=push, link=arm.n - 1, distance=0.5 * length, t_on=0.5
    )
    expected = {"t": log["time"], "active": log["active"], "link": log["link"]}
    for j in range(arm.n):
        expected[f"tau{j}"] = log["tau"][:, j]
        expected[f"r{j}"] = log["r_momentum"][:, j]
    assert set(c) == set(expected)
    for key, want in expected.items():
        assert np.max(np.abs(c[key] - np.asarray(want, dtype=float))) <= 1e-12, key
    # The run the example describes: the push is detected soon after it starts and isolated
    # on the last link by the end.
    first = int(np.argmax(c["active"] > 0))
    assert 0.5 < c["t"][first] < 0.52 and c["active"][-1] == 1.0 and c["link"][-1] == arm.n - 1
