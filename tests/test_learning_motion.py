"""MSV (eq. 3-1) and angular velocity from quaternions, on hand-checked trajectories."""

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.learning.motion import (angular_velocity, average_positions, consistent_signs, cumulative_distance,
                                      msv, pose_distance_sq)

ETA = 0.07 ** 2


def _line_and_spin(n=101, dt=0.02, v=(0.1, 0.0, 0.0), w=0.5):
    t = np.arange(n) * dt
    pos = np.outer(t, v)
    rot = Rotation.from_euler("z", (w * t)[:, None])
    return t, pos, rot.as_quat()


def test_msv_of_constant_linear_and_angular_speed():
    t, pos, quat = _line_and_spin()
    m = msv(t, pos, quat, ETA)
    # (0.1 m/s)² + η (0.5 rad/s)² = 0.01 + 0.0049 · 0.25
    assert np.allclose(m, 0.01 + ETA * 0.25, rtol=1e-6)


def test_angular_velocity_is_continuous_through_the_euler_wrap():
    # yaw goes from 170° to 190°: Euler angles jump by −360°, the real rate is constant
    t = np.linspace(0.0, 2.0, 201)
    quat = Rotation.from_euler("z", np.radians(170 + 10 * t)[:, None]).as_quat()
    w = angular_velocity(t, quat)
    assert np.allclose(w[:, 2], np.radians(10), rtol=1e-6)
    assert np.allclose(w[:, :2], 0.0, atol=1e-9)


def test_angular_velocity_ignores_quaternion_sign_flips():
    t = np.linspace(0.0, 1.0, 51)
    quat = Rotation.from_euler("x", (0.3 * t)[:, None]).as_quat()
    quat[::2] *= -1.0  # same rotations, other hemisphere
    w = angular_velocity(t, quat)
    assert np.allclose(w[:, 0], 0.3, rtol=1e-6)


def test_consistent_signs_and_averaging():
    q = np.array([[0, 0, 0, 1.0], [0, 0, 0, -1.0], [0, 0, 0, 1.0]])
    assert np.allclose(consistent_signs(q)[:, 3], 1.0)
    p = np.array([[0.0], [3.0], [0.0]])
    assert np.allclose(average_positions(p, 3)[1], 1.0)


def test_pose_distance_weights_rotation_by_eta():
    pos = np.array([[0.0, 0, 0], [0.03, 0.04, 0]])
    quat = Rotation.from_euler("z", [[0.0], [0.2]]).as_quat()
    d2 = pose_distance_sq(pos, quat, 0, ETA)
    assert np.isclose(d2[1], 0.05 ** 2 + ETA * 0.2 ** 2)
    assert np.allclose(cumulative_distance(pos), [0.0, 0.05])
