"""Prior evidence from a subtask learned before (``teachbot.learning.prior``, issue 20).

"pick up knife" was demonstrated and learned; "pick up spoon" (another utensil on the same foam block)
reuses it re-anchored on the spoon, and is demonstrated again. The hand-made recordings say, without
any code under test, where each pause is: the old knife demonstration's cue says which pause opened the
fine approach, the new spoon demonstration (another place, a little slower) has two pauses and no cue.
"""

import numpy as np
import pytest

from learning_recordings import Script, two_pause_pick
from teachbot.learning.learner import Learner
from teachbot.learning.prior import PriorKeyEvent, SubtaskPrior, predicted_boundaries, prior_from_learning
from teachbot.learning.task import Slots, task_from_primitives


def _prims(obj):
    return [(f"approach {obj}", Slots("approach", None, None, obj), ()),
            (f"grasp {obj}", Slots("grasp", None, None, obj), ("close",)),
            (f"move up {obj}", Slots("move", "up", None, obj), ()),
            (f"move {obj} down to placemat", Slots("move", "down to", None, obj, None, "placemat"), ()),
            (f"place {obj} onto placemat", Slots("place", "onto", None, obj, None, "placemat"), ("open",))]


def _pick(obj: str, at, pace: float, cue_after: str | None) -> Script:
    """Fast to 10 cm above the object and pause, briskly down to 5 cm and pause again, slowly onto it
    and grasp; lift, carry to the placemat, place. A cue 0.6 s after a pause ends names that pause."""
    s = Script()
    s.add_object("table", "platform", 0.58, 0.0, 0.0)
    s.add_object(obj, obj, at[0], at[1], at[2] - 0.075)
    s.add_object("placemat", "placemat", 0.55, -0.30, 0.03)
    return two_pause_pick(s, np.asarray(at, dtype=float), pace, cue_after)


KNIFE_AT, SPOON_AT = (0.60, 0.20, 0.10), (0.66, 0.05, 0.10)
PICK = 3  # approach, grasp, move up: the reused "pick up" part


def _knife_prior(pause: str) -> SubtaskPrior:
    old = Learner(generalize=False).learn(_pick("knife", KNIFE_AT, 1.0, pause).demo(),
                                          task_from_primitives("lay out knife", _prims("knife")))
    assert old.success
    names = [n for n, _, _ in _prims("knife")][:PICK]
    prior = prior_from_learning(old.to_json(), names, source="pick up knife")
    assert prior is not None
    return prior.on([n for n, _, _ in _prims("spoon")][:PICK])


def _approach_end(script: Script, priors=()) -> float:
    r = Learner(generalize=False).learn(script.demo(), task_from_primitives("lay out spoon", _prims("spoon")),
                                        priors=priors)
    assert r.success
    return {s.primitive: s.end for s in r.spans}["approach spoon"]


def _in(script: Script, pause: str, t: float) -> bool:
    return script.marks[pause] - 0.15 <= t <= script.marks[pause + "_end"] + 0.15


@pytest.mark.parametrize("pause", ["pause_1", "pause_2"])
def test_the_old_demonstration_decides_what_the_new_one_leaves_open(pause):
    """No cue in the spoon demonstration: either pause could end the approach. The knife's old timing
    (re-anchored on the spoon's grasp) decides, whichever pause it names: so for one of the two, the
    prior changes what the demonstration alone gives."""
    spoon = _pick("spoon", SPOON_AT, 1.1, None)
    assert _in(spoon, pause, _approach_end(spoon, [_knife_prior(pause)]))


@pytest.mark.parametrize("said, prior", [("pause_1", "pause_2"), ("pause_2", "pause_1")])
def test_a_wrong_prior_does_not_override_a_cue_in_the_new_demonstration(said, prior):
    spoon = _pick("spoon", SPOON_AT, 1.1, said)
    assert _in(spoon, said, _approach_end(spoon, [_knife_prior(prior)]))


def test_a_wrong_prior_does_not_cut_a_clear_motion():
    """A prior whose approach ended 2 s into the fine approach (where the new demonstration moves
    steadily) moves no boundary into that motion: the approach still ends in a pause."""
    spoon = _pick("spoon", SPOON_AT, 1.0, None)
    close = spoon.marks["close"]
    # the fine approach (pause_2_end .. close) is 6.9 s; a prior grasp of 4.9 s: 2 s into it
    wrong = SubtaskPrior(tuple(n for n, _, _ in _prims("spoon")[:PICK]), (8.0, 4.9, 4.0), (1, 1, 1),
                         (PriorKeyEvent("close", 1, 4.9),))
    end = _approach_end(spoon, [wrong])
    assert _in(spoon, "pause_1", end) or _in(spoon, "pause_2", end)
    assert not spoon.marks["pause_2_end"] + 0.5 < end < close - 0.5


