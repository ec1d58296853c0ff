"""The learner's view of an introduced task: primitive subtasks in order, with slots.

The slots (action, direction preposition, modifier, object, source, target) are
extracted from the names by the grammar; learning never imports it, so a
``teachbot-task/1`` file is read with a caller-supplied ``slots_of`` function.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from teachbot.errors import FormatError

TASK_FORMAT = "teachbot-task/1"
HAND_ACTIONS = ("close", "open")


@dataclass(frozen=True)
class Slots:
    """What a subtask name says (None where absent)."""

    action: str | None = None
    dir_prep: str | None = None
    modifier: str | None = None
    object: str | None = None
    source: str | None = None
    target: str | None = None

    def object_names(self) -> tuple[str, ...]:
        """The objects named by the subtask, in name order."""
        return tuple(n for n in (self.object, self.source, self.target) if n)


@dataclass(frozen=True)
class PrimitiveSubtask:
    """A leaf of the task tree: ``path`` lists the names of its ancestors, root first."""

    name: str
    slots: Slots
    hand_actions: tuple[str, ...] = ()
    path: tuple[str, ...] = ()


@dataclass
class TaskNode:
    """A node of the hierarchical task; ``children`` empty and ``primitive`` true for leaves."""

    name: str
    children: list["TaskNode"] = field(default_factory=list)
    hand_actions: tuple[str, ...] = ()
    primitive: bool = False
    slots: Slots = field(default_factory=Slots)


@dataclass
class TaskStructure:
    """The introduced task: its tree and the ordered list of primitive subtasks."""

    root: TaskNode
    primitives: list[PrimitiveSubtask]

    @property
    def name(self) -> str:
        return self.root.name


def _primitives_of(node: TaskNode, path: tuple[str, ...]) -> list[PrimitiveSubtask]:
    if node.primitive:
        return [PrimitiveSubtask(node.name, node.slots, node.hand_actions, path)]
    out: list[PrimitiveSubtask] = []
    for child in node.children:
        out.extend(_primitives_of(child, path + (node.name,)))
    return out


def task_from_tree(root: TaskNode) -> TaskStructure:
    return TaskStructure(root=root, primitives=_primitives_of(root, ()))


def task_from_primitives(name: str, primitives: list[tuple[str, Slots, tuple[str, ...]]]) -> TaskStructure:
    """A one-level task from (name, slots, hand_actions) triples (handy for tests and benchmarks)."""
    root = TaskNode(name=name, children=[TaskNode(n, hand_actions=tuple(h), primitive=True, slots=s)
                                         for n, s, h in primitives])
    return task_from_tree(root)


def task_from_dict(data: dict, slots_of: Callable[[str], Slots | None], path="<memory>") -> TaskStructure:
    """Read a ``teachbot-task/1`` object; ``slots_of`` extracts the slots from a name."""
    if not isinstance(data, dict) or "format" not in data:
        raise FormatError(path, "format")
    if data["format"] != TASK_FORMAT:
        raise FormatError(path, "format", f"is '{data['format']}', expected '{TASK_FORMAT}'")

    def node(raw, where: str) -> TaskNode:
        if not isinstance(raw, dict) or not isinstance(raw.get("name"), str) or not raw["name"].strip():
            raise FormatError(path, f"{where}.name", "is missing or not a text")
        name = " ".join(raw["name"].split())
        slots = slots_of(name) or Slots()
        if "children" in raw:
            if not isinstance(raw["children"], list) or not raw["children"]:
                raise FormatError(path, f"{where}.children", "must be a non-empty list")
            kids = [node(c, f"{where}.children[{i}]") for i, c in enumerate(raw["children"])]
            return TaskNode(name=name, children=kids, slots=slots)
        if "hand_actions" not in raw:
            raise FormatError(path, f"{where}.hand_actions", "is missing (a primitive subtask needs it, maybe empty)")
        hands = raw["hand_actions"]
        if not isinstance(hands, list) or any(h not in HAND_ACTIONS for h in hands):
            raise FormatError(path, f"{where}.hand_actions", "must list only 'close' and 'open'")
        return TaskNode(name=name, hand_actions=tuple(hands), primitive=True, slots=slots)

    return task_from_tree(node(data, "task"))
