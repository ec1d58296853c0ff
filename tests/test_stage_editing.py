"""Changing the structure in any stage (issue 20), on a learned Lay out Table (the Fig 6-1 tree): inserting
and deleting a step, renaming a node, changing its hand actions or its objects."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from teachbot.app import open_knowledge_base
from teachbot.dialogue.manager import DialogueManager
from teachbot.execution.learned import load_learned, save_learned
from teachbot.grammar import Grammar
from teachbot.learning.storage import learned_task_from_result

TASKS = Path(__file__).resolve().parents[1] / "teachbot" / "data" / "tasks"
STRUCTURE = json.loads((TASKS / "lay_out_table.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def saved(tmp_path_factory, learned_lay_out_table):
    """A knowledge base file with a learned Lay out Table whose teaching stands in the practice stage, the
    grammar, the task's id and the stretches it learned (made once: each test works on a copy)."""
    grammar = Grammar()
    path = tmp_path_factory.mktemp("taught") / "kb.sqlite"
    kb = open_knowledge_base(path)
    slots = lambda name: (s.as_dict() if (s := grammar.parse_name(name)) else None)  # noqa: E731
    task = kb.import_structure(STRUCTURE, slots=slots, learned=True)
    learned = learned_task_from_result(learned_lay_out_table)
    save_learned(kb, task.id, learned)
    kb.start_session(task.id, stage="practice")
    kb.close()
    return path, grammar, task.id, {p.name: (p.start, p.end) for p in learned.primitives}


@pytest.fixture
def taught(tmp_path, saved):
    """A dialogue back in the practice stage of a learned Lay out Table, and the stretches it learned."""
    path, grammar, task_id, stretches = saved
    shutil.copy(path, tmp_path / "kb.sqlite")
    manager = DialogueManager(open_knowledge_base(tmp_path / "kb.sqlite"), grammar=grammar)
    for line in ("hi robot", "i would like to teach you a task", "yes"):
        manager.handle_text(line)
    assert manager.current == "practice"
    manager.kb_path = tmp_path / "kb.sqlite"
    yield manager, task_id, stretches
    manager.close()


def _say(manager, text):
    return " ".join(manager.handle_text(text).utterances).lower()


def _children(manager, task_id, name):
    node = next(n for n in manager.kb.task(task_id).root.walk() if n.name == name)
    return [c.name for c in node.children]


def test_deleting_a_learned_step_keeps_its_motion_with_its_neighbour(taught):
    manager, task_id, stretches = taught
    said = _say(manager, "delete the step move up knife")
    assert "deleted move up knife from pick up knife" in said and "now belongs to grasp knife" in said
    assert "pick up knife needs a new demonstration" in said
    assert _children(manager, task_id, "pick up knife") == ["approach knife", "grasp knife"]
    learned = {p.name: (p.start, p.end) for p in load_learned(manager.kb, task_id).primitives}
    assert "move up knife" not in learned
    assert learned["grasp knife"] == (stretches["grasp knife"][0], stretches["move up knife"][1])
    assert learned["place knife onto placemat"] == stretches["place knife onto placemat"]  # elsewhere unchanged
    assert manager.current == "practice"
    said = _say(manager, "go to the practice stage")
    assert "pick up knife changed after i learned it" in said


def test_inserting_a_step_asks_about_it_in_the_introduction(taught):
    manager, task_id, _ = taught
    said = _say(manager, "insert a step before place knife onto placemat")
    assert "inserted a new step before place knife onto placemat in place knife" in said
    assert manager.current == "introduction" and "tell me the name of this subtask" in said
    assert _children(manager, task_id, "place knife") == ["move knife down to placemat", None,
                                                          "place knife onto placemat"]
    node = next(n for n in manager.kb.task(task_id).root.walk() if n.name == "place knife")
    assert node.child_count == 3
    _say(manager, "the subtask name is lower knife and it is a primitive subtask and there is no hand action")
    _say(manager, "yes")
    assert _children(manager, task_id, "place knife")[1] == "lower knife"


def test_what_cannot_be_edited_is_refused_and_nothing_changes(taught):
    manager, task_id, _ = taught
    before = manager.kb.task(task_id).root.to_structure()
    assert "is the whole task" in _say(manager, "delete the step lay out table")
    assert "do not know" in _say(manager, "delete the step pick up spoon")
    assert "is the only step" not in _say(manager, "delete the step lay out fork")  # it has a sibling
    manager2_before = manager.kb.task(task_id).root.to_structure()
    assert manager2_before != before  # lay out fork went
    assert "is the only step" in _say(manager, "delete the step lay out knife")
    assert manager.kb.task(task_id).root.to_structure() == manager2_before


