"""A scenario written as TOML, validated, run, saved as a log file and read back: the files a
study keeps. The momentum observer is then replayed over the logged sensors at another gain,
and detection re-run offline on it.

    python examples/scenario_file.py [OUT_DIR]
"""

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import phri
from phri import calibration, io, replay, sim

TOML = """
name = "slow press"
duration = 2.0
seed = 1

[sensors]
decoding = 4
jitter_counts = 0.5

[friction]
model = "none"

[controller]
residual = "momentum"
threshold = [3.0, 0.8]
reaction = "none"

[hand]
link = 1
distance = 0.3
force = 8.0
t_start = 0.2
hold_time = 0.8
"""

scenario = sim.Scenario.from_toml(TOML)  # unknown keys and bad values raise phri.PhriError

# Thresholds for both observers from the same configuration without the hand: 1.25 × the
# largest residual of its free run (documentation page "calibration").
specs = [
    replay.ResidualSpec("momentum", "momentum"),
    replay.ResidualSpec("momentum50", "momentum", 50.0),
]
cal = calibration.calibrate_thresholds(scenario, residuals=specs)
for key, thr in cal.thresholds.items():
    print(f"{key:<11} threshold (N·m): {np.round(thr, 3)}")
scenario = scenario.replace(
    controller=replace(scenario.controller, threshold=tuple(cal.thresholds["momentum"]))
)

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
path = sim.run(scenario).save(out / "slow_press.npz")
log = io.load(path)  # checked: format, signals, lengths
name = log.meta["scenario"]["name"]
print(f"{path.name}: {len(log)} ticks, {len(log.names)} signals, scenario {name!r}")

# The controller ran K_I = 200 1/s; replay the quieter K_I = 50 observer over the same sensors
# and run detection offline on it.
arm = sim.Scenario.from_dict(log.meta["scenario"]).robot.build()
quiet = replay.replay_residuals(arm, log, specs[1:])["momentum50"]
detector = phri.CollisionDetector(cal.thresholds["momentum50"])
first = next(k for k, row in enumerate(quiet) if detector.update(row))
touch = int(np.argmax(log.contact_link >= 0))
print(f"hand touches at t = {touch * scenario.dt:.3f} s")
print(f"K_I = 200 (online) detects at t = {np.argmax(log.detected) * scenario.dt:.3f} s")
print(f"K_I = 50 (offline) detects at t = {first * scenario.dt:.3f} s")
assert np.argmax(log.detected) >= touch and first >= touch
