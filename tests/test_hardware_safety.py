"""Safety unit and motion control: violating commands are refused with a reason and
never executed; stop halts within one control period; the control right is exclusive."""

import math

import numpy as np
import pytest

from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.interfaces import GripperState, MotionLimits
from teachbot.hardware.safety import SafetyUnit
from teachbot.hardware.scene import PLATFORM_TOP_Z, load_scene
from teachbot.hardware.workcell import Workcell, WorkcellConfig


@pytest.fixture()
def arm():
    with Workcell(WorkcellConfig(beads=0), load_scene("lay_out_table_demo")) as cell:
        robot = SimulatedArm(cell)
        assert robot.acquire("tester")
        yield robot
        assert robot.violations == []
        assert robot.max_joint_speed <= robot.limits.joint_speed + 1e-9


def moved(arm, before):
    return float(np.linalg.norm(np.array(arm.pose()[:3]) - np.array(before[:3])))


def test_refused_commands_name_a_reason_and_do_not_move_the_arm(arm):
    start = arm.pose()
    cases = [
        (arm.move_towards("tester", (start[0] + 0.10, start[1], PLATFORM_TOP_Z - 0.02, *start[3:])), "table"),
        (arm.move_towards("tester", (1.4, 0.0, 0.4, 0, 0, 0, 1)), "reach"),
        (arm.move_towards("tester", start, speed_scale=3.0), "speed limit"),
        (arm.move_joints("tester", (0, math.radians(100), 0, 0, 0, 0)), "shoulder joint"),
        (arm.move_towards("intruder", (start[0], start[1] + 0.05, *start[2:])), "control right"),
    ]
    for verdict, words in cases:
        assert not verdict and words in verdict.reason
    arm.advance(0.5)
    assert moved(arm, start) < 5e-4
    assert not arm.acquire("intruder")
    arm.release("tester")
    assert arm.acquire("intruder")


def test_camera_against_forearm_is_refused():
    unit = SafetyUnit()
    reasons = {unit.check(np.radians([0, 10, 60, 0, q5, q6])).reason for q5 in (-105, 105) for q6 in range(-180, 180, 10)}
    assert "the camera would hit the forearm" in reasons
    assert "" in reasons  # the same wrist bend is fine with the camera turned away


def test_stop_halts_within_one_control_period_and_latches(arm):
    start = arm.pose()
    assert arm.move_towards("tester", (start[0], start[1] - 0.3, start[2] - 0.05, *start[3:]))
    arm.advance(0.4)
    assert moved(arm, start) > 0.03
    arm.stop()
    arm.advance(arm.workcell.control_period)
    held = arm.pose()
    arm.advance(1.0)
    assert moved(arm, held) < 1e-3
    assert not arm.moving and arm.status().stopped
    verdict = arm.move_towards("tester", start)
    assert not verdict and "emergency stop" in verdict.reason
    arm.reset_stop()
    assert arm.move_to("tester", start)
    assert moved(arm, start) < 1e-3


def test_speed_limits_hold_on_a_long_move(arm):
    limits = MotionLimits(linear_speed=0.2)
    arm.limits = limits
    start = arm.pose()
    goal = (start[0] + 0.1, start[1] + 0.3, start[2] - 0.1, *start[3:])
    t0 = arm.workcell.time
    assert arm.move_to("tester", goal)
    distance = float(np.linalg.norm(np.subtract(goal[:3], start[:3])))
    assert arm.workcell.time - t0 >= distance / limits.linear_speed - 0.05
    assert moved(arm, goal) < 1e-3
    assert arm.set_gripper("tester", GripperState.CLOSED)
    assert arm.status().gripper == GripperState.CLOSED


def test_agents_satisfy_the_stage_interfaces_and_follow_a_new_scene():
    from teachbot.hardware.interfaces import Perception, RobotArm, Teleoperation
    from teachbot.hardware.teleoperation import TeleoperationAgent
    from teachbot.hardware.vision import VisionAgent

    with Workcell(WorkcellConfig(beads=0), load_scene("lay_out_table_demo")) as cell:
        arm = SimulatedArm(cell)
        assert isinstance(arm, RobotArm)
        assert isinstance(VisionAgent(arm), Perception) and isinstance(TeleoperationAgent(arm), Teleoperation)
        scene = load_scene("lay_out_table_setup_7")
        cell.load(scene)
        assert np.linalg.norm(np.subtract(arm.pose()[:3], scene.robot_start[:3])) < 1e-3
        arm.advance(0.5)  # the command follows the new start: the arm stays put
        assert np.linalg.norm(np.subtract(arm.pose()[:3], scene.robot_start[:3])) < 2e-3
        assert cell.body("knife") is not None and len(cell.bodies) == 4


def test_simulation_facade_lays_out_scenes_and_waits():
    from teachbot.hardware.simulation import Simulation

    with Simulation.start("lay_out_table_demo", beads=0, vision_noise=False) as sim:
        assert sim.arm.acquire("tester")
        start = sim.arm.pose()
        assert sim.arm.move_towards("tester", (start[0], start[1] + 0.1, *start[2:]))
        assert sim.wait_idle(10.0) and sim.time > 0.3
        sim.arm.release("tester")
        sim.load("pour_liquid_setup_2")
        assert sim.workcell.body("bottle") is not None and sim.workcell.body("knife") is None
        assert np.linalg.norm(np.subtract(sim.arm.pose()[:3], load_scene("pour_liquid_setup_2").robot_start[:3])) < 1e-3
