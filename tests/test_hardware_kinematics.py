"""The A465 model: PyBullet's forward kinematics against an independent DH computation,
and the closed-form inverse kinematics round trip."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.hardware import kinematics as kin
from teachbot.hardware.workcell import Workcell, WorkcellConfig

# The brief's table, written out again here on purpose (mm, deg).
DH_MM_DEG = [(0, 0, 330, 0), (-90, 0, 0, -90), (0, 305, 0, -90), (-90, 0, 330, 0), (90, 0, 0, 0), (-90, 0, 76, 180)]
LIMITS_DEG = [175, 90, 110, 180, 105, 180]


def craig_flange(q):
    """Modified DH: T = Rx(alpha) * Tx(a) * Rz(theta) * Tz(d), composed by hand."""
    t = np.eye(4)
    for (alpha, a, d, off), qi in zip(DH_MM_DEG, q):
        rx = np.eye(4)
        rx[:3, :3] = Rotation.from_euler("x", alpha, degrees=True).as_matrix()
        tx = np.eye(4)
        tx[0, 3] = a / 1000
        rz = np.eye(4)
        rz[:3, :3] = Rotation.from_euler("z", qi + math.radians(off)).as_matrix()
        tz = np.eye(4)
        tz[2, 3] = d / 1000
        t = t @ rx @ tx @ rz @ tz
    return t


def random_joints(rng, n):
    lim = np.radians(LIMITS_DEG) * 0.97
    return rng.uniform(-lim, lim, size=(n, 6))


@pytest.fixture(scope="module")
def cell():
    with Workcell(WorkcellConfig(beads=0)) as w:
        yield w


def test_straight_up_reaches_711_mm_above_the_shoulder():
    flange = craig_flange([0] * 6)
    assert flange[2, 3] - 0.330 == pytest.approx(0.711)
    assert np.hypot(flange[0, 3], flange[1, 3]) == pytest.approx(0.0, abs=1e-12)


def test_pybullet_flange_matches_independent_dh(cell):
    rng = np.random.default_rng(7)
    p = cell.p
    for q in random_joints(rng, 40):
        for j, v in zip(cell.arm_joints, q):
            p.resetJointState(cell.robot, j, v, physicsClientId=cell.client)
        pose = cell.link_pose("link6")
        expected = craig_flange(q)
        assert np.linalg.norm(np.array(pose[:3]) - expected[:3, 3]) < 1e-6
        angle = (Rotation.from_quat(pose[3:]).inv() * Rotation.from_matrix(expected[:3, :3])).magnitude()
        assert angle < 1e-5
        # the tool point lies TOOL_LENGTH along the flange axis, as the kinematics module says
        tcp = cell.link_pose("tcp")
        assert np.allclose(tcp[:3], expected[:3, 3] + kin.TOOL_LENGTH * expected[:3, 2], atol=1e-6)
        assert np.allclose(kin.forward_kinematics(q)[:3], tcp[:3], atol=1e-6)


def test_ik_round_trip_within_a_tenth_of_a_millimetre_and_005_degrees():
    rng = np.random.default_rng(11)
    counts = []
    for q in random_joints(rng, 300):
        pose = kin.forward_kinematics(q)
        solutions = kin.inverse_kinematics_all(pose, near=q)
        assert solutions, "a pose made by FK from legal joints must be reachable"
        counts.append(len(solutions))
        assert np.allclose(solutions[0].joints, q, atol=1e-6)  # nearest solution is the original
        for s in solutions:
            assert kin.within_limits(s.joints)
            dp, dr = kin.pose_error(kin.forward_kinematics(s.joints), pose)
            assert dp < 1e-4 and math.degrees(dr) < 0.05
    assert max(counts) > 1  # several arm/wrist configurations exist


def test_level_reach_is_the_references_864_mm():
    # §5.2.4.1: the longest radial working distance, tooling included, was 864 mm
    assert 0.711 + kin.TOOL_LENGTH == pytest.approx(0.864)
    assert kin.inverse_kinematics((0.855, 0.0, 0.30, 0, 0, 0, 1)) is not None
    assert kin.inverse_kinematics((0.870, 0.0, 0.33, 0, 0, 0, 1)) is None


def test_ik_refuses_out_of_reach_and_respects_limits():
    assert kin.inverse_kinematics((1.5, 0, 0.3, 0, 0, 0, 1)) is None
    # close to the base the elbow would need more than its 110 degrees
    assert kin.inverse_kinematics((0.45, 0.0, 0.40, 0, 0, 0, 1)) is None
    assert all(not kin.within_limits(s.joints) for s in kin.inverse_kinematics_all((0.45, 0.0, 0.40, 0, 0, 0, 1), limit_filter=False))


def test_wrist_singularity_keeps_the_forearm_roll():
    q = np.array([0.3, 0.2, 0.9, 0.7, 0.0, -0.4])
    pose = kin.forward_kinematics(q)
    best = kin.inverse_kinematics(pose, near=q)
    assert best is not None and abs(best[3] - 0.7) < 1e-9
    dp, dr = kin.pose_error(kin.forward_kinematics(best), pose)
    assert dp < 1e-6 and dr < 1e-6


def test_pybullet_prints_nothing_on_stdout():
    import subprocess
    import sys
    from pathlib import Path

    import teachbot

    root = Path(teachbot.__file__).resolve().parents[1]
    code = ("from teachbot.hardware.workcell import Workcell, WorkcellConfig\n"
            "from teachbot.hardware.scene import load_scene\n"
            "w = Workcell(WorkcellConfig(beads=0), load_scene('workcell')); w.advance(0.1); w.close()\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root,
                         env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    assert out.stdout == ""


def test_numerical_ik_is_only_a_fallback_and_is_checked(monkeypatch):
    """PyBullet's numerical IK runs only when the closed form offers no safe solution, and its
    answer is kept only when it reaches the pose (0.1 mm, 0.05 deg) within the joint limits."""
    from teachbot.hardware.arm import SimulatedArm
    from teachbot.hardware.scene import load_scene

    with Workcell(WorkcellConfig(beads=0), load_scene("lay_out_table_demo")) as cell:
        arm = SimulatedArm(cell)
        home = np.asarray(arm.commanded_joints())
        rng = np.random.default_rng(11)
        targets = [home + rng.uniform(-0.3, 0.3, 6) for _ in range(6)]
        targets = [q for q in targets if arm.safety.check(tuple(q))]
        assert len(targets) >= 3
        for q in targets:
            assert arm.inverse_kinematics(kin.forward_kinematics(q)) is not None
        assert arm.numerical_ik_calls == 0  # the closed form answered every time

        monkeypatch.setattr(kin, "inverse_kinematics_all", lambda *args, **kwargs: [])
        for q in targets:
            pose = kin.forward_kinematics(q)
            joints = arm.inverse_kinematics(pose, near=home)
            assert joints is not None and kin.within_limits(joints) and arm.safety.check(joints)
            dp, dr = kin.pose_error(kin.forward_kinematics(joints), pose)
            assert dp < 1e-4 and math.degrees(dr) < 0.05
        assert arm.numerical_ik_calls == len(targets)
        assert arm.inverse_kinematics((2.0, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0)) is None  # out of reach
        assert not arm.is_reachable((2.0, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0))
