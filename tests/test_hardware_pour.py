"""The pour skill (§5.2.2) during teleoperation: the bottle is grasped physically, turned
95 degrees about the tool X axis, and beads land in the cup."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.pour import PourSkill
from teachbot.hardware.scene import PLATFORM_TOP_Z, Scene, SceneObject, platform_object
from teachbot.hardware.teleoperation import RecordedHandStream, TeleoperationAgent
from teachbot.hardware.trajectories import Waypoint, hold, waypoint_stream
from teachbot.hardware.workcell import Workcell, WorkcellConfig

BEADS = 40


def test_pour_skill_turns_95_degrees_and_back():
    skill = PourSkill(speed=math.radians(50))
    base = Rotation.from_euler("z", 30, degrees=True)
    skill.start("left", base)
    for _ in range(100):
        skill.update(0.02)
    assert skill.holding
    turned = base.inv() * skill.orientation(Rotation.identity())
    assert np.allclose(turned.as_rotvec(), [-math.radians(95), 0, 0])
    skill.stop()
    for _ in range(100):
        skill.update(0.02)
    assert not skill.active and skill.orientation(base) == base
    with pytest.raises(ValueError):
        PourSkill.sign_of("up")


def _asleep_after(cell, seconds):
    cell.advance(seconds)
    return sum(cell.asleep(uid) for uid in cell.beads)


def _in_hand(cell, arm) -> Rotation:
    """The bottle's orientation relative to the tool."""
    bottle = cell.object_pose(cell.body("bottle"))
    return Rotation.from_quat(arm.pose()[3:]).inv() * Rotation.from_quat(bottle[3:])


@pytest.fixture(scope="module")
def pour_run():
    z = PLATFORM_TOP_Z
    scene = Scene(
        [platform_object(), SceneObject("bottle", "bottle", (0.70, 0.12, z, 0, 0, 0, 1)),
         SceneObject("cup", "cup", (0.70, -0.12, z, 0, 0, 0, 1))],
        (0.60, 0.0, 0.42, 0.0, 0.0, 0.0, 1.0),
        "pour test",
    )
    with Workcell(WorkcellConfig(beads=BEADS), scene) as cell:
        arm = SimulatedArm(cell)
        teleop = TeleoperationAgent(arm, pour=PourSkill(speed=math.radians(40)))
        level = (0.0, 0.0, 0.0, 1.0)  # approach horizontal, fingers across the bottle
        grasp = (0.712, 0.12, z + 0.10, *level)
        beside_cup = (0.70, -0.12 + 0.09, z + 0.23, *level)  # the beads' jet lands mid-cup
        plan = [
            Waypoint((0.60, 0.12, z + 0.10, *level), 1.5),
            Waypoint(grasp, 1.0),
            hold(grasp, 0.6, 1),
            Waypoint((0.712, 0.12, z + 0.23, *level), 1.0, 1),
            Waypoint(beside_cup, 1.6, 1),
            hold(beside_cup, 5.5, 1),
        ]
        stream = RecordedHandStream(waypoint_stream(scene.robot_start, plan), "pour")
        in_bottle = cell.beads_in("bottle")
        cell.advance(0.4)  # nothing touches the bottle yet: it and its beads go to sleep
        resting = [cell.asleep(uid) for uid in cell.beads + [cell.body("bottle").uid]]
        assert teleop.follow(stream)
        while teleop.elapsed() < 5.8:
            cell.step_period()
        in_hand_before = _in_hand(cell, arm)
        assert teleop.start_pour("right")
        start_rot = Rotation.from_quat(arm.pose()[3:])
        while teleop.elapsed() < 5.8 + 95 / 40 + 1.8:
            cell.step_period()
        held_rot = Rotation.from_quat(arm.pose()[3:])
        teleop.stop_pour()
        turned_back_by = teleop.elapsed() + 95 / 40 + 1.0
        while teleop.pour.active and teleop.elapsed() < turned_back_by:
            cell.step_period()
        in_hand_after = _in_hand(cell, arm)
        while not teleop.stream_finished():
            cell.step_period()
        teleop.stop_following()
        yield {
            "in_bottle": in_bottle,
            "resting": resting,
            "cup_beads_asleep_later": _asleep_after(cell, 1.0),
            "in_cup": cell.beads_in("cup"),
            "turn": start_rot.inv() * held_rot,
            "events": teleop.recording()["events"],
            "arm": arm,
            "refusals": teleop.refusals,
            "bottle_z": cell.object_pose(cell.body("bottle"))[2],
            "in_hand_turn_deg": math.degrees((in_hand_before.inv() * in_hand_after).magnitude()),
        }


def test_beads_pour_into_the_cup(pour_run):
    assert pour_run["in_bottle"] == BEADS
    assert pour_run["in_cup"] >= BEADS // 2
    assert pour_run["bottle_z"] > PLATFORM_TOP_Z + 0.05  # still held up in the fingers
    assert pour_run["arm"].violations == [] and pour_run["refusals"] == []


def test_resting_beads_sleep_until_the_fingers_touch_the_bottle(pour_run):
    # asleep while the bottle stood untouched; woken by the grasp, since they poured
    assert all(pour_run["resting"])
    assert pour_run["in_cup"] >= BEADS // 2
    # once still in the cup, they sleep again
    assert pour_run["cup_beads_asleep_later"] >= pour_run["in_cup"]


def test_the_pour_turns_95_degrees_about_tool_x_and_is_recorded(pour_run):
    rotvec = pour_run["turn"].as_rotvec()
    assert math.degrees(rotvec[0]) == pytest.approx(95.0, abs=1.0)
    assert abs(math.degrees(rotvec[1])) < 1.0 and abs(math.degrees(rotvec[2])) < 1.0
    texts = [(e["kind"], e["text"]) for e in pour_run["events"]]
    assert texts == [("command", "start to pour to right"), ("command", "stop pouring")]


def test_the_bottle_does_not_turn_in_the_fingers_while_it_is_rolled(pour_run):
    # the compliant foam pads hold it across their width: rolled to 95 degrees and back, the
    # bottle keeps its orientation in the hand (rigid pads let it pivot on two points)
    assert pour_run["in_hand_turn_deg"] < 2.0
