"""Teach once, reuse (issue 20): a subtask the robot learned in another task, offered when the teacher
names it in a new task's introduction, and copied into the new task with what was learned of it.

Copy, not a shared definition: the learned motion of a subtask is a part of the Γ_W of the task it
was demonstrated in (one demonstration, its own frames and blending). A shared node would let the
practice of one task silently refine (or a deletion of that task remove) what another task does;
a copy keeps each task whole in itself (it exports, practises and is deleted on its own), and
records where it came from (``reused_from``) so learning can say which subtasks were reused and
use their key events.

A subtask of the same kind on another object ("lay out fork" where "lay out knife" was learned,
"pick up spoon" where "pick up knife" was: utensils on the same foam block) is offered as a starting
point (:class:`Analogy`): its steps with the object's word changed, and its learned part with its
frames re-anchored on the new object (the object frames name the new object; the motion relative to
it is the old one), kept as ``ANCHORED_KIND``. It is not counted as learned: it still needs a
demonstration, in which learning uses the old demonstration as prior evidence (its key events and
durations vote for the partition; its episode counts are kept beside them, ``learning.prior``). A reused subtask carries the same prior: when the
teacher demonstrates everything, its key events vote for the partition (the reference's approach 2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from teachbot.execution.learned import load_learned
from teachbot.execution.subtasks import LearnedSubtask, primitive_names
from teachbot.knowledge.base import KnowledgeBase, NodeRecord, TaskRecord
from teachbot.learning.prior import SubtaskPrior, prior_from_json, prior_from_learning
from teachbot.learning.storage import LearnedTask, PrimitiveStretch, from_arrays, to_arrays
from teachbot.learning.subtask import learned_part, subtask_span

REUSED_KIND = "reused_subtask"  # an artefact of the new task, on the copied node: the learned part
ANCHORED_KIND = "anchored_subtask"  # likewise, re-anchored on another object: a starting point, not learned
SLOT_KEYS = ("action", "dir_prep", "modifier", "object", "source", "target")


@dataclass(frozen=True)
class ReusedPart:
    """A subtask of this task copied from a learned one: the node, its learned part, where it came from."""

    node_id: int
    name: str
    learned: LearnedTask
    source_task: str
    source_node: str
    #: what the old demonstration showed of it, on this node's primitives (None: nothing kept)
    prior: SubtaskPrior | None = None
    #: re-anchored from this object onto another one (``ANCHORED_KIND``); None for a reused part
    old_object: str | None = None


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

    @property
    def is_primitive(self) -> bool:
        return self.node.is_primitive


def same_kind(kb: KnowledgeBase, old: str, new: str) -> bool:
    """Whether ``new`` is an object of the same kind as ``old`` for re-anchoring what was learned on
    ``old``: both in the knowledge base, of the same symmetry (the footprint that the grasp and the
    frames depend on), and ``old`` grasped or docked on (it has grasping or docking poses; the
    utensils on their foam blocks). Knife, fork, spoon and spatula are; a cup is not a knife."""
    a, b = kb.get_object(old), kb.get_object(new)
    if a is None or b is None:
        return False
    return (a.symmetry or "none") == (b.symmetry or "none") and bool(a.grasping_poses or a.docking_poses)


def find_analogous(kb: KnowledgeBase, slots: dict | None, exclude_task: int | None) -> Analogy | None:
    """A learned task or subtask whose name has the same action, preposition and target as ``slots``
    but another single-word object of the same kind (``same_kind``), which its steps' names use (a
    primitive: its own name); newest task first."""
    if not slots or not slots.get("action") or not slots.get("object") or len(str(slots["object"]).split()) != 1:
        return None
    for task in reversed(kb.tasks()):
        if task.id == exclude_task or load_learned(kb, task.id) is None:
            continue
        for node in task.root.walk():
            other = node.slots or {}
            old = _slot(other, "object")
            new = str(slots["object"])
            if (not node.complete or not old or old == _slot(slots, "object")
                    or len(old.split()) != 1 or any(_slot(other, k) != _slot(slots, k)
                                                     for k in ("action", "dir_prep", "target", "source"))):
                continue
            if node.is_primitive:
                if node.id != task.root.id and same_kind(kb, old, new):
                    return Analogy(task, node, old, new)
                continue
            below = [n.name or "" for n in node.walk() if n.id != node.id]
            if (below and all(n.complete for n in node.walk()) and any(old in name.split() for name in below)
                    and same_kind(kb, old, new)):
                return Analogy(task, node, old, new)
    return None


def _prior_of(kb: KnowledgeBase, task: TaskRecord, node: NodeRecord) -> dict | None:
    """What the demonstration ``task`` was learned from showed of ``node`` (``learning.prior``), as JSON."""
    record = kb.load_record(task.id, "learning_result")
    if not record:
        return None
    prior = prior_from_learning(record, primitive_names(node), source=f"{node.name} in {task.name}")
    return prior.to_json() if prior is not None else None


def reanchored(part: LearnedTask, old: str, new: str) -> LearnedTask:
    """``part`` with its object frames on ``new`` where they were on ``old`` (the frames name objects
    through ``object_names``: the motion relative to the object stays the one learned)."""
    return replace(part, object_names=[new if n == old else n for n in part.object_names])


def copy_analogous(kb: KnowledgeBase, task_id: int, node_id: int, analogy: Analogy, name: str, slots_of) -> bool:
    """Copy the analogous subtree onto ``node_id`` under ``name``, every name below with the new object
    (``slots_of(name)``: its §3.2.2 slots), and its learned part re-anchored on the new object with
    the old demonstration's prior (``ANCHORED_KIND``): a starting point, not learned — it needs a
    demonstration. Returns whether the learned part was there to re-anchor."""
    learned = load_learned(kb, analogy.task.id)
    span = subtask_span(learned, primitive_names(analogy.node)) if learned is not None else None
    with kb.transaction():
        kb.copy_subtree(analogy.node.id, node_id)
        copied = kb.find_node_in(node_id)
        for node in copied.walk():
            new = name if node.id == node_id else analogy.renamed(node.name)
            kb.set_node_name(node.id, new, slots_of(new) if new else None)
        if span is None:
            return False
        part = reanchored(learned_part(learned, span, name), analogy.old_object, analogy.new_object)
        array, meta = to_arrays(part)
        meta["anchored_from"] = {"task": analogy.task.name, "node": analogy.node.name, "task_id": analogy.task.id,
                                 "object": analogy.old_object, "on": analogy.new_object}
        meta["prior"] = _prior_of(kb, analogy.task, analogy.node)
        kb.save_array(task_id, ANCHORED_KIND, array, node_id=node_id, meta=meta)
    return True


def copy_reused(kb: KnowledgeBase, task_id: int, node_id: int, found: LearnedSubtask, name: str,
                slots: dict | None) -> None:
    """Copy ``found`` (structure and learned part) onto node ``node_id`` of task ``task_id`` under the
    teacher's ``name``, in one transaction: the subtree's names, steps and hand actions, and the part
    of the learned motion."""
    learned = load_learned(kb, found.task.id)
    part = learned_part(learned, found.span, name)
    array, meta = to_arrays(part)
    meta["reused_from"] = {"task": found.task.name, "node": found.node.name, "task_id": found.task.id}
    meta["prior"] = _prior_of(kb, found.task, found.node)
    with kb.transaction():
        kb.copy_subtree(found.node.id, node_id)
        kb.set_node_name(node_id, name, slots)
        kb.save_array(task_id, REUSED_KIND, array, node_id=node_id, meta=meta)


def reused_parts(kb: KnowledgeBase, task_id: int, kind: str = REUSED_KIND) -> list[ReusedPart]:
    """The reused subtasks of a task (``kind`` ANCHORED_KIND: the re-anchored ones) that are still in its
    tree under the name they were copied with; each with its prior when its primitives are still as
    many as the old subtask's."""
    root = kb.task(task_id).root
    nodes = {n.id: n for n in root.walk()}
    out: list[ReusedPart] = []
    for node_id, array, meta in kb.node_arrays(task_id, kind):
        node: NodeRecord | None = nodes.get(node_id) if node_id is not None else None
        if node is None or array is None or meta is None or node.name != meta.get("task"):
            continue
        source = meta.get("reused_from") or meta.get("anchored_from") or {}
        prior = None
        if meta.get("prior") and len(primitive_names(node)) == len(meta["prior"].get("durations_s", [])):
            prior = prior_from_json(meta["prior"], primitive_names(node))
        out = [p for p in out if p.node_id != node_id]  # the newest copy of a node counts
        out.append(ReusedPart(node_id, node.name or "", from_arrays(array, meta), str(source.get("task", "")),
                              str(source.get("node", "")), prior,
                              str(source["object"]) if kind == ANCHORED_KIND and source.get("object") else None))
    return out


