"""URDFs as people write them: a world link named but not defined, fixed joints with a zero
axis, a fixed base joint, camera and laser sensor links, a tip mass fixed at the last joint,
transmissions with gear ratios and phri's rotor-inertia extension. Each model is checked
against an independent computation: the URDF's bodies composed by hand in 3D (poses from
the joint origins and axes, M(q) = Σ m J_vᵀ J_v + J_ωᵀ I J_ω per body, the rotors' kinetic
energy, the potential energy's gradient for g(q)) and compared with the arm phri builds,
through the robot's signs and offsets."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import phri
import pytest
from phri import io


# ----------------------------------------------------------------------------- the writer
@dataclass
class Body:
    name: str
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ixx, iyy, izz about the com
    inertial: bool = True


@dataclass
class Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] | None = (0.0, 1.0, 0.0)


def urdf(bodies: list[Body], joints: list[Joint], extra: str = "") -> str:
    out = ['<?xml version="1.0"?>', '<robot name="arm">']
    for b in bodies:
        if not b.inertial:
            out.append(
                f'  <link name="{b.name}"><visual><geometry><box size="0.1 0.1 0.1"/>'
                "</geometry></visual></link>"
            )
            continue
        ixx, iyy, izz = b.inertia
        out.append(
            f'  <link name="{b.name}"><inertial><origin xyz="{" ".join(map(str, b.com))}" '
            f'rpy="0 0 0"/><mass value="{b.mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" '
            f'iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>'
        )
    for j in joints:
        axis = "" if j.axis is None else f'<axis xyz="{" ".join(map(str, j.axis))}"/>'
        out.append(
            f'  <joint name="{j.name}" type="{j.kind}"><parent link="{j.parent}"/>'
            f'<child link="{j.child}"/><origin xyz="{" ".join(map(str, j.xyz))}" '
            f'rpy="{" ".join(map(str, j.rpy))}"/>{axis}'
            + (
                '<limit effort="5" velocity="10" lower="-3" upper="3"/>'
                if j.kind == "revolute"
                else ""
            )
            + "</joint>"
        )
    out.append(extra)
    out.append("</robot>")
    return "\n".join(out)


def transmission(joint: str, ratio: float, rotor: float | None = None) -> str:
    rotor_el = "" if rotor is None else f"<phri_rotor_inertia>{rotor}</phri_rotor_inertia>"
    return (
        f'<transmission name="{joint}_tran"><type>transmission_interface/SimpleTransmission'
        f'</type><joint name="{joint}"><hardwareInterface>hardware_interface/EffortJointInterface'
        f'</hardwareInterface></joint><actuator name="{joint}_motor"><mechanicalReduction>{ratio}'
        f"</mechanicalReduction>{rotor_el}</actuator></transmission>"
    )


# ------------------------------------------------------------------ the independent model
def _rot_rpy(r: float, p: float, y: float) -> np.ndarray:
    cx, sx, cy, sy, cz, sz = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return (
        np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    )


def _rot_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


class Composed:
    """The URDF's bodies composed in 3D: every link's pose from the joint angles (URDF's),
    every massive link a body; the moving joints in tree order."""

    def __init__(self, bodies, joints, drives=None, gravity=9.81):
        self.bodies = {b.name: b for b in bodies}
        self.joints = joints
        self.moving = [j for j in joints if j.kind != "fixed"]
        self.drives = drives or {}
        self.gravity = gravity
        child = {j.child for j in joints}
        self.root = next(j.parent for j in joints if j.parent not in child)

    def poses(self, q):
        """{link: (R, p)} and {moving joint: (world axis, index)} at URDF angles q."""
        angle = {j.name: q[i] for i, j in enumerate(self.moving)}
        poses = {self.root: (np.eye(3), np.zeros(3))}
        axes = {}
        pending = list(self.joints)
        while pending:
            for j in list(pending):
                if j.parent in poses:
                    r, p = poses[j.parent]
                    r_j = r @ _rot_rpy(*j.rpy)
                    p_j = p + r @ np.array(j.xyz)
                    if j.kind != "fixed":
                        a = np.array(j.axis, dtype=float)
                        axes[j.name] = r_j @ (a / np.linalg.norm(a))
                        r_j = r_j @ _rot_axis(a, angle[j.name])
                    poses[j.child] = (r_j, p_j)
                    pending.remove(j)
        return poses, axes

    def ancestors(self, link):
        """The moving joints on the path from the root to `link` (indices)."""
        parent = {j.child: j for j in self.joints}
        out = []
        while link in parent:
            j = parent[link]
            if j.kind != "fixed":
                out.append(self.moving.index(j))
            link = j.parent
        return out

    def mass_matrix(self, q):
        n, h = len(self.moving), 1e-6
        m_total = np.zeros((n, n))
        poses, axes = self.poses(q)
        for name, b in self.bodies.items():
            if b.mass <= 0 or name not in poses or not self.ancestors(name):
                continue
            jv = np.zeros((3, n))
            for i in range(n):
                dq = np.zeros(n)
                dq[i] = h
                (rp, pp), (rm, pm) = self.poses(q + dq)[0][name], self.poses(q - dq)[0][name]
                jv[:, i] = ((pp + rp @ np.array(b.com)) - (pm + rm @ np.array(b.com))) / (2 * h)
            jw = np.zeros((3, n))
            for i in self.ancestors(name):
                jw[:, i] = axes[self.moving[i].name]
            r = poses[name][0]
            inertia = r @ np.diag(b.inertia) @ r.T
            m_total += b.mass * jv.T @ jv + jw.T @ inertia @ jw
        # Rotors: the motor of joint j on its parent link spins N q̇_j relative to it.
        for j_idx, j in enumerate(self.moving):
            if j.name not in self.drives:
                continue
            ratio, rotor = self.drives[j.name]
            w = np.zeros(n)
            for i in self.ancestors(j.parent):
                w[i] = float(axes[self.moving[i].name] @ axes[j.name])
            w[j_idx] += ratio
            m_total += rotor * np.outer(w, w)
        return m_total

    def potential(self, q):
        poses, _ = self.poses(q)
        v = 0.0
        for name, b in self.bodies.items():
            if b.mass > 0 and name in poses:
                r, p = poses[name]
                v += b.mass * self.gravity * float((p + r @ np.array(b.com))[2])
        return v

    def gravity_torque(self, q):
        n, h = len(self.moving), 1e-6
        return np.array(
            [(self.potential(q + h * e) - self.potential(q - h * e)) / (2 * h) for e in np.eye(n)]
        )


def check_against(
    robot: io.PlanarRobot, model: Composed, seed: int = 0, atol: float = 1e-9
) -> None:
    """M(q) and g(q) of phri's arm at q = sign · q_urdf + offset against the composed model
    (M_phri = S M_urdf S, g_phri = S g_urdf, S = diag(signs))."""
    rng = np.random.default_rng(seed)
    s = np.diag(robot.signs)
    for _ in range(5):
        qu = rng.uniform(-2.5, 2.5, robot.n)
        qp = np.asarray(robot.signs) * qu + np.asarray(robot.offsets)
        m_ref = s @ model.mass_matrix(qu) @ s
        np.testing.assert_allclose(robot.arm.mass_matrix(qp), m_ref, rtol=1e-7, atol=atol)
        g_ref = s @ model.gravity_torque(qu)
        np.testing.assert_allclose(
            robot.arm.gravity_torque(qp), g_ref, rtol=1e-6, atol=max(1e-7, 10 * atol)
        )


def load(tmp_path, text: str, name: str = "arm.urdf") -> io.PlanarRobot:
    path = tmp_path / name
    path.write_text(text)
    return io.load_robot(path)


# ------------------------------------------------------------------------------ the robots
def rrbot_like() -> tuple[list[Body], list[Joint], dict]:
    """Three revolute joints about y, links stacked along z (the ROS rrbot's layout, one link
    more), a world link named but not defined, a fixed base joint, a camera (a tiny mass) and
    a laser (no inertial) on the last link, the joints offset along their axes."""
    h = (1.0, 0.8, 0.6)
    axel = 0.05
    bodies = [
        Body("link1", 1.0, (0, 0, 1.0), (0.084, 0.084, 0.0017)),
        Body("link2", 1.0, (0, 0, h[0] / 2 - axel), (0.08, 0.08, 0.0017)),
        Body("link3", 0.8, (0, 0, h[1] / 2 - axel), (0.04, 0.04, 0.0013)),
        Body("link4", 0.5, (0, 0, h[2] / 2 - axel), (0.015, 0.015, 0.0008)),
        Body("camera_link", 1e-5, (0, 0, 0), (1e-6, 1e-6, 1e-6)),
        Body("hokuyo_link", inertial=False),
    ]
    joints = [
        Joint("fixed", "fixed", "world", "link1", axis=None),
        Joint("joint1", "continuous", "link1", "link2", (0, 0.1, 1.95)),
        Joint("joint2", "continuous", "link2", "link3", (0, 0.1, h[0] - 2 * axel)),
        Joint("joint3", "revolute", "link3", "link4", (0, 0.1, h[1] - 2 * axel)),
        Joint(
            "camera_joint",
            "fixed",
            "link4",
            "camera_link",
            (0.05, 0, h[2] - 2 * axel),
            axis=(0, 0, 0),
        ),
        Joint(
            "hokuyo_joint", "fixed", "link4", "hokuyo_link", (0, 0, h[2] - axel / 2), axis=(0, 0, 0)
        ),
    ]
    return (
        bodies,
        joints,
        {"joint1": (6.0, 7.5e-5), "joint2": (6.0, 7.5e-5), "joint3": (-9.0, 2e-5)},
    )


def test_an_rrbot_like_arm_with_world_sensors_and_transmissions(tmp_path):
    bodies, joints, drives = rrbot_like()
    extra = "".join(transmission(j, n, r) for j, (n, r) in drives.items())
    robot = load(tmp_path, urdf(bodies, joints, extra))
    assert robot.joint_names == ("joint1", "joint2", "joint3")
    np.testing.assert_allclose(robot.arm.gear_ratio, [6.0, 6.0, -9.0])
    np.testing.assert_allclose(robot.arm.rotor_inertia, [7.5e-5, 7.5e-5, 2e-5])
    # The last link ends at the laser (on the line through its centre of mass), not at the
    # camera 5 cm to the side.
    assert robot.arm.lengths[2] == pytest.approx(0.6 - 0.05 / 2)
    assert "hokuyo_link" in robot.notes[0]
    # The camera's 1e-5 kg 5 cm to the side moves link4's centre of mass 1 µm off its line,
    # which phri's model drops (within the URDF reader's 2 mm): m l · 1 µm ≈ 5e-7 kg·m².
    check_against(robot, Composed(bodies, joints, drives), atol=2e-6)


def test_without_transmissions_the_arm_has_no_drives(tmp_path):
    bodies, joints, _ = rrbot_like()
    robot = load(tmp_path, urdf(bodies, joints))
    assert robot.arm.gear_ratio is None
    check_against(robot, Composed(bodies, joints), seed=1, atol=2e-6)


def stumbles() -> tuple[list[Body], list[Joint], dict]:
    """The issue's two-link arm: its zero hangs down (links along −z, joints about y),
    `base_weld` fixes the base to an undefined `world`, and `Weight`, a fixed joint with a
    zero axis, puts a tip mass on the last link: the Weight frame is at Joint2 (the last
    joint), its mass at the link's end."""
    bodies = [
        Body("base_link", 2.0, (0, 0, 0.05), (0.01, 0.01, 0.01)),
        Body("Link1", 0.52, (0, 0, -0.09), (3e-3, 3e-3, 1e-4)),
        Body("Link2", 0.63, (0, 0, -0.08), (2.5e-3, 2.5e-3, 1e-4)),
        Body("Weight", 0.2, (0, 0, -0.17), (2e-5, 2e-5, 2e-5)),
    ]
    joints = [
        Joint("base_weld", "fixed", "world", "base_link", axis=None),
        Joint("Joint1", "revolute", "base_link", "Link1", (0, 0.04, 0)),
        Joint("Joint2", "revolute", "Link1", "Link2", (0, 0.03, -0.2)),
        Joint("Weight", "fixed", "Link2", "Weight", (0, 0.02, 0), axis=(0, 0, 0)),
    ]
    return bodies, joints, {"Joint1": (6.0, 7.5e-5), "Joint2": (6.0, 7.5e-5)}


def test_the_stumbles_of_a_real_urdf_load(tmp_path):
    bodies, joints, drives = stumbles()
    extra = "".join(transmission(j, n, r) for j, (n, r) in drives.items())
    robot = load(tmp_path, urdf(bodies, joints, extra))
    # The zero hangs down: phri's zero is along its x, a quarter turn from the URDF's.
    assert abs(robot.offsets[0]) == pytest.approx(math.pi / 2)
    assert robot.offsets[1] == pytest.approx(0.0, abs=1e-12)
    # The last link's length: where the tip mass is (0.17 m out), the weight folded in.
    assert robot.arm.lengths[1] == pytest.approx(0.17)
    assert robot.arm.masses[1] == pytest.approx(0.63 + 0.2)
    check_against(robot, Composed(bodies, joints, drives), seed=2)


def test_the_rotor_extension_in_the_transmission_and_the_older_form(tmp_path):
    bodies, joints, _ = stumbles()
    older = (
        '<transmission name="t1" type="pr2_mechanism_model/SimpleTransmission">'
        '<joint name="Joint1"/><actuator name="m1"/><mechanicalReduction>4</mechanicalReduction>'
        "<phri_rotor_inertia>3e-5</phri_rotor_inertia></transmission>"
    )
    robot = load(tmp_path, urdf(bodies, joints, older))
    np.testing.assert_allclose(robot.arm.gear_ratio, [4.0, 1.0])
    np.testing.assert_allclose(robot.arm.rotor_inertia, [3e-5, 0.0])
    check_against(robot, Composed(bodies, joints, {"Joint1": (4.0, 3e-5)}), seed=3)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            '<transmission name="diff"><joint name="Joint1"/><joint name="Joint2"/>'
            "<actuator name='a'/></transmission>",
            r"transmission 'diff': 2 joints and 1 actuators: phri models one motor per joint",
        ),
        (transmission("Elbow", 6.0), r"transmission drives joint 'Elbow', which is not defined"),
        (transmission("base_weld", 6.0), r"drives joint 'base_weld', which is not one of the arm"),
        (transmission("Joint1", 0.0), r"mechanicalReduction is 0"),
        (
            transmission("Joint1", 6.0).replace("6.0<", "six<"),
            r"<mechanicalReduction> 'six' must be a finite number",
        ),
        (transmission("Joint1", 6.0, -1e-5), r"phri_rotor_inertia -1e-05 is negative"),
    ],
)
def test_transmissions_phri_cannot_model_are_refused_with_the_reason(tmp_path, extra, message):
    bodies, joints, _ = stumbles()
    with pytest.raises(phri.PhriError, match=message) as info:
        load(tmp_path, urdf(bodies, joints, extra))
    assert "arm.urdf" in str(info.value)


