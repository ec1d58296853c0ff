"""Generalization of the task structure (§3.3.3.2): conditions, primitive skills, relationships."""

from __future__ import annotations

from dataclasses import dataclass, field

from teachbot.learning.task import TaskNode


@dataclass(frozen=True)
class Condition:
    """A state of the hand: gripper open or closed, what it holds, where it is."""

    gripper: str  # "open" or "closed"
    holding: str | None = None
    at: str | None = None


@dataclass(frozen=True)
class SkillTrigger:
    """A primitive skill and where it triggers: sample of Γ_W and fraction of its subtask."""

    skill: str
    index: int
    progress: float


@dataclass
class SubtaskKnowledge:
    name: str
    pre: Condition
    until: Condition
    skills: list[SkillTrigger] = field(default_factory=list)
    objects: tuple[str, ...] = ()


@dataclass
class TaskKnowledge:
    primitives: list[SubtaskKnowledge]
    #: non-primitive node name → "sequential" | "any_order" | "optional" (proposed, for the teacher to confirm)
    relationships: dict[str, str]


def _name(result, object_index) -> str | None:
    if object_index is None:
        return None
    for o in result.objects:
        if o.object_index == object_index and o.name:
            return o.name
    return result.demo.objects[object_index].name


def _state_at(result, index: int) -> Condition:
    g = int(result.demo.gripper[min(index, result.demo.n - 1)])
    held = None
    for e in result.engagements:
        if e.index > index:
            break
        if e.kind == "close":
            held = _name(result, e.object_index)
        elif e.kind == "open":
            held = None
    return Condition("closed" if g else "open", held)


def generalize_structure(result) -> TaskKnowledge:
    """Pre-/until-conditions and skills per primitive, sibling relationships per node."""
    prims = result.task.primitives
    t = result.demo.t
    knowledge = []
    docking_starts = {d.start: d for d in (result.generalization.docking if result.generalization else [])}
    for j, span in enumerate(result.spans):
        i0 = int(min(result.demo.index_at(span.start), result.demo.n - 1))
        i1 = int(min(result.demo.index_at(span.end), result.demo.n - 1))
        pre = _state_at(result, i0 if j else 0)
        until = _state_at(result, i1)
        at = None
        for e in result.engagements:
            if e.index == i1 and e.kind in ("close", "open"):
                what = _name(result, e.object_index) or "the object"
                at = f"grasping {what}" if e.kind == "close" else f"released onto {what}"
        if at is None and i1 in docking_starts:
            dk = docking_starts[i1]
            what = _name(result, dk.object_index) or "the object"
            at = f"docked at {what}"
        until = Condition(until.gripper, until.holding, at)
        skills = []
        for s in result.skills:
            if s.primitive == span.primitive and span.end > span.start:
                progress = float((t[s.index] - span.start) / (span.end - span.start))
                skills.append(SkillTrigger(s.skill, s.index, progress))
        knowledge.append(SubtaskKnowledge(span.primitive, pre, until, skills, prims[j].slots.object_names()))
    relationships: dict[str, str] = {}
    _relations(result.task.root, relationships)
    return TaskKnowledge(knowledge, relationships)


def manipulated_objects(node: TaskNode) -> set[str]:
    """Objects a subtree moves: the object slot of its primitives (targets are not moved)."""
    if node.primitive:
        return {node.slots.object} if node.slots.object else set()
    out: set[str] = set()
    for c in node.children:
        out |= manipulated_objects(c)
    return out


def _relations(node: TaskNode, out: dict[str, str]) -> None:
    """Siblings that move disjoint objects (and none moves another's target) may go in any
    order; siblings sharing a moved object depend on each other and are sequential."""
    if node.primitive:
        return
    moved = [manipulated_objects(c) for c in node.children]
    targets = [_targets(c) for c in node.children]
    independent = all(moved) and all(
        not (moved[a] & moved[b]) and not (moved[a] & targets[b]) and not (moved[b] & targets[a])
        for a in range(len(moved)) for b in range(a + 1, len(moved)))
    out[node.name] = "any_order" if independent and len(node.children) > 1 else "sequential"
    for c in node.children:
        _relations(c, out)


def _targets(node: TaskNode) -> set[str]:
    if node.primitive:
        return {n for n in (node.slots.target, node.slots.source) if n}
    out: set[str] = set()
    for c in node.children:
        out |= _targets(c)
    return out
