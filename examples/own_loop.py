"""Your own control loop: one `Controller.step` per period with the measured state. A push on
the second link starts at t = 0.5 s; the reaction strategy (the paper's, sign corrected) makes
the arm yield by the assigned compliance (M K_P)⁻¹ (I + M K_C) tau_ext. With the momentum
residual K_C defaults to 80 % of its stability bound (documentation page "reaction").

    python examples/own_loop.py
"""

import numpy as np
import phri

arm = phri.PlanarArm.default()  # two links, 0.5 m and 0.4 m, 8 kg and 3 kg
q_d = np.array([0.0, 0.6])
ctl = phri.Controller(arm, residual="momentum", reaction="strategy", threshold=[2.0, 0.5])
ctl.set_reference(q_d)
plant = phri.Plant(arm, dt=ctl.dt)
plant.set_state(q_d, [0.0, 0.0])
force = np.array([0.0, -10.0])  # N, base frame, 0.3 m along link 1 (the paper's link 2)

for k in range(3000):
    q, qd = plant.q, plant.qd
    tau = ctl.step(q, qd)  # measured state in, saturated torque out
    push = force if k >= 500 else np.zeros(2)
    plant.step(tau, force=push, link=1, distance=0.3)

settings = ctl.settings
tau_ext = arm.contact_torque(plant.q, 1, 0.3, force)
assigned = phri.assigned_deflection(arm, plant.q, tau_ext, settings["kp"], settings["kc"])
print(f"detected: {ctl.active}, on link {ctl.link}; K_C = {settings['kc'][0]:.3f} 1/(kg·m²)")
print("deflection q − q_d (rad):", np.round(plant.q - q_d, 5))
print("assigned compliance (rad):", np.round(assigned, 5))
assert np.allclose(plant.q - q_d, assigned, rtol=1e-3)
