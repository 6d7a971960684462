"""phri: sensorless collision detection, contact estimation and reaction for planar robot arms.

The math lives in Rust (``phri._core``); this package re-exports it with a stable surface.
SI units everywhere (m, kg, s, N, N·m, rad); links and joints are indexed from 0.
The pymunk simulation is in :mod:`phri.sim` and is not imported here.
"""

from phri._core import (
    CollisionDetector,
    ComputedTorque,
    ContactEstimate,
    ContactEstimator,
    Controller,
    DomainError,
    JointImpedance,
    MomentumObserver,
    PhriError,
    PlanarArm,
    Plant,
    ShapeError,
    SingularityError,
    StabilityError,
    __version__,
    assigned_deflection,
    error_residual,
    max_stable_kc,
    replay_observer,
    simulate,
)

__all__ = [
    "CollisionDetector",
    "ComputedTorque",
    "ContactEstimate",
    "ContactEstimator",
    "Controller",
    "DomainError",
    "JointImpedance",
    "MomentumObserver",
    "PhriError",
    "PlanarArm",
    "Plant",
    "ShapeError",
    "SingularityError",
    "StabilityError",
    "__version__",
    "assigned_deflection",
    "error_residual",
    "max_stable_kc",
    "replay_observer",
    "simulate",
]
