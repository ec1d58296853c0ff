"""The contract "What a primitive covers", on small hand-made recordings (one per verb kind).

Each recording is scripted move by move (``learning_recordings``), so the instants where
its phases change are known without the code under test; each test checks that the
learner puts a boundary inside the right transition zone — the pause between the two
phases — and not at the tempting wrong place the issue names.
"""

import numpy as np
import pytest

from learning_recordings import (Script, grasp_point, lift, reach_with_correction, release_point, retreat,
                                 table_scene, transport_and_descend)
from teachbot.learning.coverage import VerbKind, task_coverage, verb_kind
from teachbot.learning.learner import Learner
from teachbot.learning.phases import Phase
from teachbot.learning.task import PrimitiveSubtask, Slots, task_from_primitives

APPROACH = ("approach knife", Slots("approach", None, None, "knife"), ())
GRASP = ("grasp knife", Slots("grasp", None, None, "knife"), ("close",))
PICK_UP = ("pick up knife", Slots("pick up", None, None, "knife"), ("close",))
MOVE_UP = ("move up knife", Slots("move", "up", None, "knife"), ())
MOVE_DOWN = ("move knife down to placemat", Slots("move", "down to", None, "knife", None, "placemat"), ())
CARRY = ("carry knife to placemat", Slots("carry", "to", None, "knife", None, "placemat"), ())
PLACE = ("place knife onto placemat", Slots("place", "onto", None, "knife", None, "placemat"), ("open",))


def lay_out_knife() -> Script:
    """Reach (with a quick correction), pause, fine grasp, close, lift, transport with a pause
    half-way, descent, pause, fine place, open, retreat."""
    s = table_scene(Script())
    reach_with_correction(s)
    s.close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    return s


@pytest.fixture(scope="module")
def knife():
    return lay_out_knife()


def learn(script: Script, *prims):
    result = Learner(generalize=False).learn(script.demo(), task_from_primitives("task", list(prims)))
    assert result.success
    assert result.phases is not None  # the contract applied
    return result


def ends(result) -> dict[str, float]:
    return {s.primitive: s.end for s in result.spans}


