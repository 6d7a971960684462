"""A planar arm from a URDF file (read with the standard library's XML parser).

What phri can model, and therefore what is accepted: one chain of revolute (or continuous)
joints from the root link, all turning about parallel axes, each moving link with an
``<inertial>``. Links attached by fixed joints are merged into the moving link they hang from
(their masses and inertias combined); the last moving link ends at a fixed child frame or
where its mass reaches (below). Everything else is refused with the reason: a
prismatic, floating or planar joint, a mimic joint, non-parallel axes, a branch (two moving
chains from one link), a moving link without mass, a centre of mass off the line between its
joints (phri's arm keeps it on that line).

Geometry: the plane is the one normal to the first joint's axis; every joint turning the other
way round gets the sign −1, and the joints' zero angles in the URDF become offsets (the
returned `PlanarRobot` maps a log's angles to phri's). Gravity is along the base frame's −z:
with vertical axes the arm moves in a horizontal plane (no gravity in the model); with
horizontal axes in a vertical plane (phri's −y is down); other orientations are refused.

URDFs as people write them: a ``world`` link named but not defined (Gazebo's, Drake's) is a
massless root; a fixed joint's axis is ignored (as URDF does: zero is common); massless
sensor and tool frames are folded like any fixed link. The last link ends at its farthest
fixed frame on the line through its centre of mass; a tip mass fixed at the last joint (its
frame there, its mass further out) gives the length. Drives: a ``<transmission>`` with one
joint and one actuator gives the joint's gear ratio (``<mechanicalReduction>``, motor turns
per joint turn) and, through phri's extension element ``<phri_rotor_inertia>`` (kg·m², in the
actuator), its rotor inertia (docs/real-data.md#urdf).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import phri
from phri import DomainError, PhriError
from phri._checks import number
from phri._files import bounded, read_bytes

from .robot import PlanarRobot

__all__ = ["COM_TOLERANCE", "MAX_URDF_BYTES", "MAX_URDF_LINKS", "WORLD", "robot_from_urdf"]

#: The largest URDF file read, and the most links (or joints) it may define: the arm's links
#: are capped by `phri.MAX_LINKS`; fixed frames merged into them count here.
MAX_URDF_BYTES = 16 << 20
MAX_URDF_LINKS = 10_000
#: How far (m) a centre of mass may be off the line between its link's joints.
COM_TOLERANCE = 2e-3
_PARALLEL = 1e-6
#: The link a URDF may name as a joint's parent without defining it: the world frame.
WORLD = "world"


@dataclass
class _Inertial:
    mass: float
    xyz: np.ndarray
    rpy: np.ndarray
    tensor: np.ndarray


@dataclass
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray
    rpy: np.ndarray
    axis: np.ndarray
    mimic: bool


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """The rotation of URDF roll-pitch-yaw angles (fixed axes x, y, z)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _vector(el: ET.Element | None, attr: str, default: tuple[float, ...], where: str) -> np.ndarray:
    if el is None or el.get(attr) is None:
        return np.array(default, dtype=np.float64)
    text = el.get(attr, "")
    try:
        v = np.array([float(x) for x in text.split()], dtype=np.float64)
    except ValueError:
        raise PhriError(f"{where}: {attr}={text!r} is not a list of numbers") from None
    if v.shape != (len(default),) or not np.all(np.isfinite(v)):
        raise PhriError(f"{where}: {attr}={text!r} must be {len(default)} finite numbers")
    return v


def _number(el: ET.Element, attr: str, where: str) -> float:
    text = el.get(attr)
    try:
        v = float(text) if text is not None else math.nan
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise PhriError(f"{where}: {attr}={text!r} must be a finite number")
    return v


def _text_number(el: ET.Element, where: str) -> float:
    """The number an element holds as its text (``<mechanicalReduction>6</…>``) or as its
    ``value`` attribute."""
    text = el.get("value") if el.get("value") is not None else (el.text or "").strip()
    try:
        v = float(text) if text else math.nan
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise PhriError(f"{where}: <{el.tag}> {bounded(repr(text), 60)} must be a finite number")
    return v


