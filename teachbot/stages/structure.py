"""The task tree of the knowledge base as the learner sees it (a :class:`TaskStructure`)."""

from __future__ import annotations

from teachbot.knowledge.base import NodeRecord
from teachbot.learning.task import Slots, TaskNode, TaskStructure, task_from_tree


def task_structure(root: NodeRecord) -> TaskStructure:
    """The learner's view of a task tree from the knowledge base (slots as stored at introduction)."""
    def convert(node: NodeRecord) -> TaskNode:
        raw = node.slots or {}
        slots = Slots(**{k: raw.get(k) for k in ("action", "dir_prep", "modifier", "object", "source", "target")})
        if node.is_primitive:
            return TaskNode(name=node.name, slots=slots, hand_actions=tuple(node.hand_actions or ()), primitive=True)
        return TaskNode(name=node.name, slots=slots, children=[convert(c) for c in node.children])

    return task_from_tree(convert(root))
