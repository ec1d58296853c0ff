"""End-effector motion: averaging filter, linear and angular velocity, MSV (eq. 3-1)."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.spatial.transform import Rotation


def window_samples(window_s: float, rate_hz: float) -> int:
    """An odd number of samples covering about ``window_s`` seconds (at least 1)."""
    n = max(1, int(round(window_s * rate_hz)))
    return n if n % 2 == 1 else n + 1


def average_positions(positions: np.ndarray, window: int) -> np.ndarray:
    """Averaging (moving-mean) filter of the positions, edges held at the end values."""
    if window <= 1:
        return np.asarray(positions, dtype=float).copy()
    return uniform_filter1d(np.asarray(positions, dtype=float), size=window, axis=0, mode="nearest")


def consistent_signs(quaternions: np.ndarray) -> np.ndarray:
    """Flip signs so each quaternion lies in the same hemisphere as its predecessor."""
    q = np.asarray(quaternions, dtype=float).copy()
    if len(q) < 2:
        return q
    flips = np.sum(q[1:] * q[:-1], axis=1) < 0
    sign = np.concatenate([[1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)])
    return q * sign[:, None]


def average_quaternions(quaternions: np.ndarray, window: int) -> np.ndarray:
    """Averaging filter of orientations: the rotation mean of each window.

    The quaternions are first made sign-consistent with their predecessor, so the
    component-wise moving mean followed by normalisation is the chordal mean.
    """
    q = consistent_signs(quaternions)
    if window > 1:
        q = uniform_filter1d(q, size=window, axis=0, mode="nearest")
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def linear_velocity(t: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """dp/dt by central differences (m/s)."""
    return np.gradient(np.asarray(positions, dtype=float), np.asarray(t, dtype=float), axis=0)


def angular_velocity(t: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
    """World-frame angular velocity (rad/s) from successive orientations.

    For each step the relative rotation R_{i+1} R_i^{-1} is turned into a rotation
    vector and divided by the time step; sample values average the two steps around
    them. Unlike differencing Euler angles this has no wrap-around or gimbal jumps.
    """
    t = np.asarray(t, dtype=float)
    rot = Rotation.from_quat(np.asarray(quaternions, dtype=float))
    if len(t) < 2:
        return np.zeros((len(t), 3))
    steps = (rot[1:] * rot[:-1].inv()).as_rotvec() / np.diff(t)[:, None]
    omega = np.empty((len(t), 3))
    omega[0] = steps[0]
    omega[-1] = steps[-1]
    omega[1:-1] = 0.5 * (steps[1:] + steps[:-1])
    return omega


def msv(t: np.ndarray, positions: np.ndarray, quaternions: np.ndarray, eta: float) -> np.ndarray:
    """Eq. 3-1: MSV(t) = (ẋ² + ẏ² + ż²) + η (α̇² + β̇² + γ̇²)  [m²/s²].

    The angular rates about the world axes are the components of the world-frame
    angular velocity ω; η = (gripper length)² converts them to linear speed.
    """
    v = linear_velocity(t, positions)
    w = angular_velocity(t, quaternions)
    return np.sum(v * v, axis=1) + eta * np.sum(w * w, axis=1)


def rotation_angle_between(quaternions: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Angle (rad) of the rotation taking ``reference`` to each quaternion: 2 acos |q·q_ref|."""
    dots = np.abs(np.asarray(quaternions, dtype=float) @ np.asarray(reference, dtype=float))
    return 2.0 * np.arccos(np.clip(dots, 0.0, 1.0))


def pose_distance_sq(positions: np.ndarray, quaternions: np.ndarray, ref_index: int, eta: float,
                     indices: np.ndarray | None = None) -> np.ndarray:
    """Squared pose difference (X(t) − X(T))² of eq. 3-3, angles weighted by η as in eq. 3-1."""
    idx = np.arange(len(positions)) if indices is None else np.asarray(indices)
    dp = positions[idx] - positions[ref_index]
    ang = rotation_angle_between(quaternions[idx], quaternions[ref_index])
    return np.sum(dp * dp, axis=1) + eta * ang * ang


def cumulative_distance(positions: np.ndarray) -> np.ndarray:
    """d_i: path length travelled before sample i (d_0 = 0)."""
    steps = np.linalg.norm(np.diff(np.asarray(positions, dtype=float), axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])