def task_priors(kb: KnowledgeBase, task_id: int) -> list[SubtaskPrior]:
    """The prior evidence of every reused and re-anchored subtask of a task (``learning.prior``)."""
    return [p.prior for kind in (REUSED_KIND, ANCHORED_KIND) for p in reused_parts(kb, task_id, kind)
            if p.prior is not None]


def carry_rename_into_reused(kb: KnowledgeBase, task_id: int, old: str, new: str) -> None:
    """A rename that keeps the objects keeps the reuse: the newest reused and re-anchored parts of the task
    that call a subtask or one of its steps ``old`` call it ``new`` (saved again, with where they came
    from and their prior), so "you do" and the learning report still find them. Called inside the
    transaction that renames the node."""
    for kind in (REUSED_KIND, ANCHORED_KIND):
        newest = {node_id: (array, meta) for node_id, array, meta in kb.node_arrays(task_id, kind)}
        for node_id, (array, meta) in newest.items():
            if array is None or meta is None:
                continue
            part = from_arrays(array, meta)
            if part.task_name != old and all(p.name != old for p in part.primitives):
                continue
            part = replace(part, task_name=new if part.task_name == old else part.task_name,
                           primitives=[PrimitiveStretch(new, p.start, p.end) if p.name == old else p
                                       for p in part.primitives])
            renamed, renamed_meta = to_arrays(part)
            renamed_meta.update({k: v for k, v in meta.items() if k not in renamed_meta})
            kb.save_array(task_id, kind, renamed, node_id=node_id, meta=renamed_meta)