def _stored(manager, task_id):
    """(the tree's nodes by name with their hand actions, the learned stretches by name, the parts marked as
    needing a demonstration) as a second connection to the knowledge base file reads them."""
    kb = open_knowledge_base(manager.kb_path)
    try:
        nodes = {n.name: n.hand_actions for n in kb.task(task_id).root.walk()}
        stretches = {p.name: (p.start, p.end) for p in load_learned(kb, task_id).primitives}
        marked = (kb.load_record(task_id, "needs_demonstration") or {}).get("parts", [])
    finally:
        kb.close()
    return nodes, stretches, marked


def _motion(manager, task_id):
    """The learned motion's stored arrays (Γ_W, frames, speeds; names are in its metadata)."""
    kb = open_knowledge_base(manager.kb_path)
    try:
        return kb.load_array_with_meta(task_id, "learned_task")[0]
    finally:
        kb.close()


def test_a_rename_in_practice_keeps_the_learned_motion(taught):
    manager, task_id, stretches = taught
    motion = _motion(manager, task_id)
    assert "which step do you mean" in _say(manager, "the subtask name is grab knife")
    assert "do not know a task or subtask called pick up spoon" in _say(manager, "tell me about pick up spoon")
    assert "knife is an object. i talk about objects" in _say(manager, "tell me about knife")
    said = _say(manager, "tell me about grasp knife")
    assert "its name is grasp knife. it is a primitive subtask with close gripper" in said
    said = _say(manager, "the subtask name is grab knife")
    assert "the name has changed from grasp knife to grab knife" in said
    assert "motion i learned for it stays" in said and "new demonstration" not in said
    nodes, learned, marked = _stored(manager, task_id)
    assert _children(manager, task_id, "pick up knife") == ["approach knife", "grab knife", "move up knife"]
    assert nodes["grab knife"] == ["close"] and "grasp knife" not in nodes
    assert learned["grab knife"] == stretches["grasp knife"] and "grasp knife" not in learned
    assert {k: v for k, v in learned.items() if k != "grab knife"} == \
        {k: v for k, v in stretches.items() if k != "grasp knife"}
    assert marked == []
    assert np.array_equal(_motion(manager, task_id), motion)
    assert manager.current == "practice"
    said = _say(manager, "go to the practice stage")
    assert "changed after i learned" not in said


def test_a_rename_is_checked_as_in_the_introduction(taught):
    manager, task_id, _ = taught
    before = _stored(manager, task_id)
    _say(manager, "tell me about grasp knife")
    assert "already has a step called lay out fork" in _say(manager, "the subtask name is lay out fork")
    said = _say(manager, "the subtask name is put knife")  # a primitive putting something must say where
    assert "put knife" in said and "name has changed" not in said
    assert "do not know the word" in _say(manager, "the subtask name is grasp zorblat")
    assert "already called grasp knife" in _say(manager, "the subtask name is grasp knife")
    assert _stored(manager, task_id) == before


def test_new_hand_actions_of_a_learned_step_need_a_new_demonstration(taught):
    manager, task_id, stretches = taught
    _say(manager, "go to the step by step stage")
    assert manager.current == "stepwise"
    _say(manager, "the next subtask is approach knife")
    said = _say(manager, "the hand action is open gripper")
    assert "the hand action of approach knife is now open gripper" in said
    assert "approach knife with other hand actions, so it needs a new demonstration" in said
    nodes, learned, marked = _stored(manager, task_id)
    assert nodes["approach knife"] == ["open"] and nodes["grasp knife"] == ["close"]
    assert learned == stretches  # nothing learned is lost
    assert marked == ["approach knife"]
    assert "only a primitive subtask has hand actions" in (_say(manager, "tell me about pick up knife")
                                                           + _say(manager, "the hand action is close gripper"))
    said = _say(manager, "go to the practice stage")
    assert "approach knife changed after i learned it, so it needs a new demonstration" in said


