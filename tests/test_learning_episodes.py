"""P(E) and false-episode elimination (eq. 3-6)."""

import numpy as np
import pytest

from teachbot.learning.demonstration import Demonstration
from teachbot.learning.episodes import (KeyEvent, build_episodes, eliminate_false_episodes, key_events,
                                        validity)
from teachbot.learning.segmentation import compute_votes


def test_validity_factors():
    lengths = np.array([0.30, 0.30, 0.002, 0.002])
    durations = np.array([4.0, 4.0, 0.2, 0.2])
    disp = np.array([[0.3, 0, 0], [0.2, 0.2, 0.1], [0.001, 0.001, 0], [0.001, 0.001, 0]])
    angles = np.zeros(4)
    key = np.array([False, False, False, True])
    p = validity(lengths, durations, disp, angles, key, mean_speed=0.05, eta=0.0049)
    assert p[0] > p[1] > p[2]  # a clear straight move beats a diagonal one, both beat a twitch
    assert p[2] < 0.05
    assert p[3] == pytest.approx(1.0)  # a key event makes the episode valid


def _demo_with_twitch():
    """Two moves separated by a still spell with a tiny twitch in it."""
    rate = 50.0
    seg = lambda a, b, n: np.linspace(a, b, n, endpoint=False)
    x = np.concatenate([seg(0, 0.3, 100), np.full(50, 0.3), seg(0.3, 0.302, 10), np.full(50, 0.302),
                        seg(0.302, 0.6, 100), [0.6]])
    n = len(x)
    pose = np.column_stack([x, 0 * x, 0.3 + 0 * x, np.zeros((n, 3)), np.ones(n)])
    g = np.zeros(n, dtype=int)
    return Demonstration(rate, tuple(pose[0]), [], np.arange(n) / rate, pose, g, [])


def test_elimination_merges_the_twitch_and_keeps_the_moves():
    demo = _demo_with_twitch()
    votes = compute_votes(demo)
    points = [100, 150, 160, 210]
    res = eliminate_false_episodes(votes, points, [], 0.3)
    assert len(res.points) < len(points)
    assert set(res.removed) | set(res.points) == set(points)
    eps = build_episodes(votes, res.points, [])
    assert any(e.path_length > 0.25 for e in eps)
    # each remaining episode is valid by the rule
    lengths = np.array([e.path_length for e in eps])
    assert lengths.min() > 0.001


def test_merge_direction_follows_the_stronger_boundary_vote():
    """§3.3.1.2: E_k joins E_{k-1} (T_{k-1} dropped) if v(T_{k-1}) > v(T_k), else E_{k+1}."""
    demo = _demo_with_twitch()
    votes = compute_votes(demo)
    votes.total[:] = 0.1
    votes.total[150] = 0.9
    res = eliminate_false_episodes(votes, [150, 160], [], 0.3)
    assert res.removed == [150] and res.points == [160]
    votes.total[150], votes.total[160] = 0.1, 0.9
    res = eliminate_false_episodes(votes, [150, 160], [], 0.3)
    assert res.removed == [160] and res.points == [150]


def test_key_event_boundaries_are_never_dropped():
    demo = _demo_with_twitch()
    demo.gripper[150:] = 1
    votes = compute_votes(demo)
    events = key_events(votes)
    assert events == [KeyEvent(150, "close")]
    res = eliminate_false_episodes(votes, [100, 150, 160, 210], events, 0.3)
    assert 150 in res.points
    eps = build_episodes(votes, res.points, events)
    closing = [e for e in eps if "close" in e.events]
    assert len(closing) == 1 and closing[0].end == 150  # the grasp ends with the hand closing
