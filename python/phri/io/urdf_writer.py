"""A planar arm as a URDF, in the axes of ROS (REP 103: x forward, y left, z up).

An arm in a vertical plane (gravity > 0) turns about −y: phri's plane x is the URDF's x and
phri's plane y (up) the URDF's z, so a positive phri angle lifts the link from x towards z.
An arm in a horizontal plane (gravity 0) turns about z: phri's plane is the URDF's x–y plane
as it is. Either way every joint keeps phri's sign and zero angle (`robot_from_urdf` reads the
file back with signs +1 and offsets 0), so a log's joint angles are phri's.

The frames: ``base_link`` (the root), ``link0`` … (each moving link, its origin at its joint),
``tip`` (a fixed frame at the end of the last link). Drive (rotor) inertias have no URDF field
and are left out.
"""

from __future__ import annotations

from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

import phri
from phri import PhriError

__all__ = ["BASE_FRAME", "TIP_FRAME", "link_frame", "urdf_text"]

BASE_FRAME = "base_link"
TIP_FRAME = "tip"


def link_frame(k: int) -> str:
    """The URDF frame of link `k` (0-based, phri's numbering)."""
    return f"link{k}"


def _num(v: float) -> str:
    return repr(float(v))


def urdf_text(
    arm: phri.PlanarArm, *, joint_names: Sequence[str] | None = None, name: str = "phri_arm"
) -> str:
    """The URDF of `arm` (see the module): joints named `joint_names` (default ``joint0`` …)."""
    n = int(arm.n)
    names = list(joint_names) if joint_names else [f"joint{i}" for i in range(n)]
    if len(names) != n:
        raise PhriError(f"joint_names: {len(names)} names for {n} joints", arg="joint_names")
    # URDF names its joints uniquely; a reader would take two alike for one joint
    if not all(isinstance(v, str) and v for v in names) or len(set(names)) != n:
        raise PhriError(
            f"joint_names: expected {n} different, non-empty names, got {names!r}",
            arg="joint_names",
        )
    if not (isinstance(name, str) and name):
        raise PhriError(f"name: expected the robot's name, got {name!r}", arg="name")
    vertical = float(arm.gravity) > 0.0
    axis = "0 -1 0" if vertical else "0 0 1"
    lengths, masses, com, inertias = arm.lengths, arm.masses, arm.com, arm.inertias
    out = [
        '<?xml version="1.0"?>',
        f"<!-- {'vertical plane, gravity along -z' if vertical else 'horizontal plane'}; "
        f"phri plane (x, y) = URDF ({'x, z' if vertical else 'x, y'}) -->",
        f"<robot name={quoteattr(name)}>",
        f'  <link name="{BASE_FRAME}"/>',
    ]
    parent = BASE_FRAME
    for k in range(n):
        child = link_frame(k)
        x = 0.0 if k == 0 else float(lengths[k - 1])
        # a rod along x: its inertia about the joint axis (y or z) is the model's, the same
        # about the other transverse axis; about its own axis a small positive number
        i_axis = float(inertias[k])
        ixx, iyy, izz = i_axis * 1e-3, i_axis, i_axis
        out += [
            f'  <joint name={quoteattr(names[k])} type="continuous">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f'    <origin xyz="{_num(x)} 0 0" rpy="0 0 0"/>',
            f'    <axis xyz="{axis}"/>',
            "  </joint>",
            f'  <link name="{child}">',
            "    <inertial>",
            f'      <origin xyz="{_num(com[k])} 0 0" rpy="0 0 0"/>',
            f'      <mass value="{_num(masses[k])}"/>',
            f'      <inertia ixx="{_num(ixx)}" ixy="0" ixz="0" iyy="{_num(iyy)}" iyz="0" '
            f'izz="{_num(izz)}"/>',
            "    </inertial>",
            "  </link>",
        ]
        parent = child
    out += [
        f'  <joint name="{TIP_FRAME}_joint" type="fixed">',
        f'    <parent link="{parent}"/>',
        f'    <child link="{TIP_FRAME}"/>',
        f'    <origin xyz="{_num(lengths[n - 1])} 0 0" rpy="0 0 0"/>',
        "  </joint>",
        f'  <link name="{TIP_FRAME}"/>',
        "</robot>",
        "",
    ]
    return "\n".join(out)
