"""The Vision Agent: exploration finds and identifies the objects of the demonstration
setups from rendered images, estimates their poses, and learns a new object's name."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.features import compute_features, feature_distance
from teachbot.hardware.scene import (
    PLATFORM_TOP_Z,
    Scene,
    SceneObject,
    load_scene,
    platform_object,
)
from teachbot.hardware.trajectories import block_grasp_pose, offset
from teachbot.hardware.vision import VisionAgent, VisionConfig, seed_features
from teachbot.hardware.workcell import Workcell, WorkcellConfig

QUIET = VisionConfig(noise_position=0.0, noise_yaw=0.0)
ROUND = {"bottle", "cup", "platform"}


def yaw_of(pose):
    return Rotation.from_quat(pose[3:]).as_euler("xyz")[2]


def test_contour_features_of_a_plate_with_two_slots():
    mask = np.zeros((60, 120), bool)
    mask[10:50, 10:110] = True
    rgb = np.full((60, 120, 3), 0.9)
    mask[20:25, 30:90] = False
    mask[35:40, 30:90] = False
    features, footprint = compute_features(mask, rgb, 0.002)
    assert features.child_contours == 2
    assert features.extent == pytest.approx(features.solidity, abs=0.02) and features.solidity < 0.9
    assert footprint.length > 2 * footprint.width
    assert feature_distance(features, features) == 0.0


@pytest.mark.parametrize("scene_name", ["lay_out_table_demo", "pour_liquid_demo"])
def test_exploration_finds_and_identifies_every_object(scene_name):
    with Workcell(WorkcellConfig(beads=0), load_scene(scene_name)) as cell:
        arm = SimulatedArm(cell)
        vision = VisionAgent(arm, QUIET)
        start = arm.pose()
        report = vision.explore(seed_features())
        assert len(report.objects) == len(cell.bodies)
        for obj in report.objects:
            expected = "table" if obj.model == "platform" else obj.model
            assert obj.name == expected
            body = next(b for b in cell.bodies if b.scene_object.model == obj.model)
            truth = cell.object_pose(body)
            error = np.linalg.norm(np.subtract(obj.pose[:3], truth[:3]))
            assert error < 0.00283, f"{obj.model} off by {error * 1000:.1f} mm"
            if obj.model not in ROUND:
                gap = (yaw_of(obj.pose) - yaw_of(truth) + math.pi / 2) % math.pi - math.pi / 2
                assert abs(math.degrees(gap)) < 1.5
        assert np.linalg.norm(np.subtract(arm.pose()[:3], start[:3])) < 2e-3  # back where it started
        assert arm.controller is None and arm.violations == []


def test_noise_is_configurable_and_seeded():
    scene = load_scene("lay_out_table_demo")
    found = []
    for _ in range(2):
        with Workcell(WorkcellConfig(beads=0), scene) as cell:
            vision = VisionAgent(SimulatedArm(cell), VisionConfig(noise_position=0.004, seed=5))
            found.append(vision.explore({}).objects)
    first, second = (next(o.pose for o in objs if o.model == "knife") for objs in found)
    assert first == second


def test_learning_a_new_object_name_then_recognising_it():
    known = seed_features()
    with Workcell(WorkcellConfig(beads=0), load_scene("workcell")) as cell:
        arm = SimulatedArm(cell)
        vision = VisionAgent(arm, QUIET)
        before = vision.explore(known)
        assert {o.model for o in before.unnamed} == {"spoon", "spatula"}
        # the teacher points the gripper at the spatula
        spatula = before.objects[[o.model for o in before.objects].index("spatula")]
        assert arm.acquire("teacher")
        assert arm.move_to("teacher", offset(block_grasp_pose(spatula.pose, tilt_deg=80), dz=0.10))
        pointed = vision.object_under_gripper(known)
        assert pointed is not None and pointed.model == "spatula" and pointed.name is None
        arm.release("teacher")
        known = {**known, "spatula": [pointed.features.to_dict()]}
        after = vision.explore(known)
        names = {o.model: o.name for o in after.objects}
        assert names["spatula"] == "spatula" and names["spoon"] is None and names["knife"] == "knife"


def test_elongated_objects_are_not_read_end_for_end_and_containers_are_named():
    """Utensils turned well past 90 degrees (heads towards the robot) and containers at odd
    yaws: each is named and its yaw found the right way round, with the noise on."""
    layout = [("knife", 0.62, 0.20, -147.0), ("fork", 0.48, 0.30, 160.0), ("spoon", 0.78, -0.02, -120.0),
              ("spatula", 0.50, -0.20, 135.0), ("cup", 0.72, 0.30, -35.0), ("bottle", 0.72, -0.30, 31.0)]
    objects = [platform_object()] + [
        SceneObject(model, model, (x, y, PLATFORM_TOP_Z, *Rotation.from_euler("z", yaw, degrees=True).as_quat()))
        for model, x, y, yaw in layout]
    scene = Scene(objects, load_scene("lay_out_table_demo").robot_start, "turned")
    known = {**seed_features()}
    with Workcell(WorkcellConfig(beads=0), load_scene("workcell")) as cell:  # spoon and spatula taught once
        taught = VisionAgent(SimulatedArm(cell), QUIET).explore({})
        for obj in taught.objects:
            if obj.model in ("spoon", "spatula"):
                known[obj.model] = [obj.features.to_dict()]
    with Workcell(WorkcellConfig(beads=0), scene) as cell:
        report = VisionAgent(SimulatedArm(cell), VisionConfig(seed=3)).explore(known)
        for body in cell.bodies:
            if body.scene_object.model == "platform":
                continue
            truth = cell.object_pose(body)
            obj = min((o for o in report.objects if o.model == body.scene_object.model),
                      key=lambda o: math.dist(o.pose[:2], truth[:2]))
            assert obj.name == body.scene_object.model
            assert math.dist(obj.pose[:2], truth[:2]) < 0.006
            if body.scene_object.model not in ROUND:
                gap = (yaw_of(obj.pose) - yaw_of(truth) + math.pi) % (2 * math.pi) - math.pi
                assert abs(math.degrees(gap)) < 5.0, f"{obj.model}: yaw off by {math.degrees(gap):.0f} deg"


def test_a_placemat_partly_covered_by_a_block_keeps_its_pose():
    """Table 5-1's setup 4 puts the knife's block over a corner of the placemat: the placemat's
    centre and yaw come from the rectangle its uncovered outline spans, not from the visible area."""
    import math

    from scipy.spatial.transform import Rotation

    from teachbot.hardware.simulation import Simulation
    from teachbot.hardware.vision import seed_features

    with Simulation.start("lay_out_table_setup_4", beads=0, vision_noise=False) as sim:
        found = sim.vision.explore(seed_features()).find("placemat")
        truth = sim.workcell.object_pose(sim.workcell.body("placemat"))
    assert found is not None
    assert math.hypot(found.pose[0] - truth[0], found.pose[1] - truth[1]) < 0.004
    dyaw = (Rotation.from_quat(found.pose[3:]).inv() * Rotation.from_quat(truth[3:])).magnitude()
    assert min(dyaw, math.pi - dyaw) < math.radians(1.0)  # a placemat looks the same turned half round


@pytest.mark.parametrize("setup", [5, 10])
def test_a_placemat_in_the_open_takes_its_yaw_from_its_straight_edges(setup):
    """Every placement on the placemat is relative to its yaw. The principal axis of its cells
    was up to 0.6 degrees off in these setups (the views cover the cells a little unevenly); the
    smallest rectangle around its outline rests on the straight edges."""
    from teachbot.hardware.simulation import Simulation

    with Simulation.start(f"lay_out_table_setup_{setup}", beads=0, vision_noise=False) as sim:
        found = sim.vision.explore(seed_features()).find("placemat")
        truth = sim.workcell.object_pose(sim.workcell.body("placemat"))
    assert found is not None
    dyaw = (Rotation.from_quat(found.pose[3:]).inv() * Rotation.from_quat(truth[3:])).magnitude()
    assert math.degrees(min(dyaw, math.pi - dyaw)) < 0.2
