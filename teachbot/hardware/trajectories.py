"""Scripted hand-pose streams and grasp poses for the workcell's objects.

Used to drive the teleoperation agent without a person (tests, benchmarks, the
REPL's demonstrations) and by a practising task that needs a grasp pose for an
object. Segments between waypoints follow minimum-jerk timing
s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, so speed is zero at every waypoint, as a teacher's hand
pauses at grasps and releases.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from teachbot.hardware.interfaces import HandSample
from teachbot.hardware.models import BLOCK_SIZE


@dataclass(frozen=True)
class Waypoint:
    """Reach ``pose`` over ``duration`` seconds, then hold the grip value ``grip`` (from the
    first sample on if ``grip_first``)."""

    pose: tuple[float, ...]
    duration: float
    grip: int = 0
    grip_first: bool = False


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    tau = np.clip(tau, 0.0, 1.0)
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5


def waypoint_stream(start: Sequence[float], waypoints: Sequence[Waypoint], rate_hz: float = 50.0,
                    start_grip: int = 0) -> list[HandSample]:
    """Samples from ``start`` through the waypoints at ``rate_hz``."""
    samples = [HandSample(0.0, tuple(float(v) for v in start), start_grip)]  # type: ignore[arg-type]
    t, pose, grip = 0.0, np.asarray(start, float), start_grip
    for wp in waypoints:
        goal = np.asarray(wp.pose, float)
        n = max(1, int(round(wp.duration * rate_hz)))
        slerp = Slerp([0.0, 1.0], Rotation.from_quat([pose[3:], goal[3:]]))
        s = minimum_jerk(np.arange(1, n + 1) / n)
        rots = slerp(s)
        for k in range(n):
            position = pose[:3] + s[k] * (goal[:3] - pose[:3])
            g = wp.grip if wp.grip_first or k == n - 1 else grip
            samples.append(HandSample(t + (k + 1) / rate_hz, (*map(float, position), *map(float, rots[k].as_quat())), g))
        t += n / rate_hz
        pose, grip = goal, wp.grip
    return samples


def hold(pose: Sequence[float], duration: float, grip: int) -> Waypoint:
    """Set the grip to ``grip`` and stay at ``pose`` for ``duration`` while the fingers act, as
    a teacher waits for the grip to close (or open) before moving on: a hand that starts to
    lift while the fingers still close drags the object round in them."""
    return Waypoint(tuple(pose), duration, grip, grip_first=True)


def block_grasp_pose(object_pose: Sequence[float], depth: float = 0.040, tilt_deg: float = 50.0,
                     block_height: float = BLOCK_SIZE[2]) -> tuple[float, ...]:
    """A tool pose grasping a foam block across its 50 mm, tilted down by ``tilt_deg``.

    The approach (tool X) lies in the vertical plane of the block's long axis, pointing
    away from the robot base; the finger tips sit ``depth`` below the block's top at
    its centre line. A vertical approach would need the wrist above the arm's reach
    at the platform's far side, hence the tilt (the reference's start pose is tilted
    50° too, Table 5-1).
    """
    rot = Rotation.from_quat(object_pose[3:7])
    long_axis = rot.apply([1.0, 0.0, 0.0])
    b = np.array([long_axis[0], long_axis[1]])
    b /= np.linalg.norm(b)
    if b @ np.asarray(object_pose[:2]) < 0:
        b = -b
    phi = math.radians(tilt_deg)
    x_axis = np.array([math.cos(phi) * b[0], math.cos(phi) * b[1], -math.sin(phi)])
    y_axis = np.array([-b[1], b[0], 0.0])
    z_axis = np.cross(x_axis, y_axis)
    quat = Rotation.from_matrix(np.column_stack([x_axis, y_axis, z_axis])).as_quat()
    top = object_pose[2] + block_height
    return (float(object_pose[0]), float(object_pose[1]), float(top - depth), *map(float, quat))


def offset(pose: Sequence[float], dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> tuple[float, ...]:
    """``pose`` moved in the world frame."""
    return (pose[0] + dx, pose[1] + dy, pose[2] + dz, *pose[3:7])
