"""Kinematics of the Thermo CRS A465 (brief "Reference facts"; §4.2.1's FK/IK unit).

Modified (Craig) Denavit–Hartenberg parameters, one row per joint i:
(α_{i−1}, a_{i−1}, d_i, θ offset); joint i's frame is
``Rx(α_{i−1})·Tx(a_{i−1})·Rz(θ_i)·Tz(d_i)`` with θ_i = q_i + offset. q = 0 is the arm
straight up (a singular configuration).

The tool frame (Fig 4-7b) has X along the approach direction, the flange's z6:
``T_6T = Tz(TOOL_LENGTH)·Ry(−90°)``; the tool centre point lies between the finger
tips.

Inverse kinematics is closed-form: the wrist is spherical (frames 4, 5 meet at the
wrist centre) and the shoulder has no offset, so q1 points the arm plane at the
wrist centre (two choices), q2/q3 solve a planar two-link problem (elbow up/down),
and the wrist rotation R_36·Rx(90°) = Ry(θ4)·Rz(θ5)·Ry(θ6) is a YZY Euler set (two
choices): up to 8 solutions, filtered by the joint limits, nearest to the current
configuration first. Pure numpy/scipy: no simulator.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

#: (α_{i−1} rad, a_{i−1} m, d_i m, θ offset rad) for joints 1..6.
DH_PARAMETERS: tuple[tuple[float, float, float, float], ...] = tuple(
    (math.radians(al), a / 1000.0, d / 1000.0, math.radians(off))
    for al, a, d, off in ((0, 0, 330, 0), (-90, 0, 0, -90), (0, 305, 0, -90), (-90, 0, 330, 0), (90, 0, 0, 0), (-90, 0, 76, 180))
)
JOINT_LIMITS: tuple[tuple[float, float], ...] = tuple(
    (-math.radians(v), math.radians(v)) for v in (175, 90, 110, 180, 105, 180)
)
SHOULDER_HEIGHT = 0.330
UPPER_ARM = 0.305
FOREARM = 0.330
FLANGE = 0.076
#: Flange to the finger tips along the approach direction: gripper body 83 mm + fingers 70 mm,
#: so that the arm's longest horizontal reach is the reference's 864 mm (§5.2.4.1: 711 mm to
#: the flange plus 153 mm of tooling).
GRIPPER_BODY = 0.083
FINGER_LENGTH = 0.070
TOOL_LENGTH = GRIPPER_BODY + FINGER_LENGTH

_R_6T = Rotation.from_euler("y", -90, degrees=True)
_RX90 = Rotation.from_euler("x", 90, degrees=True).as_matrix()


def _dh_matrix(alpha: float, a: float, d: float, theta: float) -> np.ndarray:
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def joint_frames(q) -> list[np.ndarray]:
    """World transforms of frames 1..6 for joint angles ``q`` (rad)."""
    frames, t = [], np.eye(4)
    for (alpha, a, d, off), qi in zip(DH_PARAMETERS, q):
        t = t @ _dh_matrix(alpha, a, d, qi + off)
        frames.append(t)
    return frames


def _make_tool_from_flange() -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = _R_6T.as_matrix()
    t[2, 3] = TOOL_LENGTH
    t.setflags(write=False)
    return t


_T_6T = _make_tool_from_flange()
_T_T6 = np.linalg.inv(_T_6T)
_T_T6.setflags(write=False)


def tool_from_flange() -> np.ndarray:
    """T_6T: the tool frame in the flange frame (a read-only constant)."""
    return _T_6T


def matrix_to_pose(t: np.ndarray) -> tuple[float, ...]:
    q = Rotation.from_matrix(t[:3, :3]).as_quat()
    return (float(t[0, 3]), float(t[1, 3]), float(t[2, 3]), *map(float, q))


def pose_to_matrix(pose) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = Rotation.from_quat(np.asarray(pose[3:7], float)).as_matrix()
    t[:3, 3] = np.asarray(pose[:3], float)
    return t


def forward_kinematics(q) -> tuple[float, ...]:
    """Tool pose (x, y, z, qx, qy, qz, qw) for joint angles ``q``."""
    return matrix_to_pose(joint_frames(q)[-1] @ tool_from_flange())


def within_limits(q, margin: float = 0.0) -> bool:
    return all(lo + margin <= v <= hi - margin for v, (lo, hi) in zip(q, JOINT_LIMITS))


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class IKSolution:
    joints: tuple[float, ...]
    distance: float  # to the reference configuration (rad, Euclidean)


def inverse_kinematics_all(pose, near=None, limit_filter: bool = True) -> list[IKSolution]:
    """Every closed-form solution for the tool ``pose``, nearest to ``near`` first."""
    near_q = np.zeros(6) if near is None else np.asarray(near, float)
    t_w6 = pose_to_matrix(pose) @ _T_T6
    r_w6 = t_w6[:3, :3]
    wrist = t_w6[:3, 3] - FLANGE * r_w6[:, 2]
    x, y, z = wrist
    h = z - SHOULDER_HEIGHT
    radial = math.hypot(x, y)
    base_angles = [near_q[0]] if radial < 1e-9 else [math.atan2(y, x), _wrap(math.atan2(y, x) + math.pi)]
    reach = (radial**2 + h**2 - UPPER_ARM**2 - FOREARM**2) / (2 * UPPER_ARM * FOREARM)
    if abs(reach) > 1.0 + 1e-12:
        return []
    reach = max(-1.0, min(1.0, reach))
    solutions: list[IKSolution] = []
    for k, q1 in enumerate(base_angles):
        r = radial if k == 0 else -radial
        for elbow in (math.acos(reach), -math.acos(reach)):
            # Planar two-link: wrist = L1·(sin φ2, cos φ2) + L2·(sin(φ2+φ3), cos(φ2+φ3)) in (r, h).
            phi2 = math.atan2(r, h) - math.atan2(FOREARM * math.sin(elbow), UPPER_ARM + FOREARM * math.cos(elbow))
            q2, q3 = _wrap(phi2), _wrap(elbow)
            arm = (q1, q2, q3)
            r_03 = joint_frames((*arm, 0.0, 0.0, 0.0))[2][:3, :3]
            m = r_03.T @ r_w6 @ _RX90
            for wrist_q in _wrist_solutions(m, near_q):
                q = tuple(float(v) for v in (*arm, *wrist_q))
                if limit_filter and not within_limits(q):
                    continue
                solutions.append(IKSolution(q, float(np.linalg.norm(np.asarray(q) - near_q))))
    solutions.sort(key=lambda s: s.distance)
    return solutions


def _wrist_solutions(m: np.ndarray, near_q: np.ndarray) -> list[tuple[float, float, float]]:
    """q4, q5, q6 with Ry(θ4)·Rz(θ5)·Ry(θ6) = m (θ = q + offset)."""
    off4, off5, off6 = (DH_PARAMETERS[i][3] for i in (3, 4, 5))
    sin5 = math.hypot(m[0, 1], m[2, 1])
    if sin5 < 1e-9:  # wrist singular: only θ4 ± θ6 is defined; keep q4 where it is
        th5 = 0.0 if m[1, 1] > 0 else math.pi
        sign = 1.0 if m[1, 1] > 0 else -1.0
        total = math.atan2(m[0, 2], m[0, 0])
        q4 = near_q[3]
        th6 = sign * (total - (q4 + off4))
        return [(_wrap(q4), _wrap(th5 - off5), _wrap(th6 - off6))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        th4, th5, th6 = Rotation.from_matrix(m).as_euler("YZY")
    first = (_wrap(th4 - off4), _wrap(th5 - off5), _wrap(th6 - off6))
    second = (_wrap(th4 + math.pi - off4), _wrap(-th5 - off5), _wrap(th6 + math.pi - off6))
    return [first, second]


def inverse_kinematics(pose, near=None) -> tuple[float, ...] | None:
    """The limit-respecting solution nearest to ``near`` (None if unreachable)."""
    solutions = inverse_kinematics_all(pose, near)
    return solutions[0].joints if solutions else None


def pose_error(a, b) -> tuple[float, float]:
    """(position error m, rotation error rad) between two poses."""
    dp = float(np.linalg.norm(np.asarray(a[:3]) - np.asarray(b[:3])))
    dr = (Rotation.from_quat(a[3:7]).inv() * Rotation.from_quat(b[3:7])).magnitude()
    return dp, float(dr)
