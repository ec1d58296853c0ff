"""Teleoperation: the mapping of §4.2.2, hand-pose files, a physical pick-and-place of the
knife onto the placemat driven by a hand-pose stream, and the demonstration record."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.errors import FormatError
from teachbot.hardware import kinematics as kin
from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.models import PLACEMAT_SIZE
from teachbot.hardware.scene import PLATFORM_TOP_Z, load_scene
from teachbot.hardware.teleoperation import (
    RecordedHandStream,
    TeleoperationAgent,
    map_hand_to_robot,
    write_csv,
)
from teachbot.hardware.trajectories import (
    Waypoint,
    block_grasp_pose,
    hold,
    offset,
    waypoint_stream,
)
from teachbot.hardware.workcell import Workcell, WorkcellConfig


def test_mapping_imitates_the_hand_motion_relative_to_its_start():
    rng = np.random.default_rng(3)
    for _ in range(20):
        robot0 = (*rng.uniform(-1, 1, 3), *Rotation.random(random_state=rng).as_quat())
        hand0 = (*rng.uniform(-1, 1, 3), *Rotation.random(random_state=rng).as_quat())
        motion = kin.pose_to_matrix((*rng.uniform(-0.2, 0.2, 3), *Rotation.random(random_state=rng).as_quat()))
        hand_t = kin.matrix_to_pose(kin.pose_to_matrix(hand0) @ motion)
        robot_t = map_hand_to_robot(robot0, hand0, hand_t)
        expected = kin.pose_to_matrix(robot0) @ motion
        assert np.allclose(kin.pose_to_matrix(robot_t), expected, atol=1e-9)
        # no motion of the hand: the robot stays
        assert np.allclose(map_hand_to_robot(robot0, hand0, hand0)[:3], robot0[:3])


def test_a_hold_sets_the_grip_as_it_begins_and_keeps_the_pose():
    """A scripted teacher closes the hand, waits while the fingers close, then lifts."""
    start = (0.5, 0.0, 0.4, 0, 0, 0, 1)
    samples = waypoint_stream(start, [hold(start, 0.5, 1), Waypoint((0.5, 0.0, 0.5, 0, 0, 0, 1), 0.5, 1)])
    held = [s for s in samples if 0.0 < s.t <= 0.5 + 1e-9]
    assert len(held) == 25 and all(s.grip == 1 for s in held)
    assert all(np.allclose(s.pose, start) for s in held)
    assert samples[-1].pose[2] == pytest.approx(0.5)


def test_hand_stream_files(tmp_path):
    samples = waypoint_stream((0.5, 0, 0.4, 0, 0, 0, 1), [Waypoint((0.6, 0.1, 0.4, 0, 0, 0, 1), 1.0, 1)])
    path = tmp_path / "hand.csv"
    write_csv(path, samples)
    stream = RecordedHandStream.from_file(path)
    assert stream.duration() == pytest.approx(1.0)
    mid = stream.sample_at(0.5)
    assert mid.pose[0] == pytest.approx(0.55, abs=1e-3) and mid.grip == 0
    assert stream.sample_at(1.0).grip == 1 and stream.sample_at(1.2) is None
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n")
    with pytest.raises(FormatError) as info:
        RecordedHandStream.from_file(bad)
    assert info.value.key == "grip"


@pytest.fixture(scope="module")
def knife_run(tmp_path_factory):
    """Teleoperate the knife from its foam-block position onto the placemat."""
    scene = load_scene("lay_out_table_demo")
    with Workcell(WorkcellConfig(beads=0), scene) as cell:
        arm = SimulatedArm(cell)
        teleop = TeleoperationAgent(arm)
        knife, mat = cell.body("knife"), cell.body("placemat")
        grasp = block_grasp_pose(cell.object_pose(knife))
        mat_pose = cell.object_pose(mat)
        place = block_grasp_pose((*mat_pose[:2], mat_pose[2] + PLACEMAT_SIZE[2] + 0.003, *mat_pose[3:]))
        # the hand's frame differs from the robot's: the stream is the same motion seen from elsewhere
        shift = kin.pose_to_matrix((0.2, -1.0, 0.3, *Rotation.from_euler("z", 90, degrees=True).as_quat()))
        plan = [
            Waypoint(offset(grasp, dz=0.08), 2.0),
            Waypoint(grasp, 1.2),
            hold(grasp, 0.8, 1),
            Waypoint(offset(grasp, dz=0.10), 1.2, 1),
            Waypoint(offset(place, dz=0.10), 2.5, 1),
            Waypoint(place, 1.2, 1),
            hold(place, 0.6, 0),
            Waypoint(offset(place, dz=0.10), 1.0, 0),
        ]
        samples = waypoint_stream(scene.robot_start, plan)
        seen = [kin.matrix_to_pose(shift @ kin.pose_to_matrix(s.pose)) for s in samples]
        path = tmp_path_factory.mktemp("teleop") / "hand.csv"
        write_csv(path, [type(s)(s.t, p, s.grip) for s, p in zip(samples, seen)])
        teleop.set_objects([{"name": "knife", "model": "knife", "pose": list(cell.object_pose(knife))}])
        assert teleop.follow(RecordedHandStream.from_file(path))
        lifted = []
        while not teleop.stream_finished():
            cell.step_period()
            if abs(teleop.elapsed() - 5.6) < 0.01:
                lifted.append(cell.object_pose(knife)[2])
                teleop.add_event("cue", "next step")
        arm.advance(0.5)
        teleop.stop_following()
        yield {
            "knife": cell.object_pose(knife),
            "mat": mat_pose,
            "lifted": lifted,
            "record": json.loads(json.dumps(teleop.recording())),
            "arm": arm,
            "refusals": list(teleop.refusals),
            "controller": arm.controller,
        }


def test_knife_lands_on_the_placemat_carried_by_the_fingers(knife_run):
    knife, mat = knife_run["knife"], knife_run["mat"]
    assert knife_run["lifted"] and knife_run["lifted"][0] > PLATFORM_TOP_Z + 0.05  # it was lifted, not pushed
    local = Rotation.from_quat(mat[3:]).inv().apply(np.subtract(knife[:3], mat[:3]))
    assert abs(local[0]) < PLACEMAT_SIZE[0] / 2 and abs(local[1]) < PLACEMAT_SIZE[1] / 2
    assert knife[2] == pytest.approx(mat[2] + PLACEMAT_SIZE[2], abs=0.003)  # resting on the mat
    yaw_gap = (Rotation.from_quat(knife[3:]).inv() * Rotation.from_quat(mat[3:])).magnitude()
    assert np.degrees(yaw_gap) < 5 or np.degrees(yaw_gap) > 175
    assert knife_run["refusals"] == [] and knife_run["arm"].violations == []
    assert knife_run["controller"] is None  # the control right was returned


def test_recording_is_a_demonstration_record(knife_run):
    rec = knife_run["record"]
    assert rec["format"] == "teachbot-demonstration/1" and rec["rate_hz"] == 50.0
    t = np.array(rec["samples"]["t"])
    assert len(t) == len(rec["samples"]["pose"]) == len(rec["samples"]["gripper"])
    assert t[0] == 0.0 and np.allclose(np.diff(t), 0.02, atol=1e-3)
    assert t[-1] > 10.0
    grip = rec["samples"]["gripper"]
    assert grip[0] == 0 and 1 in grip and grip[-1] == 0
    assert [e["kind"] for e in rec["events"]] == ["cue"] and rec["events"][0]["text"] == "next step"
    assert rec["events"][0]["t"] == pytest.approx(5.6, abs=0.02)
    assert rec["objects"][0]["name"] == "knife"
    # the recorded poses are the robot's: they start at the scene's start pose
    assert np.allclose(rec["samples"]["pose"][0][:3], load_scene("lay_out_table_demo").robot_start[:3], atol=1e-3)
    # and a record is itself a hand-pose stream
    stream = RecordedHandStream.from_demonstration(rec)
    assert stream.duration() == pytest.approx(t[-1])


def test_a_stream_attached_early_moves_the_arm_only_while_following():
    scene = load_scene("lay_out_table_demo")
    with Workcell(WorkcellConfig(beads=0), scene) as cell:
        arm = SimulatedArm(cell)
        teleop = TeleoperationAgent(arm)
        start = scene.robot_start
        # the hand moves 10 cm along world y during the first 2 s, then 10 cm up during the next 2 s
        plan = [Waypoint(offset(start, dy=0.10), 2.0), Waypoint(offset(start, dy=0.10, dz=0.10), 2.0)]
        teleop.attach(RecordedHandStream(waypoint_stream(start, plan), "early"))
        cell.advance(2.0)
        assert np.linalg.norm(np.subtract(arm.pose()[:3], start[:3])) < 1e-3  # not following yet
        assert teleop.follow()
        while not teleop.stream_finished():
            cell.step_period()
        arm.advance(0.5)
        teleop.stop_following()
        # only the motion made while following is imitated: up, not sideways
        assert np.subtract(arm.pose()[:3], start[:3]) == pytest.approx([0.0, 0.0, 0.10], abs=2e-3)
        assert teleop.recording()["samples"]["t"][0] == 0.0


@pytest.mark.parametrize("off_centre", [-0.0015, 0.0015])
def test_closing_fingers_hold_a_block_where_it_stands(off_centre):
    """The hand 1.5 mm off the block's middle along the fingers: the finger that touches first
    stops against the block instead of pushing it across the table (which turned it by about
    half a degree), and the other closes up to it."""
    scene = load_scene("lay_out_table_demo")
    with Workcell(WorkcellConfig(beads=0), scene) as cell:
        arm = SimulatedArm(cell)
        teleop = TeleoperationAgent(arm)
        fork = cell.body("fork")
        grasp = block_grasp_pose(cell.object_pose(fork))
        across = Rotation.from_quat(grasp[3:]).apply([0.0, 1.0, 0.0])  # the fingers close along tool y
        grasp = (*(np.asarray(grasp[:3]) + off_centre * across), *grasp[3:])
        plan = [Waypoint(offset(grasp, dz=0.08), 2.0), Waypoint(grasp, 1.2), hold(grasp, 1.0, 1)]
        assert teleop.follow(RecordedHandStream(waypoint_stream(scene.robot_start, plan), "off-centre"))
        before = None
        while not teleop.stream_finished():
            cell.step_period()
            if before is None and teleop.elapsed() >= 3.15:  # arrived, the hand still open
                before = cell.object_pose(fork)
        teleop.stop_following()
        after = cell.object_pose(fork)
        held = cell.held_body()
        fingers = cell.finger_positions()
    turned = (Rotation.from_quat(before[3:]).inv() * Rotation.from_quat(after[3:])).as_rotvec()
    assert held is fork
    assert abs(np.degrees(turned[2])) < 0.15  # about the vertical
    assert np.linalg.norm(np.subtract(after[:2], before[:2])) < 0.0005
    # the fingers closed unevenly, by the hand's offset, instead of centring the block
    assert abs((fingers[0] - fingers[1]) / 2) == pytest.approx(abs(off_centre), abs=0.0006)
