"""A three-link arm on the exact plant: a contact force is switched on at t = 0.5 s; the
controller detects it, finds the link and estimates the force and the point of contact.

    python examples/exact_plant.py
"""

import numpy as np
import phri

arm = phri.PlanarArm.uniform_rods([0.5, 0.4, 0.3], [8.0, 3.0, 1.5])  # horizontal plane
ctl = phri.Controller(arm, residual="momentum", threshold=0.5)  # K_I = 200 1/s
q_d = [0.2, 0.6, -0.4]
ctl.set_reference(q_d)
plant = phri.Plant(arm, dt=1e-3)  # the exact model, RK4 at 1 kHz
plant.set_state(q_d, [0.0, 0.0, 0.0])

# 2 s of closed loop in one call; a base-frame force of (6, -8) N acts 0.2 m along link 2.
log = phri.simulate(ctl, plant, 2000, force=[6.0, -8.0], link=2, distance=0.2, t_on=0.5)

onset = int(np.argmax(log["active"]))
print(f"detected at t = {log['time'][onset]:.3f} s on link {log['link'][-1]}")
print("estimated tau_ext (N·m):", np.round(log["r_momentum"][-1], 4))
print("true tau_ext (N·m):     ", np.round(log["tau_ext"][-1], 4))
print("estimated force (N):    ", np.round(log["est_force"][-1], 4), "(true: [6, -8])")
print(f"estimated point: {log['est_distance'][-1]:.4f} m along link 2 (true: 0.2)")
assert log["link"][-1] == 2 and abs(log["est_distance"][-1] - 0.2) < 1e-3