def _transmissions(root: ET.Element, path: Path) -> dict[str, tuple[float, float]]:
    """{joint name: (gear ratio, rotor inertia)} of the ``<transmission>`` elements: the
    ``<mechanicalReduction>`` (in its ``<actuator>`` or directly under the transmission, the
    older form; 1 when absent) and phri's extension ``<phri_rotor_inertia>`` (kg·m², the
    rotor about its axis, in the actuator or the transmission; 0 when absent)."""
    out: dict[str, tuple[float, float]] = {}
    for el in root.findall("transmission"):
        where = f"{path}: transmission {_name(el.get('name') or '?')}"
        joints = el.findall("joint")
        actuators = el.findall("actuator")
        if len(joints) != 1 or len(actuators) > 1:
            raise PhriError(
                f"{where}: {len(joints)} joints and {len(actuators)} actuators: phri models one "
                "motor per joint (a differential or coupled transmission is not modelled)"
            )
        joint = joints[0].get("name")
        if not joint:
            raise PhriError(f"{where}: <joint> without a name")
        scopes = [*actuators, el]
        ratio, rotor = 1.0, 0.0
        for scope in scopes:
            r = scope.find("mechanicalReduction")
            if r is not None:
                ratio = _text_number(r, where)
                break
        for scope in scopes:
            r = scope.find("phri_rotor_inertia")
            if r is not None:
                rotor = _text_number(r, where)
                break
        if ratio == 0.0:
            raise PhriError(f"{where}: mechanicalReduction is 0 (a gear ratio is non-zero)")
        if rotor < 0.0:
            raise PhriError(f"{where}: phri_rotor_inertia {rotor!r} is negative (kg·m²)")
        if joint in out:
            raise PhriError(f"{where}: joint {_name(joint)} has a second transmission")
        out[joint] = (ratio, rotor)
    return out


