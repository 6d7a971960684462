"""Type stub of ``phri._core``, the Rust extension module (crates/phri-py).

Checked against the built module by ``python -m mypy.stubtest phri._core``: keep every name,
parameter name, default and kind (property, staticmethod) as the binding declares it.

Conventions (SPEC §1): SI units (m, kg, s, N, N·m, rad); links and joints indexed from 0;
base frame with gravity along −y; a point Jacobian has rows (vx, vy, omega_z).

Layout: type aliases; exceptions; the model (`PlanarArm`); the plant (`Plant`). New classes
(observers, detection, control, contact estimation, the 1 kHz controller) get a section each,
in the order of the core modules.
"""

from typing import ClassVar, TypeAlias, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "DomainError",
    "PhriError",
    "PlanarArm",
    "Plant",
    "ShapeError",
    "SingularityError",
    "StabilityError",
    "__version__",
]

__version__: str
"""The version of the Rust crates (the package version)."""

# ---------------------------------------------------------------------------------------------
# Type aliases (stub-only; not importable at runtime)
# ---------------------------------------------------------------------------------------------

_FloatArray: TypeAlias = NDArray[np.float64]
"""Every array phri returns: a fresh, writeable, C-contiguous float64 array."""

_Vector: TypeAlias = ArrayLike
"""A length-n vector: a float64 array (no copy), a list or tuple of numbers, anything
``numpy.asarray(x, float64)`` reads as 1-D, or (for n = 1) a scalar. Wrong lengths raise
`ShapeError`, NaN/inf `DomainError`, anything else that is not numbers `PhriError`."""

_Force: TypeAlias = ArrayLike
"""A base-frame planar force (Fx, Fy) in N: two numbers."""

_Log: TypeAlias = ArrayLike
"""A (T, k) array-like of T rows, one per control period (a 1-D array is refused)."""

# ---------------------------------------------------------------------------------------------
# Exceptions: every bad input raises PhriError or a subclass; messages name the argument
# ---------------------------------------------------------------------------------------------

class PhriError(ValueError):
    """Every bad input to phri raises this (a ValueError); the message names the argument."""

class ShapeError(PhriError):
    """An argument has the wrong length or shape (``q: expected 2 values, got 3``)."""

class DomainError(PhriError):
    """A value is NaN/inf, not positive, or outside its allowed range (including link indices),
    e.g. ``masses[1]: must be > 0, got -1.0``."""

class StabilityError(PhriError):
    """A configuration (e.g. reaction gains with the momentum residual) would be unstable."""

class SingularityError(PhriError):
    """A matrix that must be invertible is singular."""

# ---------------------------------------------------------------------------------------------
# The model (SPEC §2): M(q) qdd + C(q, qd) qd + g(q) = tau + tau_ext
# ---------------------------------------------------------------------------------------------

