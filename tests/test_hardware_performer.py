"""The Task-Performing Agent on the real simulator, headless: a learned pick-and-place
performed in a new setup, reachability refusals, flips, abort within one period."""

import json
from dataclasses import replace

import numpy as np
import pytest

from teachbot.bench import adaptation as bench
from teachbot.tasks import load_task
from teachbot.execution.following import FollowerSettings
from teachbot.execution.performer import TaskPerformer, count_flips
from teachbot.execution.plan import object_frames, plan_run
from teachbot.hardware.interfaces import GripperState
from teachbot.hardware.models import PLACEMAT_SIZE
from teachbot.hardware.scene import load_scene
from teachbot.hardware.simulation import Simulation
from teachbot.hardware.vision import seed_features
from teachbot.learning.demonstration import demonstration_from_dict
from teachbot.learning.learner import Learner
from teachbot.learning.storage import learned_task_from_result

KNIFE_TASK = {"format": "teachbot-task/1", "name": "lay out knife", "children": [
    {"name": "pick up knife", "hand_actions": ["close"]},
    {"name": "place knife onto placemat", "hand_actions": ["open"]}]}


@pytest.fixture(scope="module")
def taught(tmp_path_factory):
    path = tmp_path_factory.mktemp("task") / "lay_out_knife.json"
    path.write_text(json.dumps(KNIFE_TASK))
    sim = Simulation.start("lay_out_table_demo", beads=0, vision_noise=False)
    known = seed_features()
    record = bench.record_demonstration(sim, "lay_out_table", known, items=("knife",))
    result = Learner().learn(demonstration_from_dict(record), load_task(str(path)))
    assert result.success
    learned = learned_task_from_result(result)  # as the learning stage keeps it
    performer = TaskPerformer(sim.arm)
    yield sim, known, learned, performer
    sim.close()


SYMMETRY = {"placemat": "half_turn"}


def _setup(sim, known, learned, name):
    sim.load(load_scene(name))
    report = sim.vision.explore(known)
    plan = plan_run(learned, object_frames(learned, report.objects, SYMMETRY), sim.arm.commanded_pose())
    sim.last_report = report
    return plan.path, plan.skills, plan.primitives


def _perform(taught, setup: str, lift_release: float = 0.0) -> dict:
    """Perform the knife task in ``setup``; ``lift_release`` raises everything after the grasp
    (reached gradually over 20 samples), so the knife is let go that high above the placemat."""
    sim, known, learned, performer = taught
    path, skills, prims = _setup(sim, known, learned, setup)
    if lift_release:
        ramp = np.clip((np.arange(path.n) - path.engagements[0]) / 20.0, 0.0, 1.0)
        positions = path.positions.copy()
        positions[:, 2] += lift_release * ramp
        path = replace(path, positions=positions)
    performer.set_objects(sim.last_report.objects)
    performer.drain_events()
    assert performer.start(path, skills, prims, FollowerSettings(speed_scale=1.0))
    events = []
    knife_body = sim.workcell.body("knife")
    closed, knife_z_at_open = False, None
    while performer.running and sim.time < 400:
        sim.workcell.step_period()
        events += performer.drain_events()
        if sim.arm.gripper == GripperState.CLOSED:
            closed = True
        elif closed and knife_z_at_open is None:
            knife_z_at_open = sim.workcell.object_pose(knife_body)[2]
    sim.advance(0.5)
    knife = sim.workcell.object_pose(sim.workcell.body("knife"))
    mat = sim.workcell.object_pose(sim.workcell.body("placemat"))
    return {"path": path, "skills": skills, "prims": prims, "events": events, "knife": knife, "mat": mat,
            "record": performer.recording(), "flips": performer.executed_flips,
            "joints": performer.executed_joints, "refusals": list(performer.refusals),
            "reach": performer.reachability, "knife_z_at_open": knife_z_at_open}


@pytest.fixture(scope="module")
def performed(taught):
    return _perform(taught, "lay_out_table_setup_1")


@pytest.fixture(scope="module")
def performed_far(taught):
    """Setup 3: the placemat 35 cm to the left, so parts of the carry are re-planned in joint space."""
    return _perform(taught, "lay_out_table_setup_3")


