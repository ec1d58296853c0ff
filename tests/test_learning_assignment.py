"""Objective J (eqs. 3-8 … 3-12), the three optimizers (eq. 3-8a, Table 3-1) and P(S|E)."""


import numpy as np
import pytest

from teachbot.learning.episodes import Episode
from teachbot.learning.matching import MOTION_TABLE, EpisodeScene, MotionExpectation, expectation_for, match_probability
from teachbot.learning.objective import AssignmentProblem, evaluate, psi
from teachbot.learning.optimizers import (SearchTooLarge, brute_force, coarse_to_fine, dynamic_program,
                                          hand_action_anchors)
from teachbot.learning.task import PrimitiveSubtask, Slots


def _problem(n=5, m=3, seed=0, kappa=(10000.0, 100.0, 1.0, 5.0)):
    rng = np.random.default_rng(seed)
    hands = [("close",) if i == 1 else ("open",) if i == 3 else () for i in range(n)]
    return AssignmentProblem(joint=rng.random((n, m)), hands=hands,
                             required=[("close",), (), ("open",)][:m] + [()] * max(0, m - 3),
                             cue_after=np.array([0, 1, 0, 0, 0][:n] + [0] * max(0, n - 5)),
                             named=np.zeros((n, m), dtype=int), kappa=kappa)


def test_j_terms_by_hand():
    joint = np.array([[0.9, 0.1, 0.0], [0.2, 0.8, 0.1], [0.1, 0.3, 0.7]])
    p = AssignmentProblem(joint=joint, hands=[(), ("close",), ()], required=[(), ("close",), ("open",)],
                          cue_after=np.array([1, 0, 0]), named=np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0]]))
    t = evaluate(p, [0, 1, 2])
    # match 0.9 + 0.8 + 0.7; Ω 0; Ψ: S3 wants open, none happened → 1; Φ: cue after E1 separates S1|S2 → 1; H 1
    assert t.match == pytest.approx(2.4)
    assert (t.omega, t.psi, t.phi, t.eta_h) == (0, 1, 1, 1)
    assert t.total == pytest.approx(2.4 - 100 + 1 + 5)
    t2 = evaluate(p, [0, 0, 1])
    assert t2.omega == 1 and t2.phi == 0
    # S2 gets E3 without the close, S3 gets nothing although it needs open: Ψ = 2; the knife (E2) sits in S1: H = 0
    assert t2.psi == 2 and t2.eta_h == 0
    assert t2.total == pytest.approx(0.9 + 0.2 + 0.3 - 10000 - 200)
    with pytest.raises(ValueError):
        evaluate(p, [1, 0, 2])  # the order constraint of eq. 3-8a


def test_psi_counts_introduced_actions():
    from collections import Counter

    assert psi((), Counter()) == 0
    assert psi(("close",), Counter(close=1)) == 0
    assert psi(("close", "open"), Counter(close=1)) == 1
    assert psi(("close", "close"), Counter(close=1)) == 1


@pytest.mark.parametrize("seed", range(40))
def test_dynamic_program_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 8)), int(rng.integers(1, 5))
    hands = [tuple(rng.choice(["close", "open"], size=int(rng.integers(1, 3)))) if rng.random() < 0.4 else ()
             for _ in range(n)]
    required = [tuple(rng.choice(["close", "open"], size=1)) if rng.random() < 0.4 else () for _ in range(m)]
    p = AssignmentProblem(joint=rng.random((n, m)), hands=hands, required=required,
                          cue_after=(rng.random(n) < 0.4).astype(int),
                          named=(rng.random((n, m)) < 0.2).astype(int))
    b, d = brute_force(p), dynamic_program(p)
    assert d.score == pytest.approx(b.score)
    assert evaluate(p, d.assignment).total == pytest.approx(d.score)


@pytest.mark.parametrize("seed", range(20))
def test_coarse_to_fine_equals_brute_force_when_hand_actions_anchor(seed):
    """Pick-and-place shaped problems: observed hand actions match the introduced ones."""
    rng = np.random.default_rng(100 + seed)
    m = 5  # approach, grasp (close), move, place (open), retreat
    n = int(rng.integers(5, 9))
    close_at = int(rng.integers(1, n - 3))
    open_at = int(rng.integers(close_at + 2, n - 1))
    hands = [("close",) if i == close_at else ("open",) if i == open_at else () for i in range(n)]
    p = AssignmentProblem(joint=rng.random((n, m)), hands=hands, required=[(), ("close",), (), ("open",), ()],
                          cue_after=(rng.random(n) < 0.3).astype(int), named=np.zeros((n, m), dtype=int))
    b, c, d = brute_force(p), coarse_to_fine(p), dynamic_program(p)
    assert c.score == pytest.approx(b.score)
    assert d.score == pytest.approx(b.score)


def test_hand_action_anchors_pair_in_order():
    p = _problem()
    assert hand_action_anchors(p) == [[(1, 0), (3, 2)]]


def test_coarse_to_fine_refuses_huge_groups():
    n, m = 40, 12
    p = AssignmentProblem(joint=np.ones((n, m)), hands=[()] * n, required=[()] * m,
                          cue_after=np.zeros(n, dtype=int), named=np.zeros((n, m), dtype=int))
    with pytest.raises(SearchTooLarge):
        coarse_to_fine(p, limit=1000)


