"""Candidates (eq. 3-2, §5.2.3 μ rules), votes (eqs. 3-3, 3-4), segmentation points (eq. 3-5)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.learning.demonstration import DemoEvent, Demonstration
from teachbot.learning.parameters import LearningParameters
from teachbot.learning.segmentation import (compute_votes, docking_exclusions, segmentation_points, signal_vote)
from teachbot.learning.signals import (Candidate, GripperChanges, MsvMinima, PourCommand, SignalContext,
                                       VocalCues, local_minima, significant_minima)

DOWN = Rotation.from_euler("y", 90, degrees=True).as_quat()  # tool X pointing down


def _demo(positions, gripper=None, events=(), rate=50.0, quat=DOWN):
    positions = np.asarray(positions, dtype=float)
    n = len(positions)
    t = np.arange(n) / rate
    pose = np.hstack([positions, np.tile(quat, (n, 1))])
    g = np.zeros(n, dtype=int) if gripper is None else np.asarray(gripper)
    return Demonstration(rate, tuple(pose[0]), [], t, pose, g, list(events))


def _context(msv_values, params=None):
    n = len(msv_values)
    demo = _demo(np.zeros((n, 3)))
    return SignalContext(demo, demo.positions, demo.quaternions, np.asarray(msv_values, float),
                         params or LearningParameters(msv_valley_ratio=None, msv_min_depth_ratio=1.0))


def test_local_minima_with_plateau():
    assert list(local_minima(np.array([3, 2, 1, 1, 1, 2, 3, 1, 4, 0]))) == [3, 7]


def test_significant_minima_drop_ripples():
    v = np.array([10, 1, 10, 9.5, 9.0, 9.4, 10, 2, 10])
    assert list(significant_minima(v, 2.0)) == [1, 7]
    assert 4 in list(significant_minima(v, 1.0))


def test_msv_candidates_are_minima_below_the_mean_with_mu_rules():
    # mean ≈ 4.45: the local minima 0.5, 4.0, 1.0 and 0.1 all lie below it (eq. 3-2)
    m = np.array([8.0, 0.5, 9.0, 6.0, 4.0, 6.0, 9.0, 1.0, 9.0, 0.3, 0.2, 0.1, 0.2, 9.0])
    cands = MsvMinima().candidates(_context(m))
    mean = m.mean()
    idx = [c.index for c in cands]
    assert idx == [1, 4, 7, 11]
    sigma = min(0.8 * mean, m.std())
    mus = {c.index: c.mu for c in cands}
    # index 1, 7 and 11 are the deepest of their sub-mean valleys, bounded by supra-mean peaks: μ = 1
    assert mus[1] == 1.0 and mus[7] == 1.0 and mus[11] == 1.0
    # index 4 is alone in its shallow valley, between two supra-mean peaks: beside maxima too,
    # although by depth alone it would only get 0.1
    assert mus[4] == 1.0
    assert 4.0 > mean - sigma / 4


def test_msv_depth_rule_for_a_second_minimum_in_one_valley():
    m = np.array([9.0, 0.2, 0.9, 0.5, 0.9, 2.0, 9.0, 9.0])
    cands = {c.index: c.mu for c in MsvMinima().candidates(_context(m))}
    mean = m.mean()
    sigma = min(0.8 * mean, m.std())
    assert cands[1] == 1.0  # deepest of the valley
    expected = 0.7 if 0.5 <= mean - sigma / 2 else (0.3 if 0.5 <= mean - sigma / 4 else 0.1)
    assert cands[3] == expected


def test_msv_valley_above_the_mean_is_a_candidate_not_a_crash():
    # two movements overlap: the MSV dips between them, to 3.0, above the mean but below 0.35 of
    # both peaks (msv_valley_ratio); that minimum lies in no run below the mean. It used to raise
    # KeyError (generated seed 402004, Pour Liquid)
    m = np.array([0.01] * 20 + [2.0, 10.0, 6.0, 3.0, 6.0, 10.0, 2.0] + [0.01] * 20)
    assert m[23] >= m.mean()
    cands = {c.index: c.mu for c in MsvMinima().candidates(_context(m, LearningParameters()))}
    assert 23 in cands
    assert cands[23] == LearningParameters().mu_shallow


def test_gripper_cue_and_pour_candidates():
    g = [0] * 5 + [1] * 5 + [0] * 5
    events = [DemoEvent(0.041, "cue", "next step"), DemoEvent(0.2, "command", "start to pour to right", "pour", "start", "right"),
              DemoEvent(0.25, "command", "stop following me")]
    demo = _demo(np.zeros((15, 3)), g, events)
    ctx = SignalContext(demo, demo.positions, demo.quaternions, np.zeros(15), LearningParameters())
    assert [c.index for c in GripperChanges().candidates(ctx)] == [5, 10]
    assert [c.index for c in VocalCues().candidates(ctx)] == [2]
    assert [c.index for c in PourCommand().candidates(ctx)] == [10]


def test_vote_is_mu_at_the_candidate_and_decays_with_pose_distance_in_its_window():
    x = np.linspace(0.0, 1.0, 11)  # 0.1 m apart
    demo = _demo(np.column_stack([x, 0 * x, 0 * x]))
    ctx = SignalContext(demo, demo.positions, demo.quaternions, np.zeros(11), LearningParameters())
    c = 25.0
    v = signal_vote([Candidate(2, 0.7), Candidate(8, 1.0)], ctx, c)
    assert v[2] == pytest.approx(0.7)
    assert v[3] == pytest.approx(0.7 * np.exp(-c * 0.1 ** 2))
    assert v[4] == pytest.approx(0.7 * np.exp(-c * 0.2 ** 2))
    # the window of candidate 8 starts at the midpoint (5): sample 5 belongs to it
    assert v[5] == pytest.approx(np.exp(-c * 0.3 ** 2))
    assert v[8] == pytest.approx(1.0)


def test_total_vote_is_the_weighted_sum():
    n = 200
    x = np.concatenate([np.linspace(0, 0.3, 100), np.full(100, 0.3)])
    g = [0] * 120 + [1] * 80
    demo = _demo(np.column_stack([x, 0 * x, 0.3 - 0 * x]), g, [DemoEvent(1.0, "cue", "next step")])
    votes = compute_votes(demo)
    total = sum(s.weight * s.vote for s in votes.signals)
    assert np.allclose(votes.total, total)
    weights = {s.kind: s.weight for s in votes.signals}
    assert weights == {"msv": 0.10, "gripper": 0.56, "cue": 0.15, "pour": 0.19}
    assert votes.of("gripper").vote[120] == pytest.approx(1.0)
    assert n == len(votes.total)


def test_docking_exclusion_before_a_grasp_along_the_approach():
    # straight descent along tool X (pointing down) from z = 0.3 to 0.1, then the grasp
    z = np.linspace(0.3, 0.1, 101)
    pos = np.column_stack([0 * z + 0.5, 0 * z, z])
    g = [0] * 101 + [1] * 20
    pos = np.vstack([pos, np.tile(pos[-1], (20, 1))])
    demo = _demo(pos, g)
    mask = docking_exclusions(demo, demo.positions, demo.quaternions, LearningParameters())
    # samples closer than δ_A = 70 mm along the approach before the grasp (index 101) are excluded
    dist = 0.1 - 0.1 + (z - 0.1)
    assert mask[:101].tolist() == (dist < 0.07).tolist()
    assert not mask[101:].any()


def test_docking_exclusion_before_a_release_along_the_normal():
    z = np.linspace(0.3, 0.2, 101)
    pos = np.column_stack([0 * z, 0 * z, z])
    g = [1] * 101 + [0] * 5
    pos = np.vstack([pos, np.tile(pos[-1], (5, 1))])
    demo = _demo(pos, g)
    mask = docking_exclusions(demo, demo.positions, demo.quaternions, LearningParameters())
    assert mask[:101].tolist() == ((z - 0.2) < 0.07 / 3).tolist()


def test_segmentation_points_threshold_and_key_events():
    x = np.concatenate([np.linspace(0, 0.2, 50), np.full(30, 0.2), np.linspace(0.2, 0.5, 50), np.full(30, 0.5)])
    pos = np.column_stack([x, 0 * x, 0.4 + 0 * x])
    g = [0] * 140 + [1] * 20
    demo = _demo(pos, g)
    votes = compute_votes(demo)
    sp = segmentation_points(votes)
    assert 140 in sp.indices  # the gripper change is always a segmentation point
    assert sp.threshold == pytest.approx(0.6 * votes.total.mean())
    for i in sp.indices:
        if i != 140:
            assert votes.total[i] > sp.threshold
    lower = segmentation_points(votes, 0.0)
    assert set(sp.indices) <= set(lower.indices)


def test_stop_pouring_is_not_a_pour_command():
    events = [DemoEvent(0.1, "command", "start to pour to left", "pour", "start", "left"),
              DemoEvent(0.24, "command", "stop pouring", "pour", "stop")]
    demo = _demo(np.zeros((15, 3)), None, events)
    ctx = SignalContext(demo, demo.positions, demo.quaternions, np.zeros(15), LearningParameters())
    assert [c.index for c in PourCommand().candidates(ctx)] == [5]