def test_the_learned_task_places_the_knife_on_the_moved_placemat(taught, performed):
    sim = taught[0]
    local = bench.relative(performed["mat"], performed["knife"])
    assert abs(local[0]) < PLACEMAT_SIZE[0] / 2 and abs(local[1]) < PLACEMAT_SIZE[1] / 2
    assert local[2] == pytest.approx(PLACEMAT_SIZE[2], abs=0.004)  # resting on it
    kinds = [e.kind for e in performed["events"]]
    assert kinds[-1] == "finished" and "refused" not in kinds and "stopped" not in kinds
    assert [e.text for e in performed["events"] if e.kind == "skill"] == ["close", "open"]
    assert [e.text for e in performed["events"] if e.kind == "primitive"] == ["pick up knife",
                                                                              "place knife onto placemat"]
    assert sim.arm.violations == [] and performed["refusals"] == []
    assert sim.arm.controller is None  # the control right was returned


def test_no_flips_in_the_executed_joints(performed):
    assert performed["flips"] == 0
    assert count_flips(performed["joints"]) == 0
    # the counter does see a forearm turning half round while the tool stays put
    q = np.zeros((60, 6))
    q[:, 3] = np.linspace(0, np.pi, 60)
    q[:, 5] = -np.linspace(0, np.pi, 60)
    assert count_flips(q) == 1


def test_the_run_is_recorded_as_a_demonstration(performed):
    rec = performed["record"]
    assert rec["format"] == "teachbot-demonstration/1" and rec["rate_hz"] == 50.0
    n = len(rec["samples"]["t"])
    assert n == len(rec["samples"]["pose"]) == len(rec["samples"]["gripper"]) == len(rec["progress"]) > 100
    assert np.allclose(np.diff(rec["samples"]["t"]), 0.02, atol=1e-3)
    assert np.all(np.diff(rec["progress"]) >= 0) and rec["progress"][-1] == performed["path"].n - 1
    grip = rec["samples"]["gripper"]
    assert grip[0] == 0 and 1 in grip and grip[-1] == 0
    assert {o["name"] for o in rec["objects"]} >= {"knife", "placemat"}



def test_a_re_planned_stretch_takes_about_its_taught_time(performed_far):
    mode, path = performed_far["reach"].joint_mode, performed_far["path"]
    rec = performed_far["record"]
    t, progress = np.asarray(rec["samples"]["t"]), np.asarray(rec["progress"])
    edges = np.flatnonzero(np.diff(np.r_[0, mode.astype(int), 0]))
    stretches = [(a, b - 1) for a, b in zip(edges[::2], edges[1::2]) if b - 1 > a]
    assert stretches, "setup 3 re-plans part of its path in joint space"
    for a, b in stretches:
        inside = t[(progress >= a) & (progress < b)]
        taught = float(path.t[b] - path.t[a])
        # the taught time, plus what the arm needs to catch up with its plan; not paced by the
        # poses the stretch replaces
        assert inside[-1] - inside[0] <= taught + 1.0, (a, b, taught)


def test_a_release_taught_above_the_support_is_a_guarded_put_down(taught):
    # let go 12 mm above the placemat: the hand goes on down until the mat takes the knife's
    # block, so it is not dropped; with the guard off the same run drops it
    performer = taught[3]
    guarded = _perform(taught, "lay_out_table_setup_1", lift_release=0.012)
    depth = performer.touch_down_depth
    performer.touch_down_depth = 0.0
    try:
        dropped = _perform(taught, "lay_out_table_setup_1", lift_release=0.012)
    finally:
        performer.touch_down_depth = depth
    for run in (guarded, dropped):
        assert run["refusals"] == [] and [e.text for e in run["events"] if e.kind == "skill"] == ["close", "open"]
    resting = guarded["mat"][2] + PLACEMAT_SIZE[2]  # the block's bottom on the mat's top
    assert guarded["knife"][2] == pytest.approx(resting, abs=0.002)
    assert guarded["knife_z_at_open"] - resting < 0.003
    assert dropped["knife_z_at_open"] - resting > 0.008


def test_an_unreachable_critical_episode_is_refused_with_its_engagement(taught):
    sim, _, learned, performer = taught
    sim.load(load_scene("lay_out_table_demo"))
    objects = dict(learned.demonstration_poses())
    k = objects["knife"]
    objects["knife"] = (k[0] + 0.30, k[1] + 0.10, *k[2:])  # beyond the arm's reach
    plan = plan_run(learned, objects, sim.arm.commanded_pose())
    path, skills = plan.path, plan.skills
    reach = performer.check(path, sim.arm.commanded_joints(), skills)
    assert not reach.ok and reach.unreachable_critical == [0]  # the knife's grasp
    performer.drain_events()
    verdict = performer.start(path, skills, [], FollowerSettings())
    assert not verdict
    assert [e.kind for e in performer.drain_events()] == ["refused"]
    assert sim.arm.controller is None and not performer.running


