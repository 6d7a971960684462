"""The simulated world's loop with every formula in plain Python (LuGre and viscous–Coulomb
friction, the encoder, the velocity estimators, the motors), pymunk stepped through its public
API (body properties, `Space.step`) and the contacts read with a post_solve callback
(`pymunk_reference.PostSolveSensor`): an independent implementation of what the package computes
in Rust, and the oracle of `test_sim_equivalence.py` and `test_sim_loop.py`.

`run_in_python(scenario)` builds the scene with `phri.sim.Simulation` (bodies, joints, the hand and
the obstacles, the controller) and runs this loop on it, returning the log's signals by name.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
import phri
from phri import sim
from pymunk_reference import PostSolveSensor


# ================================================================================ friction
def _lugre(model: sim.LuGre):
    inv_vs = 1.0 / model.stribeck_velocity
    params = list(
        zip(
            model.coulomb,
            [fs - fc for fs, fc in zip(model.static, model.coulomb, strict=True)],
            model.stiffness,
            model.damping,
            model.viscous,
            strict=True,
        )
    )
    z_all = [0.0] * model.n

    def torques(qd: list[float], h: float) -> list[float]:
        inv_h = 1.0 / h
        out = []
        for k, (fc, dfs, s0, s1, s2) in enumerate(params):
            v, z = qd[k], z_all[k]
            g = fc + dfs * math.exp(-((v * inv_vs) ** 2))
            if v != 0.0 and g > 0.0:
                a = s0 * abs(v) / g
                z_ss = g / s0 if v > 0.0 else -g / s0
                z_new = z_ss + (z - z_ss) * math.exp(-a * h)
            elif g > 0.0:
                z_new = z
            else:
                z_new = 0.0
            out.append(s0 * z_new + s1 * (z_new - z) * inv_h + s2 * v)
            z_all[k] = z_new
        return out

    return torques


def friction_of(model: sim.FrictionModel):
    """torques(qd, h) of the world's friction model, in Python."""
    if isinstance(model, sim.LuGre):
        return _lugre(model)
    if isinstance(model, sim.ViscousCoulomb):
        inv = 1.0 / model.smoothing_velocity
        coef = list(zip(model.viscous, model.coulomb, strict=True))
        return lambda qd, h: [
            b * v + fc * math.tanh(v * inv) for (b, fc), v in zip(coef, qd, strict=True)
        ]
    return lambda qd, h: [0.0] * model.n


# ================================================================================= sensors
class Sensors:
    """The per-tick sensor formulas in Python, with the random sequences the seed gives."""

    def __init__(self, s: sim.SensorSet, n: int, dt: float, ticks: int, seed: int) -> None:
        enc_seed, motor_seed = np.random.SeedSequence(seed).spawn(2)
        enc, vel, motor = s.encoder, s.velocity, s.motor
        self.quantum = enc.quantum
        self.jitter = None
        if enc.jitter_counts > 0.0 and enc.decoding:
            rng = np.random.default_rng(enc_seed)
            self.jitter = rng.normal(0.0, enc.jitter_counts, size=(ticks, n)).tolist()
        self.noise = None
        if any(v > 0.0 for v in motor.noise_std):
            rng = np.random.default_rng(motor_seed)
            draws = rng.standard_normal(size=(ticks, n)) * np.asarray(motor.noise_std)
            self.noise = draws.tolist()
        self.lim = [(-v, v) for v in motor.limits]
        self.kind, self.dt = vel.describe()["velocity"], dt
        if self.kind == "tracking":
            wn = 2.0 * math.pi * vel.bandwidth_hz
            root = cmath.sqrt(vel.damping**2 - 1.0)
            z1 = cmath.exp((-vel.damping + root) * wn * dt)
            z2 = cmath.exp((-vel.damping - root) * wn * dt)
            trace, det = (z1 + z2).real, (z1 * z2).real
            self.b = 1.0 - det
            self.a = (2.0 - self.b - trace) / dt
        elif self.kind == "lowpass":
            self.alpha = math.exp(-2.0 * math.pi * vel.cutoff_hz * dt)

    def measure(self, i: int, q: list[float]) -> list[float]:
        quantum = self.quantum
        if not quantum:
            return list(q)
        inv = 1.0 / quantum
        if self.jitter is None:
            return [math.floor(x * inv + 0.5) * quantum for x in q]
        return [
            math.floor(x * inv + j + 0.5) * quantum for x, j in zip(q, self.jitter[i], strict=True)
        ]

    def reset(self, qm: list[float], qd: list[float]) -> None:
        self.th, self.w = list(qm), list(qd)

    def velocity(self, qm: list[float], qd: list[float]) -> list[float]:
        if self.kind == "tracking":
            for k, x in enumerate(qm):
                e = x - self.th[k]
                wk = self.w[k] + self.a * e
                self.w[k] = wk
                self.th[k] += self.dt * wk + self.b * e
            return list(self.w)
        if self.kind == "lowpass":
            gain = (1.0 - self.alpha) / self.dt
            for k, x in enumerate(qm):
                self.w[k] = self.alpha * self.w[k] + gain * (x - self.th[k])
                self.th[k] = x
            return list(self.w)
        return list(qd)

    def motor(self, i: int, tau: list[float]) -> list[float]:
        if self.noise is not None:
            tau = [t + e for t, e in zip(tau, self.noise[i], strict=True)]
        return [
            lo if t < lo else hi if t > hi else t for t, (lo, hi) in zip(tau, self.lim, strict=True)
        ]


