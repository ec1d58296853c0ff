"""Changing the task structure in any stage (issue 20): "insert a step after X", "delete the step X".

A change to a part that was learned marks that part (the parent of the step) as needing a new
demonstration, and says so; nothing learned elsewhere is lost. Deleting a learned primitive gives
its stretch of the learned motion to its neighbour in the same part (the motion itself is still
needed to get from one step to the next), so the learned task matches its structure again and can
still be practised. An inserted step has no motion yet: the introduction asks about it, and it
is learned with the part's next demonstration.
"""

from __future__ import annotations

from teachbot.execution.learned import load_learned, save_learned
from teachbot.execution.subtasks import primitive_names
from teachbot.knowledge.base import NodeRecord
from teachbot.learning.storage import PrimitiveStretch
from teachbot.stages.base import StageContext
from teachbot.stages.introduction import MAX_STEPS

NEEDS_DEMONSTRATION_KIND = "needs_demonstration"  # record: {"parts": [names of parts changed since learning]}


def needing_demonstration(ctx: StageContext) -> list[str]:
    """The parts of the task that were changed after they were learned."""
    if ctx.task_id is None:
        return []
    return list((ctx.kb.load_record(ctx.task_id, NEEDS_DEMONSTRATION_KIND) or {}).get("parts", []))


def clear_needing_demonstration(ctx: StageContext) -> None:
    if needing_demonstration(ctx):
        ctx.kb.save_record(ctx.task_id, NEEDS_DEMONSTRATION_KIND, {"parts": []})


def _mark(ctx: StageContext, part: str) -> None:
    parts = needing_demonstration(ctx)
    if part not in parts:
        ctx.kb.save_record(ctx.task_id, NEEDS_DEMONSTRATION_KIND, {"parts": [*parts, part]})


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
            _mark(ctx, parent.name or "")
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
            _mark(ctx, parent.name or "")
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
