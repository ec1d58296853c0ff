"""Teach once, reuse (issue 20): a subtask the robot learned in another task, offered when the teacher
names it in a new task's introduction, and copied into the new task with what was learned of it.

Copy, not a shared definition: the learned motion of a subtask is a part of the Γ_W of the task it
was demonstrated in (one demonstration, its own frames and blending). A shared node would let the
practice of one task silently refine (or a deletion of that task remove) what another task does;
a copy keeps each task whole in itself (it exports, practises and is deleted on its own), and
records where it came from (``reused_from``) so learning can say which subtasks were reused and
use their key events.
"""

from __future__ import annotations

from dataclasses import dataclass

from teachbot.execution.learned import load_learned
from teachbot.execution.subtasks import LearnedSubtask, primitive_names
from teachbot.knowledge.base import KnowledgeBase, NodeRecord, TaskRecord
from teachbot.learning.storage import LearnedTask, from_arrays, to_arrays
from teachbot.learning.subtask import learned_part, subtask_span

REUSED_KIND = "reused_subtask"  # an artefact of the new task, on the copied node: the learned part
SLOT_KEYS = ("action", "dir_prep", "modifier", "object", "source", "target")


@dataclass(frozen=True)
class ReusedPart:
    """A subtask of this task copied from a learned one: the node, its learned part, where it came from."""

    node_id: int
    name: str
    learned: LearnedTask
    source_task: str
    source_node: str


ARTICLES = frozenset({"the", "a", "an"})


def _slot(slots: dict, key: str) -> str | None:
    """A slot's words without articles ("lay out the knife" names what "lay out knife" names)."""
    words = [w for w in str(slots.get(key) or "").split() if w not in ARTICLES]
    return " ".join(words) or None


def _same_slots(a: dict | None, b: dict | None) -> bool:
    if not a or not b:
        return False
    return all(_slot(a, k) == _slot(b, k) for k in SLOT_KEYS) and bool(a.get("action"))


def find_reusable(kb: KnowledgeBase, name: str, slots: dict | None, exclude_task: int | None) -> LearnedSubtask | None:
    """A learned task or subtask (not of ``exclude_task``) called ``name``, or else one whose name has
    the same slots (§3.2.2); newest task first. Only those whose motion is learned."""
    by_slots: LearnedSubtask | None = None
    for task in reversed(kb.tasks()):
        if task.id == exclude_task:
            continue
        learned = None
        for node in task.root.walk():
            if not node.complete:
                continue
            named = node.name == name
            if not named and (by_slots is not None or not _same_slots(node.slots, slots)):
                continue
            learned = learned or load_learned(kb, task.id)
            span = subtask_span(learned, primitive_names(node)) if learned is not None else None
            if span is None:
                continue
            found = LearnedSubtask(task, node, span)
            if named:
                return found
            by_slots = found
    return by_slots


@dataclass(frozen=True)
class Analogy:
    """A learned subtask with the same action as a new one but another object (lay out knife for lay
    out fork): its steps, with the object's word changed, are offered as the new one's structure."""

    task: TaskRecord
    node: NodeRecord
    old_object: str
    new_object: str

    def renamed(self, name: str | None) -> str | None:
        if name is None:
            return None
        return " ".join(self.new_object if w == self.old_object else w for w in name.split())

    def step_names(self) -> list[str]:
        return [self.renamed(c.name) or "" for c in self.node.children]


def find_analogous(kb: KnowledgeBase, slots: dict | None, exclude_task: int | None) -> Analogy | None:
    """A learned, non-primitive task or subtask whose name has the same action, preposition and target
    as ``slots`` but another single-word object that its steps' names use; newest task first."""
    if not slots or not slots.get("action") or not slots.get("object") or len(str(slots["object"]).split()) != 1:
        return None
    for task in reversed(kb.tasks()):
        if task.id == exclude_task or load_learned(kb, task.id) is None:
            continue
        for node in task.root.walk():
            other = node.slots or {}
            old = _slot(other, "object")
            if (node.is_primitive or not node.complete or not old or old == _slot(slots, "object")
                    or len(old.split()) != 1 or any(_slot(other, k) != _slot(slots, k)
                                                     for k in ("action", "dir_prep", "target", "source"))):
                continue
            below = [n.name or "" for n in node.walk() if n.id != node.id]
            if below and all(n.complete for n in node.walk()) and any(old in name.split() for name in below):
                return Analogy(task, node, old, str(slots["object"]))
    return None


def copy_analogous(kb: KnowledgeBase, node_id: int, analogy: Analogy, name: str, slots_of) -> None:
    """Copy the analogous subtree onto ``node_id`` under ``name``, every name below with the new object
    (``slots_of(name)``: its §3.2.2 slots); nothing learned is copied: it needs a demonstration."""
    with kb.transaction():
        kb.copy_subtree(analogy.node.id, node_id)
        copied = kb.find_node_in(node_id)
        for node in copied.walk():
            new = name if node.id == node_id else analogy.renamed(node.name)
            kb.set_node_name(node.id, new, slots_of(new) if new else None)


def copy_reused(kb: KnowledgeBase, task_id: int, node_id: int, found: LearnedSubtask, name: str,
                slots: dict | None) -> None:
    """Copy ``found`` (structure and learned part) onto node ``node_id`` of task ``task_id`` under the
    teacher's ``name``, in one transaction: the subtree's names, steps and hand actions, and the part
    of the learned motion."""
    learned = load_learned(kb, found.task.id)
    part = learned_part(learned, found.span, name)
    array, meta = to_arrays(part)
    meta["reused_from"] = {"task": found.task.name, "node": found.node.name, "task_id": found.task.id}
    with kb.transaction():
        kb.copy_subtree(found.node.id, node_id)
        kb.set_node_name(node_id, name, slots)
        kb.save_array(task_id, REUSED_KIND, array, node_id=node_id, meta=meta)


def reused_parts(kb: KnowledgeBase, task_id: int) -> list[ReusedPart]:
    """The reused subtasks of a task that are still in its tree under the name they were copied with."""
    root = kb.task(task_id).root
    nodes = {n.id: n for n in root.walk()}
    out: list[ReusedPart] = []
    for node_id, array, meta in kb.node_arrays(task_id, REUSED_KIND):
        node: NodeRecord | None = nodes.get(node_id) if node_id is not None else None
        if node is None or array is None or meta is None or node.name != meta.get("task"):
            continue
        source = meta.get("reused_from") or {}
        out = [p for p in out if p.node_id != node_id]  # the newest copy of a node counts
        out.append(ReusedPart(node_id, node.name or "", from_arrays(array, meta), str(source.get("task", "")),
                              str(source.get("node", ""))))
    return out
