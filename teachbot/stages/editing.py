"""Changing the task structure in any stage (issue 20).

"insert a step after X" and "delete the step X" are taken in every teaching stage. Renaming a node and
changing its hand actions or its objects use the introduction's own answers ("the subtask name is
X", "the hand action is close gripper", "the involved objects are spoon and placemat"); outside the
introduction and the background stage they apply to the node the teacher last asked about ("tell me
about pick up knife"), or in the step-by-step stage to the subtask being taught.

A change to a part that was learned marks that part as needing a new demonstration, and says so;
nothing learned elsewhere is lost:

- a step inserted or deleted marks the part it is a step of. Deleting a learned primitive gives its
  stretch of the learned motion to its neighbour in the same part (the motion itself is still
  needed to get from one step to the next), so the learned task matches its structure again and can
  still be practised. An inserted step has no motion yet: the introduction asks about it, and it is
  learned with the part's next demonstration;
- new hand actions of a learned primitive mark that primitive: the motion was demonstrated with the
  old ones;
- a new name keeps the learned motion (its stretches are renamed with the node) when the node still
  involves the same objects: the motion is anchored on the demonstration's objects and its hand
  actions, neither of which a name changes. A name with other objects (and "the involved objects
  are …", which is such a rename) marks the node: its motion was shown on other objects.
"""

from __future__ import annotations

import re

from teachbot import intents as I
from teachbot.execution.learned import load_learned, save_learned
from teachbot.execution.subtasks import primitive_names
from teachbot.knowledge.base import NodeRecord, TaskRecord
from teachbot.learning.storage import PrimitiveStretch
from teachbot.stages.base import StageContext
from teachbot.stages.introduction import MAX_STEPS
from teachbot.stages.learned_parts import OBJECT_SLOTS, carry_rename, learned_part, mark_needing
from teachbot.stages.naming import name_problem

#: the introduction's answers that change the structure in the stages that do not take them themselves,
#: and "tell me about X", which says which node they change
EDIT_FAMILIES = frozenset({"name_is", "hand_actions", "involved_objects", "ask_about"})
#: those of them the speech grammars of these stages let the teacher say. Not "name_is": its short forms
#: ("it is …", "this is …") made the demonstration stage's grammar reject a clear "next step" (the en-gb clip
#: of tests/test_audio_listen.py), and the cues are what a demonstration depends on. A spoken rename is
#: taken in the introduction and background stages (the same rename, ``rename_node``); typed, in every stage.
SPOKEN_EDIT_FAMILIES = EDIT_FAMILIES - {"name_is"}
EDITING_STAGES = ("stepwise", "demonstration", "learning", "practice")


def _node(ctx: StageContext, name: str) -> tuple[NodeRecord, NodeRecord | None] | None:
    root = ctx.kb.task(ctx.task_id).root
    node = next((n for n in root.walk() if n.name == name), None)
    if node is None:
        return None
    return node, root.parent_of(node.id)


def insert_step(ctx: StageContext, anchor: str, where: str) -> bool:
    """A new, empty step after (or before) ``anchor``; True when it was inserted (its name, steps and
    hand actions are then asked in the introduction)."""
    found = _node(ctx, anchor)
    if found is None:
        ctx.say("unknown_task", name=anchor)
        return False
    node, parent = found
    if parent is None:
        ctx.say("edit_not_the_task", name=anchor)
        return False
    if len(parent.children) + 1 > MAX_STEPS:
        ctx.say("too_many_steps", limit=MAX_STEPS)
        return False
    learned = load_learned(ctx.kb, ctx.task_id) is not None
    with ctx.kb.transaction():
        ctx.kb.insert_node(parent.id, node.position + (1 if where == "after" else 0))
        if learned:
            mark_needing(ctx, parent.name or "")
    ctx.say("step_inserted", where=where, anchor=anchor, parent=parent.name, learned=learned)
    return True


def delete_step(ctx: StageContext, name: str) -> bool:
    """Remove the step ``name`` and what is below it; True when it was removed."""
    found = _node(ctx, name)
    if found is None:
        ctx.say("unknown_task", name=name)
        return False
    node, parent = found
    if parent is None:
        ctx.say("edit_not_the_task", name=name)
        return False
    if len(parent.children) == 1:
        ctx.say("only_step", name=name, parent=parent.name)
        return False
    learned = load_learned(ctx.kb, ctx.task_id)
    heir = None
    with ctx.kb.transaction():
        if learned is not None:
            heir = _merge_stretches(learned, primitive_names(node))
            if heir is not None:
                save_learned(ctx.kb, ctx.task_id, learned)
            mark_needing(ctx, parent.name or "")
        ctx.kb.delete_node(node.id)
    ctx.say("step_deleted", name=name, parent=parent.name, heir=heir, learned=learned is not None)
    return True


