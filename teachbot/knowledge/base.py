"""``KnowledgeBase``: everything the robot knows and the teaching progress, in one SQLite file.

Every mutating call is its own transaction, so a process killed at any moment
keeps every answer that had been confirmed (and nothing half-written).
"""

from __future__ import annotations

import datetime as _dt
import io
import json
import sqlite3
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import peewee
from peewee import SqliteDatabase

from teachbot.errors import TeachbotError
from teachbot.knowledge import migrations
from teachbot.knowledge.models import (MODELS, Artefact, Demonstration, ObjectKnowledge, SchemaInfo, Task,
                                       TaskNode, TeachingSession, Word)

SlotFunction = Callable[[str], "dict[str, str | None] | None"]


class KnowledgeBaseError(TeachbotError):
    """The knowledge base file cannot be used; the message says why and that nothing was changed."""


@dataclass
class ObjectRecord:
    name: str
    color: str | None = None
    roles: str | None = None
    places: list[str] = field(default_factory=list)
    identifiable: bool = False
    features: dict | None = None
    docking_poses: list = field(default_factory=list)
    grasping_poses: list = field(default_factory=list)


@dataclass
class NodeRecord:
    """A node of a task tree as the stages see it."""

    id: int
    name: str | None
    position: int = 0
    parent_id: int | None = None
    slots: dict | None = None
    child_count: int | None = None
    hand_actions: list[str] | None = None
    relationship: str = "sequential"
    children: list["NodeRecord"] = field(default_factory=list)

    @property
    def is_primitive(self) -> bool:
        return self.child_count == 0

    def walk(self) -> Iterator["NodeRecord"]:
        """Depth-first, parents before children (the order of the introduction dialogue)."""
        yield self
        for child in self.children:
            yield from child.walk()

    def primitives(self) -> list["NodeRecord"]:
        return [n for n in self.walk() if n.is_primitive]

    def find(self, node_id: int) -> "NodeRecord | None":
        return next((n for n in self.walk() if n.id == node_id), None)

    def parent_of(self, node_id: int) -> "NodeRecord | None":
        return next((n for n in self.walk() if any(c.id == node_id for c in n.children)), None)

    def to_structure(self, with_slots: bool = False) -> dict:
        """The node as ``teachbot-task/1`` (plus slots/relationship in the knowledge-command shape)."""
        out: dict[str, Any] = {"name": self.name}
        if with_slots:
            keys = ("action", "dir_prep", "modifier", "object", "source", "target")
            out["slots"] = {k: (self.slots or {}).get(k) for k in keys}
        if self.child_count == 0:
            out["hand_actions"] = list(self.hand_actions or [])
        else:
            if with_slots:
                out["relationship"] = self.relationship
            out["children"] = [c.to_structure(with_slots) for c in self.children]
        return out


@dataclass
class TaskRecord:
    id: int
    name: str | None
    goal: str | None
    learned: bool
    root: NodeRecord


@dataclass
class SessionRecord:
    id: int
    task_id: int
    stage: str
    cursor_id: int | None
    state: dict
    finished: bool
    responses: int


def _now() -> _dt.datetime:
    return _dt.datetime.now(_dt.timezone.utc).replace(tzinfo=None)


