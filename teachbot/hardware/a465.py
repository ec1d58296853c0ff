"""URDF of the Thermo CRS A465 with gripper and eye-in-hand stereo cameras (§4.2.1, Fig 4-8).

Each joint origin is ``Tx(a_{i−1})·Rx(α_{i−1})·Tz(d_i)·Rz(θ offset)`` from the brief's
modified DH table (:mod:`teachbot.hardware.kinematics`), so PyBullet's link frames
are the DH frames. Link geometry is simple: boxes and cylinders along the DH
segments. The gripper body is fixed to the flange with its x along the approach
direction (the tool frame's orientation); two prismatic fingers 70 mm long,
padded with 5 mm foam, open to 68 mm between the pads; ``tcp`` lies between the
finger tips; two cameras 60 mm apart sit above the gripper (tool +Z) looking along
the approach direction.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.hardware import kinematics as kin

OPENING = 0.068  # between the pads, fully open
PAD = 0.005
FINGER_THICKNESS = 0.008
FINGER_WIDTH = 0.022
FINGER_TRAVEL = 0.031  # each finger, from open
CAMERA_OFFSET = (0.005, 0.0, 0.065)  # from the gripper body origin, in tool axes
CAMERA_BASELINE = 0.060

ARM_LINKS = ("link1", "link2", "link3", "link4", "link5", "link6")
_MASSES = (6.0, 5.0, 3.0, 1.0, 0.6, 0.3)


def _rpy(matrix: np.ndarray) -> tuple[float, float, float]:
    # URDF rpy: R = Rz(yaw)·Ry(pitch)·Rx(roll) = scipy extrinsic "xyz" (roll, pitch, yaw).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tuple(float(v) for v in Rotation.from_matrix(matrix).as_euler("xyz"))  # type: ignore[return-value]


def _fmt(values) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def _inertial(mass: float, size=(0.05, 0.05, 0.05), xyz=(0, 0, 0)) -> str:
    sx, sy, sz = size
    ixx, iyy, izz = (mass / 12.0 * (sy * sy + sz * sz), mass / 12.0 * (sx * sx + sz * sz), mass / 12.0 * (sx * sx + sy * sy))
    return (
        f'<inertial><origin xyz="{_fmt(xyz)}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/></inertial>'
    )


def _box(size, xyz=(0, 0, 0), rpy=(0, 0, 0), colour="grey", collide=True) -> str:
    geo = f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/><geometry><box size="{_fmt(size)}"/></geometry>'
    out = f'<visual>{geo}<material name="{colour}"/></visual>'
    if collide:
        out += f"<collision>{geo}</collision>"
    return out


def _cylinder(radius, length, xyz=(0, 0, 0), rpy=(0, 0, 0), colour="grey", collide=True) -> str:
    geo = f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(rpy)}"/><geometry><cylinder radius="{radius}" length="{length}"/></geometry>'
    out = f'<visual>{geo}<material name="{colour}"/></visual>'
    if collide:
        out += f"<collision>{geo}</collision>"
    return out


def _segment_rpy(direction) -> tuple[float, float, float]:
    """rpy turning a cylinder's z axis onto ``direction``."""
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    rot, _ = Rotation.align_vectors([d], [[0.0, 0.0, 1.0]])
    return _rpy(rot.as_matrix())