@final
class PlanarArm:
    """A planar serial arm of n revolute joints about z (SPEC §2). Immutable; compares equal to
    an arm with the same parameters; pickles by its parameters; not hashable."""

    __hash__: ClassVar[None]  # type: ignore[assignment]

    def __new__(
        cls,
        lengths: _Vector,
        masses: _Vector,
        com: _Vector,
        inertias: _Vector,
        gravity: float | None = None,
    ) -> PlanarArm:
        """Builds an arm from per-link parameters, each of length n ≥ 1.

        lengths: link lengths l_k (m, > 0). masses: m_k (kg, > 0). com: distance c_k of the
        centre of mass from joint k along link k (m, in [0, l_k]). inertias: I_k about the
        centre of mass (kg·m², > 0). gravity: g0 (m/s², acting along −y of the base frame;
        None or 0 for an arm moving in a horizontal plane).
        """

    @staticmethod
    def default() -> PlanarArm:
        """The SPEC §7 robot: uniform rods l = (0.5, 0.4) m, m = (8, 3) kg, c = l/2,
        I = m l²/12, horizontal plane (g0 = 0)."""

    @staticmethod
    def uniform_rods(
        lengths: _Vector, masses: _Vector, gravity: float | None = None
    ) -> PlanarArm:
        """An arm of uniform rods: com = l/2 (m), I = m l²/12 (kg·m²); lengths in m, masses in
        kg, gravity in m/s² along −y."""

    @property
    def n(self) -> int:
        """Number of links (= joints)."""

    @property
    def lengths(self) -> _FloatArray:
        """Link lengths, shape (n,), m (a copy)."""

    @property
    def masses(self) -> _FloatArray:
        """Link masses, shape (n,), kg (a copy)."""

    @property
    def com(self) -> _FloatArray:
        """Centre-of-mass distance along each link from its joint, shape (n,), m (a copy)."""

    @property
    def inertias(self) -> _FloatArray:
        """Inertia of each link about its centre of mass, shape (n,), kg·m² (a copy)."""

    @property
    def gravity(self) -> float:
        """Gravity g0 along −y of the base frame, m/s² (0: horizontal plane)."""

    def mass_matrix(self, q: _Vector) -> _FloatArray:
        """M(q), shape (n, n), kg·m²: symmetric positive definite. q in rad."""

    def coriolis_matrix(self, q: _Vector, qd: _Vector) -> _FloatArray:
        """C(q, qd) in the Christoffel form (Ṁ = C + Cᵀ, Ṁ − 2C skew), shape (n, n), kg·m²/s.
        q in rad, qd in rad/s."""

    def gravity_torque(self, q: _Vector) -> _FloatArray:
        """g(q) = ∂U/∂q, shape (n,), N·m. q in rad."""

    def inverse_dynamics(self, q: _Vector, qd: _Vector, qdd: _Vector) -> _FloatArray:
        """tau = M qdd + C qd + g, shape (n,), N·m. q in rad, qd in rad/s, qdd in rad/s²."""

    def forward_dynamics(self, q: _Vector, qd: _Vector, tau: _Vector) -> _FloatArray:
        """qdd = M⁻¹ (tau − C qd − g), shape (n,), rad/s². q in rad, qd in rad/s, tau in N·m."""

    def joint_positions(self, q: _Vector) -> _FloatArray:
        """Positions of the base, each joint and the tip, shape (n + 1, 2), m (row 0 = base).
        q in rad."""

    def point_jacobian(self, q: _Vector, link: int, distance: float) -> _FloatArray:
        """Jacobian of the point at ``distance`` (m, in [0, l_link]) along ``link`` (0-based),
        shape (3, n), rows (vx, vy, omega_z) per unit joint velocity: m/rad and 1. Columns
        above ``link`` are zero. q in rad."""

    def contact_torque(
        self, q: _Vector, link: int, distance: float, force: _Force
    ) -> _FloatArray:
        """Joint torques J[:2]ᵀ F, shape (n,), N·m, of a base-frame force F = (Fx, Fy) (N) at
        ``distance`` (m) along ``link``. q in rad."""

    def kinetic_energy(self, q: _Vector, qd: _Vector) -> float:
        """½ qdᵀ M(q) qd, J. q in rad, qd in rad/s."""

    def potential_energy(self, q: _Vector) -> float:
        """U = Σ m_k g0 y_com,k, J (zero at y = 0). q in rad."""

    def __eq__(self, value: object, /) -> bool:
        """Equal parameters (False for anything that is not a PlanarArm)."""

    def __reduce__(
        self,
    ) -> tuple[
        type[PlanarArm], tuple[list[float], list[float], list[float], list[float], float]
    ]:
        """Pickling: rebuilt from (lengths, masses, com, inertias, gravity)."""

# ---------------------------------------------------------------------------------------------
# The exact-model plant
# ---------------------------------------------------------------------------------------------

@final
class Plant:
    """The exact model integrated by classical RK4 at a fixed period ``dt`` (s): the torque is
    held over each period, and an optional external force (base frame, N) acts at a distance
    (m) along a link, its point moving with the link (J(q)ᵀF re-evaluated at every RK4 stage).
    Starts at rest at q = 0."""

    def __new__(cls, arm: PlanarArm, dt: float = 0.001) -> Plant:
        """A plant for ``arm`` (copied) stepping ``dt`` seconds (> 0) per call."""

    def set_state(self, q: _Vector, qd: _Vector) -> None:
        """Sets the state (q in rad, qd in rad/s), resets the clock and the external torque."""

    def step(
        self,
        tau: _Vector,
        force: _Force | None = None,
        link: int | None = None,
        distance: float | None = None,
    ) -> None:
        """Advances one period with torque ``tau`` (N·m) and, optionally, a base-frame ``force``
        (N) at ``distance`` (m) on ``link`` (give all three or none). On error the state is
        unchanged."""

    def run(
        self,
        tau: _Log,
        forces: _Log | None = None,
        link: int | None = None,
        distance: float | None = None,
    ) -> tuple[_FloatArray, _FloatArray]:
        """Runs a torque log ``tau`` of shape (T, n) (N·m, row k held over period k), optionally
        with base-frame ``forces`` of shape (T, 2) (N) at ``distance`` (m) on ``link``.
        Returns ``(q, qd)``, each (T + 1, n) in rad and rad/s, row 0 the state at the start."""

    @property
    def q(self) -> _FloatArray:
        """Joint positions, shape (n,), rad (a copy)."""

    @property
    def qd(self) -> _FloatArray:
        """Joint velocities, shape (n,), rad/s (a copy)."""

    @property
    def time(self) -> float:
        """Simulated time since the last ``set_state`` (or construction), s."""

    @property
    def dt(self) -> float:
        """Integration period, s."""

    @property
    def external_torque(self) -> _FloatArray:
        """Joint torque J[:2]ᵀ F of the external force at the start of the last step, shape
        (n,), N·m (zeros after a step without force and after ``set_state``)."""
