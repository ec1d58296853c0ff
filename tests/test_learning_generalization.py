"""Generalization invariants (§3.3.3): docking, straight critical episodes, frames, blending, structure."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.bench.synthetic_demo import generate
from teachbot.hardware.scene import load_scene
from teachbot.learning.demonstration import demonstration_from_dict
from teachbot.learning.generalization import (blending_indices, blending_weights, docking_pose_for_grasp,
                                              docking_pose_for_release, express_in)
from teachbot.learning.learner import Learner

from test_learning_learner import task


@pytest.fixture(scope="module")
def learned():
    tk = task("lay_out_table")
    demo = demonstration_from_dict(generate(tk, load_scene("lay_out_table_demo"), 5))
    result = Learner().learn(demo, tk)
    assert result.success
    return result


def test_grasp_docking_keeps_only_approach_and_tool_z_translations():
    grasp = np.array([0.5, 0.1, 0.2])
    grasp_rot = Rotation.from_euler("zy", [30, 70], degrees=True)
    guess = grasp + grasp_rot.apply([-0.09, 0.02, 0.01])
    guess_rot = grasp_rot * Rotation.from_euler("x", 2, degrees=True)
    p, r, kept = docking_pose_for_grasp(guess, guess_rot, grasp, grasp_rot, np.radians(5))
    rel = grasp_rot.inv().apply(p - grasp)
    assert rel == pytest.approx([-0.09, 0.0, 0.01])
    assert not kept and (r * grasp_rot.inv()).magnitude() == pytest.approx(0.0, abs=1e-9)
    _, r2, kept2 = docking_pose_for_grasp(guess, grasp_rot * Rotation.from_euler("x", 20, degrees=True), grasp,
                                          grasp_rot, np.radians(5))
    assert kept2 and np.degrees((r2 * grasp_rot.inv()).magnitude()) == pytest.approx(20)


def test_release_docking_is_along_the_surface_normal():
    release = np.array([0.5, -0.3, 0.2])
    p, r, _ = docking_pose_for_release(release + [0.02, -0.01, 0.05], Rotation.identity(), release,
                                       Rotation.identity(), np.radians(5))
    assert p == pytest.approx(release + [0, 0, 0.05])


def test_critical_episodes_are_straight_and_keep_their_samples(learned):
    g = learned.generalization
    assert len(g.critical) == 4  # two grasps, two releases
    for (b, h), dock in zip(g.critical, g.docking):
        seg = g.positions[b:h + 1]
        assert len(seg) == h - b + 1  # the demonstration's sample count
        direction = seg[-1] - seg[0]
        off_line = np.cross(seg - seg[0], direction / np.linalg.norm(direction))
        assert np.abs(off_line).max() < 1e-9
        assert seg[0] == pytest.approx(np.array(dock.docking[:3]))
        assert seg[-1] == pytest.approx(np.array(dock.engaged[:3]))
        # the hand acts where it acted in the demonstration
        assert seg[-1] == pytest.approx(learned.votes.context.positions[h])
        if not dock.rotation_kept:
            q = g.quaternions[b:h + 1]
            assert np.allclose(np.abs(q @ q[-1]), 1.0)


def test_generalized_trajectory_has_the_demonstration_samples(learned):
    g = learned.generalization
    assert g.positions.shape == learned.demo.positions.shape
    assert np.all(np.diff(g.t) > 0) and g.time_scale >= 1.0
    assert np.allclose(np.linalg.norm(g.quaternions, axis=1), 1.0)


def test_frames_round_trip(learned):
    g = learned.generalization
    assert len(g.object_frames) == 4 and len(g.oriented_frames) == 4
    for f in g.object_frames + g.oriented_frames:
        pos, quat = f.to_world()
        assert np.allclose(pos, g.positions, atol=1e-9)
        assert np.allclose(np.abs(np.sum(quat * g.quaternions, axis=1)), 1.0, atol=1e-9)
    # object-oriented frames: Z vertical, X pointing horizontally at the object
    first = g.oriented_frames[0]
    frot = Rotation.from_quat(first.frame[3:])
    assert frot.apply([0, 0, 1]) == pytest.approx([0, 0, 1])
    obj = learned.demo.objects[first.object_index].position
    toward = obj[:2] - np.asarray(first.frame[:2])
    assert np.dot(frot.apply([1, 0, 0])[:2], toward / np.linalg.norm(toward)) == pytest.approx(1.0)
    assert first.frame[:2] == pytest.approx(g.positions[0][:2])
    second = g.oriented_frames[1]
    assert second.frame[:3] == pytest.approx(learned.demo.objects[first.object_index].position)


def test_express_in_a_known_frame():
    frame = (1.0, 0.0, 0.0, *Rotation.from_euler("z", 90, degrees=True).as_quat())
    p, q = express_in(frame, np.array([[1.0, 1.0, 0.0]]), np.array([[0, 0, 0, 1.0]]))
    assert p[0] == pytest.approx([1.0, 0.0, 0.0])
    assert np.degrees(Rotation.from_quat(q[0]).as_euler("xyz")[2]) == pytest.approx(-90)


def test_blending_indices_and_weights_follow_eqs_3_17_and_3_21():
    d = np.linspace(0.0, 10.0, 101)  # 0.1 per sample
    idx = blending_indices(d, [(50, 60), (90, 95)], 0.4, 0.25)
    first, second = idx
    assert (first.previous, first.b, first.h) == (0, 50, 60)
    assert first.p == 20 and first.q == 13  # 40 % and 25 % of the distance to b
    assert second.previous == 60 and second.p == 72 and second.q == 68
    w = blending_weights(d, idx, approach_hold_m=0.0)  # the reference's equations alone
    assert np.all((w.lambda1 >= 0) & (w.lambda1 <= 1)) and np.all((w.lambda2 >= 0) & (w.lambda2 <= 1))
    assert np.all(w.lambda1[:21] == 0) and np.all(w.lambda1[50:61] == 1)
    assert np.all(np.diff(w.lambda1[20:50]) >= 0)
    assert w.lambda2[0] == 1 and np.all(w.lambda2[14:60] == 0)
    assert w.lambda2[60] == 1 and w.lambda2[61] > 0.9 and np.all(w.lambda2[69:96] == 0)
    f = (d[35] - d[20]) / (d[49] - d[20])
    assert w.lambda1[35] == pytest.approx(6 * f ** 5 - 15 * f ** 4 + 10 * f ** 3)


def test_learned_blending_indices_are_ordered(learned):
    for ix in learned.generalization.indices:
        assert ix.previous < ix.q <= ix.p < ix.b <= ix.h
    lam1 = learned.generalization.blending.lambda1
    for b, h in learned.generalization.critical:
        assert np.all(lam1[b:h + 1] == 1.0)


def test_task_structure_relationships_and_conditions(learned):
    s = learned.structure
    assert s.relationships["lay out table"] == "any_order"
    assert s.relationships["lay out knife"] == "sequential"
    assert s.relationships["pick up knife"] == "sequential"
    by = {k.name: k for k in s.primitives}
    assert by["approach knife"].pre.gripper == "open"
    assert by["grasp knife"].until.gripper == "closed" and by["grasp knife"].until.holding == "knife"
    assert by["move up knife"].pre.holding == "knife"
    assert by["place knife onto placemat"].until.gripper == "open"
    assert [k.skill for k in by["grasp knife"].skills] == ["close hand"]
    assert by["grasp knife"].skills[0].progress == pytest.approx(1.0)


def test_pour_liquid_is_sequential():
    tk = task("pour_liquid")
    result = Learner().learn(demonstration_from_dict(generate(tk, load_scene("pour_liquid_demo"), 3)), tk)
    assert result.structure.relationships == {"pour liquid": "sequential"}
    move = next(k for k in result.structure.primitives if k.name == "move this bottle to cup")
    assert [k.skill for k in move.skills] == ["pour"] and 0.0 < move.skills[0].progress < 1.0


def test_lambda2_holds_at_one_over_the_first_part_of_each_departure():
    d = np.linspace(0.0, 10.0, 101)  # 0.1 per sample
    idx = blending_indices(d, [(50, 60), (90, 95)], 0.4, 0.25)
    second = idx[1]  # departs at 60, q at 68 (0.8 of distance)
    held = blending_weights(d, idx, departure_hold_m=0.3)
    plain = blending_weights(d, idx, departure_hold_m=0.0)
    assert np.all(held.lambda2[60:64] == 1.0)  # the first 0.3 of the departure
    assert plain.lambda2[62] < 1.0
    assert np.all(np.diff(held.lambda2[63:second.q + 1]) <= 0) and held.lambda2[second.q + 1] == 0
    # the fade over the rest of the way to q_k is eq. 3-21's quintic, rescaled
    f = (d[66] - d[60] - 0.3) / (d[second.q] - d[60] - 0.3)
    assert held.lambda2[66] == pytest.approx(1 - (6 * f ** 5 - 15 * f ** 4 + 10 * f ** 3))
    # the start is no departure: λ2 fades from the first sample as before
    assert np.array_equal(held.lambda2[:14], plain.lambda2[:14])
    # a hold never eats more than half the way to q_k
    long_hold = blending_weights(d, idx, departure_hold_m=5.0)
    assert long_hold.lambda2[65] < 1.0 and long_hold.lambda2[64] == 1.0


def test_lambda1_reaches_one_before_the_last_part_of_each_approach():
    d = np.linspace(0.0, 10.0, 101)  # 0.1 per sample
    idx = blending_indices(d, [(50, 60), (90, 95)], 0.4, 0.25)
    first = idx[0]  # p at 20, b at 50: 2.9 from p to b - 1
    held = blending_weights(d, idx, approach_hold_m=0.9)
    plain = blending_weights(d, idx, approach_hold_m=0.0)
    assert np.all(held.lambda1[40:50] == 1.0)  # the last 0.9 before b - 1 = 49 keeps to the object
    assert plain.lambda1[45] < 1.0 and held.lambda1[39] < 1.0
    assert np.all(held.lambda1[:first.p + 1] == 0) and np.all(np.diff(held.lambda1[20:41]) >= 0)
    f = (d[30] - d[20]) / (d[49] - d[20] - 0.9)  # eq. 3-17's quintic over the shorter way
    assert held.lambda1[30] == pytest.approx(6 * f ** 5 - 15 * f ** 4 + 10 * f ** 3)
    assert held.lambda1[30] > plain.lambda1[30]
    # a hold never takes more than half the way from p_k
    long_hold = blending_weights(d, idx, approach_hold_m=5.0)
    assert long_hold.lambda1[34] < 1.0 and long_hold.lambda1[35] == 1.0