def test_dynamic_program_handles_fifty_primitives_and_two_hundred_episodes():
    rng = np.random.default_rng(7)
    n, m = 200, 50
    required = [("close",) if j % 5 == 1 else ("open",) if j % 5 == 3 else () for j in range(m)]
    # every primitive's episodes: 4 each, the hand action in the last one
    hands = []
    truth = []
    for j in range(m):
        for k in range(4):
            hands.append(required[j] if k == 3 else ())
            truth.append(j)
    joint = rng.random((n, m)) * 0.3
    joint[np.arange(n), truth] += 0.7
    p = AssignmentProblem(joint=joint, hands=hands, required=required, cue_after=np.zeros(n, dtype=int),
                          named=np.zeros((n, m), dtype=int))
    d = dynamic_program(p)
    assert list(d.assignment) == truth
    assert d.terms.omega == 0 and d.terms.psi == 0
    c = coarse_to_fine(p)
    assert c.score == pytest.approx(d.score)


def _episode(dp, holding=0.0, events=(), length=None):
    dp = np.asarray(dp, dtype=float)
    return Episode(0, 1, 0.0, 1.0, dp, float(np.linalg.norm(dp)) if length is None else length, 0.0,
                   tuple(events), holding)


def _scene(hands, objects):
    return EpisodeScene({k: np.asarray(v, dtype=float) for k, v in objects.items()}, 0.2,
                        np.asarray(hands, dtype=float))


def test_move_up_prefers_an_upward_episode():
    prim = PrimitiveSubtask("move up knife", Slots("move", "up", None, "knife"))
    exp = expectation_for(prim)
    scene = _scene([[0.5, 0, 0.2], [0.5, 0, 0.4]], {"knife": [0.5, 0, 0.1]})
    up = match_probability(_episode([0, 0, 0.2], holding=1.0), prim, exp, scene, ())
    side = match_probability(_episode([0, 0.2, 0], holding=1.0), prim, exp, scene, ())
    assert up > side + 0.3


def test_down_to_prefers_closing_in_on_the_target_without_rising():
    prim = PrimitiveSubtask("move knife down to placemat", Slots("move", "down to", None, "knife", None, "placemat"))
    exp = expectation_for(prim)
    toward = _scene([[0.5, 0.3, 0.3], [0.5, 0.0, 0.25]], {"placemat": [0.5, -0.05, 0.1]})
    away = _scene([[0.5, 0.0, 0.25], [0.5, 0.3, 0.3]], {"placemat": [0.5, -0.05, 0.1]})
    good = match_probability(_episode([0, -0.3, -0.05], holding=1.0), prim, exp, toward, ())
    bad = match_probability(_episode([0, 0.3, 0.05], holding=1.0), prim, exp, away, ())
    assert good > 0.85 and good > bad + 0.4


def test_unexpected_hand_action_makes_a_match_unlikely():
    approach = PrimitiveSubtask("approach knife", Slots("approach", None, None, "knife"))
    grasp = PrimitiveSubtask("grasp knife", Slots("grasp", None, None, "knife"), ("close",))
    scene = _scene([[0.5, 0, 0.2], [0.5, 0, 0.15]], {"knife": [0.5, 0, 0.1]})
    ep = _episode([0, 0, -0.05], events=("close",))
    assert match_probability(ep, grasp, expectation_for(grasp), scene, ("knife",)) > 0.9
    assert match_probability(ep, approach, expectation_for(approach), scene, ("knife",)) < 0.2
    assert match_probability(ep, grasp, expectation_for(grasp), scene, ("fork",)) < \
        match_probability(ep, grasp, expectation_for(grasp), scene, ("knife",))


def test_a_new_verb_is_a_table_row():
    prim = PrimitiveSubtask("hoist knife", Slots("hoist", None, None, "knife"))
    scene = _scene([[0.5, 0, 0.2], [0.5, 0, 0.4]], {})
    ep = _episode([0, 0, 0.2], holding=1.0)
    plain = match_probability(ep, prim, expectation_for(prim), scene, ())
    table = dict(MOTION_TABLE)
    table["hoist"] = MotionExpectation(direction=(0.0, 0.0, 1.0), holding=True)
    taught = match_probability(ep, prim, expectation_for(prim, table), scene, ())
    assert plain == pytest.approx(0.5) and taught > 0.75


def test_strained_subtasks_count_poorly_matched_assignments():
    from teachbot.learning.learner import strained_subtasks

    lik = np.array([[0.9, 0.1, 0.1], [0.2, 0.3, 0.1], [0.1, 0.2, 0.8]])
    p = AssignmentProblem(joint=lik, hands=[()] * 3, required=[()] * 3, cue_after=np.zeros(3, dtype=int),
                          named=np.zeros((3, 3), dtype=int), likelihood=lik)
    assert strained_subtasks(p, [0, 1, 2], 0.65) == 1  # S2 only got E2, which matches it at 0.3
    assert strained_subtasks(p, [0, 1, 2], 0.25) == 0