def test_predicted_boundaries_follow_the_anchoring_hand_actions_and_the_old_durations():
    prior = SubtaskPrior(("a", "b", "c"), (2.0, 3.0, 4.0), (1, 1, 2),
                         (PriorKeyEvent("close", 1, 2.5), PriorKeyEvent("open", 2, 3.0)))
    names, required = ["x", "a", "b", "c", "y"], [(), (), ("close",), ("open",), ()]
    shown = [("close", 12.5), ("open", 17.75)]
    # the old close lay 4.5 s into the subtask, the open 8 s; shown at 12.5 s and 17.75 s: the new pace
    # is 5.25 / 3.5 = 1.5 times the old. Each boundary is placed from its nearest anchor at that pace:
    # a's start 4.5 old s before the close, b's start 2.5 before it, c's start 0.5 after it, c's end
    # 1 old s after the open
    expected = [12.5 - 1.5 * 4.5, 12.5 - 1.5 * 2.5, 12.5 + 1.5 * 0.5, 17.75 + 1.5 * 1.0]
    assert predicted_boundaries(prior, names, required, shown) == pytest.approx(expected, abs=1e-9)
    # the subtask at the demonstration's start: its start is no boundary
    assert predicted_boundaries(prior, names[1:], required[1:], shown) == pytest.approx(expected[1:], abs=1e-9)


def test_a_prior_whose_hand_actions_the_demonstration_does_not_show_says_nothing():
    prior = SubtaskPrior(("a", "b"), (2.0, 3.0), (1, 1), (PriorKeyEvent("close", 1, 2.5),))
    assert predicted_boundaries(prior, ["a", "b", "c"], [(), ("close",), ("open",)], [("close", 5.0)]) == []
    assert predicted_boundaries(prior, ["a", "b", "c"], [(), ("close",), ("open",)],
                                [("open", 5.0), ("close", 7.0)]) == []


# ---------------------------------------------------------------- approach 2: a whole demonstration

AT = {"knife": (0.60, 0.20, 0.10), "fork": (0.66, 0.05, 0.10)}
MAT = {"knife": (0.50, -0.30, 0.11), "fork": (0.62, -0.30, 0.11)}


def _pick_and_place_prims(objs):
    out = []
    for o in objs:
        out += [(f"pick up {o}", Slots("pick", "up", None, o), ("close",)),
                (f"place {o} onto placemat", Slots("place", "onto", None, o, None, "placemat"), ("open",))]
    return out


def _lay_out(objs, cues) -> Script:
    """Each utensil: down onto it, grasp, lift, carry over the placemat, down, release, lift the hand
    10 cm and wait a second; ``cues(marks)`` gives the (t, text) said."""
    s = Script()
    s.add_object("table", "platform", 0.58, 0.0, 0.0)
    for o in objs:
        s.add_object(o, o, AT[o][0], AT[o][1], AT[o][2] - 0.075)
    s.add_object("placemat", "placemat", 0.55, -0.30, 0.03)
    s.hold(0.5)
    for o in objs:
        g, r = np.asarray(AT[o]), np.asarray(MAT[o])
        s.mark(o + "_start")
        s.move(g + [0, 0, 0.12], 2.0).hold(0.5).move(g, 1.5).hold(0.3).close()
        s.by(dz=0.12, seconds=1.2).mark(o + "_carry")
        s.move(r + [0, 0, 0.12], 2.5).move(r, 1.4).hold(0.3).open().mark(o + "_released")
        s.by(dz=0.10, seconds=1.1).mark(o + "_lifted").hold(1.0)
    for at, text in cues(s.marks):
        s.say(text, at=at)
    return s


def _knife_alone_prior() -> SubtaskPrior:
    """Lay out knife demonstrated alone, a cue at each step: its release and the lift after it are
    place knife onto placemat."""
    old = _lay_out(["knife"], lambda m: [(m["knife_start"] + 0.3, "first step"), (m["knife_carry"] + 0.3, "next step")])
    result = Learner(generalize=False).learn(old.demo(), task_from_primitives("lay out knife",
                                                                              _pick_and_place_prims(["knife"])))
    assert result.success
    return prior_from_learning(result.to_json(), [n for n, _, _ in _pick_and_place_prims(["knife"])])


def _knife_ends(script: Script, priors) -> float:
    r = Learner(generalize=False).learn(script.demo(), task_from_primitives(
        "lay out table", _pick_and_place_prims(["knife", "fork"])), priors=priors)
    assert r.success
    return {s.primitive: s.end for s in r.spans}["place knife onto placemat"]


def test_the_reused_subtasks_key_events_partition_a_demonstration_of_everything():
    """The teacher demonstrates lay out knife (reused) and lay out fork, saying only "first step". The
    knife's old demonstration, anchored on this one's release, keeps the lift after the release in place
    knife: the knife ends in the wait before the fork begins, where a cue at the fork would put it."""
    new = _lay_out(["knife", "fork"], lambda m: [(m["knife_start"] + 0.3, "first step")])
    end = _knife_ends(new, [_knife_alone_prior()])
    assert new.marks["knife_lifted"] - 0.15 <= end <= new.marks["fork_start"] + 0.15
    # this demonstration alone ends the knife at its release: the prior is what moved the boundary
    assert abs(_knife_ends(new, []) - new.marks["knife_released"]) <= 0.15


def test_a_wrong_prior_for_the_reused_subtask_does_not_override_a_cue_at_the_next_one():
    """A prior whose place knife ended at the release (0.05 s after it) against a cue as the fork begins."""
    new = _lay_out(["knife", "fork"], lambda m: [(m["knife_start"] + 0.3, "first step"),
                                                 (m["fork_start"] + 0.3, "next step")])
    right = _knife_alone_prior()
    release = next(e.offset_s for e in right.key_events if e.kind == "open")
    wrong = SubtaskPrior(right.primitives, (right.durations_s[0], release + 0.05), right.episodes, right.key_events)
    end = _knife_ends(new, [wrong])
    assert new.marks["knife_lifted"] - 0.15 <= end <= new.marks["fork_start"] + 0.15
