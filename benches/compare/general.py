"""Reference implementations of phri's cycle for any n: pure NumPy, and Pinocchio for the dynamics
terms with the same NumPy glue (observer, detection, estimate, computed torque).

For benchmarking only (see the package docstring): no validation, only the benchmark's settings.

NumPy: in absolute angles θ = T q (T lower-triangular ones) the model is
`M = Tᵀ (D ∘ cos(θ_a − θ_b)) T`, `C = Tᵀ (D ∘ sin(θ_a − θ_b) θ̇_b) T`, `g = Tᵀ (g0 G ∘ cos θ)`
with constant D and G (as in phri's arm.rs), built as explicit n×n arrays. Contact on link
k ≥ 2: least squares over joints 0..k for (Fx, Fy, mu/L) with the conditioning test of phri
(eigenvalue ratio of the normal matrix); k = 1: the normal-force model; k = 0: torque only.

Pinocchio: ``crba`` (M, upper triangle), ``computeCoriolisMatrix``, ``computeGeneralizedGravity``
and ``forwardKinematics`` (joint origins and link axes) on a chain of revolute-z joints; the rest
as in NumPy.
"""

from __future__ import annotations

import numpy as np

from .scenario import CycleParams

SINGULAR_COS = 1e-6
SINGULAR_EIG_RATIO = 1e-10