def test_approach_ends_where_the_slow_fine_adjustment_begins_not_after_the_fast_reach(knife):
    """The reach stops 3 cm short and is corrected at once; the fine adjustment starts after a
    pause. The boundary belongs in that pause, not between the reach and its correction."""
    result = learn(knife, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = knife.marks
    assert m["reach_end"] - 0.15 <= ends(result)["approach knife"] <= m["fine_start"] + 0.15


def test_a_slow_move_past_the_object_is_still_the_reach():
    """The hand comes in fast beside the knife, pauses, slides slowly past it at the same distance
    (no closer), pauses, then closes in slowly and grasps: the fine adjustment begins with the
    closing in, so the approach ends after the slide, not before it."""
    s = table_scene(Script())
    g = grasp_point()
    s.hold(1.0).move(g + [0.0, -0.07, 0.09], 2.0).hold(1.0)
    s.move(g + [0.0, 0.07, 0.09], 10.0).mark("slid_past").hold(1.2).mark("fine_start")  # as slow as the fine steps
    s.move(g + [0.0, 0.0, 0.03], 5.0).hold(0.5).move(g, 1.5).hold(0.4).close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = s.marks
    # a slow movement's end is imperceptible: the slide has stopped where the hand is within 1 mm
    # of where it ends (0.9 s before its command ends, with 0.7 % of its 14 cm to go)
    t, pos = np.array(s.t), np.array(s.pos)
    sliding = (t > m["slid_past"] - 10.0) & (t <= m["slid_past"])
    stopped = t[sliding][np.linalg.norm(pos[sliding] - pos[t == m["slid_past"]][0], axis=1) <= 0.001][0]
    assert stopped - 0.05 <= ends(result)["approach knife"] <= m["fine_start"] + 0.15


def test_grasp_ends_with_its_close_and_move_up_is_the_lift(knife):
    result = learn(knife, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = knife.marks
    assert m["close"] <= ends(result)["grasp knife"] <= m["lift_start"]
    assert m["lift_end"] - 0.15 <= ends(result)["move up knife"] <= m["transport_start"] + 0.15


def test_move_down_to_ends_where_the_fine_placing_begins_not_at_the_pause_half_way(knife):
    result = learn(knife, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = knife.marks
    end = ends(result)["move knife down to placemat"]
    assert m["descent_end"] - 0.15 <= end <= m["place_start"] + 0.15
    assert abs(end - m["transport_pause"]) > 2.0


def test_pick_up_includes_lifting_the_object_clear(knife):
    """"pick up knife" is not cut at the close: it ends after the lift."""
    result = learn(knife, PICK_UP, PLACE)
    m = knife.marks
    assert m["lift_end"] - 0.15 <= ends(result)["pick up knife"] <= m["transport_start"] + 0.15


def test_carry_to_before_a_release_covers_the_descent(knife):
    result = learn(knife, PICK_UP, CARRY, PLACE)
    m = knife.marks
    assert m["descent_end"] - 0.15 <= ends(result)["carry knife to placemat"] <= m["place_start"] + 0.15


def test_place_alone_takes_transport_and_descent_no_one_else_covered(knife):
    """After "grasp knife" only "place knife onto placemat": it covers lift (nobody claims it),
    transport, descent and the fine place; the grasp ends with its close."""
    result = learn(knife, APPROACH, GRASP, PLACE)
    m = knife.marks
    assert m["close"] <= ends(result)["grasp knife"] <= m["lift_start"]


def test_move_to_the_cup_covers_the_pour_and_place_takes_the_way_back():
    s = Script()
    s.add_object("table", "platform", 0.58, 0.0, 0.0)
    s.add_object("bottle", "bottle", 0.60, 0.20, 0.0)
    s.add_object("cup", "cup", 0.60, -0.20, 0.0)
    g = np.array([0.60, 0.20, 0.12])
    s.hold(1.0).move(g + [0, 0, 0.10], 3.0).hold(1.0).move(g, 3.0).hold(0.5).close()
    s.hold(0.8).move(g + [0, 0, 0.12], 2.0).mark("lift_end").hold(0.8)
    s.move([0.60, -0.12, 0.30], 4.0).mark("at_cup").hold(0.6)
    s.say("start to pour to right", kind="command").hold(0.4).turn(100, 3.0).hold(2.0).turn(-100, 3.0)
    s.mark("turned_back").hold(1.2).mark("leave_cup")
    s.move(g + [0, 0, 0.12], 4.0).hold(0.8).move(g + [0, 0, 0.02], 2.0).hold(1.0).move(g, 2.5).hold(0.4).open()
    s.hold(0.8).by(dz=0.1, seconds=2.0).hold(1.0)
    prims = [("pick up bottle", Slots("pick up", None, None, "bottle"), ("close",)),
             ("move this bottle to cup", Slots("move", "to", "this", "bottle", None, "cup"), ()),
             ("place this bottle onto table", Slots("place", "onto", "this", "bottle", None, "table"), ("open",))]
    result = learn(s, *prims)
    m = s.marks
    assert m["lift_end"] - 0.15 <= ends(result)["pick up bottle"] <= m["at_cup"]
    assert m["turned_back"] - 0.15 <= ends(result)["move this bottle to cup"] <= m["leave_cup"] + 0.15
    assert [p.phase for p in result.phases.timeline.segments].count(Phase.POUR) == 1


def test_a_pour_named_on_its_own_covers_the_tilt_hold_and_turn_back():
    """"carry bottle to cup" ends where the tilt begins; "pour bottle into cup" holds the tilt,
    the hold and the turn back; the place takes the way back to the table."""
    s = Script()
    s.add_object("table", "platform", 0.58, 0.0, 0.0)
    s.add_object("bottle", "bottle", 0.60, 0.20, 0.0)
    s.add_object("cup", "cup", 0.60, -0.20, 0.0)
    g = np.array([0.60, 0.20, 0.12])
    s.hold(1.0).move(g + [0, 0, 0.10], 3.0).hold(1.0).move(g, 3.0).hold(0.5).close()
    s.hold(0.8).move(g + [0, 0, 0.12], 2.0).hold(0.8)
    s.move([0.60, -0.12, 0.30], 4.0).mark("at_cup").hold(0.6)
    s.say("start to pour to right", kind="command").hold(0.4).mark("tilt").turn(100, 3.0).hold(2.0)
    s.turn(-100, 3.0).mark("turned_back").hold(1.2).mark("leave_cup")
    s.move(g + [0, 0, 0.12], 4.0).hold(0.8).move(g + [0, 0, 0.02], 2.0).hold(1.0).move(g, 2.5).hold(0.4).open()
    s.hold(0.8).by(dz=0.1, seconds=2.0).hold(1.0)
    prims = [("pick up bottle", Slots("pick up", None, None, "bottle"), ("close",)),
             ("carry bottle to cup", Slots("carry", "to", None, "bottle", None, "cup"), ()),
             ("pour bottle into cup", Slots("pour", "into", None, "bottle", None, "cup"), ()),
             ("place bottle onto table", Slots("place", "onto", None, "bottle", None, "table"), ("open",))]
    result = learn(s, *prims)
    m = s.marks
    assert [c.kind for c in result.phases.coverage][2] == VerbKind.POUR
    assert m["at_cup"] - 0.15 <= ends(result)["carry bottle to cup"] <= m["tilt"] + 0.15
    assert m["turned_back"] - 0.15 <= ends(result)["pour bottle into cup"] <= m["leave_cup"] + 0.15


def test_a_re_grasp_is_one_grasp(knife):
    """Close, open, close again at the knife: one hand action, and the grasp holds all three."""
    s = table_scene(Script())
    reach_with_correction(s)
    s.close().hold(0.6).open().hold(0.4).by(dy=0.004, seconds=0.8).hold(0.3).mark("regrasp").close()
    lift(s)
    transport_and_descend(s, pause_half_way=False)
    s.open()
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    assert [k.skill for k in result.skills] == ["close hand", "open hand"]
    assert s.marks["regrasp"] <= ends(result)["grasp knife"] <= s.marks["lift_start"]


def test_the_retreat_after_a_release_goes_to_either_neighbour():
    s = lay_out_knife()
    reach = np.array(grasp_point()) + [0.05, 0.0, 0.15]
    s.hold(0.5).mark("next_reach").move(reach, 3.0).hold(1.0)
    prims = [PICK_UP, PLACE, ("approach knife", Slots("approach", None, None, "knife"), ())]
    result = learn(s, *prims)
    end = ends(result)["place knife onto placemat"]
    assert s.marks["open"] <= end <= s.marks["next_reach"] + 0.15


def test_unknown_verbs_fall_back_on_gripper_events():
    """'wiggle' is in no row of the table: the primitive with the close still holds its close."""
    s = lay_out_knife()
    prims = [("wiggle knife", Slots("wiggle", None, None, "knife"), ("close",)), PLACE]
    result = Learner(generalize=False).learn(s.demo(), task_from_primitives("task", prims))
    assert result.success
    assert s.marks["close"] <= ends(result)["wiggle knife"] <= s.marks["open"]


@pytest.mark.parametrize("slots, hands, holding, kind", [
    (Slots("approach", None, None, "fork"), (), False, VerbKind.APPROACH),
    (Slots("move", "to", None, "knife"), (), False, VerbKind.APPROACH),
    (Slots("grab", None, None, "fork"), ("close",), False, VerbKind.GRASP),
    (Slots("take", None, None, "knife"), ("close",), False, VerbKind.PICK_UP),
    (Slots("lift", None, None, "knife"), ("close",), False, VerbKind.PICK_UP),
    (Slots("lift", None, None, "knife"), (), True, VerbKind.MOVE_UP),
    (Slots("move", "up", None, "knife"), (), True, VerbKind.MOVE_UP),
    (Slots("bring", "to", None, "fork", None, "placemat"), (), True, VerbKind.CARRY),
    (Slots("move", "down to", None, "fork", None, "placemat"), (), True, VerbKind.MOVE_DOWN),
    (Slots("set", "on", None, "fork", None, "placemat"), ("open",), True, VerbKind.PLACE),
    (Slots("pour", "into", None, "juice", None, "cup"), (), True, VerbKind.POUR),
    (Slots("wiggle", None, None, "fork"), (), True, VerbKind.UNKNOWN),
    (Slots(), ("close",), False, VerbKind.UNKNOWN),
])
def test_verb_kinds_follow_the_contracts_table(slots, hands, holding, kind):
    assert verb_kind(PrimitiveSubtask("p", slots, hands), holding) == kind


def test_coverage_reads_neighbours():
    """"grasp" takes the reach when no approach comes before; "move … to" takes the lift after a
    close and the descent before a release; "place" takes what nobody before it covered."""
    def p(name, slots, hands=()):
        return PrimitiveSubtask(name, slots, hands)

    alone = task_coverage([p("grasp knife", Slots("grasp", None, None, "knife"), ("close",)),
                           p("move knife to placemat", Slots("move", "to", None, "knife", None, "placemat")),
                           p("place knife onto placemat", Slots("place", "onto", None, "knife", None, "placemat"),
                             ("open",))])
    assert alone[0].claims == {Phase.REACH, Phase.FINE_GRASP}
    assert alone[1].claims == {Phase.LIFT, (Phase.TRANSPORT, "place"), Phase.DESCENT}
    assert alone[2].claims == {Phase.FINE_PLACE}
    short = task_coverage([p("pick up knife", Slots("pick up", None, None, "knife"), ("close",)),
                           p("place knife onto placemat", Slots("place", "onto", None, "knife", None, "placemat"),
                             ("open",))])
    assert short[0].claims == {Phase.REACH, Phase.FINE_GRASP, Phase.LIFT}
    assert short[1].claims == {(Phase.TRANSPORT, "place"), Phase.DESCENT, Phase.FINE_PLACE}
    # "move X to Y" brings X above Y; the "move X down to Y" after it only lowers it
    both = task_coverage([p("grab knife", Slots("grab", None, None, "knife"), ("close",)),
                          p("move up knife", Slots("move", "up", None, "knife")),
                          p("move knife to placemat", Slots("move", "to", None, "knife", None, "placemat")),
                          p("move knife down to placemat", Slots("move", "down to", None, "knife", None, "placemat")),
                          p("release knife onto placemat", Slots("release", "onto", None, "knife", None, "placemat"),
                            ("open",))])
    assert both[2].claims == {(Phase.TRANSPORT, "place")}
    assert both[3].claims == {Phase.DESCENT}
    assert both[4].claims == {Phase.FINE_PLACE}


def test_a_descent_running_straight_into_the_fine_place_ends_where_the_descent_stops():
    """No pause between descent and fine place (the hand creeps on at once), and a long pause
    half-way through the transport: the boundary is where the descent stops, not the pause."""
    s = table_scene(Script())
    g, r = grasp_point(), release_point()
    s.hold(1.0).move(g + [0.0, -0.04, 0.14], 3.0).hold(0.3).move(g + [0.0, 0.0, 0.12], 0.7)
    s.hold(1.5).move(g + [0.0, 0.0, 0.06], 2.5).hold(0.5).move(g, 2.5).hold(0.4).close()
    lift(s)
    here = np.array(s.pos[-1])
    s.move(here + 0.5 * (np.array([r[0], r[1], here[2]]) - here), 2.5).mark("dip").hold(1.5)
    s.move([r[0], r[1], here[2]], 2.5).move(r + [0, 0, 0.05], 2.0).mark("descent_end")
    s.move(r + [0, 0, 0.02], 2.5).hold(0.5).move(r, 2.5).hold(0.4).open()
    s.say("then", at=s.marks["descent_end"] + 0.5)
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    end = ends(result)["move knife down to placemat"]
    assert abs(end - s.marks["descent_end"]) <= 0.3


def test_a_reach_whose_slow_correction_creeps_on_then_rests_ends_in_that_rest():
    """The reach stops short, its correction creeps the last 8 mm on at the level of the tracking
    noise (2 mm/s: no movement of its own), then the hand rests before the fine adjustment closes
    in: that creep is the reach's own slow end, so the approach ends in the rest after it, not
    where the fast part stopped."""
    s = table_scene(Script())
    g = grasp_point()
    s.hold(1.0).move(g + [0.0, -0.0357, 0.1357], 3.0).mark("fast_end")
    s.move(g + [0.0, -0.03, 0.13], 4.0).mark("reach_end").hold(2.0).mark("fine_start")
    s.move(g + [0.0, 0.0, 0.05], 4.0).hold(0.6).move(g, 3.0).hold(0.4).close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = s.marks
    assert m["reach_end"] - 0.15 <= ends(result)["approach knife"] <= m["fine_start"] + 0.15


def test_a_reach_that_backs_off_from_the_object_before_docking_is_still_the_reach():
    """The hand comes in fast to 1 cm above the knife, then backs slowly off 6 cm (to where it
    docks), rests, and closes in slowly: the fine adjustment begins with the closing in, so the
    approach ends after the backing off, though it began next to the object."""
    s = table_scene(Script())
    g = grasp_point()
    s.hold(1.0).move(g + [0.0, 0.0, 0.01], 3.5).hold(0.3)
    s.move(g + [0.0, -0.03, 0.06], 4.0).mark("backed_off").hold(1.2).mark("fine_start")  # as slow as the fine steps
    s.move(g + [0.0, 0.0, 0.03], 4.0).hold(0.5).move(g, 2.0).hold(0.4).close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = s.marks
    assert m["backed_off"] - 0.15 <= ends(result)["approach knife"] <= m["fine_start"] + 0.15


def test_a_slow_backing_off_below_the_tracking_noise_is_still_the_reach():
    """The reach ends 2 cm above the knife, then the hand drifts 1.2 cm back up as slowly as the
    tracking noise (2 mm/s: no movement of its own), rests, and closes in: the fine adjustment
    begins after the drift, not where the fast reach stopped."""
    s = table_scene(Script())
    g = grasp_point()
    s.hold(1.0).move(g + [0.0, 0.0, 0.02], 3.5).mark("fast_end")
    s.move(g + [0.0, 0.0, 0.032], 6.0).mark("backed_off").hold(1.5).mark("fine_start")
    s.move(g + [0.0, 0.0, 0.01], 3.0).hold(0.5).move(g, 2.0).hold(0.4).close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = s.marks
    assert m["backed_off"] - 0.15 <= ends(result)["approach knife"] <= m["fine_start"] + 0.15


def test_a_descent_twice_as_fast_as_the_fine_steps_it_runs_into_is_still_the_descent():
    """The descent (6 cm at 80 mm/s at its peak) runs without a pause into the fine place (two 2 cm
    steps at 35 mm/s): slow against the transport, but more than twice as fast as every fine step
    after it, so "move knife down to placemat" ends where the descent stops, not where it starts."""
    s = table_scene(Script())
    g, r = grasp_point(), release_point()
    s.hold(1.0).move(g + [0.0, -0.04, 0.14], 3.0).hold(1.0).move(g + [0.0, 0.0, 0.03], 3.0)
    s.hold(0.6).move(g, 1.125).hold(0.4).close()  # the grasp's last step: 50 mm/s at its peak
    lift(s)
    here = np.array(s.pos[-1])
    s.move([r[0], r[1], r[2] + 0.10], 3.0).mark("transport_end").hold(0.8)
    s.move(r + [0.0, 0.0, 0.04], 1.4).mark("descent_end")  # 80 mm/s at its peak, straight on
    s.move(r + [0.0, 0.0, 0.02], 1.07).hold(0.5).move(r, 1.07).hold(0.4).open()  # 35 mm/s
    retreat(s)
    assert np.linalg.norm(here[:2] - r[:2]) > 0.3
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    assert abs(ends(result)["move knife down to placemat"] - s.marks["descent_end"]) <= 0.3


def test_a_fine_step_at_two_thirds_of_the_reach_speed_is_still_the_fine_grasp():
    """A teacher whose fine steps are quick: after a reach of 190 mm/s at its peak and a pause,
    a 7 cm step at 120 mm/s, then the last 5 cm at 90 mm/s. The first step is faster than half the
    reach, but nearer (in ratio) this teacher's fine speed than the reach, so the fine grasp begins
    with it and "approach knife" ends in the pause, not at the last step."""
    s = table_scene(Script())
    g = grasp_point()
    s.hold(1.0).move(g + [0.0, 0.0, 0.12], 3.0).mark("reach_end").hold(1.0).mark("fine_start")
    s.move(g + [0.0, 0.0, 0.05], 1.0).hold(0.4).move(g, 1.0).hold(0.4).close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = s.marks
    assert m["reach_end"] - 0.15 <= ends(result)["approach knife"] <= m["fine_start"] + 0.15


def test_a_fine_place_quicker_than_half_the_lift_is_still_the_fine_place():
    """The fine place is two quick steps (the last 6 cm at 125 mm/s at its peak) after a high lift
    (230 mm/s), a transport and a quicker descent: the last step is not slower than half the
    fastest movement, but it is this teacher's fine speed by definition (the last movement before
    the open), so the steps no faster than it are the fine place, and "move knife down to
    placemat" ends in the pause before them, not at the open."""
    s = table_scene(Script())
    reach_with_correction(s)
    s.close()
    lift(s, height=0.25)
    r = release_point()
    here = np.array(s.pos[-1])
    mid = here + 0.5 * (np.array([r[0], r[1], here[2]]) - here)
    s.move(mid, 2.5).hold(0.5).move([r[0], r[1], here[2]], 2.5).hold(0.8)
    s.move(r + [0.0, 0.0, 0.10], 1.2).mark("descent_end").hold(1.2).mark("place_start")
    s.move(r + [0.0, 0.0, 0.06], 0.8).hold(0.4).move(r, 0.8).hold(0.4).open()
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = s.marks
    assert m["descent_end"] - 0.15 <= ends(result)["move knife down to placemat"] <= m["place_start"] + 0.15


def test_a_slow_correction_that_goes_on_where_the_reach_was_aimed_is_still_the_reach():
    """The reach toward a point 10 cm above the knife stops 4 cm short and is corrected at once,
    as slowly as the fine steps, on along the reach's own line (it brings the hand only 0.7 of its
    path closer to the knife); a pause; then the fine steps go straight down onto the knife. The
    fine grasp heads for where the hand closes, so "approach knife" ends in the pause after the
    correction, not where the fast part stopped."""
    s = table_scene(Script())
    g = grasp_point()
    dock = g + [0.0, 0.0, 0.10]
    line = dock - np.asarray(s.start)
    line /= np.linalg.norm(line)
    s.hold(1.0).move(dock - 0.04 * line, 2.5).mark("fast_end")
    s.move(dock, 3.0).mark("reach_end").hold(1.2).mark("fine_start")  # 13 mm/s, as the fine steps
    s.move(g + [0.0, 0.0, 0.04], 4.0).hold(0.6).move(g, 3.0).hold(0.4).close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    closer = np.linalg.norm(dock - 0.04 * line - g) - np.linalg.norm(dock - g)
    assert 0.25 * 0.04 < closer < 0.85 * 0.04  # progresses by the old share, not by the grasp's
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = s.marks
    assert m["reach_end"] - 0.15 <= ends(result)["approach knife"] <= m["fine_start"] + 0.15


def test_the_hand_settling_as_it_closes_is_not_the_lift():
    """After the close the hand slides 8 mm sideways (the fingers settling on the knife), rests,
    then lifts the knife 15 cm: "pick up knife" ends after the lift, "move up knife" is the lift,
    and neither is cut at the close."""
    s = table_scene(Script())
    g = grasp_point()
    s.hold(1.0).move(g + [0.0, 0.0, 0.10], 3.0).hold(1.0).move(g, 4.0).hold(0.4).close()
    s.hold(0.1).by(dx=0.008, seconds=0.6).hold(0.6)
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    m = s.marks
    picked = learn(s, PICK_UP, PLACE)
    assert m["lift_end"] - 0.15 <= ends(picked)["pick up knife"] <= m["transport_start"] + 0.15
    raised = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    assert m["close"] <= ends(raised)["grasp knife"] <= m["lift_start"] + 0.15
    assert m["lift_end"] - 0.15 <= ends(raised)["move up knife"] <= m["transport_start"] + 0.15


def test_a_teacher_who_crept_back_to_the_object_and_then_steps_aside_is_adjusting():
    """The reach overshoots the knife by 14 cm; the teacher creeps back toward it for 20 s, too
    slowly to count as a movement, then makes a quick small step that takes the hand 1 cm
    further from the knife, rests, and closes in with fine steps. The creep is the fine grasp's
    start, so "approach knife" ends where the reach stopped, not after the step aside."""
    s = table_scene(Script())
    g = grasp_point()
    s.hold(1.0).move(g + [0.0, 0.14, 0.05], 3.0).mark("reach_end").hold(0.5).mark("creep_start")
    s.move(g + [0.0, 0.07, 0.05], 20.0).mark("creep_end").hold(0.2)
    s.by(dy=0.007, dz=0.007, seconds=1.2).mark("aside_end").hold(3.0)
    s.move(g + [0.0, 0.02, 0.02], 6.0).hold(0.8).move(g, 4.0).hold(0.4).close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    m = s.marks
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    assert m["reach_end"] - 0.15 <= ends(result)["approach knife"] <= m["creep_start"] + 3.0


def test_a_transport_that_climbs_on_after_the_lift_is_not_the_lift():
    """The knife is lifted 7 cm straight up; after a short rest the hand carries it toward the
    placemat climbing 16 cm on the way over 26 cm sideways (more up than a third of its path, less
    than sideways): the object was clear after the first movement, so "move up knife" ends in the
    rest, not after the climb."""
    s = table_scene(Script())
    g = grasp_point()
    s.hold(1.0).move(g + [0.0, 0.0, 0.10], 3.0).hold(1.0).move(g, 4.0).hold(0.4).close()
    s.hold(0.8).mark("lift_start").by(dz=0.07, seconds=1.5).mark("lift_end").hold(0.5).mark("transport_start")
    r = release_point()
    s.move([g[0], g[1] - 0.26, g[2] + 0.23], 2.5).hold(0.4)
    s.move([r[0], r[1], g[2] + 0.23], 3.0).hold(0.8)
    s.move(r + [0.0, 0.0, 0.05], 3.0).hold(1.2).move(r, 4.0).hold(0.4).open()
    retreat(s)
    m = s.marks
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    assert m["lift_end"] - 0.15 <= ends(result)["move up knife"] <= m["transport_start"] + 0.15


def test_a_slow_approach_twice_as_fast_as_the_last_fine_step_is_still_the_fine_grasp():
    """The reach stops 10 cm from the knife; after a pause the hand closes in on it in one slow
    movement (48 mm/s at its peak, a seventh of the reach's), rests, makes a last small step
    (20 mm/s) and closes. The slow movement heads straight for where the hand closes: it is the
    fine grasp, although it is more than twice as fast as the step after it (that rule keeps a
    descent that runs into the fine place with the descent; before a grasp there is no descent)."""
    s = table_scene(Script())
    g = grasp_point()
    s.hold(1.0).move(g + [0.0, 0.10, 0.006], 2.5).mark("reach_end").hold(0.7).mark("fine_start")
    s.move(g + [0.0, 0.0, 0.006], 3.9).hold(0.4).move(g, 0.56).hold(0.4).close()
    lift(s)
    r = release_point()
    here = np.array(s.pos[-1])
    s.move([r[0], r[1], here[2]], 3.0).hold(0.8).move(r + [0.0, 0.0, 0.05], 2.0).hold(1.0)
    s.move(r + [0.0, 0.0, 0.02], 1.5).hold(0.5).move(r, 1.04).hold(0.4).open()  # last step 36 mm/s
    retreat(s)
    m = s.marks
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    assert m["reach_end"] - 0.15 <= ends(result)["approach knife"] <= m["fine_start"] + 0.15


def test_a_long_slow_drop_before_the_fine_place_is_the_descent():
    """After the transport the hand lowers the knife 8 cm straight down as slowly as the fine steps
    after it (35 mm/s at its peak against 28 and 31), pauses, then places it in two short steps (1.5
    and 2.5 cm): a fine place adjusts the last centimetres, so "move knife down to placemat" ends in
    the pause after the drop, not in the pause before it."""
    s = table_scene(Script())
    reach_with_correction(s)
    s.close()
    lift(s)
    r = release_point()
    s.move(r + [0.0, 0.0, 0.12], 3.0).mark("transport_end").hold(0.8)
    s.move(r + [0.0, 0.0, 0.04], 4.3).mark("descent_end").hold(1.2).mark("place_start")  # 35 mm/s
    s.move(r + [0.0, 0.0, 0.025], 1.0).hold(0.5).move(r, 1.5).hold(0.4).open()  # 28 and 31 mm/s
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = s.marks
    assert m["descent_end"] - 0.15 <= ends(result)["move knife down to placemat"] <= m["place_start"] + 0.15


def test_slow_movements_before_the_descent_are_the_transport():
    """After the transport the hand slides slowly sideways toward the spot above the placemat (7 cm at
    44 mm/s), pauses, lowers the knife 7 cm as slowly, pauses and places it in two short steps: the fine
    place comes after the descent, so "carry knife to placemat" (which takes the descent before a
    release) ends in the pause after the drop, not where the slow slide begins."""
    s = table_scene(Script())
    reach_with_correction(s)
    s.close()
    lift(s)
    r = release_point()
    s.move(r + [0.0, 0.07, 0.10], 3.0).hold(0.5)
    s.move(r + [0.0, 0.0, 0.10], 3.0).hold(0.8)  # 44 mm/s, level, 2.2 cm nearer the release point
    s.move(r + [0.0, 0.0, 0.03], 3.75).mark("descent_end").hold(1.2).mark("place_start")  # 35 mm/s
    s.move(r + [0.0, 0.0, 0.015], 1.0).hold(0.5).move(r, 1.0).hold(0.4).open()  # 28 mm/s
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, CARRY, PLACE)
    m = s.marks
    assert m["descent_end"] - 0.15 <= ends(result)["carry knife to placemat"] <= m["place_start"] + 0.15


def test_a_small_correction_joined_to_the_lift_is_still_the_lift():
    """The hand lifts the knife 14 cm and, just before it has stopped, corrects it 1.4 cm sideways (a
    sub-movement that does not rise, with no rest between), rests, then transports: "move up knife"
    ends in the rest after the correction, not where the rising stops."""
    s = table_scene(Script())
    reach_with_correction(s)
    s.close().hold(0.8)
    here = np.array(s.pos[-1])
    s.move_and_correct(here + [0.0, 0.0, 0.14], 2.0, [0.012, -0.008, 0.0], 1.0, 0.15).mark("lift_end")
    s.hold(1.0).mark("transport_start")
    transport_and_descend(s)
    s.open()
    retreat(s)
    result = learn(s, APPROACH, GRASP, MOVE_UP, MOVE_DOWN, PLACE)
    m = s.marks
    assert m["lift_end"] - 0.15 <= ends(result)["move up knife"] <= m["transport_start"] + 0.15
