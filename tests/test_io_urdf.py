"""A planar arm from a URDF (`phri.io.robot_from_urdf`, `phri.io.load_robot`) and from phri's
TOML robot description: the accepted chains give the arm the URDF describes (checked against
its own dynamics), and everything phri cannot model is refused with the reason."""

from __future__ import annotations

import math

import numpy as np
import phri
import pytest
from phri import io

ARM = phri.PlanarArm.default()


def _link(
    name: str, mass: float | None, com: tuple[float, float, float], inertia: float, axis: str = "z"
) -> str:
    """A link with a centre of mass at `com` and `inertia` about the `axis` axis through it."""
    if mass is None:
        return f'<link name="{name}"/>'
    x, y, z = com
    # a slender body along x: `inertia` about y and z, little about x (a physical tensor)
    diag = {"ixx": min(0.01, abs(inertia)), "iyy": inertia, "izz": inertia}
    return (
        f'<link name="{name}"><inertial><origin xyz="{x} {y} {z}" rpy="0 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{diag["ixx"]}" ixy="0" ixz="0" '
        f'iyy="{diag["iyy"]}" iyz="0" izz="{diag["izz"]}"/></inertial></link>'
    )


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1)) -> str:
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>'
        f'<axis xyz="{" ".join(map(str, axis))}"/></joint>'
    )


def default_urdf(*, extra: str = "", vertical: bool = False, joints: dict | None = None) -> str:
    """The default robot as a URDF: links along x, joints about z (or, `vertical`, about y in
    the x–z plane), a tip frame at the end of link 1; `joints` overrides joint attributes."""
    l0, l1 = ARM.lengths
    m0, m1 = ARM.masses
    c0, c1 = ARM.com
    i0, i1 = ARM.inertias
    axis = (0, 1, 0) if vertical else (0, 0, 1)
    j = {
        "shoulder": dict(kind="revolute", parent="base", child="upper", xyz=(0, 0, 0.1), axis=axis),
        "elbow": dict(kind="revolute", parent="upper", child="fore", xyz=(l0, 0, 0), axis=axis),
        "tip_joint": dict(kind="fixed", parent="fore", child="tip", xyz=(l1, 0, 0)),
    }
    for k, v in (joints or {}).items():
        j[k] = {**j.get(k, {}), **v}
    ax = "y" if vertical else "z"
    links = [
        '<link name="base"/>',
        _link("upper", m0, (c0, 0, 0), i0, ax),
        _link("fore", m1, (c1, 0, 0), i1, ax),
        '<link name="tip"/>',
    ]
    body = "".join(links) + "".join(_joint(name, **kw) for name, kw in j.items()) + extra
    return f'<?xml version="1.0"?><robot name="arm">{body}</robot>'


def same_arm(a: phri.PlanarArm, b: phri.PlanarArm) -> bool:
    """Equal to rounding (the URDF's centres of mass are summed in the base frame)."""
    return a.gravity == pytest.approx(b.gravity) and all(
        np.allclose(getattr(a, k), getattr(b, k), rtol=1e-12, atol=1e-15)
        for k in ("lengths", "masses", "com", "inertias")
    )


def load(tmp_path, text: str, **kw) -> io.PlanarRobot:
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    return io.load_robot(path, **kw)


def test_the_default_robot_from_a_urdf(tmp_path):
    robot = load(tmp_path, default_urdf())
    assert same_arm(robot.arm, ARM)
    assert robot.joint_names == ("shoulder", "elbow")
    assert robot.signs == (1.0, 1.0) and robot.offsets == (0.0, 0.0)
    assert "horizontal plane" in robot.notes[0]


def test_a_vertical_plane_gets_gravity_and_the_offsets_of_the_urdf_zero(tmp_path):
    """Joints about +y (a positive angle turns the URDF's x toward −z, down): the arm moves in
    the vertical x–z plane, with gravity. phri's gravity torque at the mapped angles equals the
    gradient of the URDF arm's potential energy m g z over the URDF's angles."""
    robot = load(tmp_path, default_urdf(vertical=True), gravity=9.81)
    assert robot.arm.gravity == pytest.approx(9.81)
    assert robot.signs == (1.0, 1.0)
    # phri's x in the plane is the URDF's −x (so that turning about +y is counter-clockwise):
    # the links at the URDF's zero point along phri's angle π.
    assert robot.offsets == pytest.approx((math.pi, 0.0))
    (l0, _), (m0, m1), (c0, c1) = ARM.lengths, ARM.masses, ARM.com

    def potential(q):
        th0, th1 = q[0], q[0] + q[1]
        z0 = -c0 * math.sin(th0)
        z1 = -l0 * math.sin(th0) - c1 * math.sin(th1)
        return 9.81 * (m0 * z0 + m1 * z1)

    h = 1e-6
    for q_urdf in (np.array([0.3, -0.4]), np.array([1.2, 0.5])):
        q = np.asarray(robot.signs) * q_urdf + np.asarray(robot.offsets)
        grad = [
            (potential(q_urdf + e) - potential(q_urdf - e)) / (2 * h)
            for e in (np.array([h, 0.0]), np.array([0.0, h]))
        ]
        assert np.allclose(robot.arm.gravity_torque(q), grad, rtol=1e-6, atol=1e-8)
    assert same_arm(
        phri.PlanarArm(robot.arm.lengths, ARM.masses, ARM.com, ARM.inertias, gravity=9.81),
        robot.arm,
    )


