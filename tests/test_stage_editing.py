"""Insert and delete a step in any stage (issue 20), on a learned Lay out Table (the Fig 6-1 tree)."""

import json
from pathlib import Path

import pytest

from teachbot.app import build_manager, open_knowledge_base
from teachbot.execution.learned import load_learned, save_learned
from teachbot.grammar import Grammar
from teachbot.learning.storage import learned_task_from_result

TASKS = Path(__file__).resolve().parents[1] / "teachbot" / "data" / "tasks"
STRUCTURE = json.loads((TASKS / "lay_out_table.json").read_text(encoding="utf-8"))


@pytest.fixture
def taught(tmp_path, learned_lay_out_table):
    """A dialogue back in the practice stage of a learned Lay out Table, and the stretches it learned."""
    grammar = Grammar()
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    slots = lambda name: (s.as_dict() if (s := grammar.parse_name(name)) else None)  # noqa: E731
    task = kb.import_structure(STRUCTURE, slots=slots, learned=True)
    learned = learned_task_from_result(learned_lay_out_table)
    save_learned(kb, task.id, learned)
    kb.start_session(task.id, stage="practice")
    manager = build_manager(kb)
    for line in ("hi robot", "i would like to teach you a task", "yes"):
        manager.handle_text(line)
    assert manager.current == "practice"
    return manager, task.id, {p.name: (p.start, p.end) for p in learned.primitives}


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
