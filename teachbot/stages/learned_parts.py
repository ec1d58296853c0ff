"""What a change of the task structure does to what was learned (issue 20): the parts that need a new
demonstration, and a renamed node's stretches of the learned motion.

Kept apart from :mod:`teachbot.stages.editing` so that the introduction, where a node can be renamed
as well, uses the same bookkeeping (the editing module builds on the introduction).
"""

from __future__ import annotations

from teachbot.execution.learned import load_learned, save_learned
from teachbot.execution.subtasks import primitive_names
from teachbot.knowledge.base import NodeRecord
from teachbot.learning.storage import LearnedTask, PrimitiveStretch
from teachbot.stages.base import StageContext
from teachbot.stages.reuse import carry_rename_into_reused

NEEDS_DEMONSTRATION_KIND = "needs_demonstration"  # record: {"parts": [names of parts changed since learning]}
OBJECT_SLOTS = ("object", "source", "target")


def parts_needing(ctx: StageContext, task_id: int | None) -> list[str]:
    """The parts of task ``task_id`` that were changed after they were learned."""
    if task_id is None:
        return []
    return list((ctx.kb.load_record(task_id, NEEDS_DEMONSTRATION_KIND) or {}).get("parts", []))


def needing_demonstration(ctx: StageContext) -> list[str]:
    """The parts of the task being taught that were changed after they were learned."""
    return parts_needing(ctx, ctx.task_id)


def clear_needing_demonstration(ctx: StageContext) -> None:
    if needing_demonstration(ctx):
        ctx.kb.save_record(ctx.task_id, NEEDS_DEMONSTRATION_KIND, {"parts": []})


def mark_needing(ctx: StageContext, part: str, task_id: int | None = None) -> None:
    task_id = ctx.task_id if task_id is None else task_id
    parts = parts_needing(ctx, task_id)
    if part not in parts:
        ctx.kb.save_record(task_id, NEEDS_DEMONSTRATION_KIND, {"parts": [*parts, part]})


def unmark_needing(ctx: StageContext, part: str, task_id: int | None = None) -> None:
    task_id = ctx.task_id if task_id is None else task_id
    parts = parts_needing(ctx, task_id)
    if part in parts:
        ctx.kb.save_record(task_id, NEEDS_DEMONSTRATION_KIND, {"parts": [p for p in parts if p != part]})


def learned_part(learned: LearnedTask | None, node: NodeRecord) -> bool:
    """Whether the learned motion has a stretch of ``node`` (of one of its primitives)."""
    if learned is None:
        return False
    names = set(primitive_names(node))
    return any(p.name in names for p in learned.primitives)


def _objects(slots: dict | None) -> tuple:
    return tuple((slots or {}).get(k) for k in OBJECT_SLOTS)


def carry_rename(ctx: StageContext, task_id: int, node: NodeRecord, old: str | None, old_slots: dict | None,
                 new: str, new_slots: dict | None) -> tuple[bool, bool]:
    """What the rename of ``node`` (called ``old`` with ``old_slots`` when it was learned) to ``new`` does to
    the learned task: its stretches and its mark follow the new name. A name with other objects marks a
    learned node as needing a new demonstration (its motion was shown on the old ones). Returns (the node
    was learned, it now needs a new demonstration). Called inside the transaction that renames the node."""
    learned = load_learned(ctx.kb, task_id)
    names = set(primitive_names(node)) | ({old} if old else set())
    was_learned = learned is not None and any(p.name in names for p in learned.primitives)
    other_objects = was_learned and _objects(old_slots) != _objects(new_slots)
    if learned is not None and old and (was_learned or node.parent_id is None):
        learned.primitives = [PrimitiveStretch(new, p.start, p.end) if p.name == old else p
                              for p in learned.primitives]
        if node.parent_id is None:
            learned.task_name = new
        save_learned(ctx.kb, task_id, learned)
    parts = parts_needing(ctx, task_id)
    if old and old in parts:
        ctx.kb.save_record(task_id, NEEDS_DEMONSTRATION_KIND, {"parts": [new if p == old else p for p in parts]})
    if other_objects:
        mark_needing(ctx, new, task_id)
    elif old:
        carry_rename_into_reused(ctx.kb, task_id, old, new)
    return was_learned, other_objects