def test_abort_stops_within_one_control_period(taught):
    sim, known, learned, performer = taught
    path, skills, prims = _setup(sim, known, learned, "lay_out_table_setup_1")
    assert performer.start(path, skills, prims, FollowerSettings())
    for _ in range(60):
        sim.workcell.step_period()
    assert performer.running and performer.follower.progress > 0
    performer.abort()
    sim.workcell.step_period()  # the period already commanded ends
    held = np.array(sim.arm.commanded_joints())
    first = np.array(sim.arm.joints())
    for _ in range(25):
        sim.workcell.step_period()
    assert np.array(sim.arm.commanded_joints()) == pytest.approx(held, abs=1e-12)
    assert np.array(sim.arm.joints()) == pytest.approx(first, abs=2e-3)
    assert not performer.running and sim.arm.controller is None
    assert performer.drain_events()[-1].kind == "stopped"
    assert sim.arm.violations == []


def test_a_joint_space_detour_is_raised_to_the_height_of_the_path_it_replaces(taught):
    """A detour that dips (here through a deliberately low middle configuration) is lifted
    back to the replaced path's height, keeping its ends and passing the safety unit."""
    from scipy.spatial.transform import Rotation

    from teachbot.hardware import kinematics as kin

    performer = taught[3]
    down = Rotation.from_euler("zy", [0.0, np.radians(50)])

    def pose(angle, z):
        r = Rotation.from_euler("z", angle) * down
        return (0.55 * np.cos(angle), 0.55 * np.sin(angle), z, *r.as_quat())

    q_a = np.asarray(kin.inverse_kinematics_all(pose(-0.6, 0.33), np.zeros(6))[0].joints)
    q_b = np.asarray(kin.inverse_kinematics_all(pose(0.6, 0.33), q_a)[0].joints)
    q_low = np.asarray(kin.inverse_kinematics_all(pose(0.0, 0.20), 0.5 * (q_a + q_b))[0].joints)
    m = 41
    detour = [q_a + (k / 20) * (q_low - q_a) for k in range(21)] + [q_low + (k / 20) * (q_b - q_low)
                                                                    for k in range(1, 21)]
    replaced = np.array([pose(a, 0.33) for a in np.linspace(-0.6, 0.6, m)])
    before = np.array([kin.forward_kinematics(q)[2] for q in detour])
    assert before.min() < 0.25  # the detour as given sags far below the path

    lifted = performer._keep_height(detour, replaced)
    heights = np.array([kin.forward_kinematics(q)[2] for q in lifted])
    assert len(lifted) == m
    assert heights.min() >= 0.33 - 0.01
    assert np.allclose(lifted[0], q_a) and np.allclose(lifted[-1], q_b)
    assert all(performer.arm.safety.check(tuple(q)) for q in lifted)
    steps = np.abs(np.diff(np.asarray(lifted), axis=0)).max()
    assert steps < performer.flip_threshold  # still a continuous motion


def test_feedback_given_after_the_check_moves_a_re_planned_point_in_the_tool_frame(taught):
    from types import SimpleNamespace

    from scipy.spatial.transform import Rotation

    from teachbot.hardware import kinematics as kin
    from teachbot.execution.performer import Reachability

    performer = taught[3]
    rot = Rotation.from_euler("zy", [0.3, np.radians(50)])
    pose = np.array([0.5, 0.15, 0.30, *rot.as_quat()])
    q_plan = np.asarray(kin.inverse_kinematics_all(pose, np.zeros(6))[0].joints)
    reach = Reachability(ok=True, unreachable_critical=[], replanned=[(0, 0)], joints=q_plan[None, :], flips=0,
                         joint_mode=np.array([True]), checked_poses=pose[None, :].copy())
    saved = performer.path
    try:
        performer.path = SimpleNamespace(positions=pose[None, :3].copy(), quaternions=pose[None, 3:].copy())
        assert np.array_equal(performer._with_feedback(reach, 0), q_plan)  # no feedback: the plan
        # "move more up" in the tool frame: +Z_T by 1 cm, applied as the feedback module does
        performer.path.positions[0] = pose[:3] + rot.apply([0.0, 0.0, 0.01])
        performer.path_changed()  # as the practice stage does after a correction
        q = performer._with_feedback(reach, 0)
        before, after = kin.forward_kinematics(q_plan), kin.forward_kinematics(q)
        moved = Rotation.from_quat(before[3:]).inv().apply(np.subtract(after[:3], before[:3]))
        assert moved == pytest.approx([0.0, 0.0, 0.01], abs=1e-6)
        assert (Rotation.from_quat(before[3:]).inv() * Rotation.from_quat(after[3:])).magnitude() < 1e-6
    finally:
        performer.path = saved