class NumpyCycle:
    """The cycle in pure NumPy for any n (explicit n×n matrices)."""

    def __init__(self, p: CycleParams) -> None:
        n = p.n
        self.n = n
        lengths = np.array(p.lengths)
        masses = np.array(p.masses)
        com = np.array(p.com)
        inertias = np.array(p.inertias)
        outboard = np.concatenate([np.cumsum(masses[::-1])[::-1][1:], [0.0]])
        g_coef = masses * com + lengths * outboard
        diag = inertias + masses * com**2 + lengths**2 * outboard
        a = np.arange(n)
        lo, hi = np.minimum.outer(a, a), np.maximum.outer(a, a)
        d = lengths[lo] * g_coef[hi]
        d[a, a] = diag
        self.d = d
        self.tri = np.tri(n)
        self.lengths = lengths
        self.g_theta = p.gravity * g_coef
        self.kp = np.array(p.kp)
        self.kd = np.array(p.kd)
        self.k_i = np.array(p.observer_gain)
        self.threshold = np.array(p.threshold)
        self.limit = None if p.torque_limit is None else np.array(p.torque_limit)
        self.q_d = np.array(p.q_d)
        self.qd_d = np.zeros(n)
        self.qdd_d = np.zeros(n)
        self.dt = p.dt
        self.est_gain = p.estimator_gain
        self.min_force = p.min_force
        self.reset(self.q_d.copy(), np.zeros(n))

    def terms(self, q: np.ndarray, qd: np.ndarray):
        """(cos θ, sin θ, M, C qd, Cᵀ qd, g, joint origins (n + 1, 2))."""
        t = self.tri
        theta = t @ q
        c = np.cos(theta)
        s = np.sin(theta)
        cos_d = np.multiply.outer(c, c) + np.multiply.outer(s, s)
        sin_d = np.multiply.outer(s, c) - np.multiply.outer(c, s)
        mass = t.T @ (self.d * cos_d) @ t
        w = t @ qd
        c_theta = self.d * sin_d * w  # column b scaled by θ̇_b
        c_qd = t.T @ (c_theta @ w)
        ct_qd = t.T @ (c_theta.T @ w)
        g = t.T @ (self.g_theta * c)
        origins = np.zeros((self.n + 1, 2))
        origins[1:] = np.cumsum(self.lengths[:, None] * np.stack([c, s], axis=1), axis=0)
        return c, s, mass, c_qd, ct_qd, g, origins

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        n = self.n
        _, _, mass, _, ct_qd, g, _ = self.terms(q, qd)
        self.p0 = mass @ qd
        self.beta_prev = ct_qd - g
        self.integral = np.zeros(n)
        self.r = np.zeros(n)
        self.tau = np.zeros(n)
        self.r_err = np.zeros(n)
        self.steps = 0
        self.active = False
        self.link = -1
        self.last_link = -1
        self.d_hat = 0.0
        self.force = np.zeros(2)
        self.dist = 0.0
        self.moment = 0.0

    def step(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        c, s, mass, c_qd, ct_qd, g, origins = self.terms(q, qd)
        beta = ct_qd - g
        if self.steps > 0:
            self.integral += self.dt * (self.tau + self.r) + 0.5 * self.dt * (self.beta_prev + beta)
            self.r = self.k_i * (mass @ qd - self.p0 - self.integral)
        self.beta_prev = beta
        r = self.r
        self.r_err = mass @ (self.kp * (q - self.q_d))
        above = np.nonzero(np.abs(r) > self.threshold)[0]
        if not self.active:
            if above.size:
                self.active = True
                self.link = int(above[-1])
        else:
            if above.size:
                self.link = int(above[-1])
            if np.all(np.abs(r) < self.threshold):
                self.active = False
        if self.active:
            self.estimate(c, s, origins, r)
        else:
            self.last_link = -1
            self.force = np.zeros(2)
            self.dist = self.moment = 0.0
        v = self.qdd_d + self.kd * (self.qd_d - qd) + self.kp * (self.q_d - q)
        tau = mass @ v + c_qd + g
        if self.limit is not None:
            tau = np.clip(tau, -self.limit, self.limit)
        self.tau = tau
        self.steps += 1
        return tau

    def estimate(self, c: np.ndarray, s: np.ndarray, origins: np.ndarray, r: np.ndarray) -> None:
        k = self.link
        if k != self.last_link:
            self.d_hat = 0.5 * float(self.lengths[k])
            self.last_link = k
        self.dist = self.d_hat
        self.force = np.zeros(2)
        self.moment = 0.0
        if k == 0:
            self.moment = float(r[0])
            return
        x_k = np.array([c[k], s[k]])
        y_k = np.array([-s[k], c[k]])
        if k == 1:
            det = float(origins[1] @ x_k)
            if abs(det) < SINGULAR_COS * self.lengths[0]:
                return
            f_n = (r[0] - r[1]) / det
            force = f_n * y_k
            moment = r[1] - self.d_hat * f_n
        else:
            point = origins[k] + self.d_hat * x_k
            scale = float(np.sum(self.lengths[: k + 1]))
            rel = point - origins[: k + 1]
            rows = np.column_stack([-rel[:, 1], rel[:, 0], np.full(k + 1, scale)])
            normal_matrix = rows.T @ rows
            eig = np.linalg.eigvalsh(normal_matrix)
            if not eig[-1] > 0.0 or eig[0] <= SINGULAR_EIG_RATIO * eig[-1]:
                return
            gamma = np.linalg.solve(normal_matrix, rows.T @ r[: k + 1])
            force = gamma[:2]
            moment = gamma[2] * scale
        self.force = force
        self.moment = float(moment)
        f_abs = float(np.hypot(force[0], force[1]))
        normal = float(force @ y_k)
        if f_abs >= self.min_force and f_abs != 0.0 and abs(normal) > 1e-9 * f_abs:
            d = self.d_hat + self.dt * self.est_gain * self.moment / normal
            self.d_hat = float(np.clip(d, 0.0, self.lengths[k]))
        self.dist = self.d_hat

    def outputs(self) -> list[float]:
        return [*self.tau, *self.r, *self.r_err, *self.force, self.dist, self.moment]


def pinocchio_available() -> bool:
    try:
        import pinocchio  # noqa: F401
    except ImportError:
        return False
    return True


def pinocchio_model(p: CycleParams):
    """The planar arm as a Pinocchio chain of revolute-z joints (x along each link, gravity
    along −y)."""
    import pinocchio as pin

    model = pin.Model()
    parent = 0
    placement = pin.SE3.Identity()
    for k in range(p.n):
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{k}")
        rot = p.inertias[k] * np.eye(3)
        inertia = pin.Inertia(p.masses[k], np.array([p.com[k], 0.0, 0.0]), rot)
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
        placement = pin.SE3(np.eye(3), np.array([p.lengths[k], 0.0, 0.0]))
    model.gravity = pin.Motion(np.array([0.0, -p.gravity, 0.0]), np.zeros(3))
    return model


class PinocchioCycle(NumpyCycle):
    """Pinocchio for M, C, g and the kinematics; NumPy for the rest of the cycle."""

    def __init__(self, p: CycleParams) -> None:
        import pinocchio as pin

        self.pin = pin
        self.model = pinocchio_model(p)
        self.data = self.model.createData()
        self.joints = list(range(1, p.n + 1))
        super().__init__(p)

    def terms(self, q: np.ndarray, qd: np.ndarray):
        pin, model, data = self.pin, self.model, self.data
        upper = pin.crba(model, data, q)
        mass = np.triu(upper) + np.triu(upper, 1).T
        coriolis = pin.computeCoriolisMatrix(model, data, q, qd)
        g = pin.computeGeneralizedGravity(model, data, q)
        pin.forwardKinematics(model, data, q)
        omi = data.oMi
        origins = np.zeros((self.n + 1, 2))
        c = np.empty(self.n)
        s = np.empty(self.n)
        for k in self.joints:
            m = omi[k]
            origins[k - 1] = m.translation[:2]
            c[k - 1] = m.rotation[0, 0]
            s[k - 1] = m.rotation[1, 0]
        origins[self.n] = origins[self.n - 1] + self.lengths[-1] * np.array([c[-1], s[-1]])
        return c, s, mass, coriolis @ qd, coriolis.T @ qd, g, origins
