"""Vocal cues as evidence with a timing model (``teachbot.learning.cues``, eq. 3-11)."""

import pytest

from learning_recordings import (Script, grasp_point, lift, reach_with_correction, retreat, table_scene, two_pause_pick,
                                 transport_and_descend)
from teachbot.learning.cues import cue_support, fits
from teachbot.learning.learner import Learner
from teachbot.learning.parameters import CueTiming
from teachbot.learning.task import Slots, task_from_primitives

T = CueTiming()


@pytest.mark.parametrize("cue, fitting", [
    (10.0 - 0.5, True),  # 0.5 s before the motion begins
    (10.0 + 1.5, True),  # 1.5 s after
    (9.0, True),  # inside the pause before the motion
    (10.0 + 1.5 + T.slack_s + 0.2, False),  # too late
    (8.0 - T.lead_s - T.slack_s - 0.2, False),  # long before the pause
])
def test_a_cue_fits_from_half_a_second_before_to_a_second_and_a_half_after_the_motion(cue, fitting):
    # a transition zone from 8 s (the hand stops) to 10 s (the next motion begins)
    assert fits(cue, 8.0, 10.0, T) is fitting


def test_a_cue_supports_the_change_nearest_before_it_never_a_later_one():
    zones = [(4.0, 4.5), (10.0, 10.2), (11.0, 11.3)]
    support = cue_support([11.2], zones, T)
    assert support[2] == pytest.approx(T.weight) and support[0] == support[1] == 0.0
    support = cue_support([10.9], zones, T)  # said 0.7 s after the second change, before the third
    assert support[1] == pytest.approx(T.weight) and support[2] == 0.0


def test_repeated_cues_support_once_and_spurious_ones_nothing():
    zones = [(4.0, 4.5), (10.0, 10.2)]
    support = cue_support([10.5, 11.0, 30.0], zones, T)
    assert list(support) == [0.0, pytest.approx(T.weight)]


def test_cues_before_the_first_movement_announce_the_start():
    assert not cue_support([0.5], [(0.0, 1.0)], T, first_onset=2.0).any()


def test_the_grammar_knows_the_contracts_cue_words():
    from teachbot import intents as I
    from teachbot.grammar import load_grammar

    g = load_grammar()
    for text in ("first step", "next step", "next subtask", "then", "now", "okay next", "and then"):
        assert isinstance(g.parse(text, "demonstration"), I.SegmentationCue), text


def _knife(cues):
    s = table_scene(Script())
    reach_with_correction(s)
    s.close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    for at, text in cues(s.marks):
        s.say(text, at=at)
    return s


PRIMS = [("approach knife", Slots("approach", None, None, "knife"), ()),
         ("grasp knife", Slots("grasp", None, None, "knife"), ("close",)),
         ("move up knife", Slots("move", "up", None, "knife"), ()),
         ("move knife down to placemat", Slots("move", "down to", None, "knife", None, "placemat"), ()),
         ("place knife onto placemat", Slots("place", "onto", None, "knife", None, "placemat"), ("open",))]


def _ends(script):
    r = Learner(generalize=False).learn(script.demo(), task_from_primitives("t", PRIMS))
    assert r.success
    return r, {s.primitive: s.end for s in r.spans}


def test_a_spurious_cue_in_the_middle_of_the_transport_does_not_cut_it():
    s = _knife(lambda m: [(m["transport_pause"] + 0.3, "okay next"), (m["transport_pause"] + 0.6, "now")])
    _, ends = _ends(s)
    assert s.marks["descent_end"] - 0.15 <= ends["move knife down to placemat"] <= s.marks["place_start"] + 0.15
    assert s.marks["lift_end"] - 0.15 <= ends["move up knife"] <= s.marks["transport_start"] + 0.15


def test_a_cue_is_counted_at_the_phase_change_before_it_not_at_its_own_instant():
    s = _knife(lambda m: [(m["place_start"] + 1.2, "then")])
    result, ends = _ends(s)
    assert ends["move knife down to placemat"] < s.marks["place_start"] + 0.15
    assert result.final.result.terms.phi == pytest.approx(T.weight)


def test_a_cue_supports_another_reading_of_a_change_only_when_it_fits_no_change_itself():
    zones = [(10.0, 10.2), (10.4, 10.6), (20.0, 20.5)]  # the second is an option of the first
    secondary = [False, True, False]
    support = cue_support([10.9], zones, T, secondary=secondary)  # fits both: the change itself
    assert support[0] == pytest.approx(T.weight) and support[1] == 0.0
    support = cue_support([12.4], zones, T, secondary=secondary)  # too late for the change, not the option
    assert support[1] == pytest.approx(T.weight) and support[0] == support[2] == 0.0


def test_a_cue_said_while_the_hand_still_moves_does_not_pick_another_reading_of_a_change():
    """The change is read at 7 s (its zone 6 … 9.6 s); another reading is the rest from 13.3 s
    (where a slow movement stopped) to the close at 14.3 s. A "then" at 12.7 s, said while the
    hand still moved, fits that reading only with the slack for a late onset: it supports nothing.
    Said at 13.5 s, in the rest, it supports the reading."""
    zones = [(6.0, 9.6), (13.3, 14.3), (14.3, 15.4)]  # the change, its other reading, the lift
    secondary = [False, True, False]
    assert not cue_support([12.7], zones, T, secondary=secondary).any()
    support = cue_support([13.5], zones, T, secondary=secondary)
    assert support[1] == pytest.approx(T.weight) and support[0] == support[2] == 0.0


def _two_pauses(cue_after: str | None):
    """The hand comes fast to 10 cm above the knife and pauses, moves briskly down to 5 cm and
    pauses again, then adjusts slowly onto the knife and grasps: either pause may open the fine
    adjustment. A cue 0.6 s after a pause ends says which one did."""
    return two_pause_pick(table_scene(Script()), grasp_point(), cue_after=cue_after)


@pytest.mark.parametrize("pause", ["pause_1", "pause_2"])
def test_a_cue_chooses_which_pause_opens_the_fine_adjustment(pause):
    s = _two_pauses(pause)
    _, ends = _ends(s)
    assert s.marks[pause] - 0.15 <= ends["approach knife"] <= s.marks[pause + "_end"] + 0.15


def test_without_a_cue_the_approach_ends_in_one_of_the_pauses():
    s = _two_pauses(None)
    _, ends = _ends(s)
    assert any(s.marks[p] - 0.15 <= ends["approach knife"] <= s.marks[p + "_end"] + 0.15
               for p in ("pause_1", "pause_2"))
