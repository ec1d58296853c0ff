"""Learned subtasks in the knowledge base: which task holds a subtask by name, and whether its part
of the learned motion can run on its own ("please perform SUBTASK")."""

from __future__ import annotations

from dataclasses import dataclass

from teachbot.execution.learned import load_learned
from teachbot.knowledge.base import KnowledgeBase, NodeRecord, TaskRecord
from teachbot.learning.subtask import SubtaskSpan, holding_at, subtask_span


@dataclass(frozen=True)
class LearnedSubtask:
    """A subtask of a learned task. ``span`` is None when its motion is not (or no longer) learned;
    ``needs_first`` names the subtask that must run before it (it starts holding an object)."""

    task: TaskRecord
    node: NodeRecord
    span: SubtaskSpan | None
    needs_first: str | None = None


def primitive_names(node: NodeRecord) -> list[str]:
    """The names of a node's primitive subtasks, in order (the node itself when it is one)."""
    return [n.name or "" for n in node.walk() if n.is_primitive]


def _needs_first(root: NodeRecord, target: NodeRecord, primitive: str) -> str:
    """The outermost subtask around ``primitive`` that does not hold ``target`` (e.g. "pick up knife"
    for "place knife onto placemat"); the primitive's own name when there is none."""
    path: list[NodeRecord] = []

    def down(node: NodeRecord) -> bool:
        path.append(node)
        if node.name == primitive and node.is_primitive:
            return True
        if any(down(c) for c in node.children):
            return True
        path.pop()
        return False

    if not down(root):
        return primitive
    for node in path:
        if target.id not in {n.id for n in node.walk()} and node.name:
            return node.name
    return primitive


def find_learned_subtask(kb: KnowledgeBase, name: str, prefer_task: int | None = None) -> LearnedSubtask | None:
    """The subtask called ``name`` (not a whole task) of a task, the one being taught first, then
    the newest; its span in the learned motion when that task's motion is learned. None when no
    task has a subtask of that name."""
    tasks = list(reversed(kb.tasks(named_only=False)))
    tasks.sort(key=lambda t: t.id != prefer_task)
    found: LearnedSubtask | None = None
    for task in tasks:
        node = next((n for n in task.root.walk() if n.name == name and n.id != task.root.id), None)
        if node is None:
            continue
        learned = load_learned(kb, task.id)
        span = subtask_span(learned, primitive_names(node)) if learned is not None else None
        if span is None:
            found = found or LearnedSubtask(task, node, None)
            continue
        holding = holding_at(learned, span)
        first = _needs_first(task.root, node, holding) if holding else None
        return LearnedSubtask(task, node, span, first)
    return found