def _merge_stretches(learned, names: list[str]) -> str | None:
    """Give the learned stretches of ``names`` to the stretch before them (after them when they come
    first); the name of the one that took them, None when none of them was learned."""
    stretches = learned.primitives
    idx = [i for i, p in enumerate(stretches) if p.name in names]
    if not idx or len(idx) == len(stretches):
        return None
    lo, hi = idx[0], idx[-1]
    if lo > 0:
        keep = stretches[lo - 1]
        merged = PrimitiveStretch(keep.name, keep.start, stretches[hi].end)
        learned.primitives = [*stretches[:lo - 1], merged, *stretches[hi + 1:]]
    else:
        keep = stretches[hi + 1]
        merged = PrimitiveStretch(keep.name, stretches[lo].start, keep.end)
        learned.primitives = [merged, *stretches[hi + 2:]]
    return keep.name


# ---------------------------------------------------------------- renaming, hand actions, objects

def involved_objects(node: NodeRecord) -> list[str]:
    """Objects named in a node's subtree (object, source and target slots), in order of appearance."""
    seen: list[str] = []
    for n in node.walk():
        for key in OBJECT_SLOTS:
            word = (n.slots or {}).get(key)
            if word and word not in seen:
                seen.append(word)
    return seen


def involved_actions(node: NodeRecord) -> list[str]:
    seen: list[str] = []
    for n in node.walk():
        word = (n.slots or {}).get("action")
        if word and word not in seen:
            seen.append(word)
    return seen


def involved_hand_actions(node: NodeRecord) -> list[str]:
    return [a for n in node.walk() if n.is_primitive for a in (n.hand_actions or [])]


def describe_node(ctx: StageContext, task: TaskRecord, node: NodeRecord) -> None:
    """What the robot knows of a task or subtask (§3.2.1): its steps, hand actions and objects."""
    goal = task.goal if node.parent_id is None else None
    ctx.say("task_summary", name=node.name, goal=goal, children=[c.name for c in node.children],
            hand_count=len(involved_hand_actions(node)), object_count=len(involved_objects(node)),
            primitive=node.is_primitive, hand_actions=node.hand_actions or [])


def rename_node(ctx: StageContext, task_id: int, node: NodeRecord, name: str) -> bool:
    """Give ``node`` of task ``task_id`` the name ``name`` (checked as in the introduction); True when renamed.

    The learned motion keeps its stretches under the new name; a name with other objects marks a
    learned node as needing a new demonstration (see the module's docstring)."""
    if name == node.name:
        ctx.say("name_unchanged", name=name)
        return False
    if name_problem(name, node.is_primitive, ctx, say_unknown=True) is not None:
        return False
    root = ctx.kb.task(task_id).root
    if any(n.name == name and n.id != node.id for n in root.walk()):
        ctx.say("name_in_use", name=name, task=root.name or "this task")
        return False
    slots = ctx.name_slots(name)
    old = node.name or ""
    with ctx.kb.transaction():
        ctx.kb.set_node_name(node.id, name, slots)
        was_learned, other_objects = carry_rename(ctx, task_id, node, old, node.slots, name, slots)
    if ctx.memory.last_task == old:
        ctx.memory.last_task = name
    ctx.say("task_name_changed", old=old, new=name, learned=was_learned and not other_objects,
            needs_demonstration=other_objects)
    return True


def change_hand_actions(ctx: StageContext, task_id: int, node: NodeRecord, actions: list[str]) -> bool:
    """New hand actions for the primitive ``node``; True when changed (a learned one then needs a new
    demonstration: its motion was shown with the old ones)."""
    if not node.is_primitive:
        ctx.say("hand_actions_only_primitive", name=node.name)
        return False
    if list(node.hand_actions or []) == list(actions):
        ctx.say("hand_actions_unchanged", name=node.name, actions=list(actions))
        return False
    was_learned = learned_part(load_learned(ctx.kb, task_id), node)
    with ctx.kb.transaction():
        ctx.kb.set_hand_actions(node.id, list(actions))
        if was_learned:
            mark_needing(ctx, node.name or "", task_id)
    ctx.say("hand_actions_changed", name=node.name, actions=list(actions), needs_demonstration=was_learned)
    return True


