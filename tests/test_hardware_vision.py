"""The Vision Agent: exploration finds and identifies the objects of the demonstration
setups from rendered colour and depth images only, estimates their poses, and learns a new
object's name. The tests judge it against the simulator's ground truth (body poses), which
the vision itself never reads; detections are matched to bodies by position."""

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


def truth_of(cell) -> dict:
    """Model → true pose of the scene's bodies (one body per model in these scenes)."""
    return {b.scene_object.model: cell.object_pose(b) for b in cell.bodies}


def matched(report, truths: dict, gate: float = 0.03) -> dict:
    """Model → the detection nearest to that body (the platform: the platform-sized one)."""
    out = {}
    for model, pose in truths.items():
        if model == "platform":
            big = [o for o in report.objects if o.features.area > 0.2]
            if big:
                out[model] = big[0]
            continue
        near = [o for o in report.objects if o.features.area <= 0.2 and math.dist(o.pose[:2], pose[:2]) < gate]
        if near:
            out[model] = min(near, key=lambda o: math.dist(o.pose[:2], pose[:2]))
    return out


def scene_of(layout, name="layout"):
    objects = [platform_object()] + [
        SceneObject(None if model == "box" else model, model,
                    (x, y, PLATFORM_TOP_Z, *Rotation.from_euler("z", yaw, degrees=True).as_quat()))
        for model, x, y, yaw in layout]
    return Scene(objects, load_scene("lay_out_table_demo").robot_start, name)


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
        truths = truth_of(cell)
        found = matched(report, truths)
        assert len(report.objects) == len(cell.bodies)  # nothing spurious, nothing missed
        assert set(found) == set(truths)
        for model, obj in found.items():
            assert obj.name == ("table" if model == "platform" else model)
            truth = truths[model]
            if model == "platform":  # measured from its outline: centre within a few mm, top height
                assert math.dist(obj.pose[:2], truth[:2]) < 0.004
                assert obj.height == pytest.approx(PLATFORM_TOP_Z, abs=0.002)
                continue
            error = np.linalg.norm(np.subtract(obj.pose[:3], truth[:3]))
            assert error < 0.00283, f"{model} off by {error * 1000:.1f} mm"
            if model not in ROUND:
                gap = (yaw_of(obj.pose) - yaw_of(truth) + math.pi / 2) % math.pi - math.pi / 2
                assert abs(math.degrees(gap)) < 1.5
        assert np.linalg.norm(np.subtract(arm.pose()[:3], start[:3])) < 2e-3  # back where it started
        assert arm.controller is None and arm.violations == []


class _NoMaskRenderer:
    """PyBullet as the vision sees it, with every camera image checked: the segmentation mask
    must be switched off, and the mask slot of the answer is replaced by None, so a use of it
    would fail."""

    def __init__(self, p):
        self._p = p
        self.images = 0

    def __getattr__(self, name):
        return getattr(self._p, name)

    def getCameraImage(self, *args, **kwargs):  # noqa: N802 - PyBullet's name
        assert kwargs.get("flags", 0) & self._p.ER_NO_SEGMENTATION_MASK, "the segmentation mask was asked for"
        self.images += 1
        width, height, rgb, depth, _ = self._p.getCameraImage(*args, **kwargs)
        return width, height, rgb, depth, None


def test_exploration_without_the_simulators_segmentation_finds_objects_standing_against_each_other():
    """Colour and depth only: the cup against the knife's block, the bottle against the cup,
    a box the robot does not know against the block's end, the fork's block standing on the
    placemat. Each is found where it is and named; the box is reported, unnamed."""
    knife_x, knife_y = 0.62, -0.20
    layout = [("knife", knife_x, knife_y, 0.0),
              ("cup", knife_x + 0.02, knife_y + 0.025 + 0.040 + 0.0005, 0.0),
              ("bottle", knife_x + 0.02 + 0.0690, knife_y + 0.0655 + 0.0020, 0.0),
              ("box", knife_x - 0.080 - 0.050 - 0.0005, knife_y, 0.0),
              ("placemat", 0.55, 0.25, 10.0)]
    scene = scene_of(layout, "against")
    fork = SceneObject("fork", "fork", (0.62, 0.28, PLATFORM_TOP_Z + 0.0029,
                                        *Rotation.from_euler("z", 80, degrees=True).as_quat()))
    scene = Scene([*scene.objects, fork], scene.robot_start, scene.name)
    with Workcell(WorkcellConfig(beads=0), scene) as cell:
        renderer = _NoMaskRenderer(cell.p)
        cell.p = renderer
        report = VisionAgent(SimulatedArm(cell), QUIET).explore(seed_features())
        cell.p = renderer._p
        truths = truth_of(cell)
    assert renderer.images >= 6
    found = matched(report, truths)
    assert set(found) == set(truths), f"missed {set(truths) - set(found)}"
    assert len(report.objects) == len(truths)  # touching objects are not merged, nor split
    for model, obj in found.items():
        if model == "platform":
            continue
        assert obj.name == (None if model == "box" else model), model
        assert math.dist(obj.pose[:3], truths[model][:3]) < 0.004, model
        if model not in ROUND | {"box"}:
            gap = (yaw_of(obj.pose) - yaw_of(truths[model]) + math.pi / 2) % math.pi - math.pi / 2
            assert abs(math.degrees(gap)) < 1.0, model


