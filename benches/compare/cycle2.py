"""Reference implementations of phri's 2-link cycle in plain Python floats and in pure NumPy.

For benchmarking only: they exist to be compared against ``phri.Controller`` (see the package
docstring), carry no input validation and know only the settings of the benchmark (momentum
residual, no reaction, adaptive estimator, fixed reference).

Per tick, like phri: absolute angles θ0 = q0, θ1 = q0 + q1 and their sin/cos (cos q1, sin q1
by the angle-difference identities); the closed forms of `docs/dynamics.md` for M, C qd, Cᵀ qd
and g;
the observer `I += dt (tau_prev + r) + dt (β_prev + β)/2`, `r = K_I (p − p0 − I)`; the error
residual `M K_P (q − q_d)`; detection (highest joint over its threshold, release at the
threshold); on link 1 the normal-force model `F_n = (r0 − r1) / (l0 cos q1)`, the moment at the
estimated point and the adaptive update `d += dt k_a mu / F_n` clamped to the link; computed
torque and saturation.
"""

from __future__ import annotations

import math

import numpy as np

from .general import NumpyCycle
from .scenario import CycleParams

SINGULAR_COS = 1e-6


class PythonCycle:
    """The cycle in plain Python floats (n = 2)."""

    def __init__(self, p: CycleParams) -> None:
        assert p.n == 2
        (l0, l1), (m0, m1), (c0, c1), (i0, i1) = p.lengths, p.masses, p.com, p.inertias
        self.l0, self.l1 = l0, l1
        # M = [[a + 2 b cos q1, e + b cos q1], [e + b cos q1, e]], h = −b sin q1.
        self.a = i0 + i1 + m0 * c0 * c0 + m1 * (l0 * l0 + c1 * c1)
        self.b = m1 * l0 * c1
        self.e = i1 + m1 * c1 * c1
        self.ga = p.gravity * (m0 * c0 + m1 * l0)
        self.gb = p.gravity * m1 * c1
        self.kp0, self.kp1 = p.kp
        self.kd0, self.kd1 = p.kd
        self.k0, self.k1 = p.observer_gain
        self.thr0, self.thr1 = p.threshold
        lim = p.torque_limit if p.torque_limit is not None else (math.inf, math.inf)
        self.lim0, self.lim1 = lim
        self.qd0_, self.qd1_ = p.q_d
        self.dt = p.dt
        self.adapt = p.dt * p.estimator_gain
        self.min_force = p.min_force
        self.reset(0.0, 0.0, 0.0, 0.0)

    def _terms(self, q0, q1, qd0, qd1):
        c0 = math.cos(q0)
        s0 = math.sin(q0)
        t1 = q0 + q1
        c1 = math.cos(t1)
        s1 = math.sin(t1)
        cq = c1 * c0 + s1 * s0
        b = self.b
        m00 = self.a + 2.0 * b * cq
        m01 = self.e + b * cq
        m11 = self.e
        h = -b * (s1 * c0 - c1 * s0)
        gr1 = self.gb * c1
        gr0 = self.ga * c0 + gr1
        return c0, s0, c1, s1, cq, m00, m01, m11, h, gr0, gr1

    def reset(self, q0: float, q1: float, qd0: float, qd1: float) -> None:
        _, _, _, _, _, m00, m01, m11, h, gr0, gr1 = self._terms(q0, q1, qd0, qd1)
        self.p00 = m00 * qd0 + m01 * qd1
        self.p01 = m01 * qd0 + m11 * qd1
        self.bp0 = -gr0
        self.bp1 = h * (qd0 + qd1) * qd0 - gr1
        self.i0 = self.i1 = 0.0
        self.r0 = self.r1 = 0.0
        self.tau0 = self.tau1 = 0.0
        self.rerr0 = self.rerr1 = 0.0
        self.steps = 0
        self.active = False
        self.link = -1
        self.last_link = -1
        self.d_hat = 0.0
        self.fx = self.fy = self.dist = self.moment = 0.0

    def step(self, q0: float, q1: float, qd0: float, qd1: float) -> tuple[float, float]:
        _, _, c1, s1, cq, m00, m01, m11, h, gr0, gr1 = self._terms(q0, q1, qd0, qd1)
        # Observer.
        if self.steps > 0:
            dt = self.dt
            b0 = -gr0
            b1 = h * (qd0 + qd1) * qd0 - gr1
            self.i0 += dt * (self.tau0 + self.r0) + 0.5 * dt * (self.bp0 + b0)
            self.i1 += dt * (self.tau1 + self.r1) + 0.5 * dt * (self.bp1 + b1)
            self.bp0, self.bp1 = b0, b1
            self.r0 = r0 = self.k0 * (m00 * qd0 + m01 * qd1 - self.p00 - self.i0)
            self.r1 = r1 = self.k1 * (m01 * qd0 + m11 * qd1 - self.p01 - self.i1)
        else:
            r0 = r1 = 0.0
        # Error residual M K_P (q − q_d).
        e0 = self.kp0 * (q0 - self.qd0_)
        e1 = self.kp1 * (q1 - self.qd1_)
        self.rerr0 = m00 * e0 + m01 * e1
        self.rerr1 = m01 * e0 + m11 * e1
        # Detection and isolation.
        above1 = abs(r1) > self.thr1
        highest = 1 if above1 else (0 if abs(r0) > self.thr0 else -1)
        if not self.active:
            if highest >= 0:
                self.active = True
                self.link = highest
        else:
            if highest >= 0:
                self.link = highest
            if abs(r0) < self.thr0 and abs(r1) < self.thr1:
                self.active = False
        # Contact estimate on the isolated link.
        if self.active:
            k = self.link
            if k != self.last_link:
                self.d_hat = 0.5 * (self.l1 if k == 1 else self.l0)
                self.last_link = k
            if k == 1:
                det = self.l0 * cq
                if abs(det) < SINGULAR_COS * self.l0:
                    self.fx = self.fy = self.moment = 0.0
                else:
                    f_n = (r0 - r1) / det
                    mu = r1 - self.d_hat * f_n
                    self.fx = -f_n * s1
                    self.fy = f_n * c1
                    self.moment = mu
                    f_abs = math.sqrt(self.fx * self.fx + self.fy * self.fy)
                    normal = -self.fx * s1 + self.fy * c1
                    if f_abs >= self.min_force and f_abs != 0.0 and abs(normal) > 1e-9 * f_abs:
                        d = self.d_hat + self.adapt * mu / normal
                        self.d_hat = min(max(d, 0.0), self.l1)
            else:
                self.fx = self.fy = 0.0
                self.moment = r0
            self.dist = self.d_hat
        else:
            self.last_link = -1
            self.fx = self.fy = self.dist = self.moment = 0.0
        # Computed torque, saturated.
        w1 = qd0 + qd1
        v0 = self.kd0 * -qd0 + self.kp0 * (self.qd0_ - q0)
        v1 = self.kd1 * -qd1 + self.kp1 * (self.qd1_ - q1)
        t0 = m00 * v0 + m01 * v1 + h * qd1 * qd0 + h * w1 * qd1 + gr0
        t1 = m01 * v0 + m11 * v1 - h * qd0 * qd0 + gr1
        lim0, lim1 = self.lim0, self.lim1
        self.tau0 = t0 = -lim0 if t0 < -lim0 else (lim0 if t0 > lim0 else t0)
        self.tau1 = t1 = -lim1 if t1 < -lim1 else (lim1 if t1 > lim1 else t1)
        self.steps += 1
        return t0, t1

    def outputs(self) -> list[float]:
        """The last tick's outputs in the order of `scenario.COLUMNS`."""
        return [
            self.tau0,
            self.tau1,
            self.r0,
            self.r1,
            self.rerr0,
            self.rerr1,
            self.fx,
            self.fy,
            self.dist,
            self.moment,
        ]


