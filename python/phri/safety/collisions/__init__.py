"""Unexpected collisions: a moving arm runs into a body part; reactions compared on the same runs.

A `CollisionCase` describes one run on the default robot: joint 0 sweeps (minimum jerk) so that
the point at `distance_m` on `link` meets a body part (`BODY_PARTS`: hand, lower arm, chest,
head) at `speed_m_s` along the link's normal, and the reference carries on `depth_m` past the
part's undeformed surface (the arm "wants" to go through). `clamped` backs the part by a wall.
`reaction` is the controller's reaction: "none", "stop", "impedance" (joint impedance with low
stiffness), "strategy" (the paper's), "reflex" (τ = g + K_R r for a short phase, then a
latched hold) or "brake" (τ = g − k_B M q̇, the recommended reaction). `build_case` makes it a
`phri.sim` scenario, `run_case` simulates and measures it (`collision_metrics`),
`compare_reactions` runs one case with every reaction, and `collision_benchmark` runs the grid
of body parts × speeds × free and clamped × reactions (`benchmark`).

**The body-part model.** phri.sim's obstacle is one rigid shape of mass m on a spring–damper
mount. A rigid contact transfers the momentum μ·v (μ the reduced mass of arm and part) within one
physics substep, which the 1 kHz force sensor reads as a spike of μ v / 1 ms in the first tick —
for the ISO/TS 15066 hand mass of 0.6 kg at 0.5 m/s ~220 N, whatever the reaction: the spike is
over before any controller can act. The part is therefore modelled as a light contact surface
(`surface_mass_kg`, 0.05 kg: skin and soft tissue; spike ~25 N at 0.5 m/s) on a spring whose
stiffness is the region's effective spring constant (ISO/TS 15066 Table A.3, from the limit
table) in series with how firmly the person holds the part (`support_stiffness_n_per_m`,
project choice) for a free part, or the spring constant alone for a clamped part (rigid wall
behind it). The peak force of a free impact is then ~v √(k m_robot) and builds over a few ms;
it, the force after the first 20 ms (`peak_force_after_n`), the impulse and the clamping force
are what reactions can change, and what `compare_reactions` shows. A two-mass body model
(surface spring, then the part's effective mass on its support) is not available in phri.sim.

**What the reactions do in a clamp.** "stop" latches the *measured* position of the detection
tick. The paper's servo is soft at the contact point (the stiffness M K_P seen through the
Jacobian: a few N/mm on link 0, well under 1 N/mm on link 1) compared with clamped tissue
(25–150 N/mm), so the part pushes the arm back until the force is about the servo stiffness
times the penetration at detection: the stop keeps pressing with that force (a few N with the
momentum residual, ~15 N with the slower error residual) for as long as it is latched. The
strategy and the impedance keep tracking q_d with more compliance: a clamp deep inside q_d
stays pressed and is let go only when the task retreats (`retreat=True`); in a stiff clamp
they alternate between yielding and pressing (re-impacts, ~8 Hz), and the strategy's loop is
unstable against the tissue's spring (docs/reaction.md). The reflex pushes the arm back along
the contact force and then holds clear. The brake stops the arm within ~10 ms and lets the part
push it away: one contact, and the part is free.

Modules: `cases` (what a case is, the named cases), `build` (a case made a scenario), `run`
(simulation), `metrics` (what is measured), `benchmark` (the grid and its verdicts). The
comparison table and the force plot are in `phri.report`. Units: m, m/s, s, N, N·s, kg,
N/m; times in the metrics are s unless the name says ms.
"""

from .benchmark import (
    BENCHMARK_SPEEDS_M_S,
    RECOMMENDED_REACTION,
    YIELDING_REACTIONS,
    benchmark_summary,
    collision_benchmark,
    first_impact_limits,
)
from .build import BuiltCase, build_case
from .cases import BODY_PARTS, REACTIONS, BodyPart, CollisionCase, clamping, hand_collision
from .metrics import (
    CONTACT_FORCE_N,
    REIMPACT_FORCE_N,
    REIMPACT_GAP_S,
    collision_metrics,
    contact_count,
)
from .run import CaseResult, compare_reactions, run_case

__all__ = [
    "BENCHMARK_SPEEDS_M_S",
    "BODY_PARTS",
    "CONTACT_FORCE_N",
    "REACTIONS",
    "RECOMMENDED_REACTION",
    "REIMPACT_FORCE_N",
    "REIMPACT_GAP_S",
    "YIELDING_REACTIONS",
    "BodyPart",
    "BuiltCase",
    "CaseResult",
    "CollisionCase",
    "benchmark_summary",
    "build_case",
    "clamping",
    "collision_benchmark",
    "collision_metrics",
    "compare_reactions",
    "contact_count",
    "first_impact_limits",
    "hand_collision",
    "run_case",
]