def test_what_breaks_the_planar_premise_is_still_refused(tmp_path):
    bodies, joints, _ = stumbles()
    tilted = [
        Joint(**{**j.__dict__, "axis": (0, 1, 0.2)}) if j.name == "Joint2" else j for j in joints
    ]
    with pytest.raises(
        phri.PhriError, match=r"joint 'Joint2' turns about an axis .* parallel axes"
    ):
        load(tmp_path, urdf(bodies, tilted))
    slide = [
        Joint(**{**j.__dict__, "kind": "prismatic"}) if j.name == "Joint2" else j for j in joints
    ]
    with pytest.raises(phri.PhriError, match=r"joint 'Joint2' is prismatic"):
        load(tmp_path, urdf(bodies, slide))
    # A last link whose mass and frames all sit at its joint has no length to give.
    at_joint = [
        Body(**{**b.__dict__, "com": (0, 0, 0)}) if b.name in ("Link2", "Weight") else b
        for b in bodies
    ]
    with pytest.raises(phri.PhriError, match=r"the last link 'Link2' has no length"):
        load(tmp_path, urdf(at_joint, joints))
    # A world link referenced by a moving joint of the arm is still a root like any other.
    undefined = [
        Joint(**{**j.__dict__, "parent": "ground"}) if j.name == "base_weld" else j for j in joints
    ]
    with pytest.raises(phri.PhriError, match=r"refers to link 'ground', which is not defined"):
        load(tmp_path, urdf(bodies, undefined))


def test_the_writer_refuses_names_a_urdf_cannot_hold_and_the_reader_a_nan_tolerance(
    tmp_path,
) -> None:
    from phri import PhriError
    from phri.io import robot_from_urdf, urdf_text

    arm = phri.PlanarArm.default()
    for names in (["a", "a"], [1, 2], ["a", ""]):
        with pytest.raises(PhriError, match="joint_names"):
            urdf_text(arm, joint_names=names)
    with pytest.raises(PhriError, match="name"):
        urdf_text(arm, name="")
    # markup in a name is escaped: the file reads back as the same arm
    path = tmp_path / "arm.urdf"
    path.write_text(urdf_text(arm, name="a&b<c>", joint_names=["j&1", "j<2>"]))
    robot = robot_from_urdf(path)
    np.testing.assert_allclose(robot.arm.lengths, arm.lengths, rtol=1e-12)
    np.testing.assert_allclose(robot.arm.masses, arm.masses, rtol=1e-12)
    with pytest.raises(PhriError, match="com_tolerance"):
        robot_from_urdf(path, com_tolerance=float("nan"))
