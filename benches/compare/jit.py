"""numba ``@njit`` reference implementations of phri's 2-link cycle (optional: ``pip install
'phri[bench]'`` or ``pip install numba``).

For benchmarking only (see the package docstring). The same arithmetic as
:class:`benches.compare.cycle2.PythonCycle`, on a parameter array ``P`` and a state array ``S``:

- :func:`step_arrays` — one cycle called from Python per step with arrays in and out (what the
  performance notes call "numba called per step");
- :func:`step_scalars` — one cycle per step with four floats in and a 2-tuple out;
- :func:`replay` — every recorded state in one jitted call (the loop inside numba);
- :func:`closed_loop` — the cycle in closed loop with an RK4 plant of the same arm and the push
  table, N ticks in one jitted call (the counterpart of ``phri.simulate``).

Compiling all four takes a few seconds on first use; :func:`compile_all` does it up front so
that the compile time is never timed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .scenario import CycleParams

# Parameter array layout.
_L0, _L1, _A, _B, _E, _GA, _GB = range(7)
_KP0, _KP1, _KD0, _KD1, _KI0, _KI1, _THR0, _THR1, _LIM0, _LIM1 = range(7, 17)
_QD0, _QD1, _DT, _ADAPT, _MINF = range(17, 22)
N_PARAMS = 22
# State array layout.
_P00, _P01, _BP0, _BP1, _I0, _I1, _R0, _R1, _T0, _T1, _E0, _E1 = range(12)
_STEPS, _ACTIVE, _LINK, _LAST, _DHAT, _FX, _FY, _DIST, _MOM = range(12, 21)
N_STATE = 21
# Plant constants appended for closed_loop: m0, m1, c0, i0 are not needed (M is closed form).
N_OUT = 10


def params(p: CycleParams) -> np.ndarray:
    """The parameter array of `p` (n = 2)."""
    assert p.n == 2
    (l0, l1), (m0, m1), (c0, c1), (i0, i1) = p.lengths, p.masses, p.com, p.inertias
    lim = p.torque_limit if p.torque_limit is not None else (math.inf, math.inf)
    out = np.zeros(N_PARAMS)
    out[[_L0, _L1]] = l0, l1
    out[_A] = i0 + i1 + m0 * c0 * c0 + m1 * (l0 * l0 + c1 * c1)
    out[_B] = m1 * l0 * c1
    out[_E] = i1 + m1 * c1 * c1
    out[_GA] = p.gravity * (m0 * c0 + m1 * l0)
    out[_GB] = p.gravity * m1 * c1
    out[[_KP0, _KP1]] = p.kp
    out[[_KD0, _KD1]] = p.kd
    out[[_KI0, _KI1]] = p.observer_gain
    out[[_THR0, _THR1]] = p.threshold
    out[[_LIM0, _LIM1]] = lim
    out[[_QD0, _QD1]] = p.q_d
    out[_DT] = p.dt
    out[_ADAPT] = p.dt * p.estimator_gain
    out[_MINF] = p.min_force
    return out


@njit(cache=False, inline="always")
def _terms(P, q0, q1):
    c0 = math.cos(q0)
    s0 = math.sin(q0)
    t1 = q0 + q1
    c1 = math.cos(t1)
    s1 = math.sin(t1)
    cq = c1 * c0 + s1 * s0
    b = P[_B]
    m00 = P[_A] + 2.0 * b * cq
    m01 = P[_E] + b * cq
    m11 = P[_E]
    h = -b * (s1 * c0 - c1 * s0)
    gr1 = P[_GB] * c1
    gr0 = P[_GA] * c0 + gr1
    return c0, s0, c1, s1, cq, m00, m01, m11, h, gr0, gr1


@njit(cache=False)
def reset(P, S, q0, q1, qd0, qd1):
    _, _, _, _, _, m00, m01, m11, h, gr0, gr1 = _terms(P, q0, q1)
    S[:] = 0.0
    S[_P00] = m00 * qd0 + m01 * qd1
    S[_P01] = m01 * qd0 + m11 * qd1
    S[_BP0] = -gr0
    S[_BP1] = h * (qd0 + qd1) * qd0 - gr1
    S[_LINK] = -1.0
    S[_LAST] = -1.0


@njit(cache=False, inline="always")
def _cycle(P, S, q0, q1, qd0, qd1):
    _, _, c1, s1, cq, m00, m01, m11, h, gr0, gr1 = _terms(P, q0, q1)
    if S[_STEPS] > 0.0:
        dt = P[_DT]
        b0 = -gr0
        b1 = h * (qd0 + qd1) * qd0 - gr1
        S[_I0] += dt * (S[_T0] + S[_R0]) + 0.5 * dt * (S[_BP0] + b0)
        S[_I1] += dt * (S[_T1] + S[_R1]) + 0.5 * dt * (S[_BP1] + b1)
        S[_BP0] = b0
        S[_BP1] = b1
        S[_R0] = P[_KI0] * (m00 * qd0 + m01 * qd1 - S[_P00] - S[_I0])
        S[_R1] = P[_KI1] * (m01 * qd0 + m11 * qd1 - S[_P01] - S[_I1])
    r0 = S[_R0]
    r1 = S[_R1]
    e0 = P[_KP0] * (q0 - P[_QD0])
    e1 = P[_KP1] * (q1 - P[_QD1])
    S[_E0] = m00 * e0 + m01 * e1
    S[_E1] = m01 * e0 + m11 * e1
    highest = 1.0 if abs(r1) > P[_THR1] else (0.0 if abs(r0) > P[_THR0] else -1.0)
    if S[_ACTIVE] == 0.0:
        if highest >= 0.0:
            S[_ACTIVE] = 1.0
            S[_LINK] = highest
    else:
        if highest >= 0.0:
            S[_LINK] = highest
        if abs(r0) < P[_THR0] and abs(r1) < P[_THR1]:
            S[_ACTIVE] = 0.0
    if S[_ACTIVE] != 0.0:
        k = S[_LINK]
        if k != S[_LAST]:
            S[_DHAT] = 0.5 * (P[_L1] if k == 1.0 else P[_L0])
            S[_LAST] = k
        if k == 1.0:
            det = P[_L0] * cq
            if abs(det) < 1e-6 * P[_L0]:
                S[_FX] = 0.0
                S[_FY] = 0.0
                S[_MOM] = 0.0
            else:
                f_n = (r0 - r1) * (1.0 / det)
                mu = r1 - S[_DHAT] * f_n
                fx = -f_n * s1
                fy = f_n * c1
                S[_FX] = fx
                S[_FY] = fy
                S[_MOM] = mu
                f_abs = math.sqrt(fx * fx + fy * fy)
                normal = -fx * s1 + fy * c1
                if f_abs >= P[_MINF] and f_abs != 0.0 and abs(normal) > 1e-9 * f_abs:
                    d = S[_DHAT] + P[_ADAPT] * mu / normal
                    S[_DHAT] = min(max(d, 0.0), P[_L1])
        else:
            S[_FX] = 0.0
            S[_FY] = 0.0
            S[_MOM] = r0
        S[_DIST] = S[_DHAT]
    else:
        S[_LAST] = -1.0
        S[_FX] = 0.0
        S[_FY] = 0.0
        S[_DIST] = 0.0
        S[_MOM] = 0.0
    w1 = qd0 + qd1
    v0 = -P[_KD0] * qd0 + P[_KP0] * (P[_QD0] - q0)
    v1 = -P[_KD1] * qd1 + P[_KP1] * (P[_QD1] - q1)
    t0 = m00 * v0 + m01 * v1 + h * qd1 * qd0 + h * w1 * qd1 + gr0
    t1 = m01 * v0 + m11 * v1 - h * qd0 * qd0 + gr1
    t0 = min(max(t0, -P[_LIM0]), P[_LIM0])
    t1 = min(max(t1, -P[_LIM1]), P[_LIM1])
    S[_T0] = t0
    S[_T1] = t1
    S[_STEPS] += 1.0
    return t0, t1


@njit(cache=False)
def step_arrays(P, S, q, qd, out):
    """One cycle: q, qd arrays in, the torque into `out`."""
    t0, t1 = _cycle(P, S, q[0], q[1], qd[0], qd[1])
    out[0] = t0
    out[1] = t1


@njit(cache=False)
def step_scalars(P, S, q0, q1, qd0, qd1):
    """One cycle: four floats in, the torque as a tuple."""
    return _cycle(P, S, q0, q1, qd0, qd1)


@njit(cache=False, inline="always")
def _write_outputs(S, out, k):
    out[k, 0] = S[_T0]
    out[k, 1] = S[_T1]
    out[k, 2] = S[_R0]
    out[k, 3] = S[_R1]
    out[k, 4] = S[_E0]
    out[k, 5] = S[_E1]
    out[k, 6] = S[_FX]
    out[k, 7] = S[_FY]
    out[k, 8] = S[_DIST]
    out[k, 9] = S[_MOM]


@njit(cache=False)
def replay(P, S, q, qd, out):
    """Every recorded state in one call; outputs per tick into `out` (T, 10)."""
    for k in range(q.shape[0]):
        _cycle(P, S, q[k, 0], q[k, 1], qd[k, 0], qd[k, 1])
        _write_outputs(S, out, k)


@njit(cache=False, inline="always")
def _qdd(P, q0, q1, v0, v1, tau0, tau1, link, dist, fx, fy):
    """Forward dynamics of the 2-link arm with a base-frame force at `dist` on `link`."""
    c0, s0, c1, s1, _, m00, m01, m11, h, gr0, gr1 = _terms(P, q0, q1)
    e0 = tau0 - (h * v1 * v0 + h * (v0 + v1) * v1) - gr0
    e1 = tau1 - (-h * v0 * v0) - gr1
    if link >= 0:
        o1x = P[_L0] * c0
        o1y = P[_L0] * s0
        if link == 0:
            px = dist * c0
            py = dist * s0
        else:
            px = o1x + dist * c1
            py = o1y + dist * s1
        e0 += px * fy - py * fx
        if link == 1:
            e1 += (px - o1x) * fy - (py - o1y) * fx
    inv_det = 1.0 / (m00 * m11 - m01 * m01)
    return (m11 * e0 - m01 * e1) * inv_det, (m00 * e1 - m01 * e0) * inv_det


@njit(cache=False)
def closed_loop(P, S, x, forces, link, dist, out_q):
    """`len(forces)` ticks of the cycle with an RK4 plant (state x = q0, q1, qd0, qd1), the push
    `forces[k]` at `dist` on `link`; q per tick into `out_q` (T, 2)."""
    dt = P[_DT]
    dt_sixth = dt / 6.0
    q0, q1, v0, v1 = x[0], x[1], x[2], x[3]
    reset(P, S, q0, q1, v0, v1)
    for k in range(forces.shape[0]):
        out_q[k, 0] = q0
        out_q[k, 1] = q1
        t0, t1 = _cycle(P, S, q0, q1, v0, v1)
        fx = forces[k, 0]
        fy = forces[k, 1]
        a0, a1 = _qdd(P, q0, q1, v0, v1, t0, t1, link, dist, fx, fy)
        kq0, kq1, kv0, kv1 = v0, v1, a0, a1
        sq0, sq1, sv0, sv1 = v0, v1, a0, a1
        for stage in range(1, 4):
            w = 0.5 * dt if stage < 3 else dt
            nq0 = q0 + w * kq0
            nq1 = q1 + w * kq1
            nv0 = v0 + w * kv0
            nv1 = v1 + w * kv1
            a0, a1 = _qdd(P, nq0, nq1, nv0, nv1, t0, t1, link, dist, fx, fy)
            kq0, kq1, kv0, kv1 = nv0, nv1, a0, a1
            wt = 2.0 if stage < 3 else 1.0
            sq0 += wt * kq0
            sq1 += wt * kq1
            sv0 += wt * kv0
            sv1 += wt * kv1
        q0 += dt_sixth * sq0
        q1 += dt_sixth * sq1
        v0 += dt_sixth * sv0
        v1 += dt_sixth * sv1
    x[0], x[1], x[2], x[3] = q0, q1, v0, v1


def compile_all() -> None:
    """Compiles every function (a few seconds), so that no timing includes numba's compiler."""
    from .scenario import make_scenario

    sc = make_scenario(2, steps=8)
    p = params(sc.params)
    s = np.zeros(N_STATE)
    q, qd = sc.states()
    reset(p, s, q[0, 0], q[0, 1], qd[0, 0], qd[0, 1])
    out = np.zeros(2)
    step_arrays(p, s, q[0], qd[0], out)
    step_scalars(p, s, q[0, 0], q[0, 1], qd[0, 0], qd[0, 1])
    replay(p, s, q, qd, np.zeros((len(q), N_OUT)))
    closed_loop(p, s, np.zeros(4), sc.forces, 1, 0.3, np.zeros((len(q), 2)))
