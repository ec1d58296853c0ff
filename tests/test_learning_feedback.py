"""Practice feedback (§3.3.5): tool-frame corrections, growing steps, refinement of the stored task."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.bench.synthetic_demo import generate
from teachbot.tasks import load_task
from teachbot.hardware.scene import load_scene
from teachbot.learning.adaptation import adapt
from teachbot.learning.demonstration import demonstration_from_dict
from teachbot.learning.feedback import (
    FeedbackPolicy,
    FeedbackSteps,
    fade_in,
    offset_poses,
    path_weights,
    refine_learned,
    source_weights,
    tool_offset,
)
from teachbot.learning.learner import Learner
from teachbot.learning.storage import from_arrays, learned_task_from_result, to_arrays


@pytest.fixture(scope="module")
def learned():
    tk = load_task("pour_liquid")
    demo = demonstration_from_dict(generate(tk, load_scene("pour_liquid_demo"), 3))
    result = Learner().learn(demo, tk)
    assert result.success
    return result


def demo_objects(result):
    return {o.name: tuple(o.pose) for o in result.demo.objects if o.name}


def start_pose(result):
    g = result.generalization
    return tuple(np.concatenate([g.positions[0], g.quaternions[0]]))


# ---------------------------------------------------------------- directions in the tool frame

@pytest.mark.parametrize("motion,direction,axis,sign,rotational", [
    ("move", "forward", 0, 1, False), ("move", "backward", 0, -1, False),
    ("move", "left", 1, 1, False), ("move", "right", 1, -1, False),
    ("move", "up", 2, 1, False), ("move", "down", 2, -1, False),
    ("roll", "right", 0, 1, True), ("roll", "left", 0, -1, True),
    ("turn", "down", 1, 1, True), ("turn", "up", 1, -1, True),
    ("tilt", "down", 1, 1, True),
    ("turn", "left", 2, 1, True), ("turn", "right", 2, -1, True),
])
def test_each_feedback_has_its_axis_and_sign(motion, direction, axis, sign, rotational):
    dp, rv = tool_offset(motion, direction, 0.01)
    moved, other = (rv, dp) if rotational else (dp, rv)
    expected = np.zeros(3)
    expected[axis] = sign * 0.01
    assert np.allclose(moved, expected)
    assert np.allclose(other, 0.0)


def test_unknown_feedback_is_refused():
    with pytest.raises(ValueError):
        tool_offset("roll", "up", 0.01)


def test_offset_is_in_the_tool_frame():
    """"move more right" moves along the tool's −Y, wherever the tool points."""
    tool = Rotation.from_euler("zyx", [30, 70, -20], degrees=True)
    pos = np.array([[0.5, 0.1, 0.3]])
    quat = tool.as_quat()[None, :].copy()
    dp, rv = tool_offset("move", "right", 0.02)
    offset_poses(pos, quat, np.array([1.0]), dp, rv)
    assert np.allclose(pos[0] - [0.5, 0.1, 0.3], tool.apply([0, -0.02, 0]))
    assert np.allclose(Rotation.from_quat(quat[0]).as_matrix(), tool.as_matrix())
    # a turn changes the orientation about the tool's own Z and keeps the position
    dp, rv = tool_offset("turn", "left", np.radians(10))
    offset_poses(pos, quat, np.array([1.0]), dp, rv)
    relative = tool.inv() * Rotation.from_quat(quat[0])
    assert np.allclose(relative.as_rotvec(), [0, 0, np.radians(10)])


def test_repeated_corrections_grow_and_a_new_one_starts_small():
    policy = FeedbackPolicy(FeedbackSteps(translation_m=0.005, growth=1.5, repeat_window_s=4.0,
                                          max_translation_m=0.012))
    steps = [policy.correction("move", "right", t).step for t in (0.0, 1.0, 2.0, 3.0)]
    assert steps[0] == pytest.approx(0.005)
    assert steps[1] == pytest.approx(0.0075)
    assert steps[2] == pytest.approx(0.01125)
    assert steps[3] == pytest.approx(0.012)  # capped
    assert policy.correction("move", "left", 3.5).step == pytest.approx(0.005)  # the opposite: honoured, small
    assert policy.correction("move", "left", 20.0).step == pytest.approx(0.005)  # too late to count as a repeat
    # the opposite correction still moves the opposite way
    assert policy.correction("move", "right", 21.0).translation[1] < 0 < policy.correction("move", "left", 40).translation[1]


# ---------------------------------------------------------------- where a correction applies

def test_weights_cover_up_to_the_engagement_then_fade_with_lambda2(learned):
    path = adapt(learned.generalization, demo_objects(learned), start_pose(learned), names=[
        o.name for o in learned.demo.objects], engagement_samples=[g.index for g in learned.engagements
                                                                     if g.object_index is not None])
    h0, h1 = path.engagements[0], path.engagements[1]
    at = h0 // 2
    w = path_weights(path.engagements, path.segment, path.lambda2, at)
    assert np.all(w[:at] == 0)
    assert np.all(w[at:h0 + 1] == 1)
    assert np.allclose(w[h0 + 1:h1], np.clip(path.lambda2[h0 + 1:h1], 0, 1))
    assert w[h0 + 1] > 0.9 and w[h1 - 1] == pytest.approx(0.0)
    assert w[h1] == pytest.approx(0.0)
    assert np.all(w[h1 + 1:] == 0)
    # continuity of the refined path: no jump bigger than a step's share anywhere after ``at``
    pos = path.positions.copy()
    quat = path.quaternions.copy()
    offset_poses(pos, quat, w, [0, -0.02, 0], [0, 0, 0])
    before = np.linalg.norm(np.diff(path.positions[at:], axis=0), axis=1).max()
    after = np.linalg.norm(np.diff(pos[at:], axis=0), axis=1).max()
    assert after < before + 0.005