def urdf_text() -> str:
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="crs_a465">',
        '<material name="grey"><color rgba="0.62 0.64 0.68 1"/></material>',
        '<material name="blue"><color rgba="0.20 0.32 0.62 1"/></material>',
        '<material name="dark"><color rgba="0.12 0.12 0.14 1"/></material>',
        '<material name="foam"><color rgba="0.85 0.75 0.35 1"/></material>',
        '<link name="base">' + _inertial(20.0, (0.2, 0.2, 0.3), (0, 0, 0.12))
        + _cylinder(0.11, 0.25, (0, 0, 0.125), colour="blue") + "</link>",
    ]
    # Link geometry along the next DH segment, expressed in the link's own frame.
    geometry = {
        "link1": _cylinder(0.085, 0.10, (0, 0, -0.05), colour="grey"),
        "link2": _box((kin.UPPER_ARM + 0.08, 0.08, 0.09), (kin.UPPER_ARM / 2, 0, 0), colour="blue"),
        "link3": _cylinder(0.045, kin.FOREARM - 0.04, (0, kin.FOREARM / 2 + 0.02, 0), (math.pi / 2, 0, 0), colour="grey"),
        "link4": _cylinder(0.04, 0.04, (0, 0, 0), colour="blue", collide=False),
        "link5": _cylinder(0.035, 0.05, (0, 0, 0.02), colour="grey", collide=False),
        "link6": _cylinder(0.032, 0.02, (0, 0, -0.01), colour="dark"),
    }
    parent = "base"
    for i, ((alpha, a, d, off), (lo, hi), name) in enumerate(zip(kin.DH_PARAMETERS, kin.JOINT_LIMITS, ARM_LINKS)):
        rot = Rotation.from_euler("x", alpha).as_matrix() @ Rotation.from_euler("z", off).as_matrix()
        xyz = np.array([a, 0.0, 0.0]) + Rotation.from_euler("x", alpha).as_matrix() @ np.array([0.0, 0.0, d])
        parts.append(f'<link name="{name}">' + _inertial(_MASSES[i]) + geometry[name] + "</link>")
        parts.append(
            f'<joint name="joint{i + 1}" type="revolute"><parent link="{parent}"/><child link="{name}"/>'
            f'<origin xyz="{_fmt(xyz)}" rpy="{_fmt(_rpy(rot))}"/><axis xyz="0 0 1"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="500" velocity="3"/></joint>'
        )
        parent = name
    # Gripper body: frame = tool orientation at the flange.
    body_rpy = _rpy(Rotation.from_euler("y", -90, degrees=True).as_matrix())
    body_w = OPENING + 2 * (PAD + FINGER_THICKNESS) + 0.01
    parts.append(
        '<link name="gripper">' + _inertial(0.4, (kin.GRIPPER_BODY, body_w, 0.04), (kin.GRIPPER_BODY / 2, 0, 0))
        + _box((kin.GRIPPER_BODY, body_w, 0.04), (kin.GRIPPER_BODY / 2, 0, 0), colour="dark") + "</link>"
    )
    parts.append(
        f'<joint name="flange_gripper" type="fixed"><parent link="link6"/><child link="gripper"/>'
        f'<origin xyz="0 0 0" rpy="{_fmt(body_rpy)}"/></joint>'
    )
    for side, sign in (("left", 1.0), ("right", -1.0)):
        # Finger frame: at the pad's inner face, at the finger root; the finger moves along -sign·y.
        finger = _box(
            (kin.FINGER_LENGTH, FINGER_THICKNESS, FINGER_WIDTH),
            (kin.FINGER_LENGTH / 2, sign * (PAD + FINGER_THICKNESS / 2), 0),
            colour="dark",
        ) + _box((kin.FINGER_LENGTH, PAD, FINGER_WIDTH), (kin.FINGER_LENGTH / 2, sign * PAD / 2, 0), colour="foam")
        parts.append(f'<link name="finger_{side}">' + _inertial(0.05, (0.07, 0.013, 0.022)) + finger + "</link>")
        parts.append(
            f'<joint name="finger_{side}_joint" type="prismatic"><parent link="gripper"/><child link="finger_{side}"/>'
            f'<origin xyz="{_fmt((kin.GRIPPER_BODY, sign * OPENING / 2, 0))}"/><axis xyz="0 {-sign} 0"/>'
            f'<limit lower="0" upper="{FINGER_TRAVEL}" effort="40" velocity="0.2"/></joint>'
        )
    parts.append('<link name="tcp">' + _inertial(0.001, (0.001, 0.001, 0.001)) + "</link>")
    parts.append(
        f'<joint name="tcp_joint" type="fixed"><parent link="gripper"/><child link="tcp"/>'
        f'<origin xyz="{_fmt((kin.TOOL_LENGTH, 0, 0))}"/></joint>'
    )
    cx, cy, cz = CAMERA_OFFSET
    parts.append(
        '<link name="camera">' + _inertial(0.1, (0.03, 0.09, 0.03))
        + _box((0.04, CAMERA_BASELINE + 0.03, 0.04), (0, 0, 0), colour="dark") + "</link>"
    )
    parts.append(
        f'<joint name="camera_mount" type="fixed"><parent link="gripper"/><child link="camera"/>'
        f'<origin xyz="{_fmt((cx, cy, cz))}"/></joint>'
    )
    for side, sign in (("left", 1.0), ("right", -1.0)):
        parts.append(f'<link name="camera_{side}">' + _inertial(0.001, (0.01, 0.01, 0.01)) + "</link>")
        parts.append(
            f'<joint name="camera_{side}_joint" type="fixed"><parent link="camera"/><child link="camera_{side}"/>'
            f'<origin xyz="{_fmt((0.016, sign * CAMERA_BASELINE / 2, 0))}"/></joint>'
        )
    parts.append("</robot>")
    return "\n".join(parts)


def write_urdf(folder: str | Path) -> Path:
    path = Path(folder) / "crs_a465.urdf"
    path.write_text(urdf_text(), encoding="utf-8")
    return path