def test_an_object_behind_the_bottle_is_found_and_named():
    """The cup close behind the tall bottle, where most outward-looking views cannot see the
    platform: found, named, and its centre from the circle its visible rim spans."""
    layout = [("bottle", 0.64, 0.05, 0.0), ("cup", 0.64 + 0.0285 + 0.012 + 0.040, 0.05 + 0.006, 0.0)]
    with Workcell(WorkcellConfig(beads=0), scene_of(layout, "behind")) as cell:
        report = VisionAgent(SimulatedArm(cell), QUIET).explore(seed_features())
        truths = truth_of(cell)
    found = matched(report, truths)
    for model in ("bottle", "cup"):
        assert found[model].name == model
        assert math.dist(found[model].pose[:2], truths[model][:2]) < 0.003


def test_a_raised_support_is_not_an_object_and_gives_the_height():
    """Pour Liquid's setup 7 stands the bottle on a 79 mm support: the support (the platform's
    material) is no object of its own, and the bottle's z is the support's top."""
    with Workcell(WorkcellConfig(beads=0), load_scene("pour_liquid_setup_7")) as cell:
        report = VisionAgent(SimulatedArm(cell), QUIET).explore(seed_features())
        truths = truth_of(cell)
    found = matched(report, truths)
    assert len(report.objects) == 3
    assert found["bottle"].name == "bottle"
    assert found["bottle"].pose[2] == pytest.approx(truths["bottle"][2], abs=0.002)


def test_noise_is_configurable_and_seeded():
    scene = load_scene("lay_out_table_demo")
    found = []
    for _ in range(2):
        with Workcell(WorkcellConfig(beads=0), scene) as cell:
            vision = VisionAgent(SimulatedArm(cell), VisionConfig(noise_position=0.004, seed=5))
            found.append(vision.explore(seed_features()).find("knife").pose)
    first, second = found
    assert first == second


def test_learning_a_new_object_name_then_recognising_it():
    known = seed_features()
    with Workcell(WorkcellConfig(beads=0), load_scene("workcell")) as cell:
        arm = SimulatedArm(cell)
        vision = VisionAgent(arm, QUIET)
        before = vision.explore(known)
        truths = truth_of(cell)
        found = matched(before, truths)
        assert {m for m, o in found.items() if o.name is None} == {"spoon", "spatula"}
        # the teacher points the gripper at the spatula
        spatula = found["spatula"]
        assert arm.acquire("teacher")
        assert arm.move_to("teacher", offset(block_grasp_pose(spatula.pose, tilt_deg=80), dz=0.10))
        pointed = vision.object_under_gripper(known)
        assert pointed is not None and pointed.name is None
        assert math.dist(pointed.pose[:2], truths["spatula"][:2]) < 0.005
        arm.release("teacher")
        known = {**known, "spatula": [pointed.features.to_dict()]}
        names = {m: o.name for m, o in matched(vision.explore(known), truths).items()}
        assert names["spatula"] == "spatula" and names["spoon"] is None and names["knife"] == "knife"


def test_elongated_objects_are_not_read_end_for_end_and_containers_are_named():
    """Utensils turned well past 90 degrees (heads towards the robot) and containers at odd
    yaws: each is named and its yaw found the right way round, with the noise on."""
    layout = [("knife", 0.62, 0.20, -147.0), ("fork", 0.48, 0.30, 160.0), ("spoon", 0.78, -0.02, -120.0),
              ("spatula", 0.50, -0.20, 135.0), ("cup", 0.72, 0.30, -35.0), ("bottle", 0.72, -0.30, 31.0)]
    known = {**seed_features()}
    with Workcell(WorkcellConfig(beads=0), load_scene("workcell")) as cell:  # spoon and spatula taught once
        taught = matched(VisionAgent(SimulatedArm(cell), QUIET).explore({}), truth_of(cell))
        for model in ("spoon", "spatula"):
            known[model] = [taught[model].features.to_dict()]
    with Workcell(WorkcellConfig(beads=0), scene_of(layout, "turned")) as cell:
        report = VisionAgent(SimulatedArm(cell), VisionConfig(seed=3)).explore(known)
        truths = truth_of(cell)
    found = matched(report, truths, gate=0.006)
    for model, truth in truths.items():
        if model == "platform":
            continue
        assert model in found, f"{model} not found within 6 mm"
        assert found[model].name == model
        if model not in ROUND:
            gap = (yaw_of(found[model].pose) - yaw_of(truth) + math.pi) % (2 * math.pi) - math.pi
            assert abs(math.degrees(gap)) < 5.0, f"{model}: yaw off by {math.degrees(gap):.0f} deg"


def test_a_placemat_partly_covered_by_a_block_keeps_its_pose():
    """Table 5-1's setup 4 puts the knife's block over a corner of the placemat: the placemat's
    centre and yaw come from the rectangle its uncovered outline spans, not from the visible area."""
    from teachbot.hardware.simulation import Simulation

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


def test_a_demonstration_record_names_objects_in_the_robots_own_words():
    from teachbot.hardware.interfaces import DetectedObject, VisualFeatures

    features = VisualFeatures(1.0, 0.8, 1.0, (0.5, 0.5, 0.5), 0, (0.0,) * 7)
    pose = (0.6, 0.1, 0.109, 0.0, 0.0, 0.0, 1.0)
    assert DetectedObject("knife", pose, features).to_record() == {"name": "knife", "model": "knife",
                                                                   "pose": list(pose)}
    assert DetectedObject(None, pose, features).to_record()["model"] == "object"
    assert not hasattr(DetectedObject(None, pose, features), "model")
