"""Boundary refinement, step recordings as extra demonstrations, retiming of Γ_W under limits."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.bench.segmentation import layout_structure
from teachbot.bench.synthetic_demo import generate
from teachbot.hardware.scene import load_scene
from teachbot.learning.demonstration import demonstration_from_dict
from teachbot.learning.generalization import critical_offsets, derivative_window, motion_peaks, retime
from teachbot.learning.learner import Learner
from teachbot.learning.matching import UP, MotionExpectation, task_expectations
from teachbot.learning.parameters import LearningParameters
from teachbot.learning.stepwise import (PrimitiveMotion, StepRecording, StepResult, expectations_with_steps,
                                        sub_task, subtask_range)

from test_learning_learner import accuracy, task


def test_refinement_moves_only_free_boundaries_and_keeps_j_successful():
    tk = layout_structure(["knife", "fork"])
    record = generate(tk, load_scene("workcell"), 3006, cue_rate=0.0)
    demo = demonstration_from_dict(record)
    # the reference's pipeline (the fallback for verbs outside the contract's table) refines its boundaries
    plain = Learner(LearningParameters(refine_boundaries=False, use_phases=False), generalize=False).learn(demo, tk)
    refined = Learner(LearningParameters(use_phases=False), generalize=False).learn(demo, tk)
    assert plain.success and refined.success
    assert "refined boundaries" in refined.final.result.method
    assert accuracy(refined, record) > accuracy(plain, record) + 0.02
    changes = set(demo.t[np.flatnonzero(np.diff(demo.gripper) != 0) + 1])
    ends = lambda r: [s.end for s in r.spans[:-1]]
    # boundaries at hand actions stay where they were
    assert {e for e in ends(plain) if e in changes} == {e for e in ends(refined) if e in changes}
    assert refined.score >= -LearningParameters().kappa[1] / 2
    for skill in refined.skills:
        prim = next(p for p in tk.primitives if p.name == skill.primitive)
        assert ("close" if skill.skill == "close hand" else "open") in prim.hand_actions


def test_docking_subtask_after_an_approach_to_the_same_object_is_fine():
    tk = layout_structure(["knife"])
    ex = task_expectations(tk.primitives)
    names = [p.name for p in tk.primitives]
    assert ex[names.index("grasp knife")].scale == "fine"
    assert ex[names.index("place knife onto placemat")].scale == "fine"  # after "move knife down to placemat"
    pour = task("pour_liquid")
    assert task_expectations(pour.primitives)[2].scale is None  # "place bottle onto table" after "move … to cup"


def test_step_motion_fills_what_the_words_leave_open():
    ex = [MotionExpectation(), MotionExpectation(direction=UP)]
    motions = [PrimitiveMotion(0, np.array([0.0, 0.3, 0.0]), 0.32, 4.0, 1.2, 0.5),
               PrimitiveMotion(1, np.array([0.3, 0.0, 0.0]), 0.31, 3.0, 6.0, 0.5)]
    out = expectations_with_steps(ex, [StepResult(None, 0, 1, None, motions)])
    assert out[0].direction == pytest.approx((0.0, 1.0, 0.0)) and out[0].scale == "fine"
    assert out[1].direction == UP and out[1].scale == "gross"  # the words' direction is kept
    wiggly = [PrimitiveMotion(0, np.array([0.0, 0.05, 0.0]), 0.3, 4.0, 3.0, 1.0)]
    assert expectations_with_steps(ex, [StepResult(None, 0, 0, None, wiggly)])[0] == ex[0]


def test_step_recordings_are_extra_demonstrations_and_a_coarse_hypothesis():
    tk = task("lay_out_table")
    scene = load_scene("lay_out_table_demo")
    record = generate(tk, scene, 9)
    first, last = subtask_range(tk, "lay out knife")
    assert (first, last) == (0, 4)
    step = demonstration_from_dict(generate(sub_task(tk, first, last, "lay out knife"), scene, 21))
    demo = demonstration_from_dict(record)
    steps = [StepRecording("lay out knife", step)]
    result = Learner().learn(demo, tk, steps=steps)
    assert result.success and accuracy(result, record) > 0.9
    assert len(result.steps) == 1 and result.steps[0].success
    assert [m.primitive for m in result.steps[0].motions] == [0, 1, 2, 3, 4]
    assert sum(m.path_fraction for m in result.steps[0].motions) == pytest.approx(1.0)
    # the step's docking is one more demonstration of the docking poses of its subtasks
    own = critical_offsets(result)
    theirs = critical_offsets(result.steps[0].result, result.steps[0].first)
    grasp = next(d for d in result.generalization.docking if d.kind == "grasp")
    assert grasp.demonstrations == 2
    key = (tk.primitives.index(next(p for p in tk.primitives if p.name == "grasp knife")), "close")
    expected = np.mean(own[key] + theirs[key], axis=0)
    rot = Rotation.from_quat(grasp.engaged[3:])
    assert rot.inv().apply(np.subtract(grasp.docking[:3], grasp.engaged[:3])) == pytest.approx(expected, abs=1e-9)
    assert expected[1] == pytest.approx(0.0, abs=1e-12)  # only X_E and Z_E translations (Fig 3-4)
    fork = next(d for d in reversed(result.generalization.docking) if d.kind == "grasp")
    assert fork.demonstrations == 1  # no step recording of the fork
    c2f = Learner(optimizer="coarse-to-fine", generalize=False).learn(demo, tk, steps=steps)
    dp = Learner(generalize=False).learn(demo, tk, steps=steps)
    assert c2f.attempts[0].result.hypotheses >= 2  # hand actions + the step's boundaries
    assert c2f.score == pytest.approx(dp.score)
    with pytest.raises(ValueError):
        Learner().learn(demo, tk, steps=[StepRecording("juggle knife", step)])


def test_retiming_honours_limits_locally_and_keeps_the_poses():
    params = LearningParameters()
    t = np.arange(0.0, 20.0, 0.02)
    s = np.clip((t - 2.0) / 1.0, 0.0, 1.0)  # a fast one-second move (about 1.9 m/s peak) …
    slow = np.clip((t - 8.0) / 10.0, 0.0, 1.0)  # … then a slow ten-second one
    mj = lambda u: u ** 3 * (10 - 15 * u + 6 * u * u)
    pos = np.column_stack([mj(s), 0.3 * mj(slow), np.zeros_like(t)])
    w = derivative_window(t)
    assert motion_peaks(t, pos, w).speed > params.max_speed_m_s
    new = retime(t, pos, params)
    peaks = motion_peaks(new, pos, w)
    assert peaks.speed <= params.max_speed_m_s * (1 + 1e-9)
    assert peaks.acceleration <= params.max_acceleration_m_s2 * (1 + 1e-9)
    assert peaks.jerk <= params.max_jerk_m_s3 * (1 + 1e-9)
    assert np.all(np.diff(new) > 0) and new[0] == t[0]
    # the slow part keeps the demonstration's timing; a uniform slow-down would stretch it too
    tail = t > 12.0
    assert np.diff(new[tail]) == pytest.approx(np.diff(t[tail]))
    uniform = max(motion_peaks(t, pos, w).speed / params.max_speed_m_s,
                  np.sqrt(motion_peaks(t, pos, w).acceleration / params.max_acceleration_m_s2),
                  np.cbrt(motion_peaks(t, pos, w).jerk / params.max_jerk_m_s3))
    assert new[-1] - new[0] < 0.6 * uniform * (t[-1] - t[0])


def test_generalized_trajectory_within_limits_with_straight_critical_episodes():
    tk = task("lay_out_table")
    demo = demonstration_from_dict(generate(tk, load_scene("lay_out_table_setup_2"), 13))
    result = Learner().learn(demo, tk)
    g = result.generalization
    p = LearningParameters()
    peaks = g.peaks()
    assert peaks.speed <= p.max_speed_m_s * (1 + 1e-9)
    assert peaks.acceleration <= p.max_acceleration_m_s2 * (1 + 1e-9)
    assert peaks.jerk <= p.max_jerk_m_s3 * (1 + 1e-9)
    assert len(g.t) == demo.n and np.all(np.diff(g.t) > 0) and g.time_scale >= 1.0
    for (b, h), dock in zip(g.critical, g.docking):
        seg = g.positions[b:h + 1]
        line = seg[-1] - seg[0]
        off = np.cross(seg - seg[0], line / np.linalg.norm(line))
        assert np.abs(off).max() < 1e-9
        length = np.linalg.norm(np.array(dock.engaged[:3]) - np.array(dock.docking[:3]))
        assert np.sum(np.linalg.norm(np.diff(seg, axis=0), axis=1)) == pytest.approx(length, rel=1e-6)