# ==================================================================================== loop
def run_in_python(scenario: sim.Scenario, reference: tuple | None = None) -> dict[str, np.ndarray]:
    """Runs `scenario` through the Python loop; the signals by their log names.
    `reference`: (q_d, qd_d, qdd_d) arrays of (ticks, n) replacing the scenario's trajectory."""
    s = sim.Simulation(scenario)
    world, ctl, n, dt, ticks = s.world, s.controller, s.n, s.dt, s.ticks
    friction = friction_of(world.friction)
    sensor = PostSolveSensor(world)
    for i, part in enumerate(world.human_parts):
        sensor.register(part.shape, i)
    hand, obstacles = s.human.hand, s.human.obstacles
    bodies, h = world.bodies, world.h

    def world_step(tau: list[float]) -> list[float]:
        acc = [0.0] * n
        for _ in range(world.substeps):
            w = [b.angular_velocity for b in bodies]
            qd = [w[0]] + [w[k] - w[k - 1] for k in range(1, n)]
            tf = friction(qd, h)
            net_next = 0.0
            for k in range(n - 1, -1, -1):
                net = tau[k] - tf[k]
                bodies[k].torque = net - net_next
                net_next = net
                acc[k] += tf[k]
            world.space.step(h)
        inv = 1.0 / world.substeps
        return [a * inv for a in acc]

    def state() -> tuple[list[float], list[float]]:
        q, qd, pa, pw = [], [], 0.0, 0.0
        for b in bodies:
            q.append(b.angle - pa)
            qd.append(b.angular_velocity - pw)
            pa, pw = b.angle, b.angular_velocity
        return q, qd

    world.set_state(s.q0, s.qd0)
    q, qd = state()
    sens = Sensors(s.sensors, n, dt, ticks, scenario.seed)
    sens.reset(sens.measure(0, q), qd)
    ctl.reset(np.array(sens.measure(0, q)), np.array(qd))
    traj = scenario.trajectory
    q_d, qd_d, qdd_d = reference if reference is not None else (s._q_d, s._qd_d, s._qdd_d)
    per_tick = reference is not None or traj.kind not in ("hold", "sinusoid")
    if per_tick:
        pass
    elif traj.kind == "hold":
        ctl.set_reference(s._q_d[0], s._qd_d[0], s._qdd_d[0])
    elif traj.kind == "sinusoid":
        zeros = (0.0,) * n
        ctl.set_sinusoid(
            np.asarray(traj.offset or zeros),
            np.asarray(traj.amplitude or zeros),
            np.asarray(traj.omega or zeros) / (2.0 * math.pi),
            np.asarray(traj.phase or zeros),
        )
    names = ["q_true", "qd_true", "q_meas", "qd_meas", "tau_cmd", "tau_applied", "tau_friction"]
    rows: dict[str, list] = {k: [] for k in [*names, "controller", "contact", "human"]}
    for i in range(ticks):
        t = i * dt
        if per_tick:
            ctl.set_reference(q_d[i], qd_d[i], qdd_d[i])
        qm = sens.measure(i, q)
        qdm = sens.velocity(qm, qd)
        tau_cmd = list(ctl.step_scalars(*qm, *qdm))
        c_state = list(ctl.state_row())
        tau_app = sens.motor(i, tau_cmd)
        if hand is not None:
            hand.update(t, dt)
        tau_f = world_step(tau_app)
        q_next, qd_next = state()
        for name, v in zip(names, (q, qd, qm, qdm, tau_cmd, tau_app, tau_f), strict=True):
            rows[name].append(v)
        rows["controller"].append(c_state)
        rows["contact"].append(sensor.collect(q_next))
        human = hand.state() if hand is not None else []
        for ob in obstacles:
            human.extend(ob.displacement())
        rows["human"].append(human)
        q, qd = q_next, qd_next
    out = {name: np.array(rows[name]) for name in names}
    c = np.array(rows["controller"])
    out["r_momentum"], out["r_error"] = c[:, :n], c[:, n : 2 * n]
    out["r_reaction"] = c[:, 2 * n : 3 * n]
    out["detected"] = c[:, 3 * n] > 0.5
    at = {name: i for i, name in enumerate(ctl.state_layout)}
    out["est_force"] = c[:, at["est_force[0]"] : at["est_force[1]"] + 1]
    out["est_distance"] = c[:, at["est_distance"]]
    reasons = phri.Controller.estimate_reasons()
    out["est_reason_text"] = np.array([reasons[int(v)] for v in c[:, -1]])
    k = np.array(rows["contact"])
    fields = ["contact_link", "contact_distance", "contact_lateral"]
    for j, name in enumerate(fields):
        out[name] = k[:, j]
    out["contact_point"], out["contact_force"] = k[:, 3:5], k[:, 5:7]
    out["contact_normal_force"], out["contact_part"] = k[:, 7], k[:, 8]
    out["contact_pairs"], out["contact_tau"] = k[:, 9], k[:, 10:]
    hm = np.array(rows["human"])
    if hand is not None:
        out["hand_wrist"], out["hand_position"] = hm[:, 0:2], hm[:, 2:4]
        out["hand_spring_force"], out["hand_phase"] = hm[:, 4], hm[:, 5]
        hm = hm[:, 6:]
    if obstacles:
        out["obstacle_displacement"] = hm.reshape(ticks, -1, 2)
    return out
