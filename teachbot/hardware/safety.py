"""The Robot Safety Unit (§4.2.1, Fig 4-5): refuses commands that would hurt the arm.

It checks a joint configuration before it is commanded — never after — with the
arm's own kinematics and simple geometry (points on the arm, the gripper and the
camera; the forearm and upper arm as capsules):

* joint limits (brief "Reference facts");
* workspace bounds (radial reach of the tool point, height);
* collisions with the robot table (z = 0) and the platform;
* the eye-in-hand camera and gripper against the forearm (the reference's worry
  when the wrist bends back, §6.2.2), and against the upper arm and base column;
* speed: a requested speed above the limits is refused (the motion control unit
  interpolates within them).

The verdict names the first violated rule in words a teacher understands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from teachbot.hardware import a465
from teachbot.hardware import kinematics as kin
from teachbot.hardware.interfaces import Verdict
from teachbot.hardware.models import PLATFORM_SIZE
from teachbot.hardware.scene import PLATFORM_TOP_Z, PLATFORM_XY

_JOINT_NAMES = ("base", "shoulder", "elbow", "forearm roll", "wrist bend", "wrist roll")


@dataclass(frozen=True)
class SafetyConfig:
    max_reach: float = 0.864  # m, the reference's maximum radial working distance
    max_height: float = 1.2
    table_clearance: float = 0.015
    platform_top: float = PLATFORM_TOP_Z
    platform_centre: tuple[float, float] = PLATFORM_XY
    platform_size: tuple[float, float] = PLATFORM_SIZE
    fingertip_clearance: float = 0.004  # finger tips may come this close to the platform
    body_clearance: float = 0.015
    forearm_radius: float = 0.045
    upper_arm_radius: float = 0.055
    camera_clearance: float = 0.010
    base_radius: float = 0.13
    base_height: float = 0.42


def _box_corners(centre, half) -> np.ndarray:
    cx, cy, cz = centre
    hx, hy, hz = half
    return np.array([[cx + sx * hx, cy + sy * hy, cz + sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


# Points in the tool frame (origin between the finger tips, X approach, Z towards the camera).
_BODY_X = -kin.TOOL_LENGTH
_HALF_W = a465.OPENING / 2 + a465.PAD + a465.FINGER_THICKNESS
_GRIPPER_POINTS = _box_corners((_BODY_X + kin.GRIPPER_BODY / 2, 0, 0), (kin.GRIPPER_BODY / 2, _HALF_W + 0.005, 0.02))
_FINGERTIP_POINTS = np.array([[0.0, s * _HALF_W, z] for s in (-1, 1) for z in (-a465.FINGER_WIDTH / 2, a465.FINGER_WIDTH / 2)])
_FINGER_ROOTS = _FINGERTIP_POINTS + np.array([-kin.FINGER_LENGTH / 2, 0, 0])
_CAMERA_POINTS = _box_corners(
    (_BODY_X + a465.CAMERA_OFFSET[0], a465.CAMERA_OFFSET[1], a465.CAMERA_OFFSET[2]),
    (0.02, (a465.CAMERA_BASELINE + 0.03) / 2, 0.02),
)


_HAND_POINTS = np.vstack([_GRIPPER_POINTS, _CAMERA_POINTS, _FINGERTIP_POINTS, _FINGER_ROOTS])
_n_g, _n_c, _n_t = len(_GRIPPER_POINTS), len(_CAMERA_POINTS), len(_FINGERTIP_POINTS)
_GRIPPER = slice(0, _n_g)
_CAMERA = slice(_n_g, _n_g + _n_c)
_BODY = slice(0, _n_g + _n_c)
_TIPS = slice(_n_g + _n_c, len(_HAND_POINTS))


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.linalg.norm(points - closest, axis=1)


class SafetyUnit:
    """Checks configurations and speeds against the workcell's fixed hazards."""

    def __init__(self, config: SafetyConfig | None = None) -> None:
        self.config = config or SafetyConfig()

    def check_joints(self, q) -> Verdict:
        try:
            values = [float(v) for v in q]
        except (TypeError, ValueError):
            return Verdict(False, "that is not a configuration of the arm's six joints")
        if len(values) != len(kin.JOINT_LIMITS) or not all(math.isfinite(v) for v in values):
            return Verdict(False, "that is not a configuration of the arm's six joints")
        for i, (v, (lo, hi)) in enumerate(zip(values, kin.JOINT_LIMITS)):
            if not lo - 1e-9 <= v <= hi + 1e-9:
                return Verdict(False, f"the {_JOINT_NAMES[i]} joint would pass its limit "
                                      f"({math.degrees(v):.0f} degrees, limit {math.degrees(hi):.0f})")
        return Verdict(True)

    def check(self, q) -> Verdict:
        """Everything the safety unit knows about the configuration ``q``."""
        verdict = self.check_joints(q)
        if not verdict:
            return verdict
        q = [float(v) for v in q]
        cfg = self.config
        frames = kin.joint_frames(q)
        tool = frames[5] @ kin.tool_from_flange()
        tcp = tool[:3, 3]
        if math.hypot(tcp[0], tcp[1]) > cfg.max_reach:
            return Verdict(False, "the gripper would leave the workspace (beyond the arm's reach)")
        if tcp[2] > cfg.max_height:
            return Verdict(False, "the gripper would go above the workspace")
        hand = _HAND_POINTS @ tool[:3, :3].T + tcp  # gripper, camera, finger tips and roots
        gripper, camera, tips = hand[_GRIPPER], hand[_CAMERA], hand[_TIPS]
        shoulder, elbow, wrist, flange = frames[1][:3, 3], frames[2][:3, 3], frames[3][:3, 3], frames[5][:3, 3]
        bodies = np.vstack([elbow, wrist, flange, hand[_BODY]])
        if min(float(bodies[:, 2].min()), float(tips[:, 2].min())) < cfg.table_clearance:
            return Verdict(False, "the arm would hit the robot table")
        over = self._over_platform(bodies)
        if over.any() and float(bodies[over, 2].min()) < cfg.platform_top + cfg.body_clearance:
            return Verdict(False, "the arm would hit the table (the platform)")
        over = self._over_platform(tips)
        if over.any() and float(tips[over, 2].min()) < cfg.platform_top + cfg.fingertip_clearance:
            return Verdict(False, "the fingers would hit the table (the platform)")
        if float(_segment_distance(camera, elbow, wrist).min()) < cfg.forearm_radius + cfg.camera_clearance:
            return Verdict(False, "the camera would hit the forearm")
        if float(_segment_distance(gripper, elbow, wrist + 0.5 * (elbow - wrist)).min()) < cfg.forearm_radius + 0.005:
            return Verdict(False, "the gripper would hit the forearm")
        if float(_segment_distance(hand, shoulder, elbow).min()) < cfg.upper_arm_radius + 0.01:
            return Verdict(False, "the gripper would hit the upper arm")
        body = hand[_BODY]
        near_base = np.hypot(body[:, 0], body[:, 1]) < cfg.base_radius
        if (near_base & (body[:, 2] < cfg.base_height)).any():
            return Verdict(False, "the gripper would hit the robot's base")
        return Verdict(True)

    def check_speed(self, speed_scale: float) -> Verdict:
        if not math.isfinite(speed_scale):
            return Verdict(False, "the speed must be a number")
        if not (0.0 < speed_scale <= 1.0 + 1e-9):
            return Verdict(False, "that is faster than the arm's speed limit" if speed_scale > 1 else "the speed must be positive")
        return Verdict(True)

    def _over_platform(self, points: np.ndarray) -> np.ndarray:
        cfg = self.config
        cx, cy = cfg.platform_centre
        sx, sy = cfg.platform_size
        return (np.abs(points[:, 0] - cx) < sx / 2 + 0.01) & (np.abs(points[:, 1] - cy) < sy / 2 + 0.01)