class KnowledgeBase:
    """The robot's knowledge: objects, vocabulary, tasks, demonstrations, learned artefacts, progress."""

    def __init__(self, path: str | Path, *, seed: Callable[["KnowledgeBase"], None] | None = None) -> None:
        self.path = Path(path) if str(path) != ":memory:" else None
        if self.path is not None:
            if self.path.is_dir():
                raise KnowledgeBaseError(f"{self.path} is a folder, not a knowledge base file.")
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fresh = not self.path.exists() or self.path.stat().st_size == 0
        else:
            fresh = True
        self._db = SqliteDatabase(str(self.path) if self.path else ":memory:",
                                  pragmas={"foreign_keys": 1, "journal_mode": "wal", "synchronous": "full"})
        try:
            self._db.connect()
            with self.bound():
                if fresh:
                    self._create()
                    if seed is not None:
                        seed(self)
                else:
                    self._check_and_migrate()
        except (peewee.DatabaseError, sqlite3.DatabaseError) as exc:
            self._db.close()
            raise KnowledgeBaseError(f"{self.path} is not a teachbot knowledge base or is damaged ({exc}); "
                                     "it was left untouched. Use --db to choose another file.") from None

    # ------------------------------------------------------------------ plumbing
    @contextmanager
    def bound(self) -> Iterator[None]:
        with self._db.bind_ctx(MODELS):
            yield

    @contextmanager
    def _tx(self) -> Iterator[None]:
        with self.bound(), self._db.atomic():
            yield

    def close(self) -> None:
        if not self._db.is_closed():
            self._db.close()

    def _create(self) -> None:
        with self._db.atomic():
            self._db.create_tables(MODELS)
            SchemaInfo.create(key="version", value=str(migrations.SCHEMA_VERSION))

    def _check_and_migrate(self) -> None:
        tables = set(self._db.get_tables())
        if "schema_info" not in tables:
            raise KnowledgeBaseError(f"{self.path} is not a teachbot knowledge base (it has no schema version); "
                                     "it was left untouched. Use --db to choose another file.")
        row = SchemaInfo.get_or_none(SchemaInfo.key == "version")
        try:
            version = int(row.value) if row else -1
        except ValueError:
            version = -1
        if version < 1:
            raise KnowledgeBaseError(f"{self.path} has a broken schema version; it was left untouched.")
        if version > migrations.SCHEMA_VERSION:
            raise KnowledgeBaseError(
                f"{self.path} was written by a newer teachbot (schema {version}; this one knows up to "
                f"{migrations.SCHEMA_VERSION}). It was left untouched: update teachbot or use --db.")
        if version < migrations.SCHEMA_VERSION:
            with self._db.atomic():
                migrations.migrate(self._db, version)
                SchemaInfo.update(value=str(migrations.SCHEMA_VERSION)).where(SchemaInfo.key == "version").execute()

    def schema_version(self) -> int:
        with self.bound():
            return int(SchemaInfo.get(SchemaInfo.key == "version").value)

    # ------------------------------------------------------------------ vocabulary
    def add_word(self, word: str, category: str) -> None:
        with self._tx():
            Word.insert(text=word, category=category).on_conflict_ignore().execute()

    def learned_words(self) -> list[tuple[str, str]]:
        with self.bound():
            return [(w.text, w.category) for w in Word.select().order_by(Word.id)]

    # ------------------------------------------------------------------ objects
    @staticmethod
    def _object(row: ObjectKnowledge) -> ObjectRecord:
        return ObjectRecord(name=row.name, color=row.color, roles=row.roles, places=list(row.places or []),
                            identifiable=row.identifiable, features=row.features,
                            docking_poses=list(row.docking_poses or []), grasping_poses=list(row.grasping_poses or []))

    def objects(self) -> list[ObjectRecord]:
        with self.bound():
            return [self._object(r) for r in ObjectKnowledge.select().order_by(ObjectKnowledge.id)]

    def get_object(self, name: str) -> ObjectRecord | None:
        with self.bound():
            row = ObjectKnowledge.get_or_none(ObjectKnowledge.name == name)
            return self._object(row) if row else None

    def add_object(self, record: ObjectRecord) -> None:
        with self._tx():
            ObjectKnowledge.insert(name=record.name, color=record.color, roles=record.roles, places=record.places,
                                   identifiable=record.identifiable, features=record.features,
                                   docking_poses=record.docking_poses,
                                   grasping_poses=record.grasping_poses).on_conflict_replace().execute()

    def set_object_attribute(self, name: str, attribute: str, value: Any) -> Any:
        """Change one attribute of an object (creating the object if new); returns the previous value."""
        column = {"color": "color", "roles": "roles", "places": "places", "features": "features",
                  "identifiable": "identifiable", "docking_poses": "docking_poses",
                  "grasping_poses": "grasping_poses"}[attribute]
        with self._tx():
            row, _ = ObjectKnowledge.get_or_create(name=name)
            old = getattr(row, column)
            setattr(row, column, value)
            row.save()
            return old

    def rename_object(self, old: str, new: str) -> None:
        with self._tx():
            ObjectKnowledge.update(name=new).where(ObjectKnowledge.name == old).execute()

    # ------------------------------------------------------------------ tasks
    def create_task(self, name: str | None = None, slots: dict | None = None) -> TaskRecord:
        with self._tx():
            task = Task.create(name=name, created=_now())
            TaskNode.create(task=task, parent=None, position=0, name=name, slots=slots)
        return self.task(task.id)

    def task(self, task_id: int) -> TaskRecord:
        with self.bound():
            task = Task.get_by_id(task_id)
            rows = list(TaskNode.select().where(TaskNode.task == task).order_by(TaskNode.position, TaskNode.id))
        nodes = {r.id: NodeRecord(id=r.id, name=r.name, position=r.position, parent_id=r.parent_id, slots=r.slots,
                                  child_count=r.child_count, hand_actions=r.hand_actions,
                                  relationship=r.relationship) for r in rows}
        root = None
        for r in rows:
            node = nodes[r.id]
            if r.parent_id is None:
                root = node
            else:
                nodes[r.parent_id].children.append(node)
        for node in nodes.values():
            node.children.sort(key=lambda n: n.position)
        return TaskRecord(id=task.id, name=task.name, goal=task.goal, learned=task.learned, root=root)

    def tasks(self, *, named_only: bool = True) -> list[TaskRecord]:
        with self.bound():
            ids = [t.id for t in Task.select().order_by(Task.id) if t.name or not named_only]
        return [self.task(i) for i in ids]

    def find_task(self, name: str) -> TaskRecord | None:
        """The newest task whose name is ``name``."""
        with self.bound():
            row = Task.select().where(Task.name == name).order_by(Task.id.desc()).first()
        return self.task(row.id) if row else None

    def find_node(self, name: str) -> tuple[TaskRecord, NodeRecord] | None:
        """A task or subtask of any task by name, newest task first."""
        for task in reversed(self.tasks(named_only=False)):
            for node in task.root.walk():
                if node.name == name:
                    return task, node
        return None

    def set_node_name(self, node_id: int, name: str | None, slots: dict | None = None) -> None:
        with self._tx():
            node = TaskNode.get_by_id(node_id)
            node.name, node.slots = name, slots
            node.save()
            if node.parent_id is None:
                Task.update(name=name).where(Task.id == node.task_id).execute()

    def set_child_count(self, node_id: int, count: int | None) -> None:
        """Set how many steps a node has, keeping the children already built and adding empty ones.

        ``None`` forgets the answer (the node's steps are asked again).
        """
        with self._tx():
            node = TaskNode.get_by_id(node_id)
            node.child_count = count
            if count != 0:
                node.hand_actions = None
            node.save()
            children = list(TaskNode.select().where(TaskNode.parent == node).order_by(TaskNode.position))
            for extra in children[count or 0:]:
                extra.delete_instance(recursive=True)
            for pos in range(len(children), count or 0):
                TaskNode.create(task=node.task_id, parent=node, position=pos)

    def set_hand_actions(self, node_id: int, actions: list[str] | None) -> None:
        with self._tx():
            TaskNode.update(hand_actions=actions).where(TaskNode.id == node_id).execute()

    def set_relationship(self, node_id: int, relationship: str) -> None:
        with self._tx():
            TaskNode.update(relationship=relationship).where(TaskNode.id == node_id).execute()

    def set_task_goal(self, task_id: int, goal: str | None) -> None:
        with self._tx():
            Task.update(goal=goal).where(Task.id == task_id).execute()

    def set_learned(self, task_id: int, learned: bool = True) -> None:
        with self._tx():
            Task.update(learned=learned).where(Task.id == task_id).execute()

    def import_structure(self, structure: dict, *, slots: SlotFunction | None = None, learned: bool = False,
                         goal: str | None = None) -> TaskRecord:
        """Store a ``teachbot-task/1`` tree as a new task."""
        slots = slots or (lambda name: None)
        with self._tx():
            task = Task.create(name=structure["name"], goal=goal, learned=learned, created=_now())

            def add(node: dict, parent, position: int) -> None:
                children = node.get("children")
                row = TaskNode.create(task=task, parent=parent, position=position, name=node["name"],
                                      slots=slots(node["name"]),
                                      child_count=len(children) if children is not None else 0,
                                      hand_actions=None if children is not None else list(node.get("hand_actions", [])),
                                      relationship=node.get("relationship", "sequential"))
                for i, child in enumerate(children or []):
                    add(child, row, i)

            add(structure, None, 0)
        return self.task(task.id)

    def delete_task(self, task_id: int) -> None:
        with self._tx():
            Task.delete().where(Task.id == task_id).execute()

    # ------------------------------------------------------------------ demonstrations and artefacts
    def add_demonstration(self, task_id: int, record: dict, node_id: int | None = None) -> int:
        with self._tx():
            return Demonstration.create(task=task_id, node=node_id, record=record, created=_now()).id

    def demonstrations(self, task_id: int) -> list[dict]:
        with self.bound():
            return [d.record for d in Demonstration.select().where(Demonstration.task == task_id)
                    .order_by(Demonstration.id)]

    def demonstration_entries(self, task_id: int) -> list[tuple[int | None, dict]]:
        """(node id or None for a whole demonstration, record), oldest first."""
        with self.bound():
            return [(d.node_id, d.record) for d in Demonstration.select().where(Demonstration.task == task_id)
                    .order_by(Demonstration.id)]

    def save_record(self, task_id: int, kind: str, record: dict, node_id: int | None = None) -> None:
        """A learned JSON record (e.g. the learning result) for the task."""
        with self._tx():
            Artefact.create(task=task_id, node=node_id, kind=kind, data=None, meta=record, created=_now())

    def load_record(self, task_id: int, kind: str) -> dict | None:
        with self.bound():
            row = (Artefact.select().where((Artefact.task == task_id) & (Artefact.kind == kind))
                   .order_by(Artefact.id.desc()).first())
        return None if row is None else row.meta

    def save_array(self, task_id: int, kind: str, array, node_id: int | None = None, meta: dict | None = None) -> None:
        import numpy as np

        buf = io.BytesIO()
        np.save(buf, np.asarray(array), allow_pickle=False)
        with self._tx():
            Artefact.create(task=task_id, node=node_id, kind=kind, data=buf.getvalue(), meta=meta, created=_now())

    def load_array(self, task_id: int, kind: str):
        import numpy as np

        with self.bound():
            row = (Artefact.select().where((Artefact.task == task_id) & (Artefact.kind == kind))
                   .order_by(Artefact.id.desc()).first())
        return None if row is None else np.load(io.BytesIO(row.data), allow_pickle=False)

    def load_array_with_meta(self, task_id: int, kind: str):
        """(array, meta) of the newest artefact of ``kind``, or None."""
        import numpy as np

        with self.bound():
            row = (Artefact.select().where((Artefact.task == task_id) & (Artefact.kind == kind))
                   .order_by(Artefact.id.desc()).first())
        return None if row is None else (np.load(io.BytesIO(row.data), allow_pickle=False), row.meta)

    # ------------------------------------------------------------------ teaching progress
    @staticmethod
    def _session(row: TeachingSession) -> SessionRecord:
        return SessionRecord(id=row.id, task_id=row.task_id, stage=row.stage, cursor_id=row.cursor_id,
                             state=dict(row.state or {}), finished=row.finished, responses=row.responses)

    def start_session(self, task_id: int, stage: str = "background") -> SessionRecord:
        with self._tx():
            row = TeachingSession.create(task=task_id, stage=stage, updated=_now(), state={})
        return self._session(row)

    def session(self, session_id: int) -> SessionRecord:
        with self.bound():
            return self._session(TeachingSession.get_by_id(session_id))

    def unfinished_session(self) -> SessionRecord | None:
        with self.bound():
            row = (TeachingSession.select().where(TeachingSession.finished == False)  # noqa: E712
                   .order_by(TeachingSession.updated.desc(), TeachingSession.id.desc()).first())
            return self._session(row) if row else None

    def update_session(self, session_id: int, **changes: Any) -> None:
        allowed = {"stage", "cursor_id", "state", "finished", "responses"}
        unknown = set(changes) - allowed
        if unknown:
            raise ValueError(f"unknown session fields {sorted(unknown)}")
        values = {("cursor" if k == "cursor_id" else k): v for k, v in changes.items()}
        values["updated"] = _now()
        with self._tx():
            TeachingSession.update(**values).where(TeachingSession.id == session_id).execute()

    # ------------------------------------------------------------------ export
    def dump_json(self) -> str:
        return json.dumps({"objects": [o.__dict__ for o in self.objects()],
                           "tasks": [t.root.to_structure() for t in self.tasks()]})
