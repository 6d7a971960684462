"""Type stub of ``phri._core``, the Rust extension module (crates/phri-py).

Checked against the built module by ``python -m mypy.stubtest phri._core``: keep every name,
parameter name, default and kind (property, staticmethod) as the binding declares it.

Conventions (docs/conventions.md): SI units (m, kg, s, N, N·m, rad); links and joints indexed from
0; base frame with gravity along −y; a point Jacobian has rows (vx, vy, omega_z).

Layout: type aliases; exceptions; the model (`PlanarArm`); the plant (`Plant`); residuals;
detection; control laws; contact estimation; the 1 kHz controller and its closed-loop batch.
"""

from collections.abc import Sequence
from typing import Any, ClassVar, Literal, TypeAlias, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phri._errors import DomainError as DomainError
from phri._errors import PhriError as PhriError
from phri._errors import PhriFileNotFoundError as PhriFileNotFoundError
from phri._errors import PhriTypeError as PhriTypeError
from phri._errors import ShapeError as ShapeError
from phri._errors import SingularityError as SingularityError
from phri._errors import StabilityError as StabilityError

__all__ = [
    "BRAKE_RATE",
    "DEFAULTS",
    "MAX_BUFFER_BYTES",
    "MAX_LINKS",
    "PAPER_TORQUE_LIMIT",
    "RECOMMENDED_ESTIMATOR_LAW",
    "RECOMMENDED_REACTION",
    "RESIDUALS",
    "CollisionDetector",
    "ComputedTorque",
    "ContactEstimate",
    "ContactEstimator",
    "Controller",
    "DomainError",
    "FourierTrajectory",
    "Identification",
    "JointFriction",
    "JointImpedance",
    "MomentumObserver",
    "PhriError",
    "PhriFileNotFoundError",
    "PhriTypeError",
    "PlanarArm",
    "Plant",
    "ShapeError",
    "SingularityError",
    "StabilityError",
    "_SimEncoder",
    "_SimFriction",
    "_SimMotor",
    "_SimVelocity",
    "_SimWorld",
    "__version__",
    "_sim_hypot",
    "_sim_joint_positions",
    "assigned_deflection",
    "base_parameters",
    "error_residual",
    "fourier_trajectory",
    "identify",
    "max_stable_kc",
    "reaction_stability",
    "replay_contact",
    "replay_observer",
    "replay_reaction_estimate",
    "replay_residual",
    "simulate",
    "zero_phase_velocity",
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
`ShapeError`, NaN/inf `DomainError`, anything else that is not numbers `PhriTypeError`."""

_Force: TypeAlias = ArrayLike
"""A base-frame planar force (Fx, Fy) in N: two numbers."""

_Gains: TypeAlias = ArrayLike
"""A per-joint setting: one number (every joint) or one per joint."""

_Log: TypeAlias = ArrayLike
"""A (T, k) array-like of T rows, one per control period (a 1-D array is refused)."""

# ---------------------------------------------------------------------------------------------
# Constants (the exception tree lives in phri._errors, re-exported above)
# ---------------------------------------------------------------------------------------------

#: The paper's motor limits (N·m) of the two-joint default robot: joint 0, joint 1.
PAPER_TORQUE_LIMIT: tuple[float, float]

#: The reaction phri recommends (docs/reaction.md): "brake".
RECOMMENDED_REACTION: str

#: The brake reaction's default rate (1/s).
BRAKE_RATE: float

#: The adaptive law phri recommends for the contact point (docs/contact-estimation.md):
#: "normalised". The estimator's own default stays the paper's "ratio".
RECOMMENDED_ESTIMATOR_LAW: str

#: The core's numeric defaults by the keyword that takes them (``dt``, ``estimator_gain``,
#: ``min_force``, ``reflex_duration``, ``reaction_filter``, ``brake_rate``, ``release_delay``,
#: ``cutoff_hz``, ``filter_order``, ``min_speed``, ``base_frequency``, ``harmonics``,
#: ``candidates``): the defaults the signatures show.
DEFAULTS: dict[str, float | int]

#: The residual generators by the name ``residual=`` takes (docs/residuals.md): the momentum
#: observer, the error residual, the disturbance observer, the super-twisting observer.
RESIDUALS: tuple[str, ...]

#: The most links an arm may have (docs/errors.md): larger arms raise `DomainError`.
MAX_LINKS: int

#: The largest buffer (bytes) allocated for a count the caller gives (a `simulate` log, a
#: `Plant.run` log, a sampled trajectory): larger requests raise `DomainError` before anything
#: is allocated.
MAX_BUFFER_BYTES: int

# ---------------------------------------------------------------------------------------------
# The model (docs/dynamics.md): M(q) qdd + C(q, qd) qd + g(q) = tau + tau_ext
# ---------------------------------------------------------------------------------------------

@final
class PlanarArm:
    """A planar serial arm of n revolute joints about z (docs/dynamics.md). Immutable; compares
    equal to an arm with the same parameters; pickles by its parameters; not hashable.

    Builds an arm from per-link parameters, each of length n ≥ 1.

    lengths: link lengths l_k (m, > 0). masses: m_k (kg, > 0). com: distance c_k of the
    centre of mass from joint k along link k (m, in [0, l_k]). inertias: I_k about the
    centre of mass (kg·m², > 0). gravity: g0 (m/s², acting along −y of the base frame;
    None or 0 for an arm moving in a horizontal plane). rotor_inertia: I_r,j of the motor
    of joint j about its axis (kg·m², ≥ 0; None: zeros). gear_ratio: N_j, signed, non-zero
    (the rotor turns N_j q̇_j relative to its stator; negative for a reversing gear; None:
    ones). The motor of joint j ≥ 1 rides on link j − 1 (docs/dynamics.md#the-drives);
    both None: no drives."""

    __hash__: ClassVar[None]  # type: ignore[assignment]

    def __new__(
        cls,
        lengths: _Vector,
        masses: _Vector,
        com: _Vector,
        inertias: _Vector,
        gravity: float | None = None,
        rotor_inertia: _Vector | None = None,
        gear_ratio: _Vector | None = None,
    ) -> PlanarArm: ...
    def with_drives(
        self, rotor_inertia: _Vector | None = None, gear_ratio: _Vector | None = None
    ) -> PlanarArm:
        """The same arm with these motors (both None: the rigid chain without drives)."""

    @property
    def rotor_inertia(self) -> _FloatArray | None:
        """Rotor inertias of the joints' motors, shape (n,), kg·m² (a copy); None without
        drives."""

    @property
    def gear_ratio(self) -> _FloatArray | None:
        """Gear ratios of the joints' motors, shape (n,), signed (a copy); None without
        drives."""

    @staticmethod
    def default() -> PlanarArm:
        """The default robot of the experiments (docs/conventions.md): uniform rods l = (0.5, 0.4)
        m, m = (8, 3) kg, c = l/2, I = m l²/12, horizontal plane (g0 = 0)."""

    @staticmethod
    def uniform_rods(lengths: _Vector, masses: _Vector, gravity: float | None = None) -> PlanarArm:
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

    def contact_torque(self, q: _Vector, link: int, distance: float, force: _Force) -> _FloatArray:
        """Joint torques J[:2]ᵀ F, shape (n,), N·m, of a base-frame force F = (Fx, Fy) (N) at
        ``distance`` (m) along ``link``. q in rad."""

    def kinetic_energy(self, q: _Vector, qd: _Vector) -> float:
        """½ qdᵀ M(q) qd, J. q in rad, qd in rad/s."""

    def potential_energy(self, q: _Vector) -> float:
        """U = Σ m_k g0 y_com,k, J (zero at y = 0). q in rad."""

    def __eq__(self, value: object, /) -> bool: ...  # equal parameters; False for a non-arm
    def __reduce__(
        self,
    ) -> tuple[type[PlanarArm], tuple[list[float], list[float], list[float], list[float], float]]:
        """Pickling: rebuilt from (lengths, masses, com, inertias, gravity)."""

    def __copy__(self) -> PlanarArm:
        """`copy.copy`: an arm is immutable, so the copy is the object itself."""

    def __deepcopy__(self, memo: Any) -> PlanarArm:
        """`copy.deepcopy`: an arm is immutable and holds no Python objects, so the copy is the
        object itself."""

# ---------------------------------------------------------------------------------------------
# The exact-model plant
# ---------------------------------------------------------------------------------------------

@final
class Plant:
    """The exact model integrated by classical RK4 at a fixed period ``dt`` (s): the torque is
    held over each period, and an optional external force (base frame, N) acts at a distance
    (m) along a link, its point moving with the link (J(q)ᵀF re-evaluated at every RK4 stage).
    Starts at rest at q = 0.

    A plant for ``arm`` (copied) stepping ``dt`` seconds (> 0) per call, by classical
    RK4 (default) or semi-implicit Euler ("euler": one dynamics evaluation per period,
    first order; for fast sweeps)."""

    def __new__(
        cls, arm: PlanarArm, dt: float = 0.001, integrator: Literal["rk4", "euler"] = "rk4"
    ) -> Plant: ...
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
    def integrator(self) -> Literal["rk4", "euler"]:
        """The integration scheme."""

    @property
    def dt(self) -> float:
        """Integration period, s."""

    @property
    def external_torque(self) -> _FloatArray:
        """Joint torque J[:2]ᵀ F of the external force at the start of the last step, shape
        (n,), N·m (zeros after a step without force and after ``set_state``)."""

    def __reduce__(self) -> tuple[Any, tuple[bytes]]:
        """Pickling: the whole plant (model, state, clock, external force, integrator scratch) as
        a snapshot, restored bit for bit: the copy continues exactly as the original would."""

    @classmethod
    def _from_state(cls, state: bytes) -> Plant:
        """The plant of a snapshot written by `__reduce__` (a `PhriError` naming `state` for
        anything else)."""

    def __copy__(self) -> Plant:
        """An independent copy of the whole plant (nothing is shared)."""

    def __deepcopy__(self, memo: Any) -> Plant:
        """An independent copy of the whole plant (the same as `__copy__`: it holds no Python
        objects)."""

# ---------------------------------------------------------------------------------------------
# Residuals (docs/residuals.md): estimates of tau_ext
# ---------------------------------------------------------------------------------------------

@final
class MomentumObserver:
    """The momentum observer (docs/residuals.md, trapezoid discretization): r follows tau_ext
    through a first-order lag of time constant 1/K_I. ``gain`` K_I (1/s, > 0) per joint or one
    value; ``dt`` (s, > 0). ``torque`` "held" (the torque of a period: a command, the default) or
    "sampled" (the value of a measured torque at each sample); ``friction`` a JointFriction
    subtracted from the torque. Call ``reset`` at the first sample, then ``update`` every
    period."""

    def __new__(
        cls,
        arm: PlanarArm,
        gain: _Gains,
        dt: float = 0.001,
        *,
        torque: Literal["held", "sampled"] | None = None,
        friction: JointFriction | None = None,
    ) -> MomentumObserver: ...
    def reset(self, q: _Vector, qd: _Vector, tau: _Vector | None = None) -> None:
        """Starts at (q, qd): p_0 = M(q) qd, integral and r cleared. ``tau`` (N·m): the torque
        sample at (q, qd), required with torque="sampled"."""

    def update(self, q: _Vector, qd: _Vector, tau: _Vector, dt: float | None = None) -> _FloatArray:
        """One update with the new (q, qd) and ``tau`` (N·m): held, the torque applied over the
        period that just ended; sampled, the torque at (q, qd). ``dt`` (s): the period since the
        last sample (default: the observer's). Returns r (N·m), shape (n,)."""

    @property
    def residual(self) -> _FloatArray:
        """The current residual r (N·m), shape (n,)."""

    @property
    def gain(self) -> _FloatArray:
        """K_I (1/s), shape (n,)."""

    @property
    def dt(self) -> float:
        """The period (s)."""

    @property
    def torque(self) -> Literal["held", "sampled"]:
        """What a torque sample means to this observer."""

    @property
    def friction(self) -> JointFriction | None:
        """The friction model subtracted from the torque (None: none)."""

def error_residual(
    arm: PlanarArm,
    q: _Vector,
    qd: _Vector,
    q_ref: _Vector,
    qd_ref: _Vector,
    kp: _Gains,
    kd: _Gains | None = None,
    *,
    friction: JointFriction | None = None,
) -> _FloatArray:
    """The error-based estimate ``M(q)[K_P (q − q_ref) + K_D (qd − qd_ref)]`` (N·m),
    docs/residuals.md, with the sign of docs/paper-differences.md (a push that makes q exceed
    q_ref is positive); ``kd=None`` is the paper's K_P-only form. ``kp`` (1/s²), ``kd`` (1/s).
    ``friction``: the friction a computed-torque loop did not compensate, added as tau_f(qd)."""

def replay_observer(
    arm: PlanarArm,
    q: _Log,
    qd: _Log,
    tau: _Log,
    gain: _Gains,
    dt: float | None = None,
    *,
    time: _Vector | None = None,
    torque: Literal["held", "sampled"] | None = None,
    friction: JointFriction | None = None,
) -> _FloatArray:
    """Runs the momentum observer over a whole log: ``q`` (rad), ``qd`` (rad/s), ``tau`` (N·m)
    of shape (T, n). ``torque`` "held" (default): ``tau[k]`` applied from sample k to k+1;
    "sampled": the torque at sample k. Samples ``dt`` s apart (default 1 ms) or at the times
    ``time`` (s, shape (T,), strictly increasing). ``friction`` is subtracted from the torque.
    Returns r, shape (T, n), r[0] = 0."""

def replay_residual(
    arm: PlanarArm,
    kind: Literal["dob", "super_twisting"],
    q: _Log,
    qd: _Log,
    tau: _Log,
    dt: float | None = None,
    *,
    bandwidth: _Gains | None = None,
    k1: _Gains | None = None,
    k2: _Gains | None = None,
    t1: _Gains | None = None,
    t2: _Gains | None = None,
    torque: Literal["held", "sampled"] | None = None,
    friction: JointFriction | None = None,
) -> _FloatArray:
    """Replays a residual generator over a whole log (docs/residuals.md): "dob" (the disturbance
    observer on the filtered momentum dynamics, ``bandwidth`` ω rad/s) or "super_twisting" (the
    super-twisting momentum observer, gains ``k1``, ``k2``, ``t1``, ``t2``), each gain one value
    or one per joint; ``torque`` and ``friction`` as in ``replay_observer``. Returns r, (T, n)."""

def replay_contact(
    arm: PlanarArm,
    q: _Log,
    r: _Log,
    *,
    threshold: _Gains,
    release: _Gains | None = None,
    norm_threshold: float | None = None,
    norm_release: float | None = None,
    contact_threshold: _Gains | None = None,
    threshold_velocity_gain: _Gains | None = None,
    qd: _Log | None = None,
    dt: float = 0.001,
    estimator: Literal["adaptive", "direct"] = "adaptive",
    estimator_gain: float = 10.0,
    min_force: float = 0.5,
    initial_distance: float | None = None,
) -> dict[str, _FloatArray]:
    """Runs the detector and the contact estimator over a log, as the controller does each tick
    (docs/detection.md, docs/contact-estimation.md): ``q`` (rad) and ``r`` (N·m, the residual
    with any bias removed) of shape (T, n); ``qd`` (rad/s, (T, n)) with
    ``threshold_velocity_gain``. Detector settings as ``Controller``'s (N·m); the estimator
    ``estimator``, ``estimator_gain`` k_a (1/s), ``min_force`` (N), ``initial_distance`` (m) at
    the period ``dt`` (s).

    Returns arrays: active, contact (T,) bool; link, onset_link, confirmed_link (T,) int (−1:
    none; the link at the detection tick and the confirmed link); est_force (T, 2) N;
    est_normal_force (N), est_distance (m), est_moment (N·m), each (T,); est_point (T, 2) m;
    est_valid (T,) bool; est_status (T,) int, an index into ``Controller.estimate_reasons()``."""

# ---------------------------------------------------------------------------------------------
# Detection and isolation (docs/detection.md)
# ---------------------------------------------------------------------------------------------

@final
class CollisionDetector:
    """Threshold detection with hysteresis and isolation (docs/detection.md): a collision starts
    when some |r_i| exceeds ``threshold`` (or ‖r‖ exceeds ``norm_threshold``) and ends when every
    |r_i| has stayed below ``release`` (default: half the threshold) for ``release_delay`` s
    (default 0.05). The isolated link is the highest joint above its noise level (half its
    threshold), held for 5 ms (``confirmed_link``), then re-evaluated. Settings in N·m, one
    value or one per joint; ``dt`` (s)."""

    def __new__(
        cls,
        threshold: _Gains,
        release: _Gains | None = None,
        *,
        norm_threshold: float | None = None,
        norm_release: float | None = None,
        dt: float = 0.001,
        release_delay: float = 0.05,
    ) -> CollisionDetector: ...
    def update(self, r: _Vector) -> bool:
        """One update with the residual r (N·m); returns whether a collision is in progress."""

    def run(self, r: _Log) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
        """`update` with every row of a (T, n) residual log r (N·m), in order; returns
        ``(active, link)``: (T,) bool, whether a collision is in progress after each row, and
        (T,) int64, the isolated link after it (−1: none in progress or none isolated). The
        detector is left as the row-by-row updates leave it. A non-finite value refuses the
        whole log (`DomainError` naming its row and column) before any row is stepped: the
        state is then unchanged."""

    def reset(self) -> None:
        """Clears the state."""

    @property
    def active(self) -> bool:
        """Whether a collision is in progress."""

    @property
    def link(self) -> int | None:
        """The isolated link (0-based) of the current collision, or None."""

    @property
    def last_link(self) -> int | None:
        """The isolated link of the last collision (kept after release), or None."""

    @property
    def onset_link(self) -> int | None:
        """The link isolated at the detection tick of the current/last collision, or None."""

    @property
    def confirmed_link(self) -> int | None:
        """The link confirmed a few ticks after the detection, or None until then."""

    @property
    def detection_time(self) -> float | None:
        """Time (s; update k is at k·dt) at which the current/last collision was detected."""

    @property
    def detection_step(self) -> int | None:
        """Index of the update at which the current/last collision was detected."""

    @property
    def release_time(self) -> float | None:
        """Time of the last release (s)."""

    @property
    def detections(self) -> int:
        """Collisions started since reset."""

    @property
    def threshold(self) -> list[float]:
        """Per-joint thresholds (N·m) as given."""

    @property
    def release(self) -> list[float]:
        """Per-joint release levels (N·m)."""

    @property
    def dt(self) -> float:
        """The period (s)."""

# ---------------------------------------------------------------------------------------------
# Control laws (docs/reaction.md)
# ---------------------------------------------------------------------------------------------

@final
class ComputedTorque:
    """Computed torque (eq. 6): ``tau = M(q)[qdd_d + K_D (qd_d − qd) + K_P (q_d − q)] + C qd + g``,
    saturated at ``torque_limit`` (N·m, None = unlimited). ``kp`` (1/s²), ``kd`` (1/s)."""

    def __new__(
        cls, arm: PlanarArm, kp: _Gains, kd: _Gains, torque_limit: _Gains | None = None
    ) -> ComputedTorque: ...
    def torque(
        self,
        q: _Vector,
        qd: _Vector,
        q_d: _Vector,
        qd_d: _Vector | None = None,
        qdd_d: _Vector | None = None,
    ) -> _FloatArray:
        """The saturated torque (N·m), shape (n,)."""

@final
class JointImpedance:
    """Joint impedance (docs/reaction.md): the closed loop behaves as ``M_d ë + B_d ė + K_d e =
    −tau_ext``, e = q_d − q. ``stiffness`` K_d (N·m/rad, ≥ 0), ``damping`` B_d (N·m·s/rad, > 0),
    ``inertia`` M_d (diagonal, kg·m²) or None for M_d = M(q) (then the estimate cancels: PD +
    feed-forward)."""

    def __new__(
        cls,
        arm: PlanarArm,
        stiffness: _Gains,
        damping: _Gains,
        inertia: _Gains | None = None,
        torque_limit: _Gains | None = None,
    ) -> JointImpedance: ...
    def torque(
        self,
        q: _Vector,
        qd: _Vector,
        q_d: _Vector,
        qd_d: _Vector | None = None,
        qdd_d: _Vector | None = None,
        tau_ext_hat: _Vector | None = None,
    ) -> _FloatArray:
        """The saturated torque (N·m), shape (n,); ``tau_ext_hat`` the contact-torque estimate."""

def reaction_stability(
    controller: Controller,
    q: _Vector,
    link: int,
    distance: float,
    stiffness: float,
    damping: float,
    normal: _Force | None = None,
) -> dict[str, Any]:
    """The linearised stability of the loop ``controller`` closes, with its reaction engaged, on
    its arm resting at ``q`` (rad) against a contact spring-damper: ``stiffness`` (N/m) and
    ``damping`` (N·s/m) along the unit ``normal`` (base frame; default: perpendicular to the
    link at ``q``) at ``distance`` (m) from joint ``link`` (docs/reaction.md). Returns a dict:
    ``spectral_radius`` (per period; < 1 stable), ``gain_margin`` (the factor on the reaction's
    gain at which the loop turns unstable; ``inf`` when none up to 10⁴ does; < 1 for an unstable
    loop: the largest stable factor), ``gain_margin_db`` (20 log10 of it) and ``neutral_modes``
    (rest positions the law does not hold, left out of the radius). The gain scaled is K_C
    (strategy), K_R (reflex), the brake rate, the impedance's stiffness and damping, or K_P and
    K_D ("none", "stop"). With ``residual="dob"`` the disturbance observer's states are in the
    loop (it is linear: the verdict is exact for the linearised plant); a reflex on
    ``residual="super_twisting"`` is refused (a PhriError naming ``residual``): its sliding
    terms have no linearisation at rest, so this test does not certify its stability. Laws that
    do not read the residual get the same verdict whichever residual runs."""

def max_stable_kc(
    arm: PlanarArm,
    observer_gain: _Gains | None = None,
    dt: float = 0.001,
    reaction_filter: float = 0.0,
) -> float:
    """The largest uniform K_C for which the momentum-residual reaction is stable
    (docs/reaction.md): without a reaction filter (``reaction_filter`` = 0, 1/s)
    ``(2/κ − 1) / max_q λ_max(M(q))`` with κ = max K_I · dt; with one,
    ``(2 − κ)(2 − a) / (a κ max_q λ_max(M(q)))``, a = 1 − exp(−reaction_filter · dt);
    ``observer_gain`` default 200 1/s. The controller's default K_C is the paper's 5, or 80 % of
    this bound when that is lower."""

def replay_reaction_estimate(
    residual: ArrayLike, detected: ArrayLike, reaction_filter: float, dt: float = 0.001
) -> _FloatArray:
    """The estimate τ̄ (N·m, (T, n)) a momentum-residual reaction strategy with a reaction filter
    acted on, recomputed from a log (docs/reaction.md): ``residual`` (T, n) the momentum residual
    (N·m, bias removed), ``detected`` (T,) whether a collision was in progress after each tick,
    ``reaction_filter`` (1/s, > 0), ``dt`` (s). τ̄ starts at zero and follows the residual of tick
    k while a collision was in progress after tick k − 1, as in the controller."""

def assigned_deflection(
    arm: PlanarArm, q: ArrayLike, tau_ext: ArrayLike, kp: _Gains, kc: _Gains | None = None
) -> _FloatArray:
    """The static deflection q − q_d (rad) the reaction strategy assigns (docs/reaction.md):
    ``(M(q) K_P)⁻¹ (I + M(q) K_C) tau_ext`` for a contact torque ``tau_ext`` (N·m) at pose ``q``
    (rad); ``kp`` (1/s²) and ``kc`` per joint (None: 0, computed torque's own compliance).
    ``q`` and ``tau_ext`` may be (n,) or (T, n): one deflection per row."""

# ---------------------------------------------------------------------------------------------
# Contact force and point (docs/contact-estimation.md)
# ---------------------------------------------------------------------------------------------

@final
class ContactEstimate:
    """One step's contact estimate. Every number is finite; ``valid`` says whether force and
    point can be used and ``reason`` why not."""

    @property
    def link(self) -> int | None:
        """The link (0-based) the estimate is for, or None (no contact)."""

    @property
    def force(self) -> _FloatArray:
        """Contact force in the base frame (N), shape (2,)."""

    @property
    def normal_force(self) -> float:
        """Force along the link's normal y_k (N)."""

    @property
    def distance(self) -> float:
        """Contact point: distance along the link from joint ``link`` (m)."""

    @property
    def point(self) -> _FloatArray:
        """Contact point in the base frame (m), shape (2,)."""

    @property
    def moment(self) -> float:
        """Moment of the contact wrench about the point it was computed at (N·m): the estimated
        point (adaptive) or joint ``link`` (direct)."""

    @property
    def valid(self) -> bool:
        """Whether force and point are usable."""

    @property
    def reason(self) -> str:
        """Why (not) valid, in words."""

    @property
    def status(
        self,
    ) -> Literal[
        "ok",
        "clamped",
        "no_contact",
        "torque_only",
        "singular",
        "tangential",
        "below_min_force",
        "non_finite",
    ]:
        """The status as a short code."""

@final
class ContactEstimator:
    """Contact force and point from a residual (docs/contact-estimation.md): k ≥ 2 any direction, k
    = 1 normal force, k = 0 torque only (flagged). ``method`` "adaptive" (eqs. 22–23) or "direct";
    ``gain`` k_a (1/s); ``dt`` (s); ``min_force`` (N): below it the point is held;
    ``initial_distance`` (m): the adaptive point's start on a new contact (None: mid-link);
    ``law``: the adaptive update, "ratio" (the paper's eq. 23, μ/F_n) or "normalised" (μ/F̄_n with
    the normal force low-passed at k_a: unbiased under residual noise)."""

    def __new__(
        cls,
        arm: PlanarArm,
        method: Literal["adaptive", "direct"] = "adaptive",
        gain: float = 10.0,
        dt: float = 0.001,
        min_force: float = 0.5,
        initial_distance: float | None = None,
        law: Literal["ratio", "normalised"] = "ratio",
    ) -> ContactEstimator: ...
    def update(self, q: _Vector, r: _Vector, link: int | None) -> ContactEstimate:
        """One update from the state q (rad), a residual r (N·m) and the colliding link (None:
        no contact, which also restarts the adaptive point)."""

    def run(self, q: _Log, r: _Log, link: ArrayLike) -> dict[str, _FloatArray]:
        """`update` on every tick of a log in one call, from the current state (left in the
        final one): ``q`` (rad) and ``r`` (N·m) of shape (T, n), ``link`` (T,) integers, −1 on
        a tick without contact (an update with None). Every input is checked before the first
        update: a link below −1 or ≥ n raises `PhriError` naming ``link``.

        Returns arrays: force (T, 2) (N, base frame), normal_force (T,) (N), distance (T,)
        (m), point (T, 2) (m, base frame), moment (T,) (N·m), valid (T,) bool. On ticks
        without contact force, normal_force and moment are 0, distance and point NaN, valid
        False."""

    def reset(self) -> None:
        """Forgets the contact."""

    @property
    def estimate(self) -> ContactEstimate:
        """The last estimate."""

    @property
    def method(self) -> Literal["adaptive", "direct"]:
        """The method in use."""

# ---------------------------------------------------------------------------------------------
# The whole 1 kHz cycle
# ---------------------------------------------------------------------------------------------

@final
class Controller:
    """The whole cycle (docs/residuals.md to docs/contact-estimation.md) in one Rust call per tick:
    both residuals → detection and isolation → contact estimation → nominal or reaction control →
    saturated torque.

    Per-joint settings take one value (every joint) or one per joint. A setting whose default is
    None takes the value named in its line (the recommended one, or none at all).

    Args:
        arm: the robot (copied).
        dt: the control period (s).
        kp: the computed-torque stiffness K_P (1/s²); None: 500 on joint 0 and 100 elsewhere.
        kd: the computed-torque damping K_D (1/s); None: 50 on joint 0 and 10 elsewhere.
        residual: the residual used for detection, estimation and reaction: "error" (eq. 7),
            "momentum", "dob" (the disturbance observer on the filtered momentum dynamics) or
            "super_twisting" (the super-twisting momentum observer); the last three estimate
            the external joint torque under any controller, which the contact estimate needs
            (docs/residuals.md). The reaction "strategy" takes "error" or "momentum" only.
        observer_gain: the momentum observer's gain K_I (1/s); None: 200.
        threshold: the detection level (N·m); calibrate it (docs/calibration.md); None: 1 on
            every joint, a level that only suits the exact model.
        release: the level below which a collision ends (N·m); None: half the threshold.
        norm_threshold: a level on ‖r‖ (N·m) that also starts a collision; None: off.
        norm_release: the release level on ‖r‖ (N·m); None: half of ``norm_threshold``.
        reaction: "none", "stop" (latched hold, see ``resume``), "strategy" (the paper's, with
            ``kc``), "impedance" (``stiffness``, ``damping``), "reflex" (``tau = g + reflex_gain ·
            r`` for ``reflex_duration`` s, then a latched hold) or "brake" (``tau = g − brake_rate
            · M q̇``: damping only, latched until ``resume``; the recommended reaction, stable with
            any passive contact, docs/reaction.md).
        kc: the strategy's gain K_C; None: the paper's 5, or 80 % of the stability bound with the
            momentum residual when that is lower.
        stiffness: the impedance reaction's stiffness (N·m/rad); None: 2.
        damping: the impedance reaction's damping (N·m·s/rad); None: 0.7 of critical on each
            joint's own inertia at the straight arm.
        reflex_gain: the reflex reaction's gain on r; None: 1 (cancels the contact torque).
        reflex_duration: how long the reflex acts before its hold (s).
        torque_limit: the motor limits (N·m); None: unlimited.
        estimator: the contact estimator, "adaptive" or "direct".
        estimator_gain: the adaptive estimator's gain k_a (1/s).
        min_force: the smallest force the estimator reports (N).
        initial_distance: the adaptive estimator's first guess of the contact distance (m, along
            the link, clamped to it); None: the middle of the link.
        error_kd: adds the K_D term to the error residual.
        contact_threshold: a lower level (N·m, ≤ threshold) that only flags ``contact``; None:
            off.
        threshold_velocity_gain: scales every level of joint i to ``level_i + gain_i·|qd_i|``
            (N·m·s/rad, ≥ 0); None: 0.
        bias_window: after construction, ``reset`` or ``capture_bias``, the residual in use is
            averaged over this window (s, 0 = off) with detection off, and that bias is
            subtracted afterwards.
        friction: the joint friction the model knows (a JointFriction); the observer subtracts
            it from the applied torque and the computed-torque law adds it to its feed-forward,
            so that the error residual sees the contact torque alone (docs/residuals.md); None:
            none.
        reaction_filter: the bandwidth of the strategy's estimate (1/s, 0 = none): the momentum
            residual is low-passed before the reaction acts on it; the error-based estimate under
            its reaction adds the damping force with a velocity low-passed at it
            (docs/reaction.md).
        estimator_law: the adaptive law, "ratio" (the paper's eq. 23) or "normalised"
            (docs/contact-estimation.md).
        brake_rate: the brake reaction's rate (1/s).
        release_delay: how long every residual stays below release before a collision ends (s).
        bandwidth: the disturbance observer's bandwidth ω (rad/s, ω·dt ≤ 1); None: 400.
        k1: the super-twisting observer's linear gain K₁ (1/s, K₁·dt < 2); None: 400.
        k2: its integral gain K₂ (1/s², ≥ 0); None: K₁²/4 at the default K₁, 40,000.
        t1: its sliding gain T₁ (√(N·m/s), ≥ 0); None: 5.
        t2: its integral sliding gain T₂ (N·m/s, ≥ 0); None: 20.
    """

    def __new__(
        cls,
        arm: PlanarArm,
        *,
        dt: float = 0.001,
        kp: _Gains | None = None,
        kd: _Gains | None = None,
        residual: Literal["error", "momentum", "dob", "super_twisting"] = "error",
        observer_gain: _Gains | None = None,
        threshold: _Gains | None = None,
        release: _Gains | None = None,
        norm_threshold: float | None = None,
        norm_release: float | None = None,
        reaction: Literal["none", "stop", "strategy", "impedance", "reflex", "brake"] = "none",
        kc: _Gains | None = None,
        stiffness: _Gains | None = None,
        damping: _Gains | None = None,
        reflex_gain: _Gains | None = None,
        reflex_duration: float = 0.05,
        torque_limit: _Gains | None = None,
        estimator: Literal["adaptive", "direct"] = "adaptive",
        estimator_gain: float = 10.0,
        min_force: float = 0.5,
        initial_distance: float | None = None,
        error_kd: bool = False,
        contact_threshold: _Gains | None = None,
        threshold_velocity_gain: _Gains | None = None,
        bias_window: float = 0.0,
        friction: JointFriction | None = None,
        reaction_filter: float = 20.0,
        estimator_law: Literal["ratio", "normalised"] = "ratio",
        brake_rate: float = 100.0,
        release_delay: float = 0.05,
        bandwidth: _Gains | None = None,
        k1: _Gains | None = None,
        k2: _Gains | None = None,
        t1: _Gains | None = None,
        t2: _Gains | None = None,
    ) -> Controller: ...
    def reset(self, q: _Vector, qd: _Vector) -> None:
        """Starts over at the measured state: observer (p_0), detector, estimator, clock."""

    def resume(self) -> None:
        """Clears a latched reaction (stop, reflex hold, brake, impedance): the nominal reference is
        tracked again from the next tick."""

    def capture_bias(self) -> None:
        """Starts a bias capture of ``bias_window`` s (arm at rest and free)."""

    def set_reference(
        self, q_d: _Vector, qd_d: _Vector | None = None, qdd_d: _Vector | None = None
    ) -> None:
        """A fixed reference q_d (rad) and its rates (rad/s, rad/s²; default 0)."""

    def set_sinusoid(
        self,
        offset: _Gains,
        amplitude: _Gains,
        frequency: _Gains,
        phase: _Gains | None = None,
    ) -> None:
        """The controller generates ``q_d = offset + amplitude sin(2π frequency t + phase)``
        itself (rad, rad, Hz, rad; per joint), sampled at its clock t = steps · dt."""

    def set_thresholds(
        self,
        threshold: _Gains,
        release: _Gains | None = None,
        norm_threshold: float | None = None,
        norm_release: float | None = None,
    ) -> None:
        """Replaces the detection thresholds (N·m), e.g. after a calibration run."""

    def step(self, q: _Vector, qd: _Vector, tau_applied: _Vector | None = None) -> _FloatArray:
        """One tick with the measured q (rad), qd (rad/s); returns the saturated torque (N·m).
        The observer integrates the torque commanded at the previous tick; pass
        ``tau_applied`` when the motors delivered something else."""

    def step_scalars(self, *values: float) -> tuple[float, ...]:
        """The fast path for plain floats: ``step_scalars(q_0, …, q_{n−1}, qd_0, …, qd_{n−1})``
        returns the torque as a tuple of n floats; n more values after qd are the torque the
        motors applied over the last period (as ``tau_applied`` of ``step``)."""

    def state_row(self) -> tuple[float, ...]:
        """Everything a loop records after a step, in one call, laid out as ``state_layout``:
        r_momentum (n), r_error (n), r_reaction (n: the estimate the reaction acts on), active,
        link (−1: none), confirmed_link (the link confirmed after the detection, −1: none yet),
        reference (n), contact, est_link (−1), est_force (2), est_normal_force, est_distance,
        est_point (2), est_moment, est_valid, est_status (an index into ``estimate_reasons()``)."""

    @property
    def state_layout(self) -> list[str]:
        """The names of ``state_row``'s entries (per-joint ones as ``name[i]``)."""

    @staticmethod
    def estimate_reasons() -> list[str]:
        """The estimate's reason texts, indexed by ``state_row``'s est_status code."""

    @property
    def n(self) -> int:
        """Number of links."""

    @property
    def dt(self) -> float:
        """The period (s)."""

    @property
    def residual_kind(self) -> Literal["error", "momentum", "dob", "super_twisting"]:
        """The residual used for detection, estimation and reaction."""

    @property
    def reaction(self) -> str:
        """The reaction's name."""

    @property
    def settings(self) -> dict[str, Any]:
        """Every setting in use, defaults filled in, keyed by the constructor's keyword names
        (per-joint values as lists; `torque_limit` None when unlimited):
        `Controller(arm, **settings)` builds an identical controller."""

    @property
    def kc(self) -> list[float] | None:
        """The reaction gain K_C in use (None unless reaction="strategy")."""

    @property
    def threshold(self) -> list[float]:
        """Per-joint detection thresholds (N·m)."""

    @property
    def release(self) -> list[float]:
        """Per-joint release levels (N·m)."""

    @property
    def momentum_residual(self) -> _FloatArray:
        """Momentum residual of the last step (N·m)."""

    @property
    def error_residual(self) -> _FloatArray:
        """Error-based estimate of the last step (N·m): M K_P (q − q_d), or while the
        error-residual reaction is engaged its exact solution (I + M K_C)⁻¹ M K_P (q − q_d)
        plus, with a reaction filter, the damping force M K_D (q̇_f − q̇_d)."""

    @property
    def reaction_estimate(self) -> _FloatArray | None:
        """The low-passed estimate τ̄ (N·m) the momentum-residual reaction strategy acts on
        (``reaction_filter``); None for every other configuration."""

    @property
    def residual(self) -> _FloatArray:
        """The residual in use (N·m)."""

    @property
    def torque(self) -> _FloatArray:
        """The last commanded (saturated) torque (N·m)."""

    @property
    def active(self) -> bool:
        """Whether a collision is in progress."""

    @property
    def contact(self) -> bool:
        """Whether some residual is above its contact level (flag only) or a collision is on."""

    @property
    def bias(self) -> _FloatArray:
        """The bias subtracted from the residual in use (N·m), shape (n,)."""

    @property
    def capturing_bias(self) -> bool:
        """Whether a bias capture is in progress."""

    @property
    def latched(self) -> bool:
        """Whether the reaction is latched (a "stop", the hold after a "reflex", a "brake" or an
        "impedance" once engaged)."""

    @property
    def link(self) -> int | None:
        """The isolated link of the current collision (None when none)."""

    @property
    def onset_link(self) -> int | None:
        """The link isolated at the detection tick of the current/last collision, or None."""

    @property
    def confirmed_link(self) -> int | None:
        """The link confirmed a few ticks after the detection, or None until then."""

    @property
    def detection_time(self) -> float | None:
        """Time (s, controller clock) at which the current/last collision was detected."""

    @property
    def detections(self) -> int:
        """Collisions detected since reset."""

    @property
    def estimate(self) -> ContactEstimate:
        """The contact estimate of the last step."""

    @property
    def reference(self) -> _FloatArray:
        """The position reference tracked in the last step (rad): q_d, or the reaction's q_r."""

    @property
    def desired(self) -> _FloatArray:
        """The nominal reference q_d of the last step (rad)."""

    @property
    def time(self) -> float:
        """Time of the last step (s): step k is at k·dt."""

    @property
    def steps(self) -> int:
        """Steps since reset."""

    def __reduce__(self) -> tuple[Any, tuple[bytes]]:
        """Pickling: the whole controller (configuration, model, every stage's state and scratch)
        as a snapshot, restored bit for bit: the copy continues exactly as the original would."""

    @classmethod
    def _from_state(cls, state: bytes) -> Controller:
        """The controller of a snapshot written by `__reduce__` (a `PhriError` naming `state` for
        anything else)."""

    def __copy__(self) -> Controller:
        """An independent copy of the whole controller (nothing is shared)."""

    def __deepcopy__(self, memo: Any) -> Controller:
        """An independent copy of the whole controller (the same as `__copy__`: it holds no Python
        objects)."""

def simulate(
    controller: Controller,
    plant: Plant,
    steps: int,
    *,
    force: _Force | None = None,
    link: int | None = None,
    distance: float | None = None,
    t_on: float = 0.0,
    t_off: float | None = None,
    forces: _Log | None = None,
    reset: bool = True,
    record: bool = True,
) -> dict[str, Any]:
    """The batch loop's binding: the arguments of `phri.simulate` (which documents them), the
    signals as a dict of arrays; `phri.simulate` returns them as a `phri.Log`."""

# ---------------------------------------------------------------------------------------------
# Joint friction and identification from free motion (docs/identification.md)
# ---------------------------------------------------------------------------------------------

@final
class JointFriction:
    """Joint friction as a static map of the joint velocity qd (rad/s), per joint i:
    ``tau_f = b qd + [F_c + (F_s − F_c) exp(−(qd / v_st)²)] tanh(qd / v_s)`` (N·m): the torque
    the friction takes from the motor (the joint receives tau − tau_f), with the sign of qd.

    viscous: b (N·m·s/rad, ≥ 0). coulomb: F_c (N·m, ≥ 0). static: F_s (N·m, ≥ F_c) and
    stribeck_velocity: v_st (rad/s, > 0), both or neither (the Stribeck term). smoothing_velocity:
    v_s (rad/s, > 0; None is ``DEFAULT_SMOOTHING_VELOCITY``): tanh instead of sign, so that a
    noisy velocity at rest does not flip the Coulomb torque. Each one value (every joint) or
    one per joint; ``n`` (the number of joints) is their length, required when all are single
    values. Immutable; compares equal by parameters; pickles."""

    DEFAULT_SMOOTHING_VELOCITY: ClassVar[float]
    """v_s used when none is given (rad/s): 0.02, 4× the rest noise of the paper-like
    velocity estimate."""

    __hash__: ClassVar[None]  # type: ignore[assignment]

    def __new__(
        cls,
        *,
        viscous: _Gains,
        coulomb: _Gains,
        static: _Gains | None = None,
        stribeck_velocity: _Gains | None = None,
        smoothing_velocity: _Gains | None = None,
        n: int | None = None,
    ) -> JointFriction: ...
    @staticmethod
    def none(n: int) -> JointFriction:
        """No friction on ``n`` joints."""

    @property
    def n(self) -> int:
        """Number of joints."""

    @property
    def viscous(self) -> _FloatArray:
        """Viscous coefficients b (N·m·s/rad), shape (n,)."""

    @property
    def coulomb(self) -> _FloatArray:
        """Coulomb levels F_c (N·m), shape (n,)."""

    @property
    def static(self) -> _FloatArray | None:
        """Static levels F_s (N·m), or None without the Stribeck term."""

    @property
    def stribeck_velocity(self) -> _FloatArray | None:
        """Stribeck velocities v_st (rad/s), or None without the Stribeck term."""

    @property
    def smoothing_velocity(self) -> _FloatArray:
        """Smoothing velocities v_s (rad/s), shape (n,)."""

    def torque(self, qd: _Vector | _Log) -> _FloatArray:
        """The friction torque (N·m) for velocities ``qd`` (rad/s) of shape (n,) or (T, n)."""

    def __eq__(self, value: object, /) -> bool: ...  # equal parameters
    def __reduce__(self) -> tuple[Any, tuple[()]]:
        """Pickling: rebuilt from its parameters."""

    def __copy__(self) -> JointFriction:
        """`copy.copy`: a friction model is immutable, so the copy is the object itself."""

    def __deepcopy__(self, memo: Any) -> JointFriction:
        """`copy.deepcopy`: a friction model is immutable and holds no Python objects, so the
        copy is the object itself."""

@final
class Identification:
    """The result of `identify`. Parameters are dicts in a fixed order: ``diag[a]`` =
    I_a + m_a c_a² + l_a² Σ_{k>a} m_k (kg·m²) and ``G[a]`` = m_a c_a + l_a Σ_{k>a} m_k (kg·m)
    (no G[0] in a horizontal plane), with drives the rotors' share of the diagonal included in
    diag and ``rotor_inertia[j]`` (kg·m²) for every geared joint j ≥ 1;
    ``viscous[i]`` (N·m·s/rad), ``coulomb[i]`` (N·m) and, with a Stribeck velocity,
    ``static[i]`` (N·m)."""

    @property
    def arm(self) -> PlanarArm:
        """One physical arm with the identified dynamics: the lengths and gravity of the model,
        the ``masses`` given to `identify`, or the model's scaled by `mass_scale`; with drives,
        the model's gear ratios, the identified rotor inertias (a negative estimate built as 0,
        with a warning) and the model's where the data cannot see them (joint 0)."""

    @property
    def mass_scale(self) -> float:
        """The factor on the model's masses in `arm`: 1 when they give a physical arm (centres
        of mass on their links, positive inertias) as they are."""

    @property
    def friction(self) -> JointFriction:
        """The identified friction, with the smoothing (and Stribeck) velocity of the fit;
        estimates below their bound (0, or F_c for F_s) are clamped and listed in `warnings`."""

    @property
    def base_parameters(self) -> dict[str, float]:
        """The identified base parameters."""

    @property
    def holdout_rms(self) -> _FloatArray | None:
        """The torque prediction error per joint on the held-out logs (N·m RMS of the filtered
        torque over their rows), shape (n,); None without ``holdout``."""

    @property
    def base_standard_errors(self) -> dict[str, float]:
        """Their standard errors: σ √diag((WᵀW)⁻¹) of the weighted regression."""

    @property
    def friction_parameters(self) -> dict[str, float]:
        """The least-squares friction estimates, before clamping."""

    @property
    def friction_standard_errors(self) -> dict[str, float]:
        """Their standard errors."""

    @property
    def condition_number(self) -> float:
        """Condition number of the weighted regressor with unit-norm columns (1 is ideal)."""

    @property
    def residual_rms(self) -> _FloatArray:
        """RMS of the filtered torque residual per joint over the rows used (N·m), shape (n,)."""

    @property
    def rows(self) -> list[int]:
        """Rows of the regression per joint."""

    @property
    def dt(self) -> float:
        """Period of the grid the log was filtered on (s)."""

    @property
    def samples(self) -> int:
        """Samples of that grid."""

    @property
    def resampled(self) -> bool:
        """Whether irregular timestamps were resampled onto a uniform grid."""

    @property
    def decimation(self) -> int:
        """Row spacing of the regression (samples)."""

    @property
    def warnings(self) -> list[str]:
        """Things to know about the result (clamped estimates, scaled masses)."""

def identify(
    arm: PlanarArm,
    t: _Vector | Sequence[_Vector],
    q: _Log | Sequence[_Log],
    qd: _Log | Sequence[_Log | None] | None,
    tau: _Log | Sequence[_Log],
    *,
    torque: Literal["held", "sampled"],
    velocity: Literal["position", "measured"] = "position",
    cutoff_hz: float = 10.0,
    filter_order: int = 4,
    smoothing_velocity: _Gains | None = None,
    stribeck_velocity: _Gains | None = None,
    min_speed: float = 0.1,
    decimation: int | None = None,
    masses: _Vector | None = None,
    torque_noise: _Gains | None = None,
    holdout: Sequence[int] | None = None,
) -> Identification:
    """Identifies the base parameters and the joint friction from a log of free motion (no
    contact): ``t`` (s, shape (T,), strictly increasing; irregular stamps are resampled), ``q``
    (rad), ``qd`` (rad/s; used only with ``velocity="measured"``), ``tau`` (N·m), each (T, n).
    The lengths and gravity of ``arm`` are taken as known.

    torque: "held" (``tau[k]`` applied from t[k] to t[k+1]: a commanded torque, as phri's loop
    and simulation log it) or "sampled" (a measured torque at t[k]); no default, since a wrong
    choice shifts the torque by half a period. velocity: "position" (default; the zero-phase
    derivative of q: no estimator lag) or "measured" (the logged qd, filtered). cutoff_hz
    (default 10) and filter_order (4): the zero-phase Butterworth low-pass.
    smoothing_velocity (rad/s): v_s of the identified friction (None:
    `JointFriction.DEFAULT_SMOOTHING_VELOCITY`). stribeck_velocity (rad/s): identify the static
    levels too, at this fixed v_st. min_speed (rad/s, default 0.1): a joint's samples slower
    than this are left out (stiction and pre-sliding). decimation: the row spacing (None: the
    Nyquist spacing of the cut-off).
    masses (kg): the masses of the rebuilt `Identification.arm`, exactly. torque_noise (N·m,
    one value or one per joint): each joint's torque noise; its rows are weighted by the
    inverse (None: by the inverse of its residual RMS in an ordinary first fit).

    Several logs at once (a campaign): ``t``, ``q``, ``tau`` (and ``qd``) lists of one array per
    log; each log is resampled, filtered and differentiated on its own time grid, and their
    rows form one regression. An error in one says ``log k:``. holdout: indices of logs that
    are not fitted but predicted, their error in `Identification.holdout_rms`.

    With an ``arm`` that has drives (`PlanarArm.with_drives`; the gear ratios known, the rotor
    inertias a starting guess), the rotor inertia of every joint j ≥ 1 whose gear ratio is not
    1 is a parameter, ``rotor_inertia[j]`` (kg·m²; docs/identification.md#the-drives).
    A joint that moves faster than min_speed in fewer than 2 % of the samples is refused by
    name ("the log does not excite joint i")."""

def base_parameters(arm: PlanarArm) -> dict[str, float]:
    """The base parameters of ``arm`` (what `identify` estimates): ``diag[a]`` (kg·m²) for every
    link and ``G[a]`` (kg·m) for every link but link 0 in a horizontal plane; with drives, also
    ``rotor_inertia[j]`` (kg·m²) for every joint j ≥ 1 whose gear ratio is not 1."""

def zero_phase_velocity(
    t: _Vector, q: _Log, *, cutoff_hz: float = 10.0, filter_order: int = 4
) -> _FloatArray:
    """The joint velocity `identify` uses by default (rad/s, shape (T, n)): the central
    difference of the zero-phase low-pass of ``q`` (rad, (T, n)) sampled at ``t`` (s). No
    estimator lag, but non-causal (a sudden change shows ~1/cutoff_hz early): for offline
    replays."""

@final
class FourierTrajectory:
    """An exciting trajectory (`fourier_trajectory`): per joint
    ``qd_i = Σ_k a_ik cos(2πkft) + b_ik sin(2πkft)``, k = 1..H, and its integral and
    derivative, at rest at both ends."""

    @property
    def t(self) -> _FloatArray:
        """Sample times (s), shape (T,), from 0 to `duration`."""

    @property
    def q(self) -> _FloatArray:
        """Positions (rad), shape (T, n)."""

    @property
    def qd(self) -> _FloatArray:
        """Velocities (rad/s), shape (T, n)."""

    @property
    def qdd(self) -> _FloatArray:
        """Accelerations (rad/s²), shape (T, n)."""

    @property
    def offset(self) -> _FloatArray:
        """q_i0 (rad), shape (n,)."""

    @property
    def cos_coefficients(self) -> _FloatArray:
        """a_ik (rad/s), shape (n, H)."""

    @property
    def sin_coefficients(self) -> _FloatArray:
        """b_ik (rad/s), shape (n, H)."""

    @property
    def base_frequency(self) -> float:
        """f (Hz)."""

    @property
    def harmonics(self) -> int:
        """H."""

    @property
    def periods(self) -> int:
        """Number of periods."""

    @property
    def dt(self) -> float:
        """Sample period (s)."""

    @property
    def duration(self) -> float:
        """periods / f (s): the time of the last sample."""

    @property
    def condition_number(self) -> float:
        """Condition number of the column-scaled identification regressor on the trajectory."""

    @property
    def candidate(self) -> int:
        """The draw (0-based) that was kept."""

    def sample(self, t: float | _Vector) -> tuple[_FloatArray, _FloatArray, _FloatArray]:
        """q, qd, qdd at time(s) ``t`` (s): shape (n,) each for a number, (T, n) for (T,)."""

def fourier_trajectory(
    arm: PlanarArm,
    *,
    position_limits: tuple[_Gains, _Gains],
    velocity_limits: _Gains,
    acceleration_limits: _Gains,
    base_frequency: float = 0.1,
    harmonics: int = 5,
    periods: int = 1,
    dt: float = 0.001,
    candidates: int = 20,
    seed: int = 0,
) -> FourierTrajectory:
    """An exciting trajectory for identifying ``arm`` (Swevers et al. 1997): a Fourier series
    of ``harmonics`` (default 5) of ``base_frequency`` (Hz, default 0.1) per joint over
    ``periods`` periods sampled every ``dt`` (s); at rest with zero acceleration at both ends;
    within ``position_limits`` = (lower, upper) (rad), ``velocity_limits`` (rad/s) and
    ``acceleration_limits`` (rad/s²), each one value or one per joint; the draw with the lowest
    regressor condition number among ``candidates`` (default 20) seeded by ``seed``. Follow it
    in the simulation with ``Simulation(scenario).run(reference=(tr.q, tr.qd, tr.qdd))`` and
    ``initial_q=tr.q[0]``, ``duration = len(tr.t) · dt``."""

# --- the simulated world's per-tick glue (crates/phri-world), private: built by phri.sim ----
@final
class _SimFriction:
    """Joint friction of the simulated arm (``phri.sim.friction`` builds it)."""

    @staticmethod
    def none(n: int) -> _SimFriction:
        """No friction on `n` joints."""
    @staticmethod
    def viscous_coulomb(
        viscous: _Vector, coulomb: _Vector, smoothing_velocity: float
    ) -> _SimFriction:
        """b·v + F_c·tanh(v / v_ε): `viscous` b (N·m·s/rad) and `coulomb` F_c (N·m) per joint."""
    @staticmethod
    def lugre(
        coulomb: _Vector,
        stiction: _Vector,
        stiffness: _Vector,
        damping: _Vector,
        viscous: _Vector,
        stribeck_velocity: float,
    ) -> _SimFriction:
        """LuGre per joint: F_c, F_s − F_c, σ0, σ1, σ2 (one value per joint each) and v_s."""
    def torques(self, qd: _Vector, h: float) -> list[float]:
        """Friction torques (N·m) for joint velocities `qd` (rad/s) over a substep `h` (s);
        advances the state."""
    def reset(self) -> None:
        """Relaxes every bristle."""
    @property
    def bristle_state(self) -> list[float]:
        """The bristle deflections z (rad) of a LuGre model, else empty."""

@final
class _SimEncoder:
    """The encoder: quantum (rad, 0 = none) and the run's jitter (counts)."""

    def __new__(cls, n: int, quantum: float) -> _SimEncoder: ...
    def set_jitter(self, jitter: NDArray[np.float64] | None = None) -> None:
        """The jitter (counts) of a run, `ticks × n`, or None."""
    def measure(self, tick: int, q: _Vector) -> list[float]:
        """The reading (rad) at tick `tick` of true positions `q` (rad)."""

@final
class _SimVelocity:
    """A velocity estimate: the true velocity, a tracking loop or a low-passed difference."""

    @staticmethod
    def true_velocity(n: int) -> _SimVelocity:
        """The ideal sensor on `n` joints."""
    @staticmethod
    def tracking(n: int, a: float, b: float, dt: float) -> _SimVelocity:
        """A type-II tracking loop with gains `a`, `b` and period `dt` (s)."""
    @staticmethod
    def lowpass(n: int, alpha: float, dt: float) -> _SimVelocity:
        """A first-order low-pass of pole `alpha` of the backward difference, period `dt` (s)."""
    def reset(self, q: _Vector, qd: _Vector) -> None:
        """Starts at measured positions `q` (rad) and velocities `qd` (rad/s)."""
    @property
    def state(self) -> tuple[list[float], list[float]]:
        """The internal state: (θ̂ rad, ω̂ rad/s) of a tracking loop, (last position rad, filtered
        velocity rad/s) of a low-pass; empty for the ideal sensor."""
    def update(self, q_meas: _Vector, qd_true: _Vector) -> list[float]:
        """One update from measured positions `q_meas` (rad); returns the estimate (rad/s)."""

@final
class _SimMotor:
    """The motors: limits (N·m, inf = none) and the run's torque noise (N·m)."""

    def __new__(cls, limits: _Vector) -> _SimMotor: ...
    def set_noise(self, noise: NDArray[np.float64] | None = None) -> None:
        """The torque noise (N·m) of a run, `ticks × n`, or None."""
    def apply(self, tick: int, tau: _Vector) -> list[float]:
        """The delivered torque (N·m) at tick `tick` for the commanded `tau` (N·m)."""

@final
class _SimWorld:
    """The world around a pymunk space (``phri.sim.World`` builds it)."""

    def __new__(
        cls,
        functions: list[int],
        space: int,
        links: list[int],
        arm: PlanarArm,
        com: list[float],
        dt: float,
        substeps: int,
        friction: _SimFriction,
        keep: list[object],
    ) -> _SimWorld: ...
    @staticmethod
    def function_names() -> list[tuple[str, str]]:
        """The Chipmunk functions `__new__` takes, with the C type each must have (cffi's
        spelling)."""
    def keep_alive(self, obj: object) -> None:
        """Holds one more Python object (a human part) as long as the world lives."""
    def register_part(self, body: int, part: int) -> None:
        """Registers the body at address `body` as human part `part` for the force sensor."""
    def track(self, body: int, x: float, y: float) -> None:
        """Logs the position (m) of the body at address `body` minus (`x`, `y`) every period."""
    def state(self) -> tuple[list[float], list[float]]:
        """The true joint positions (rad) and velocities (rad/s)."""
    def step(self, tau: _Vector) -> list[float]:
        """One control period with joint torques `tau` (N·m); returns the mean friction (N·m)."""
    def collect(self, q: _Vector) -> list[float]:
        """Ends the force sensor's period at true positions `q` (rad): 10 fields and J_cᵀF."""
    @property
    def last_contact_count(self) -> int:
        """Contact points of the first cached contact pair at the last substep (for tests)."""
    def reset_friction(self) -> None:
        """Relaxes the friction state."""
    @property
    def bristle_state(self) -> list[float]:
        """The friction's bristle deflections (rad; LuGre only, else empty)."""
    @property
    def row_width(self) -> int:
        """Width of the world's part of a log row."""
    def start(
        self,
        ticks: int,
        encoder: _SimEncoder,
        velocity: _SimVelocity,
        motor: _SimMotor,
        extra: int,
        blocks: list[tuple[int, bool]] | None = None,
    ) -> tuple[list[float], list[float], list[float]]:
        """Starts a run of `ticks` periods with these sensors (random sequences prepared) and
        `extra` further values per row that the caller passes each tick. Returns (q, qd,
        q_meas) at t = 0 for the controller's reset. `blocks`: the row's columns as blocks of
        (width, float) in order (the widths add up to the row's), each logged as one
        `(ticks, width)` row-major block after the other, the float ones in the first store of
        `log_blocks` and the others in the second; None: one block of the whole row (`log`)."""
    def set_reference(
        self,
        q_d: NDArray[np.float64] | None = None,
        qd_d: NDArray[np.float64] | None = None,
        qdd_d: NDArray[np.float64] | None = None,
    ) -> None:
        """The reference `run` sets before every tick: (q_d rad, qd_d rad/s, qdd_d rad/s²), each
        `(ticks, n)`; None: the controller's own (a fixed reference or a sinusoid)."""
    def set_hand(
        self,
        wrist: int,
        hand: int,
        *,
        mode: str,
        force: float,
        depth: float,
        x_touch: float,
        wrist_start: float,
        t_start: float,
        approach_speed: float,
        hold_time: float,
        slide_distance: float,
        slide_speed: float,
        release_speed: float,
        force_gain: float,
        stiffness: float,
        damping: float,
        rest_length: float,
        origin: tuple[float, float],
        approach: tuple[float, float],
        tangent: tuple[float, float],
    ) -> None:
        """Steps the hand script (``phri.sim.Hand``) at the start of every tick: the kinematic
        wrist at address `wrist`, the hand at `hand`; `mode` "depth" or "force"; line
        coordinates `x_touch` (the hand's centre at the first touch) and `wrist_start` (m) along
        `approach` from `origin`, sliding along `tangent`; the rest as `Hand` names them (SI).
        Each log row then ends with the spring force (N) and the phase index. Called again
        with the same bodies, replaces the settings and keeps the script's state. Refuses a
        non-finite value or a stiffness ≤ 0 naming it, and a second hand."""
    def update_hand(self, t: float, dt: float) -> None:
        """Advances the hand script to `t` (s) for a period of `dt` (s) outside a tick (a loop
        of the caller's own)."""
    def hand_state(self) -> tuple[int, float, float, float, float]:
        """The hand script's state after its last update: (phase index, spring force N, wrist
        line coordinate m, slide m, start of the phase s)."""
    def hand_spring_force(self) -> float:
        """The hand's spring–damper force now (N): k (L0 − ℓ) − c ℓ̇."""
    def sense(self) -> tuple[list[float], list[float]]:
        """This tick's start (the hand script, with a hand) and readings (q_meas rad, qd_meas
        rad/s) for a controller outside Rust."""
    def act(self, tau_cmd: _Vector, state: list[float], *extra: float) -> None:
        """The rest of the tick after a controller outside Rust commanded `tau_cmd` (N·m):
        `state` is its row (3n + 13 values), `extra` the caller's values."""
    def run(self, controller: Controller, stop: int, *extra: float) -> None:
        """Ticks with `controller` (a `phri.Controller`) until tick `stop` (exclusive), each row
        ending with `extra`. Stops early, without an error, when the state turns non-finite."""
    @property
    def tick(self) -> int:
        """The index of the coming tick."""
    @property
    def finite(self) -> bool:
        """True while the true state is finite."""
    def log(self) -> NDArray[np.float64]:
        """The run's log rows so far, `(ticks, width)`, handed over without a copy: the world
        keeps no log afterwards (a further tick or `log` is refused until `start`). Refused
        for a run logged in blocks (`log_blocks`)."""
    def log_blocks(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The run's log as the two stores of `start`'s blocks (1-D: the float blocks, then the
        others, one after the other), handed over without a copy as `log`."""

def _sim_hypot(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """√(x² + y²) elementwise as the hand script computes the spring's length (CPython's
    ``math.hypot`` algorithm), for tests."""

def _sim_joint_positions(arm: PlanarArm, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """The joint positions (base, joints, tip; m) at each row of a (T, n) trajectory q (rad):
    (T, n + 1, 2)."""