def pose_problem(pose) -> str | None:
    """Why ``pose`` is not a tool pose at all (seven finite numbers, a non-zero quaternion), or None."""
    try:
        values = np.asarray(pose, dtype=float)
    except (TypeError, ValueError):
        return "a pose must be seven numbers (x, y, z, qx, qy, qz, qw)"
    if values.shape != (7,):
        return "a pose must be seven numbers (x, y, z, qx, qy, qz, qw)"
    if not np.isfinite(values).all():
        return "a pose must hold finite numbers"
    if float(np.linalg.norm(values[3:])) < 1e-9:
        return "a pose's quaternion must not be zero"
    return None


def start_configuration(pose, safety: SafetyUnit | None = None,
                        near=(0.0, 0.3, 1.2, 0.0, 0.4, 0.0)) -> tuple[tuple[float, ...] | None, Verdict]:
    """Joint angles that put the tool at a scene's ``robot_start`` and that the safety unit passes,
    nearest ``near`` first; (None, why not) when there are none. The arm is placed there without
    moving, so this check is all that stands between a start pose and the arm."""
    problem = pose_problem(pose)
    if problem is not None:
        return None, Verdict(False, problem)
    safety = safety or SafetyUnit()
    solutions = kin.inverse_kinematics_all(pose, near)
    if not solutions:
        return None, Verdict(False, "the arm cannot reach it")
    verdict = Verdict(False, "")
    for solution in solutions:
        verdict = safety.check(solution.joints)
        if verdict:
            return solution.joints, verdict
    return None, verdict