class NumpyCycle2(NumpyCycle):
    """The cycle in pure NumPy, as a NumPy user writes it for 2 links: small arrays, ``@``,
    ``np.linalg.solve`` for the 2×2 contact system, ``np.clip`` for the saturation."""

    def __init__(self, p: CycleParams) -> None:
        assert p.n == 2
        (l0, _), (m0, m1), (c0, c1), (i0, i1) = p.lengths, p.masses, p.com, p.inertias
        self.lengths = np.array(p.lengths)
        self.a = i0 + i1 + m0 * c0 * c0 + m1 * (l0 * l0 + c1 * c1)
        self.b = m1 * l0 * c1
        self.e = i1 + m1 * c1 * c1
        self.gcoef = np.array([p.gravity * (m0 * c0 + m1 * l0), p.gravity * m1 * c1])
        self.kp = np.array(p.kp)
        self.kd = np.array(p.kd)
        self.k_i = np.array(p.observer_gain)
        self.threshold = np.array(p.threshold)
        self.limit = None if p.torque_limit is None else np.array(p.torque_limit)
        self.q_d = np.array(p.q_d)
        self.qd_d = np.zeros(2)
        self.qdd_d = np.zeros(2)
        self.dt = p.dt
        self.est_gain = p.estimator_gain
        self.min_force = p.min_force
        self.reset(np.zeros(2), np.zeros(2))

    def terms(self, q: np.ndarray, qd: np.ndarray):
        """sin/cos of the absolute angles, M, C qd, Cᵀ qd, g and the joint origins."""
        theta = np.cumsum(q)
        c = np.cos(theta)
        s = np.sin(theta)
        cq = c[1] * c[0] + s[1] * s[0]
        sq = s[1] * c[0] - c[1] * s[0]
        m01 = self.e + self.b * cq
        mass = np.array([[self.a + 2.0 * self.b * cq, m01], [m01, self.e]])
        h = -self.b * sq
        coriolis = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
        g = self.gcoef * c
        g[0] += g[1]
        origins = np.zeros((3, 2))
        origins[1:] = np.cumsum(self.lengths[:, None] * np.stack([c, s], axis=1), axis=0)
        return c, s, mass, coriolis @ qd, coriolis.T @ qd, g, origins

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        _, _, mass, _, ct_qd, g, _ = self.terms(q, qd)
        self.p0 = mass @ qd
        self.beta_prev = ct_qd - g
        self.integral = np.zeros(2)
        self.r = np.zeros(2)
        self.tau = np.zeros(2)
        self.r_err = np.zeros(2)
        self.steps = 0
        self.active = False
        self.link = -1
        self.last_link = -1
        self.d_hat = 0.0
        self.force = np.zeros(2)
        self.dist = 0.0
        self.moment = 0.0

    def estimate(self, c: np.ndarray, s: np.ndarray, origins: np.ndarray, r: np.ndarray) -> None:
        k = self.link
        if k != self.last_link:
            self.d_hat = 0.5 * float(self.lengths[k])
            self.last_link = k
        self.dist = self.d_hat
        if k == 0:
            self.force = np.zeros(2)
            self.moment = float(r[0])
            return
        x1 = np.array([c[1], s[1]])
        y1 = np.array([-s[1], c[1]])
        point = origins[1] + self.d_hat * x1
        arms = (point - origins[:2]) @ x1  # (P − o_i)·x_1
        det = arms[0] - arms[1]
        if abs(det) < SINGULAR_COS * self.lengths[0]:
            self.force = np.zeros(2)
            self.moment = 0.0
            return
        f_n, mu = np.linalg.solve(np.stack([arms, np.ones(2)], axis=1), r)
        self.force = f_n * y1
        self.moment = float(mu)
        f_abs = float(np.linalg.norm(self.force))
        normal = float(self.force @ y1)
        if f_abs >= self.min_force and f_abs != 0.0 and abs(normal) > 1e-9 * f_abs:
            d = self.d_hat + self.dt * self.est_gain * mu / normal
            self.d_hat = float(np.clip(d, 0.0, self.lengths[1]))
        self.dist = self.d_hat

    def outputs(self) -> list[float]:
        return [
            *self.tau,
            *self.r,
            *self.r_err,
            *self.force,
            self.dist,
            self.moment,
        ]
