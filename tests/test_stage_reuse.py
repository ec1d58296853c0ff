"""Teach once, reuse (issue 20): a learned subtask named in a new introduction is offered; yes copies it
with its learned part, no introduces it afresh; a learned subtask is found for "please perform X"."""

import pytest

from reusing import STRUCTURE, new_introduction, say
from teachbot.execution.subtasks import find_learned_subtask
from teachbot.stages.reuse import reused_parts


@pytest.fixture
def base(learned_table_base):
    """A knowledge base that holds Lay out Table (the reference's Fig 6-1 tree) with its learned motion."""
    return learned_table_base


def _node(kb, task_id, name):
    return next(n for n in kb.task(task_id).root.walk() if n.name == name)


def test_a_learned_subtask_is_offered_and_yes_copies_it_with_its_learned_part(base):
    kb, source_id = base
    manager = new_introduction(kb, "two")
    said = say(manager, "the subtask name is lay out knife")
    assert "learned lay out knife before" in said and "shall i use what i learned" in said
    said = say(manager, "yes")
    assert "second step" in said  # nothing more is asked about lay out knife
    new_id = manager.ctx.task_id
    assert new_id != source_id
    copied = _node(kb, new_id, "lay out knife").to_structure()
    assert copied == STRUCTURE["children"][0]  # the whole subtree, as the file describes it
    assert _node(kb, new_id, "lay out knife").id != _node(kb, source_id, "lay out knife").id  # a copy
    parts = reused_parts(kb, new_id)
    assert [(p.name, p.source_task) for p in parts] == [("lay out knife", "lay out table")]
    assert [s.kind for s in parts[0].learned.skills] == ["close", "open"]
    assert parts[0].learned.engaged_objects() == ["knife", "placemat"]
    assert _node(kb, source_id, "lay out knife").to_structure() == STRUCTURE["children"][0]  # the source is intact


def test_no_introduces_the_subtask_afresh(base):
    kb, _ = base
    manager = new_introduction(kb, "two")
    assert "shall i use what i learned" in say(manager, "the subtask name is lay out fork")
    said = say(manager, "no")
    assert "afresh" in said and "how many steps" in said
    node = _node(kb, manager.ctx.task_id, "lay out fork")
    assert node.child_count is None and node.children == []
    assert reused_parts(kb, manager.ctx.task_id) == []


def test_a_name_with_the_same_slots_is_offered_too(base):
    kb, _ = base
    manager = new_introduction(kb, "two")
    said = say(manager, "the subtask name is lay out the knife")
    assert "learned lay out knife before" in said and "sounds the same" in said


def test_another_object_is_not_the_same_subtask(base):
    kb, _ = base
    manager = new_introduction(kb, "two")
    said = say(manager, "the subtask name is lay out spoon")
    assert "shall i use" not in said and "lay out spoon" in said


def test_a_subtask_that_starts_holding_says_what_comes_first(base):
    kb, source_id = base
    found = find_learned_subtask(kb, "place knife", None)
    assert found.task.id == source_id and found.needs_first == "pick up knife"
    assert find_learned_subtask(kb, "lay out fork", None).needs_first is None
    assert find_learned_subtask(kb, "lay out table", None) is None  # a whole task is not a subtask


def test_a_rename_that_keeps_the_objects_keeps_the_reuse(base):
    """After the introduction, renaming a reused subtask or one of its steps (same objects) keeps it reused
    under the new names, so "you do" and the learning report still find it."""
    kb, _ = base
    manager = new_introduction(kb, "two")
    for line in ("the subtask name is lay out knife", "yes", "the subtask name is lay out fork", "yes"):
        say(manager, line)
    assert manager.current != "introduction"  # the structure is complete
    new_id = manager.ctx.task_id
    say(manager, "tell me about lay out knife")
    assert "changed from lay out knife to arrange knife" in say(manager, "the subtask name is arrange knife")
    say(manager, "tell me about grasp knife")
    assert "changed from grasp knife to grab knife" in say(manager, "the subtask name is grab knife")
    parts = {p.name: p for p in reused_parts(kb, new_id)}
    assert set(parts) == {"arrange knife", "lay out fork"}
    knife = parts["arrange knife"]
    assert knife.learned.task_name == "arrange knife" and knife.source_task == "lay out table"
    assert [p.name for p in knife.learned.primitives] == ["approach knife", "grab knife", "move up knife",
                                                          "move knife down to placemat", "place knife onto placemat"]