def test_offsets_signs_and_merged_fixed_links(tmp_path):
    """The elbow bent 90° at the URDF's zero and turning about −z; a 0.5 kg sensor fixed on
    the forearm's axis at 0.1 m is merged into it."""
    l0, l1 = ARM.lengths
    urdf = default_urdf(
        joints={
            "elbow": dict(rpy=(0, 0, math.pi / 2), axis=(0, 0, -1)),
        },
        extra=_link("sensor", 0.5, (0, 0, 0), 0.001)
        + _joint("sensor_joint", "fixed", "fore", "sensor", xyz=(0.1, 0, 0)),
    )
    robot = load(tmp_path, urdf)
    assert robot.signs == (1.0, -1.0)
    assert robot.offsets == pytest.approx((0.0, math.pi / 2))
    m1, c1, i1 = ARM.masses[1], ARM.com[1], ARM.inertias[1]
    mass = m1 + 0.5
    com = (m1 * c1 + 0.5 * 0.1) / mass
    inertia = i1 + m1 * (c1 - com) ** 2 + 0.001 + 0.5 * (0.1 - com) ** 2
    assert robot.arm.masses[1] == pytest.approx(mass)
    assert robot.arm.com[1] == pytest.approx(com)
    assert robot.arm.inertias[1] == pytest.approx(inertia)
    assert robot.arm.lengths == pytest.approx([l0, l1])
    log = io.RobotLog(
        t=[0.0, 0.001],
        q=[[0.1, 0.2], [0.1, 0.2]],
        qd=[[1.0, 2.0]] * 2,
        tau=[[3.0, 4.0]] * 2,
        joint_names=("shoulder", "elbow"),
    )
    adapted = robot.adapt(log)
    assert np.allclose(adapted.q[0], [0.1, -0.2 + math.pi / 2])
    assert np.allclose(adapted.qd[0], [1.0, -2.0]) and np.allclose(adapted.tau[0], [3.0, -4.0])


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"joints": {"elbow": {"kind": "prismatic"}}},
            r"joint 'elbow' is prismatic: phri models revolute",
        ),
        (
            {"joints": {"elbow": {"axis": (0, 1, 1)}}},
            r"joint 'elbow' turns about an axis 45.00° from",
        ),
        (
            {
                "extra": _link("other", 1.0, (0.1, 0, 0), 0.01)
                + _joint("side", "revolute", "upper", "other")
            },
            r"link 'upper' branches into 'elbow', 'side': phri models one chain",
        ),
        (
            {"joints": {"shoulder": {"axis": (1, 0, 1)}, "elbow": {"axis": (1, 0, 1)}}},
            r"the joint axes are 45.0° from the vertical",
        ),
        ({"joints": {"elbow": {"kind": "screw"}}}, r"joint 'elbow' has an unknown type 'screw'"),
    ],
)
def test_what_is_not_a_planar_chain_is_refused_with_the_reason(tmp_path, change, message):
    with pytest.raises(phri.PhriError, match=message):
        load(tmp_path, default_urdf(**change))


def test_refusals_of_the_links(tmp_path):
    fore = _link("fore", ARM.masses[1], (ARM.com[1], 0, 0), ARM.inertias[1])
    no_inertial = default_urdf().replace(fore, '<link name="fore"/>')
    with pytest.raises(phri.PhriError, match=r"link 'fore' has no <inertial> with a mass"):
        load(tmp_path, no_inertial)
    off_axis = default_urdf().replace(f'xyz="{ARM.com[1]} 0 0"', f'xyz="{ARM.com[1]} 0.03 0"')
    with pytest.raises(
        phri.PhriError, match=r"centre of mass of link 'fore' is 3.00 cm off the line"
    ):
        load(tmp_path, off_axis)
    # Off the plane (along the axis) is fine: it does not change the planar dynamics.
    along_axis = default_urdf().replace(f'xyz="{ARM.com[1]} 0 0"', f'xyz="{ARM.com[1]} 0 0.05"')
    assert same_arm(load(tmp_path, along_axis).arm, ARM)
    for text, message in [
        ("<robot", r"not valid XML"),
        ("<model/>", r"not a URDF \(the root element is <model>"),
        ('<robot><link name="a"/></robot>', r"no revolute joint: nothing moves"),
    ]:
        with pytest.raises(phri.PhriError, match=message):
            load(tmp_path, text)


def test_the_toml_robot_is_the_scenario_parsers(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text(
        "[robot]\nlengths = [0.5, 0.4, 0.3]\nmasses = [5.0, 3.0, 1.0]\ngravity = 9.81\n"
    )
    robot = io.load_robot(path)
    assert robot.arm == phri.PlanarArm.uniform_rods([0.5, 0.4, 0.3], [5.0, 3.0, 1.0], gravity=9.81)
    path.write_text("[robot]\nlengths = [0.5, 0.4]\nmass = [5.0, 3.0]\n")
    with pytest.raises(phri.PhriError, match=r"robot.toml: robot.mass: unknown field"):
        io.load_robot(path)
    path.write_text("[world]\n")
    with pytest.raises(phri.PhriError, match=r"no \[robot\] table"):
        io.load_robot(path)
    (tmp_path / "robot.xml").write_text("<robot/>")
    with pytest.raises(phri.PhriError, match=r"robot.xml: expected a .urdf or .toml"):
        io.load_robot(tmp_path / "robot.xml")
    with pytest.raises(phri.PhriError, match=r"nothing.urdf: no such robot file"):
        io.load_robot(tmp_path / "nothing.urdf")
