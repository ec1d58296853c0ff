"""A learned subtask offered as a start for the same kind of object (issue 20): "pick up spoon" where "pick
up knife" was learned takes its hand action and its learned part re-anchored on the spoon, is not
learned until demonstrated, and gives learning the old demonstration as prior evidence."""

import pytest

from reusing import STRUCTURE, new_introduction, say
from teachbot.stages.reuse import ANCHORED_KIND, reused_parts, task_priors


@pytest.fixture
def base(learned_table_base, learned_lay_out_table):
    """Lay out Table with its learned motion and the learning record of the demonstration it came from."""
    kb, task_id = learned_table_base
    kb.save_record(task_id, "learning_result", learned_lay_out_table.to_json())
    return kb, task_id


def leaves(node: dict) -> list[str]:
    return [node["name"]] if not node.get("children") else [n for c in node["children"] for n in leaves(c)]


def test_pick_up_spoon_starts_from_pick_up_knife_reanchored_on_the_spoon(base, learned_lay_out_table):
    """In Fig 6-1, pick up knife is approach, grasp and move up knife: pick up spoon gets those steps on
    the spoon, grasp spoon the close, and the learned part of pick up knife on the spoon; a cup (round,
    not held as the knife was) gets no such offer; lay out knife, reused as it was, carries its prior
    too (the votes of the reference's approach 2)."""
    kb, _ = base
    manager = new_introduction(kb, "three")
    said = say(manager, "the subtask name is pick up spoon")
    assert "learned pick up knife before" in said
    assert "approach spoon, grasp spoon, and move up spoon" in said and "still demonstrate" in said
    said = say(manager, "yes")
    assert "moved what i learned of pick up knife onto the spoon" in said and "second step" in said
    said = say(manager, "the subtask name is pick up cup")
    assert "learned pick up knife before" not in said and "have the same steps" not in said
    say(manager, "yes")  # the name read back
    say(manager, "it is a primitive subtask and the hand action is close gripper")
    say(manager, "yes")
    said = say(manager, "the subtask name is lay out knife")
    assert "shall i use what i learned" in said
    say(manager, "yes")
    task_id = manager.ctx.task_id
    node = next(n for n in kb.task(task_id).root.walk() if n.name == "pick up spoon")
    assert [(c.name, c.hand_actions) for c in node.children] == [
        ("approach spoon", []), ("grasp spoon", ["close"]), ("move up spoon", [])]
    assert [p.name for p in reused_parts(kb, task_id)] == ["lay out knife"]  # pick up spoon is only a start
    [part] = reused_parts(kb, task_id, ANCHORED_KIND)
    assert (part.name, part.source_node, part.old_object) == ("pick up spoon", "pick up knife", "knife")
    assert "knife" not in part.learned.engaged_objects() and part.learned.engaged_objects()[0] == "spoon"
    assert [s.kind for s in part.learned.skills] == ["close"]
    # the prior: the old demonstration's spans of pick up knife's steps, its close in grasp knife
    old = {s.primitive: s for s in learned_lay_out_table.spans}
    steps = ("approach knife", "grasp knife", "move up knife")
    close = next(s.t for s in learned_lay_out_table.skills if s.primitive == "grasp knife")
    knife, spoon = task_priors(kb, task_id)
    assert spoon.primitives == ("approach spoon", "grasp spoon", "move up spoon")
    assert spoon.source == "pick up knife in lay out table"
    assert spoon.durations_s == pytest.approx(tuple(old[n].end - old[n].start for n in steps))
    assert [(e.kind, e.primitive) for e in spoon.key_events] == [("close", 1)]
    assert spoon.key_events[0].offset_s == pytest.approx(close - old["grasp knife"].start)
    names = leaves(STRUCTURE["children"][0])  # the file's primitives of lay out knife, in order
    assert knife.primitives == tuple(names)
    assert [(e.kind, names[e.primitive]) for e in knife.key_events] == [("close", "grasp knife"),
                                                                        ("open", "place knife onto placemat")]