def test_other_objects_in_the_demonstration_stage_need_a_new_demonstration(taught):
    manager, task_id, stretches = taught
    _say(manager, "go to the demonstrate task in whole stage")
    assert manager.current == "demonstration"
    _say(manager, "tell me about place fork onto placemat")
    said = _say(manager, "the involved objects are spoon and plate")
    assert "the name has changed from place fork onto placemat to place spoon onto plate" in said
    assert "involves other objects" in said and "needs a new demonstration" in said
    nodes, learned, marked = _stored(manager, task_id)
    assert nodes["place spoon onto plate"] == ["open"] and "place fork onto placemat" not in nodes
    assert learned["place spoon onto plate"] == stretches["place fork onto placemat"]
    assert {k: v for k, v in learned.items() if k != "place spoon onto plate"} == \
        {k: v for k, v in stretches.items() if k != "place fork onto placemat"}
    assert marked == ["place spoon onto plate"]


def test_you_do_outside_the_demonstration_says_where_it_works(taught):
    manager, _, _ = taught
    said = _say(manager, "you do pick up knife")
    assert "only inside a demonstration of the whole task" in said and "please perform pick up knife" in said
    assert "not a subtask i have learned" in _say(manager, "you do pick up spoon")
    assert manager.current == "practice"



def test_a_rename_in_the_introduction_keeps_the_learned_motion(taught):
    manager, task_id, stretches = taught
    for line in ("go to the overall task introduction stage", "go to its child subtask", "go to its child subtask",
                 "go to its child subtask", "go to its next subtask"):
        said = _say(manager, line)
    assert "this subtask is grasp knife" in said
    assert "tell me the name of this subtask" in _say(manager, "no")
    _say(manager, "the subtask name is grab knife")
    said = _say(manager, "yes")
    assert "i had learned it under its old name; the motion i learned for it stays" in said
    nodes, learned, marked = _stored(manager, task_id)
    assert nodes["grab knife"] == ["close"] and "grasp knife" not in nodes
    assert learned["grab knife"] == stretches["grasp knife"] and "grasp knife" not in learned
    assert marked == []



def test_the_background_and_learning_stages_change_the_structure_the_same_way(taught):
    manager, task_id, stretches = taught
    _say(manager, "go to the learning stage")
    assert manager.current == "learning"
    _say(manager, "tell me about pick up fork")
    said = _say(manager, "there is no hand action")
    assert "pick up fork now has no hand action" in said and "needs a new demonstration" in said
    _say(manager, "go to the check background knowledge stage")
    assert manager.current == "background"
    _say(manager, "tell me about place fork onto placemat")
    said = _say(manager, "the subtask name is put fork onto placemat")
    assert "the name has changed from place fork onto placemat to put fork onto placemat" in said
    assert "motion i learned for it stays" in said
    nodes, learned, marked = _stored(manager, task_id)
    assert nodes["pick up fork"] == [] and nodes["put fork onto placemat"] == ["open"]
    assert learned["put fork onto placemat"] == stretches["place fork onto placemat"]
    assert marked == ["pick up fork"]


def test_a_rename_in_the_introduction_taken_back_gives_the_motion_its_old_name(taught):
    from teachbot.dialogue.confirmation import ConfirmationPolicy

    manager, task_id, stretches = taught
    manager.ctx.confirmation = ConfirmationPolicy(streak=0)  # answers are read back and kept at once
    _say(manager, "insert a step after approach knife")  # the introduction asks about the new step
    assert "this subtask is approach knife" in _say(manager, "go to its previous subtask")
    _say(manager, "no")
    said = _say(manager, "the subtask name is carry knife")
    assert "the subtask name is carry knife" in said and "motion i learned for it stays" in said
    assert _stored(manager, task_id)[1]["carry knife"] == stretches["approach knife"]
    _say(manager, "no")  # taken back: the node is asked about again, the motion has its old name
    nodes, learned, _ = _stored(manager, task_id)
    assert learned["approach knife"] == stretches["approach knife"] and "carry knife" not in learned
    assert "is this right" in _say(manager, "the subtask name is lift knife")  # asked after a correction
    assert "motion i learned for it stays" in _say(manager, "yes")
    nodes, learned, marked = _stored(manager, task_id)
    assert nodes["lift knife"] == [] and "approach knife" not in nodes
    assert learned["lift knife"] == stretches["approach knife"] and "approach knife" not in learned
    assert marked == ["pick up knife"]  # by the inserted step, not by the rename
