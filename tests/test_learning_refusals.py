"""Demonstrations that cannot be learned honestly: absurd records, unseen or never-grasped
objects, hand actions the demonstration does not show; and what the robot says about them."""

import copy
import subprocess
import sys

import pytest

from learning_recordings import Script, lift, reach_with_correction, retreat, table_scene, transport_and_descend
from teachbot.errors import FormatError
from teachbot.learning.demonstration import demonstration_from_dict
from teachbot.learning.failure import FailureCause
from teachbot.learning.learner import Learner
from teachbot.learning.task import Slots, task_from_primitives


def knife_record() -> dict:
    s = table_scene(Script())
    reach_with_correction(s)
    s.close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    return s.record()


RECORD = knife_record()


def _set(path, value):
    def mutate(r):
        target = r
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value(target[path[-1]]) if callable(value) else value
    return mutate


def _nan_time(t):
    t = list(t)
    t[5] = float("nan")
    return t


def _inf_pose(p):
    p = [list(x) for x in p]
    p[3][0] = float("inf")
    return p


def _swap(t):
    t = list(t)
    t[4], t[5] = t[5], t[4]
    return t


@pytest.mark.parametrize("mutate, key", [
    (_set(("samples", "t"), _nan_time), "samples.t"),
    (_set(("samples", "t"), _swap), "samples.t"),
    (_set(("samples", "pose"), _inf_pose), "samples.pose"),
    (_set(("rate_hz",), 1e308), "rate_hz"),
    (_set(("rate_hz",), float("inf")), "rate_hz"),
    (_set(("samples", "gripper"), lambda g: [0.5] + list(g[1:])), "samples.gripper"),
    (_set(("events",), [{"t": 1.0, "kind": "cue", "text": "next step"}] * 4000), "events"),
    (_set(("events",), [{"t": float("nan"), "kind": "cue", "text": "next step"}]), "events[0].t"),
    (_set(("samples", "pose"), lambda p: [[x[0] + 1e6] + list(x[1:]) for x in p]), "samples.pose"),
    (_set(("robot_start",), [0, 0, float("nan"), 0, 0, 0, 1]), "robot_start"),
])
def test_absurd_recordings_are_refused_naming_the_key(mutate, key):
    record = copy.deepcopy(RECORD)
    mutate(record)
    with pytest.raises(FormatError) as err:
        demonstration_from_dict(record, "demo.json")
    assert err.value.key == key and "demo.json" in str(err.value)


def test_learn_of_a_file_that_is_not_utf8_json_says_so(tmp_path):
    bad = tmp_path / "demo.json"
    bad.write_bytes(b"\xff\xfe\x00\x81 not text")
    out = subprocess.run([sys.executable, "-m", "teachbot.cli", "learn", str(bad), "--task", "lay out table"],
                         capture_output=True, text=True)
    assert out.returncode != 0
    assert "not UTF-8" in out.stderr and "Traceback" not in out.stderr


PRIMS = [("pick up knife", Slots("pick up", None, None, "knife"), ("close",)),
         ("place knife onto placemat", Slots("place", "onto", None, "knife", None, "placemat"), ("open",))]


def test_an_object_the_task_names_but_never_grasped_is_a_failure_not_a_success():
    """The task picks up a fork; the fork is on the table, but the demonstration grasps the knife."""
    record = copy.deepcopy(RECORD)
    record["objects"].append({"name": "fork", "model": "fork", "pose": [0.40, 0.35, 0.03, 0, 0, 0, 1]})
    prims = [("pick up fork", Slots("pick up", None, None, "fork"), ("close",)),
             ("place fork onto placemat", Slots("place", "onto", None, "fork", None, "placemat"), ("open",))]
    result = Learner().learn(demonstration_from_dict(record), task_from_primitives("lay out fork", prims))
    assert not result.success and result.generalization is None
    assert result.failure.cause == FailureCause.OBJECT_NOT_ENGAGED
    assert result.failure.object == "fork" and result.failure.primitive == "pick up fork"
    assert result.to_json()["failure"]["cause"] == "object not engaged"


def test_an_object_the_exploration_did_not_find_is_a_failure():
    """"put spoon in cup" with only knife and placemat on the table (and nothing unnamed)."""
    prims = [("pick up spoon", Slots("pick up", None, None, "spoon"), ("close",)),
             ("put spoon in cup", Slots("put", "in", None, "spoon", None, "cup"), ("open",))]
    result = Learner().learn(demonstration_from_dict(RECORD), task_from_primitives("spoon in cup", prims))
    assert not result.success
    assert result.failure.cause == FailureCause.OBJECT_NOT_SEEN and result.failure.object == "spoon"


def test_an_unnamed_object_may_be_the_one_the_task_names():
    record = copy.deepcopy(RECORD)
    record["objects"][1]["name"] = None  # the knife cannot be named yet
    result = Learner().learn(demonstration_from_dict(record), task_from_primitives("knife", PRIMS))
    assert result.success and result.objects[0].name == "knife" and result.objects[0].name_inferred


def test_a_hand_action_the_demonstration_does_not_show_is_named():
    demo = demonstration_from_dict(RECORD)
    demo.gripper[:] = 0
    result = Learner().learn(demo, task_from_primitives("knife", PRIMS))
    assert not result.success
    f = result.failure
    assert f.cause == FailureCause.HAND_ACTION_NOT_SHOWN and f.primitive == "pick up knife"
    assert (f.hand_action, f.introduced, f.shown) == ("close", 1, 0)


def test_the_robot_says_the_failure_in_the_teachers_words():
    from teachbot.dialogue.wording import Wording
    from teachbot.learning.failure import LearningFailure

    w = Wording()
    unseen = w.render("learning_failure_reason", failure=LearningFailure(FailureCause.OBJECT_NOT_SEEN,
                                                                         "pick up spoon", "spoon"))
    assert "spoon" in unseen and "it is ready" in unseen
    missing = w.render("learning_failure_reason", failure=LearningFailure(
        FailureCause.HAND_ACTION_NOT_SHOWN, "pick up knife", hand_action="close", introduced=1, shown=0))
    assert "pick up knife" in missing and "never" in missing
    assert w.render("objects_not_seen", names=["spoon", "cup"]) == (
        "I cannot see a spoon and a cup; please put them in my workspace and say 'it is ready'.")


def test_a_task_whose_objects_are_not_on_the_table_is_not_demonstrated(tmp_path):
    """The demonstration stage: "put spoon in cup" with knife, fork and placemat on the table."""
    from teachbot.app import build_manager, open_knowledge_base
    from teachbot.dialogue.transcript import play_teacher_side

    script = tmp_path / "spoon.transcript"
    script.write_text("\n".join([
        "T: hi robot", "T: I would like to teach you a task", "T: it is ready", "T: no",
        "T: the task name is put spoon in cup and it has two steps", "T: yes",
        "T: the subtask name is pick up spoon and it is a primitive subtask and the hand action is close gripper",
        "T: yes",
        "T: the subtask name is place spoon into cup and it is a primitive subtask and the hand action is open "
        "gripper",
        "T: go to the next teaching and learning stage", "T: it is ready",
        "T: teleoperation system follow me", ""]), encoding="utf-8")
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    manager = build_manager(kb, {"scene": "lay_out_table_demo"})
    try:
        said = play_teacher_side(manager, script)
    finally:
        manager.close()
    text = " ".join(str(x) for x in said)
    assert "demonstrate task in whole stage" in text
    assert text.count("I cannot see a spoon and a cup") == 2  # after the exploration, and when asked to follow
    assert "I am following you now" not in text
