"""Tasks that travel: a task with everything it needs as one ``teachbot-task-bundle/1`` JSON file.

A bundle holds the task tree (every node with its slots, relationship, hand actions, conditions
and trajectory range), the learned words its names use, the objects its names, demonstrations and
learned artefacts mention (with their features, poses and symmetry), its learned artefacts (arrays
as ``.npy`` bytes in base64, never pickled, with their meta: the frames, skills and primitives of
the learned task) and its demonstrations. Nodes are referred to by their place in the tree
(``node`` keys: the path of child positions from the root), never by a database id, so a bundle
imports into any base.

``{"format": "teachbot-task-bundle/1", "teachbot": str, "task": {"name", "goal", "learned", "root"},
"words": [{"text", "category"}], "objects": [{ObjectRecord fields}], "artefacts": [{"kind", "node",
"meta", "npy"}], "demonstrations": [{"node", "record"}]}`` — a node: ``{"name", "slots",
"child_count", "hand_actions", "relationship", "pre_conditions", "until_conditions",
"trajectory_range", "children": [...]}``.
"""

from __future__ import annotations

import base64
import io
import re
from dataclasses import asdict, dataclass, field

import numpy as np

from teachbot.knowledge.base import KnowledgeBase, ObjectRecord, _now
from teachbot.knowledge.errors import KnowledgeBaseError, TaskInUse
from teachbot.knowledge.models import Artefact, Demonstration, Task, TaskNode, Word

FORMAT = "teachbot-task-bundle/1"
FORMAT_VERSION = 1
_NODE_FIELDS = ("name", "slots", "child_count", "hand_actions", "relationship", "pre_conditions",
                "until_conditions", "trajectory_range")
_OBJECT_SLOTS = ("object", "target", "source")


class BundleError(KnowledgeBaseError):
    """A bundle that cannot be imported; the message says why, and nothing was changed."""


def _words_of(text: str | None) -> set[str]:
    return set(re.findall(r"[a-z]+", (text or "").lower()))


def export_task(kb: KnowledgeBase, task_id: int, version: str = "") -> dict:
    """The bundle of the task ``task_id`` (see the module's docstring)."""
    task = kb.task(task_id)
    keys: dict[int, list[int]] = {}

    with kb.bound():
        rows = {r.id: r for r in TaskNode.select().where(TaskNode.task == task_id)}

        def node(record, path: list[int]) -> dict:
            keys[record.id] = path
            row = rows[record.id]
            out = {f: getattr(row, f) for f in _NODE_FIELDS}
            out["children"] = [node(c, path + [i]) for i, c in enumerate(record.children)]
            return out

        root = node(task.root, [])
        artefacts = [{"kind": a.kind, "node": keys.get(a.node_id) if a.node_id else None, "meta": a.meta,
                      "npy": base64.b64encode(bytes(a.data)).decode("ascii") if a.data is not None else None}
                     for a in Artefact.select().where(Artefact.task == task_id).order_by(Artefact.id)]
        demonstrations = [{"node": keys.get(d.node_id) if d.node_id else None, "record": d.record}
                          for d in Demonstration.select().where(Demonstration.task == task_id)
                          .order_by(Demonstration.id)]
        learned_words = [(w.text, w.category) for w in Word.select().order_by(Word.id)]

    names: set[str] = set()
    spoken: set[str] = set()
    for n in task.root.walk():
        spoken |= _words_of(n.name)
        names |= {v for k, v in (n.slots or {}).items() if k in _OBJECT_SLOTS and v}
    for d in demonstrations:
        names |= {o.get("name") for o in d["record"].get("objects", []) if isinstance(o, dict) and o.get("name")}
    for a in artefacts:
        if isinstance(a["meta"], dict):
            names |= {n for n in a["meta"].get("object_names", []) if isinstance(n, str)}
    objects = [asdict(o) for o in kb.objects() if o.name in names]
    words = [{"text": t, "category": c} for t, c in learned_words if _words_of(t) & (spoken | names)]
    return {"format": FORMAT, "teachbot": version,
            "task": {"name": task.name, "goal": task.goal, "learned": task.learned, "root": root},
            "words": words, "objects": objects, "artefacts": artefacts, "demonstrations": demonstrations}


@dataclass
class ImportPlan:
    """What importing a bundle would change: the task it replaces and the objects that differ."""

    task_name: str
    replaces_task: int | None = None  # the id of the task of the same name already in the base
    changed_objects: list[str] = field(default_factory=list)  # known objects the bundle describes otherwise
    new_objects: list[str] = field(default_factory=list)

    @property
    def replaces_anything(self) -> bool:
        return self.replaces_task is not None or bool(self.changed_objects)

    def describe(self) -> str:
        parts = []
        if self.replaces_task is not None:
            parts.append(f"the task '{self.task_name}' that this knowledge base already has")
        if self.changed_objects:
            parts.append("what it knows of " + ", ".join(self.changed_objects))
        return " and ".join(parts)


