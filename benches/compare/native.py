"""The native limit from Python: ``benches/native/cycle2.c`` (phri's two-link cycle and closed
loops in plain C) built here with the system C compiler at -O3, with the thinnest CPython
extension around it (``benches/native/pyext.c``).

For benchmarking only. :func:`build` compiles one shared object (the extension module, whose
C functions ctypes also calls); :class:`Native` configures it from a scenario and offers

- :meth:`Native.step` — one tick from Python, four floats in, a 2-tuple out (the floor of a
  per-tick call: what ``phri.Controller.step_scalars`` is compared with);
- :meth:`Native.replay` — the cycle over recorded states in one C call;
- :meth:`Native.closed_loop` — the cycle with the exact plant (RK4 or Euler) in one C call,
  the counterpart of ``phri.simulate(record=False)``.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.machinery
import importlib.util
import os
import shutil
import subprocess
import sysconfig
from pathlib import Path
from types import ModuleType

import numpy as np

from .scenario import CycleParams

SOURCE = Path(__file__).resolve().parents[1] / "native"
FLAGS = ("-O3", "-ffp-contract=off", "-fno-math-errno", "-fPIC", "-shared")
OUT = 10  # values per tick of the replay (tau, r_momentum, r_error, est_force, distance, moment)


class NativeUnavailable(RuntimeError):
    """No C compiler (or no Python headers) to build the native limit with."""


def _d2() -> type:
    return ctypes.c_double * 2


class Params(ctypes.Structure):
    """``phri_c_params`` of cycle2.h."""

    _fields_ = [
        ("l0", ctypes.c_double),
        ("l1", ctypes.c_double),
        ("gravity", ctypes.c_double),
        ("d01", ctypes.c_double),
        ("g_coef", _d2()),
        ("diag", _d2()),
        ("dt", ctypes.c_double),
        ("kp", _d2()),
        ("kd", _d2()),
        ("observer_gain", _d2()),
        ("threshold", _d2()),
        ("release", _d2()),
        ("torque_limit", _d2()),
        ("q_d", _d2()),
        ("qd_d", _d2()),
        ("qdd_d", _d2()),
        ("estimator_gain", ctypes.c_double),
        ("min_force", ctypes.c_double),
    ]


class State(ctypes.Structure):
    """``phri_c_state`` of cycle2.h."""

    _fields_ = [
        ("p0", _d2()),
        ("integral", _d2()),
        ("r", _d2()),
        ("beta_prev", _d2()),
        ("r_err", _d2()),
        ("residual", _d2()),
        ("bias", _d2()),
        ("tau", _d2()),
        ("steps", ctypes.c_uint64),
        ("active", ctypes.c_int),
        ("link", ctypes.c_int),
        ("last_link", ctypes.c_int),
        ("detections", ctypes.c_uint64),
        ("onset_step", ctypes.c_int64),
        ("d_hat", ctypes.c_double),
        ("est_valid", ctypes.c_int),
        ("est_force", _d2()),
        ("est_normal", ctypes.c_double),
        ("est_distance", ctypes.c_double),
        ("est_moment", ctypes.c_double),
        ("est_point", _d2()),
    ]


def compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def build(out_dir: Path | None = None) -> Path:
    """Compiles cycle2.c and pyext.c into the extension module `_phri_native` (cached by the
    sources' hash under `target/native-bench/`); returns its path."""
    cc = compiler()
    if cc is None:
        raise NativeUnavailable("no C compiler (cc, gcc or $CC)")
    include = sysconfig.get_paths()["include"]
    if not (Path(include) / "Python.h").exists():
        raise NativeUnavailable(f"no Python headers in {include}")
    sources = [SOURCE / "cycle2.c", SOURCE / "pyext.c"]
    digest = hashlib.sha256()
    for f in [*sources, SOURCE / "cycle2.h"]:
        digest.update(f.read_bytes())
    digest.update(" ".join(FLAGS).encode())
    out_dir = out_dir or SOURCE.parents[1] / "target" / "native-bench"
    out_dir.mkdir(parents=True, exist_ok=True)
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    target = out_dir / f"_phri_native-{digest.hexdigest()[:12]}{suffix}"
    if not target.exists():
        cmd = [cc, *FLAGS, f"-I{include}", f"-I{SOURCE}", *map(str, sources), "-lm", "-o"]
        tmp = target.with_suffix(".tmp")
        result = subprocess.run([*cmd, str(tmp)], capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise NativeUnavailable(f"{cc} failed: {result.stderr.strip()[:500]}")
        tmp.replace(target)
    return target


def _load_module(path: Path) -> ModuleType:
    loader = importlib.machinery.ExtensionFileLoader("_phri_native", str(path))
    spec = importlib.util.spec_from_file_location("_phri_native", path, loader=loader)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


class Native:
    """The C cycle configured as ``phri.Controller`` is in a scenario (momentum residual, no
    reaction, adaptive estimator, fixed reference); n = 2 only."""

    def __init__(self, p: CycleParams, path: Path | None = None) -> None:
        if p.n != 2:
            raise ValueError("the native limit is written for two links")
        path = path or build()
        self.module = _load_module(path)
        lib = ctypes.CDLL(str(path))
        lib.phri_ext_params.restype = ctypes.POINTER(Params)
        lib.phri_ext_state.restype = ctypes.POINTER(State)
        dp = ctypes.POINTER(ctypes.c_double)
        lib.phri_c_replay.argtypes = [
            ctypes.POINTER(Params),
            ctypes.POINTER(State),
            dp,
            dp,
            ctypes.c_size_t,
            dp,
        ]
        lib.phri_c_closed_loop.argtypes = [
            ctypes.POINTER(Params),
            ctypes.POINTER(State),
            dp,
            dp,
            ctypes.c_size_t,
            ctypes.c_int,
            ctypes.c_double,
            ctypes.c_int,
            dp,
        ]
        lib.phri_c_closed_loop.restype = ctypes.c_long
        lib.phri_c_reset.argtypes = [ctypes.POINTER(Params), ctypes.POINTER(State), dp, dp]
        two = ctypes.c_double * 2
        lib.phri_c_params_init.argtypes = [
            ctypes.POINTER(Params),
            two,
            two,
            two,
            two,
            ctypes.c_double,
        ]
        self.lib = lib
        self.params = lib.phri_ext_params()
        self.state = lib.phri_ext_state()
        lib.phri_c_params_init(
            self.params,
            two(*p.lengths),
            two(*p.masses),
            two(*p.com),
            two(*p.inertias),
            p.gravity,
        )
        q = self.params.contents
        q.dt = p.dt
        q.kp[:] = p.kp
        q.kd[:] = p.kd
        q.observer_gain[:] = p.observer_gain
        q.threshold[:] = p.threshold
        q.release[:] = p.threshold  # the scenario's phri controller releases at the threshold
        q.torque_limit[:] = p.torque_limit if p.torque_limit is not None else (np.inf, np.inf)
        q.q_d[:] = p.q_d
        q.estimator_gain = p.estimator_gain
        q.min_force = p.min_force
        self.step = self.module.step  # step(q0, q1, qd0, qd1) -> (tau0, tau1)
        self.reset = self.module.reset  # reset(q0, q1, qd0, qd1)

    def outputs(self) -> list[float]:
        """The last tick's outputs in the order of `scenario.COLUMNS`."""
        s = self.state.contents
        return [*s.tau, *s.r, *s.r_err, *s.est_force, s.est_distance, s.est_moment]

    def replay(self, q: np.ndarray, qd: np.ndarray, out: np.ndarray | None = None) -> None:
        """The cycle over recorded states (T, 2) in one C call; outputs into `out` (T, 10)."""
        q = np.ascontiguousarray(q, dtype=float)
        qd = np.ascontiguousarray(qd, dtype=float)
        dp = ctypes.POINTER(ctypes.c_double)
        ptr = None if out is None else out.ctypes.data_as(dp)
        self.lib.phri_c_replay(
            self.params, self.state, q.ctypes.data_as(dp), qd.ctypes.data_as(dp), len(q), ptr
        )

    def closed_loop(
        self,
        x0: np.ndarray,
        forces: np.ndarray,
        link: int,
        distance: float,
        euler: bool,
        q_log: np.ndarray | None = None,
    ) -> int:
        """The cycle with the exact plant from x0 = (q0, q1, qd0, qd1) for one tick per row of
        `forces` (T, 2), the controller reset at x0 first; q per tick into `q_log` (T, 2).
        Returns the ticks done."""
        dp = ctypes.POINTER(ctypes.c_double)
        x = np.array(x0, dtype=float)
        forces = np.ascontiguousarray(forces, dtype=float)
        self.reset(*x.tolist())
        ptr = None if q_log is None else q_log.ctypes.data_as(dp)
        done = self.lib.phri_c_closed_loop(
            self.params,
            self.state,
            x.ctypes.data_as(dp),
            forces.ctypes.data_as(dp),
            len(forces),
            link,
            distance,
            int(euler),
            ptr,
        )
        return int(done)
