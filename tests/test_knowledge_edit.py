"""Changing a stored task tree (issue 20): a step inserted, a subtree deleted with what hangs on it, a
subtree copied into another task; on both backends (``new_base``)."""

import numpy as np

from teachbot.knowledge.base import KnowledgeBase

TREE = {"name": "lay out table", "children": [
    {"name": "lay out knife", "children": [{"name": "pick up knife", "hand_actions": ["close"]},
                                           {"name": "place knife onto placemat", "hand_actions": ["open"]}]},
    {"name": "lay out fork", "children": [{"name": "pick up fork", "hand_actions": ["close"]},
                                          {"name": "place fork onto placemat", "hand_actions": ["open"]}]}]}


def _node(kb, task_id, name):
    return next(n for n in kb.task(task_id).root.walk() if n.name == name)


def test_a_deleted_subtree_takes_what_hangs_on_it_and_leaves_the_rest(new_base):
    kb = KnowledgeBase(new_base())
    task = kb.import_structure(TREE)
    fork = _node(kb, task.id, "lay out fork")
    picked = _node(kb, task.id, "pick up fork")
    kb.add_demonstration(task.id, {"step": True}, node_id=picked.id)
    kb.add_demonstration(task.id, {"whole": True})
    kb.save_array(task.id, "reused_subtask", np.ones((2, 3)), node_id=fork.id, meta={"x": 1})
    session = kb.start_session(task.id, stage="introduction")
    kb.update_session(session.id, cursor_id=picked.id)
    kb.delete_node(fork.id)
    root = kb.task(task.id).root
    assert root.to_structure() == {"name": "lay out table", "children": [TREE["children"][0]]}
    assert root.child_count == 1
    assert kb.demonstration_entries(task.id) == [(None, {"whole": True})]  # the step demonstration went
    assert kb.node_arrays(task.id, "reused_subtask") == []
    assert kb.session(session.id).cursor_id is None and kb.session(session.id).stage == "introduction"
    assert [t.name for t in kb.tasks()].count("pick up fork") == 0  # no orphan became a task of its own


def test_an_inserted_step_is_empty_and_the_later_ones_move_on(new_base):
    kb = KnowledgeBase(new_base())
    task = kb.import_structure(TREE)
    knife = _node(kb, task.id, "lay out knife")
    new_id = kb.insert_node(knife.id, 1)
    knife = _node(kb, task.id, "lay out knife")
    assert [c.name for c in knife.children] == ["pick up knife", None, "place knife onto placemat"]
    assert [c.position for c in knife.children] == [0, 1, 2] and knife.child_count == 3
    assert knife.children[1].id == new_id and knife.children[1].child_count is None


def test_a_copied_subtree_is_a_copy(new_base):
    kb = KnowledgeBase(new_base())
    source = kb.import_structure(TREE)
    target = kb.import_structure({"name": "set table", "children": [{"name": "x", "hand_actions": []}]})
    slot = _node(kb, target.id, "x")
    kb.copy_subtree(_node(kb, source.id, "lay out knife").id, slot.id)
    copied = kb.find_node_in(slot.id)
    assert copied.to_structure() == TREE["children"][0]
    assert {n.id for n in copied.walk()}.isdisjoint({n.id for n in kb.task(source.id).root.walk()})
    assert kb.task(source.id).root.to_structure() == TREE
