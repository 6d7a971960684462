"""An unexpected collision: the moving arm runs into a free hand at 0.5 m/s. Without a reaction
it keeps pushing past the hand's ISO/TS 15066 limit; the torque reflex backs off at once.

    python examples/collision.py
"""

from phri import report
from phri.safety import collisions, default_limits

case = collisions.hand_collision()  # link 1 meets the hand 0.15 m from the elbow
results = collisions.compare_reactions(case, ["none", "reflex"])
print(report.format_comparison(results))

limit = default_limits()["hand"].quasi_static_force_n
none, reflex = (r.metrics for r in results)
print(f"detected after {reflex['detection_delay_ms']:.0f} ms on link {reflex['isolated_link']}")
print(
    f"peak force: {none['peak_force_n']:.0f} N without a reaction, "
    f"{reflex['peak_force_n']:.0f} N with the reflex (limit {limit:.0f} N)"
)
assert none["peak_force_n"] > limit > reflex["peak_force_n"]
