"""The simulated world: a hand presses 10 N on the second link of an arm holding its pose, with
paper-like sensors (quantized encoder with jitter) and LuGre joint friction. The residuals
are compared with the force sensor's true contact torque J_cᵀF during the hold.

    python examples/simulated_press.py
"""

import numpy as np
from phri import sim

scenario = sim.held_contact(
    force=10.0, distance=0.3, sensors="paper", friction="lugre", hold_time=1.0, settle=0.3
)
log = sim.run(scenario)

hold = np.flatnonzero(log.hand_phase == sim.PHASES.index("hold"))[300:]  # after 0.3 s
true = log.contact_tau[hold].mean(axis=0)
force = log.contact_normal_force[hold].mean()
print(f"{scenario.ticks} ticks; measured force in the hold {force:.2f} N")
print("true J_cᵀF (N·m):        ", np.round(true, 3))
for name in ("r_error", "r_momentum"):
    r = log[name][hold]
    mean, std = np.round(r.mean(axis=0), 3), np.round(r.std(axis=0), 3)
    print(f"{name:<10} mean (N·m):", mean, " std:", std)
# At rest every residual also carries the friction torque that helps hold the arm.
print("joint friction (N·m):    ", np.round(log.tau_friction[hold].mean(axis=0), 3))
assert log.detected[hold].all() and (log.detected_link[hold] == 1).all()