def _parse(
    path: Path,
) -> tuple[dict[str, _Inertial | None], list[_Joint], dict[str, tuple[float, float]]]:
    data = read_bytes(path, "URDF", MAX_URDF_BYTES)
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        # a URDF needs no document type: refusing it refuses entity expansion and external
        # entities whatever the XML parser would do with them
        raise PhriError(f"{path}: a URDF with a <!DOCTYPE> or <!ENTITY> declaration is refused")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise PhriError(f"{path}: not valid XML ({bounded(str(exc), 200)})") from None
    except (RecursionError, MemoryError):
        raise PhriError(f"{path}: the XML is nested too deep or too large") from None
    if root.tag != "robot":
        raise PhriError(
            f"{path}: not a URDF (the root element is <{bounded(str(root.tag), 80)}>, not <robot>)"
        )
    link_els, joint_els = root.findall("link"), root.findall("joint")
    for what, els in (("links", link_els), ("joints", joint_els)):
        if len(els) > MAX_URDF_LINKS:
            raise DomainError(f"{path}: {len(els)} {what}, more than the cap {MAX_URDF_LINKS}")
    links: dict[str, _Inertial | None] = {}
    for el in link_els:
        name = el.get("name")
        if not name:
            raise PhriError(f"{path}: a <link> without a name")
        where = f"{path}: link {_name(name)}"
        if name in links:
            raise PhriError(f"{where} is defined twice (link names must be unique)")
        inertial = el.find("inertial")
        if inertial is None:
            links[name] = None
            continue
        mass_el, tensor_el = inertial.find("mass"), inertial.find("inertia")
        if mass_el is None or tensor_el is None:
            raise PhriError(f"{where}: <inertial> needs <mass> and <inertia>")
        origin = inertial.find("origin")
        t = {k: _number(tensor_el, k, where) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        tensor = np.array(
            [
                [t["ixx"], t["ixy"], t["ixz"]],
                [t["ixy"], t["iyy"], t["iyz"]],
                [t["ixz"], t["iyz"], t["izz"]],
            ]
        )
        mass = _number(mass_el, "value", where)
        if mass < 0.0:
            raise PhriError(f"{where}: mass value={mass!r} is negative")
        _check_tensor(tensor, where)
        links[name] = _Inertial(
            mass=mass,
            xyz=_vector(origin, "xyz", (0.0, 0.0, 0.0), where),
            rpy=_vector(origin, "rpy", (0.0, 0.0, 0.0), where),
            tensor=tensor,
        )
    joints = []
    seen: set[str] = set()
    for el in joint_els:
        name = el.get("name") or "?"
        where = f"{path}: joint {_name(name)}"
        if name in seen:
            raise PhriError(f"{where} is defined twice (joint names must be unique)")
        seen.add(name)
        parent, child = el.find("parent"), el.find("child")
        if parent is None or child is None or not parent.get("link") or not child.get("link"):
            raise PhriError(f"{where}: needs <parent link=…> and <child link=…>")
        origin = el.find("origin")
        kind = el.get("type", "")
        if kind == "fixed":
            # URDF ignores a fixed joint's axis (zero, or anything, is common)
            axis = np.array([1.0, 0.0, 0.0])
        else:
            axis = _vector(el.find("axis"), "xyz", (1.0, 0.0, 0.0), where)
            if not np.linalg.norm(axis) > 0.0:
                raise PhriError(f"{where}: the axis is zero")
        joints.append(
            _Joint(
                name=name,
                kind=kind,
                parent=parent.get("link", ""),
                child=child.get("link", ""),
                xyz=_vector(origin, "xyz", (0.0, 0.0, 0.0), where),
                rpy=_vector(origin, "rpy", (0.0, 0.0, 0.0), where),
                axis=axis / np.linalg.norm(axis),
                mimic=el.find("mimic") is not None,
            )
        )
    if any(j.parent == WORLD for j in joints) and WORLD not in links:
        # Gazebo and Drake name the world frame without defining it: a massless root
        links[WORLD] = None
    for j in joints:
        for link in (j.parent, j.child):
            if link not in links:
                raise PhriError(
                    f"{path}: joint {_name(j.name)} refers to link {_name(link)}, which is not "
                    "defined"
                )
        if j.parent == j.child:
            raise PhriError(f"{path}: joint {_name(j.name)} joins link {_name(j.child)} to itself")
    drives = _transmissions(root, path)
    names = {j.name: j for j in joints}
    for joint in drives:
        if joint not in names:
            raise PhriError(
                f"{path}: a transmission drives joint {_name(joint)}, which is not defined"
            )
    return links, joints, drives


def _name(name: str) -> str:
    return bounded(repr(name), 80)


def _check_tensor(tensor: np.ndarray, where: str) -> None:
    """A physical inertia tensor: symmetric positive semi-definite, its principal moments
    satisfying the triangle inequality (each at most the sum of the other two)."""
    scale = float(np.max(np.abs(tensor)))
    if scale == 0.0:
        return  # a point mass
    if not np.isfinite(scale) or scale > 1e12:
        raise PhriError(f"{where}: <inertia> values must be of magnitude at most 1e12")
    moments = np.linalg.eigvalsh(tensor)
    tol = 1e-9 * scale
    if moments[0] < -tol:
        raise PhriError(
            f"{where}: <inertia> is not positive semi-definite (principal moments "
            f"{', '.join(f'{m:.6g}' for m in moments)} kg·m²)"
        )
    if moments[2] > moments[0] + moments[1] + tol:
        raise PhriError(
            f"{where}: <inertia> breaks the triangle inequality (principal moment "
            f"{moments[2]:.6g} > {moments[0]:.6g} + {moments[1]:.6g} kg·m²): no body has it"
        )


def _last_end(
    src: str,
    links: dict[str, _Inertial | None],
    pos: dict[str, np.ndarray],
    rot: dict[str, np.ndarray],
    members: list[str],
    last: _Joint,
    planar: Callable[[np.ndarray], np.ndarray],
    com_tolerance: float,
) -> tuple[str, np.ndarray]:
    """Where the last link ends (a description, the point): the farthest fixed child frame (a
    tip, tool or sensor frame) whose line from the last joint passes within `com_tolerance` of
    the link's centre of mass (else the farthest frame); when every frame is at the joint in
    the plane, as for a tip mass fixed at the joint (its frame there, its mass further out),
    the farthest centre of mass projected on the line from the joint through the link's
    centre of mass. (The length of the last link enters no dynamics: only where its
    contacts can be.)"""
    origin = pos[last.child]
    parts = [(links[m], m) for m in members if links[m] is not None and links[m].mass > 0.0]
    mass = sum(i.mass for i, _ in parts)
    centres = [pos[m] + rot[m] @ i.xyz for i, m in parts]
    c = (
        planar(sum(i.mass * x for (i, _), x in zip(parts, centres, strict=True)) / mass - origin)
        if mass > 0.0
        else np.zeros(2)
    )
    frames = sorted(
        (name for name in members if name != last.child),
        key=lambda name: -float(np.linalg.norm(planar(pos[name] - origin))),
    )
    for name in frames:
        d = planar(pos[name] - origin)
        length = float(np.hypot(*d))
        if length < 1e-9:
            break
        across = abs(float(d[0] * c[1] - d[1] * c[0])) / length
        if across <= com_tolerance and float(c @ d) >= 0.0:
            return f"the tip {name!r}", pos[name]
    if frames and float(np.linalg.norm(planar(pos[frames[0]] - origin))) >= 1e-9:
        # No frame's line passes the centre of mass: the farthest (the check of the centre
        # of mass refuses it with the distance)
        return f"the tip {frames[0]!r}", pos[frames[0]]
    reach = float(np.hypot(*c))
    if reach < 1e-9:
        raise PhriError(
            f"{src}: the last link {last.child!r} has no length: its centre of mass and every "
            f"frame fixed to it are at joint {last.name!r} in the plane; add a tip frame at its "
            "end"
        )
    u = c / reach
    points = [(name, pos[name]) for name in frames] + [
        (m, x) for (_, m), x in zip(parts, centres, strict=True)
    ]
    name, far = max(points, key=lambda p: float(planar(p[1] - origin) @ u))
    length = max(float(planar(far - origin) @ u), reach)
    # The end: on the line through the centre of mass, as far out as the farthest point.
    basis = np.array([planar(np.eye(3)[k]) for k in range(3)])  # rows: planar(e_x), …
    end3 = origin + np.linalg.lstsq(basis.T, length * u, rcond=None)[0]
    return f"{name!r} projected on the line through the centre of mass ({length:.4g} m)", end3


def robot_from_urdf(
    path: str | os.PathLike, *, gravity: float = 9.81, com_tolerance: float = COM_TOLERANCE
) -> PlanarRobot:
    """The planar arm of a URDF (see the module for what is accepted). `gravity` (m/s²) acts
    along the base frame's −z; `com_tolerance` (m) is how far a centre of mass may be off the
    line between its link's joints."""
    p = Path(path)
    gravity = number("gravity", gravity, low=0.0)
    # a NaN tolerance would pass every centre of mass, however far off its link's line
    com_tolerance = number("com_tolerance", com_tolerance, low=0.0)
    links, joints, drives = _parse(p)
    src = str(p)
    for j in joints:
        if j.kind in ("prismatic", "floating", "planar"):
            raise PhriError(
                f"{src}: joint {j.name!r} is {j.kind}: phri models revolute joints only"
            )
        if j.kind not in ("revolute", "continuous", "fixed"):
            raise PhriError(f"{src}: joint {j.name!r} has an unknown type {j.kind!r}")
        if j.mimic and j.kind != "fixed":
            raise PhriError(
                f"{src}: joint {j.name!r} mimics another joint: coupled joints are not modelled"
            )
    children: dict[str, list[_Joint]] = {name: [] for name in links}
    parent_of: dict[str, _Joint] = {}
    for j in joints:
        if j.child in parent_of:
            raise PhriError(f"{src}: link {j.child!r} is the child of two joints")
        parent_of[j.child] = j
        children[j.parent].append(j)
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        shown = bounded(", ".join(repr(r) for r in roots), 300)
        raise PhriError(f"{src}: expected one root link, found {len(roots)}: {shown}")
    root = roots[0]

    # Poses at zero angles, in the root frame, breadth first (no recursion: chains of any
    # length within the caps).
    rot: dict[str, np.ndarray] = {root: np.eye(3)}
    pos: dict[str, np.ndarray] = {root: np.zeros(3)}
    order = [root]
    for link in order:
        for j in children[link]:
            rot[j.child] = rot[link] @ _rpy(*j.rpy)
            pos[j.child] = pos[link] + rot[link] @ j.xyz
            order.append(j.child)
    if len(order) != len(links):
        # every link has at most one parent, so a link the root does not reach is on a cycle
        cut = [name for name in links if name not in rot]
        raise PhriError(
            f"{src}: links {bounded(', '.join(repr(c) for c in cut), 300)} are not reached from "
            f"the root {root!r}: their joints form a cycle"
        )

    # Moving joints below each link, leaves first.
    moving_below: dict[str, int] = {}
    for link in reversed(order):
        moving_below[link] = sum(
            (j.kind != "fixed") + moving_below[j.child] for j in children[link]
        )
    if moving_below[root] == 0:
        raise PhriError(f"{src}: no revolute joint: nothing moves")

    # The chain: from the root, the one child joint with motion at or below it.
    chain: list[_Joint] = []
    link = root
    while moving_below[link] > 0:
        branches = [j for j in children[link] if j.kind != "fixed" or moving_below[j.child] > 0]
        if len(branches) > 1:
            raise PhriError(
                f"{src}: link {link!r} branches into {', '.join(repr(b.name) for b in branches)}: "
                "phri models one chain"
            )
        j = branches[0]
        if j.kind != "fixed":
            chain.append(j)
        link = j.child

    # Axes: parallel to the first, sign per joint.
    axes = [rot[j.child] @ j.axis for j in chain]
    a = axes[0]
    signs = []
    for j, ax in zip(chain, axes, strict=True):
        if np.linalg.norm(np.cross(ax, a)) > _PARALLEL:
            angle = math.degrees(math.acos(max(-1.0, min(1.0, abs(float(ax @ a))))))
            raise PhriError(
                f"{src}: joint {j.name!r} turns about an axis {angle:.2f}° from joint "
                f"{chain[0].name!r}'s: a planar arm needs parallel axes"
            )
        signs.append(1.0 if ax @ a > 0 else -1.0)

    # The plane's basis and gravity in it.
    up = np.array([0.0, 0.0, 1.0])
    vertical = abs(float(a @ up))
    if vertical > 1.0 - _PARALLEL:
        g = 0.0
        x = np.array([1.0, 0.0, 0.0])
        e1 = x - (x @ a) * a
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(a, e1)
        plane = "horizontal"
    elif vertical < _PARALLEL:
        g = gravity
        e2 = up
        e1 = np.cross(e2, a)
        plane = "vertical"
    else:
        tilt = math.degrees(math.acos(vertical))
        raise PhriError(
            f"{src}: the joint axes are {tilt:.1f}° from the vertical: gravity would act partly "
            "along them (phri's arm moves in a horizontal or a vertical plane)"
        )

    def planar(v: np.ndarray) -> np.ndarray:
        return np.array([float(v @ e1), float(v @ e2)])

    # Bodies: each moving link with what hangs from it by fixed joints.
    def body(start: str) -> list[str]:
        out, stack = [], [start]
        while stack:
            name = stack.pop()
            out.append(name)
            stack += [j.child for j in children[name] if j.kind == "fixed"]
        return out

    bodies = [body(j.child) for j in chain]
    joint_pos = [pos[j.child] for j in chain]
    last = chain[-1]
    tip, end = _last_end(src, links, pos, rot, bodies[-1], last, planar, com_tolerance)
    ends = [*joint_pos[1:], end]

    lengths, com, inertias, masses, phis = [], [], [], [], []
    for k, (j, members) in enumerate(zip(chain, bodies, strict=True)):
        d = planar(ends[k] - joint_pos[k])
        length = float(np.hypot(*d))
        end_name = chain[k + 1].name if k + 1 < len(chain) else tip
        if length < 1e-9:
            raise PhriError(
                f"{src}: joint {j.name!r} and {end_name} coincide in the plane: link "
                f"{j.child!r} has no length"
            )
        u = d / length
        parts = [(links[m], m) for m in members if links[m] is not None]
        if not parts or sum(i.mass for i, _ in parts) <= 0.0:
            raise PhriError(
                f"{src}: link {j.child!r} has no <inertial> with a mass: the dynamics need its "
                "mass and inertia"
            )
        mass = sum(i.mass for i, _ in parts)
        centres = [pos[m] + rot[m] @ i.xyz for i, m in parts]
        c3 = sum(i.mass * c for (i, _), c in zip(parts, centres, strict=True)) / mass
        inertia = 0.0
        for (i, m), c in zip(parts, centres, strict=True):
            r = rot[m] @ _rpy(*i.rpy)
            inertia += float(a @ (r @ i.tensor @ r.T) @ a)
            inertia += i.mass * float(np.sum(planar(c - c3) ** 2))
        c2 = planar(c3 - joint_pos[k])
        along = float(c2 @ u)
        across = abs(float(u[0] * c2[1] - u[1] * c2[0]))
        if across > com_tolerance:
            raise PhriError(
                f"{src}: the centre of mass of link {j.child!r} is {across * 100:.2f} cm off the "
                f"line from joint {j.name!r} to {end_name} (at most {com_tolerance * 100:g} cm: "
                "phri's planar model puts it on that line)"
            )
        lengths.append(length)
        com.append(along)
        inertias.append(inertia)
        masses.append(mass)
        phis.append(math.atan2(d[1], d[0]))
    offsets = [phis[0]] + [
        math.remainder(phis[k] - phis[k - 1], 2 * math.pi) for k in range(1, len(phis))
    ]
    for name in drives:
        if name not in {j.name for j in chain}:
            raise PhriError(
                f"{src}: a transmission drives joint {name!r}, which is not one of the arm's "
                f"joints ({', '.join(repr(j.name) for j in chain)})"
            )
    geared = any(j.name in drives for j in chain)
    ratios = [drives.get(j.name, (1.0, 0.0))[0] for j in chain]
    rotors = [drives.get(j.name, (1.0, 0.0))[1] for j in chain]
    try:
        arm = phri.PlanarArm(
            lengths,
            masses,
            com,
            inertias,
            gravity=g,
            # The motor turns N times per turn of its joint in the URDF's sense; in phri's
            # sense (sign · q) the same N (both senses flip together).
            rotor_inertia=rotors if geared else None,
            gear_ratio=ratios if geared else None,
        )
    except PhriError as exc:  # keeps the class (a DomainError for a size above its cap)
        raise exc.restated(f"{src}: the URDF gives no valid planar arm ({exc})") from None
    return PlanarRobot(
        arm=arm,
        joint_names=tuple(j.name for j in chain),
        signs=tuple(signs),
        offsets=tuple(offsets),
        source=src,
        notes=(
            f"{len(chain)} revolute joints about parallel axes ({plane} plane, gravity "
            f"{g:g} m/s² in it); the last link ends at {tip}",
        ),
    )