def check_bundle(bundle: object, where: str = "the bundle") -> dict:
    """The bundle if this teachbot can read it; a clear error otherwise (a newer format included)."""
    if not isinstance(bundle, dict) or not isinstance(bundle.get("format"), str):
        raise BundleError(f"{where} is not a teachbot task bundle (it has no 'format').")
    match = re.fullmatch(r"teachbot-task-bundle/(\d+)", bundle["format"])
    if not match:
        raise BundleError(f"{where} is not a teachbot task bundle (its format is '{bundle['format']}').")
    if int(match.group(1)) > FORMAT_VERSION:
        raise BundleError(f"{where} was written by a newer teachbot (format {bundle['format']}; this one reads "
                          f"up to {FORMAT}). Nothing was imported: update teachbot to import it.")
    task = bundle.get("task")
    if not isinstance(task, dict) or not isinstance(task.get("root"), dict) or not task.get("name"):
        raise BundleError(f"{where}: the key 'task' (with its 'name' and 'root') is missing or malformed.")
    for key in ("words", "objects", "artefacts", "demonstrations"):
        if not isinstance(bundle.get(key, []), list):
            raise BundleError(f"{where}: the key '{key}' must be a list.")
    return bundle


def plan_import(kb: KnowledgeBase, bundle: dict) -> ImportPlan:
    bundle = check_bundle(bundle)
    name = bundle["task"]["name"]
    existing = kb.find_task(name)
    plan = ImportPlan(task_name=name, replaces_task=existing.id if existing else None)
    for obj in bundle.get("objects", []):
        known = kb.get_object(obj["name"])
        if known is None:
            plan.new_objects.append(obj["name"])
        elif asdict(known) != asdict(_object(obj)):
            plan.changed_objects.append(obj["name"])
    return plan


def _object(data: dict) -> ObjectRecord:
    fields = ObjectRecord.__dataclass_fields__
    return ObjectRecord(**{k: v for k, v in data.items() if k in fields})


def import_bundle(kb: KnowledgeBase, bundle: dict, *, replace: bool) -> int:
    """Add the bundle's task (and its words, objects, artefacts, demonstrations) to ``kb`` in one
    transaction; what it would replace is replaced only with ``replace`` (else :class:`BundleError`,
    nothing changed). Returns the new task's id."""
    plan = plan_import(kb, bundle)
    if plan.replaces_anything and not replace:
        raise BundleError(f"importing would replace {plan.describe()}; nothing was changed "
                          "(agree to replace it, or use --replace).")
    if plan.replaces_task is not None and kb.task_holder(plan.replaces_task) is not None:
        raise TaskInUse(plan.replaces_task, plan.task_name, kb.task_holder(plan.replaces_task))
    data = bundle["task"]
    with kb.transaction():
        if plan.replaces_task is not None:
            kb.delete_task(plan.replaces_task)
        for w in bundle.get("words", []):
            kb.add_word(w["text"], w["category"])
        for obj in bundle.get("objects", []):
            if obj["name"] in plan.new_objects or obj["name"] in plan.changed_objects:
                kb.add_object(_object(obj))
        with kb.bound():
            task = Task.create(name=data["name"], goal=data.get("goal"), learned=bool(data.get("learned")),
                               created=_now())
            ids: dict[tuple, int] = {}

            def add(node: dict, parent, path: tuple, position: int) -> None:
                row = TaskNode.create(task=task, parent=parent, position=position,
                                      **{f: node.get(f) for f in _NODE_FIELDS if f != "relationship"},
                                      relationship=node.get("relationship") or "sequential")
                ids[path] = row.id
                for i, child in enumerate(node.get("children", [])):
                    add(child, row, path + (i,), i)

            add(data["root"], None, (), 0)

            def node_id(key) -> int | None:
                if key is None:
                    return None
                try:
                    return ids[tuple(key)]
                except (KeyError, TypeError):
                    raise BundleError(f"the bundle refers to a node {key} that its tree does not have; "
                                      "nothing was imported.") from None

            for a in bundle.get("artefacts", []):
                try:
                    raw = base64.b64decode(a["npy"], validate=True) if a.get("npy") else None
                    if raw is not None:  # only plain arrays: never unpickled
                        np.load(io.BytesIO(raw), allow_pickle=False)
                except (ValueError, OSError, EOFError):
                    raise BundleError(f"the bundle's '{a.get('kind')}' array is damaged; nothing was "
                                      "imported.") from None
                Artefact.create(task=task, node=node_id(a.get("node")), kind=a["kind"], data=raw, meta=a.get("meta"),
                                created=_now())
            for d in bundle.get("demonstrations", []):
                Demonstration.create(task=task, node=node_id(d.get("node")), record=d["record"], created=_now())
    return task.id