def change_objects(ctx: StageContext, task_id: int, node: NodeRecord, objects: tuple[str, ...]) -> bool:
    """"the involved objects are spoon and placemat": the objects ``node``'s name names, replaced in the
    order they appear in it (its object, then its target); a rename (:func:`rename_node`)."""
    slots = dict(node.slots or {})
    keys = [k for k in ("object", "target") if slots.get(k)]
    if not keys or not node.name:
        ctx.say("no_objects_to_change", name=node.name or "this step")
        return False
    name = node.name
    for key, new in zip(keys, objects):
        name = _replace_word(name, slots[key], new, last=key == "target")
    return rename_node(ctx, task_id, node, name)


def _replace_word(text: str, old: str, new: str, last: bool) -> str:
    """``text`` with the first (or ``last``) whole-word occurrence of ``old`` replaced by ``new``."""
    hits = list(re.finditer(rf"\b{re.escape(old)}\b", text))
    if not hits:
        return text
    hit = hits[-1] if last else hits[0]
    return text[:hit.start()] + new + text[hit.end():]


# ---------------------------------------------------------------- in the stages that do not take these answers

def focused_node(ctx: StageContext) -> tuple[TaskRecord, NodeRecord] | None:
    """The node the teacher talks about: the one last asked about or taught step by step, in the task
    being taught (in any task when none is)."""
    name = ctx.memory.last_task
    if name is None:
        return None
    if ctx.task_id is None:
        return ctx.kb.find_node(name)
    task = ctx.kb.task(ctx.task_id)
    node = next((n for n in task.root.walk() if n.name == name), None)
    return (task, node) if node is not None else None


def change_in_stage(ctx: StageContext, intent: I.Intent) -> None:
    """One of :data:`EDIT_FAMILIES` in a stage of :data:`EDITING_STAGES`: "tell me about X" describes X
    and makes it the node the answers change; "the subtask name is Y", "the hand action is …" and "the
    involved objects are …" then change it."""
    if isinstance(intent, I.AskAbout):
        subject = intent.subject
        if subject.kind in ("object", "this"):
            ctx.say("objects_in_background")
            return
        if subject.name:
            previous, ctx.memory.last_task = ctx.memory.last_task, subject.name
            found = focused_node(ctx)
            if found is None:  # another task's step is described, not changed here
                ctx.memory.last_task = previous
                found = ctx.kb.find_node(subject.name)
                if found is None:
                    known_object = ctx.kb.get_object(subject.name) is not None
                    ctx.say("objects_in_background" if known_object else "unknown_task", name=subject.name)
                    return
                describe_node(ctx, *found)
                ctx.say("not_in_this_task", name=subject.name)
                return
        elif subject.kind == "task" and ctx.task_id is not None:
            task = ctx.kb.task(ctx.task_id)
            found = task, task.root
            ctx.memory.last_task = task.root.name
        else:
            found = focused_node(ctx)
            if found is None:
                ctx.say("which_step")
                return
        describe_node(ctx, *found)
        return
    found = focused_node(ctx)
    if found is None and isinstance(intent, I.NameIs) and intent.kind == "task" and ctx.task_id is not None:
        task = ctx.kb.task(ctx.task_id)
        found = task, task.root
    if found is None:
        ctx.say("which_step")
        return
    task, node = found
    if isinstance(intent, I.NameIs):
        if intent.kind == "object":
            ctx.say("objects_in_background")
            return
        if intent.ordinal is not None:
            index = intent.ordinal - 1 if intent.ordinal > 0 else len(node.children) + intent.ordinal
            if not 0 <= index < len(node.children):
                ctx.say("no_such_step", name=node.name, count=len(node.children))
                return
            node = node.children[index]
        rename_node(ctx, task.id, node, intent.name)
    elif isinstance(intent, I.HandActionsAre):
        change_hand_actions(ctx, task.id, node, list(intent.actions))
    elif isinstance(intent, I.InvolvedObjectsAre):
        change_objects(ctx, task.id, node, tuple(intent.objects))