def test_fade_in_rises_smoothly_before_the_correction():
    t = np.arange(100) * 0.02
    w = np.zeros(100)
    w[50:] = 1.0
    out = fade_in(w, t, 50, 0.4)
    assert out[50] == 1.0 and out[29] == 0.0
    assert np.all(np.diff(out[29:51]) >= 0)
    assert 0 < out[40] < 1


# ---------------------------------------------------------------- the stored task

def test_learned_task_round_trips_through_arrays(learned):
    task = learned_task_from_result(learned)
    array, meta = to_arrays(task)
    back = from_arrays(array, meta)
    assert np.allclose(back.generalization.positions, task.generalization.positions)
    assert [f.frame for f in back.generalization.oriented_frames] == [f.frame for f in task.generalization.oriented_frames]
    assert back.skills == task.skills and back.primitives == task.primitives
    assert back.engaged_objects() == ["bottle", "cup", "table"]
    pour = next(s for s in back.skills if s.kind == "pour")
    assert pour.direction == "left"  # as the generated teacher said: "start to pour to left"
    assert pour.hold_s > 0 and pour.resume_index > pour.index
    # the adapted path is the same from either
    objects, start = demo_objects(learned), start_pose(learned)
    a = adapt(task.generalization, objects, start, names=task.object_names, engagement_samples=task.engagement_samples)
    b = adapt(back.generalization, objects, start, names=back.object_names, engagement_samples=back.engagement_samples)
    assert np.allclose(a.positions, b.positions)


def test_damaged_arrays_are_a_clear_error(learned):
    from teachbot.errors import TeachbotError

    array, meta = to_arrays(learned_task_from_result(learned))
    with pytest.raises(TeachbotError):
        from_arrays(array[:, :20], meta)
    with pytest.raises(TeachbotError):
        from_arrays(array, {**meta, "format": "something-else/9"})


def test_refined_knowledge_moves_the_next_run_in_every_frame(learned):
    """A correction before the grasp moves the next run's grasp pose relative to the bottle, in a new setup too."""
    task = learned_task_from_result(learned)
    g = task.generalization
    objects, start = demo_objects(learned), start_pose(learned)
    kw = dict(names=task.object_names, engagement_samples=task.engagement_samples)
    before_demo = adapt(g, objects, start, **kw)
    moved = dict(objects)
    bottle = np.asarray(objects["bottle"], dtype=float)
    moved["bottle"] = tuple(np.concatenate([bottle[:3] + [-0.03, 0.06, 0.0],
                                            (Rotation.from_euler("z", 20, degrees=True)
                                             * Rotation.from_quat(bottle[3:])).as_quat()]))
    before_new = adapt(g, moved, start, **kw)
    h0 = before_demo.engagements[0]
    w = fade_in(source_weights(path_weights(before_demo.engagements, before_demo.segment, before_demo.lambda2,
                                            h0 - 20), before_demo.source if hasattr(before_demo, "source")
                               else np.arange(before_demo.n), task.n), g.t, h0 - 20, 0.4)
    correction = FeedbackPolicy().correction("move", "right", 0.0)
    refine_learned(task, w, correction)
    assert task.refinements == 1
    after_demo = adapt(task.generalization, objects, start, **kw)
    after_new = adapt(task.generalization, moved, start, **kw)
    for before, after, setup in ((before_demo, after_demo, objects), (before_new, after_new, moved)):
        r_bottle = Rotation.from_quat(np.asarray(setup["bottle"])[3:])
        tool = Rotation.from_quat(before.quaternions[h0])
        shift = after.positions[h0] - before.positions[h0]
        assert np.allclose(shift, tool.apply([0, -0.005, 0]), atol=2e-4)  # 5 mm to the tool's right
        # relative to the bottle the shift is the same in both setups
        rel = r_bottle.inv().apply(shift)
        if setup is objects:
            rel_demo = rel
    assert np.allclose(rel, rel_demo, atol=3e-4)
    # far from the correction nothing moved
    end = before_demo.engagements[1]
    assert np.allclose(after_demo.positions[end:], before_demo.positions[end:], atol=1e-9)


def test_speed_refinement_scales_the_taught_speeds_over_the_weighted_stretch(learned):
    task = learned_task_from_result(learned)
    w = np.zeros(task.n)
    w[100:200] = 1.0
    refine_learned(task, w, None, speed_factor=1.25)
    assert np.allclose(task.speed_factor[100:200], 1.25)
    assert np.allclose(task.speed_factor[:100], 1.0) and np.allclose(task.speed_factor[200:], 1.0)
