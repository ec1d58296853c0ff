"""``KnowledgeBase``: everything the robot knows and the teaching progress, in one SQLite file or
in a database on a PostgreSQL server that several teachbot processes share.

Every mutating call is its own transaction, so a process killed at any moment
keeps every answer that had been confirmed (and nothing half-written). On a server,
each teaching holds its task (:meth:`KnowledgeBase.claim_task`), and a lost connection is
restored with a bounded number of attempts (:meth:`KnowledgeBase._reconnect`).
"""

from __future__ import annotations

import datetime as _dt
import functools
import io
import json
import sqlite3
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import peewee
import numpy as np
from peewee import SqliteDatabase

from teachbot.knowledge import files, migrations, postgres
from teachbot.knowledge.errors import (KnowledgeBaseConnectionLost, KnowledgeBaseError, KnowledgeBaseInUse,
                                       KnowledgeBaseReadOnly, KnowledgeBaseUnavailable, NoKnowledgeBaseYet, TaskInUse)
from teachbot.knowledge.models import (BOUND, MODELS, Artefact, Demonstration, ObjectKnowledge, SchemaInfo, Task,
                                       TaskNode, TeachingSession, Word)

SlotFunction = Callable[[str], "dict[str, str | None] | None"]
SEEDED_KEY = "seeded"  # schema_info row written in the transaction that seeded the base
#: A lost server connection: attempts after these pauses, about 24 s in all. With the first five alone
#: (7.7 s), a server restarted after a crash on a loaded machine was not back in time once (CI, 2026-12-24).
RECONNECT_DELAYS_S = (0.2, 0.5, 1.0, 2.0, 4.0, 8.0, 8.0)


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
    symmetry: str = "none"  # of the footprint about the vertical: none | half_turn (a rectangle) | round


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

    @property
    def complete(self) -> bool:
        """Everything the introduction asks about this node (not its children) has been answered."""
        if self.name is None or self.child_count is None:
            return False
        return not self.is_primitive or self.hand_actions is not None

    def to_structure(self, with_slots: bool = False) -> dict:
        """The node as ``teachbot-task/1`` (plus slots/relationship in the knowledge-command shape; there a
        node still being introduced says ``"complete": false``, the only case where ``name`` may be null)."""
        out: dict[str, Any] = {"name": self.name}
        if with_slots:
            keys = ("action", "dir_prep", "modifier", "object", "source", "target")
            out["slots"] = {k: (self.slots or {}).get(k) for k in keys}
            out["complete"] = self.complete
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


def _restored_on_loss(method):
    """A call on a server whose connection was lost is run again once the connection is restored: it
    was one transaction of its own, rolled back by the server, so nothing of it was half-done. (Inside
    a :meth:`KnowledgeBase.transaction` block the block as a whole is reported instead.)"""

    @functools.wraps(method)
    def call(self, *args, **kwargs):
        if self.url is None or self._depth > 0:
            return method(self, *args, **kwargs)
        try:
            return method(self, *args, **kwargs)
        except (peewee.OperationalError, peewee.InterfaceError) as exc:
            if not self._lost(exc):
                raise
            self._reconnect(exc)
        return method(self, *args, **kwargs)

    return call


def _now() -> _dt.datetime:
    return _dt.datetime.now(_dt.timezone.utc).replace(tzinfo=None)


class KnowledgeBase:
    """The robot's knowledge: objects, vocabulary, tasks, demonstrations, learned artefacts, progress."""

    def __init__(self, path: str | Path, *, seed: Callable[["KnowledgeBase"], None] | None = None,
                 mode: str = "write", reconnect_delays: tuple[float, ...] = RECONNECT_DELAYS_S) -> None:
        """Open (creating and seeding it when new) the knowledge base at ``path``: a file, ``:memory:``
        or a ``postgresql://user@host:port/dbname`` address.

        ``mode``: ``"write"`` (the default), ``"exclusive"`` (as write, and no other process may teach on
        it while this one is open: the teaching session; on a server, where several teach at once,
        each teaching claims its task instead), ``"read"`` (never written, e.g. `teachbot
        knowledge`), or ``"scratch"`` (a private copy that is thrown away when closed: teaching on a
        file that cannot be written, "without saving"). Nothing is written to a file that is not a
        teachbot knowledge base of a schema this version knows, not even a pragma.
        """
        if mode not in ("write", "exclusive", "read", "scratch"):
            raise ValueError(f"unknown knowledge base mode {mode!r}")
        self.mode = mode
        self.url = str(path) if postgres.is_url(path) else None
        self.path = Path(path) if str(path) != ":memory:" and self.url is None else None
        self._lock: files.WriterLock | None = None
        self._scratch: Path | None = None
        self._depth = 0  # open transaction() blocks (a lost connection inside one cannot be retried)
        self._claimed: set[int] = set()  # tasks this teaching holds (on a server: advisory locks)
        self._reconnect_delays = tuple(reconnect_delays)
        self.commits = 0  # outermost transactions committed (bench knowledge counts them)
        self.reconnections = 0  # lost server connections restored
        if self.url is not None:
            self._open_server(seed)
            return
        db_path = ":memory:"
        if self.path is not None:
            db_path = str(self._prepare_file(self.path, seed))
        self._db = SqliteDatabase(db_path, pragmas=self._pragmas(), uri=db_path.startswith("file:"))
        try:
            self._db.connect()
            with self.bound():
                if self.path is None:
                    self._create_and_seed(seed)
                else:
                    self._check_and_migrate(seed)
        except (peewee.DatabaseError, sqlite3.DatabaseError) as exc:
            self.close()
            raise KnowledgeBaseError(f"{self.path} is not a teachbot knowledge base or is damaged ({exc}); "
                                     "it was left untouched. Use --db to choose another file.") from None
        except BaseException:
            self.close()
            raise

    def _open_server(self, seed) -> None:
        """Connect to the server (one clear line when it cannot be reached), then check the database's
        schema, create and seed it when empty, or migrate it, under a lock so two teachbots starting at
        once agree."""
        assert self.url is not None
        if self.mode == "scratch":
            raise KnowledgeBaseError("teaching without saving needs a knowledge base file; a shared "
                                     "knowledge base on a server is taught on directly.")
        self._db = postgres.database(self.url, read_only=self.mode == "read")
        try:
            self._db.connect()
        except peewee.DatabaseError as exc:
            self._db = None
            raise KnowledgeBaseUnavailable(
                f"cannot reach the knowledge base server {postgres.safe_url(self.url)} "
                f"({postgres.first_line(exc)}). Is the PostgreSQL server running?") from None
        try:
            with self.bound():
                self._check_server_schema(seed)
        except peewee.DatabaseError as exc:
            self.close()
            raise KnowledgeBaseError(f"the database {postgres.safe_url(self.url)} cannot be used as a "
                                     f"knowledge base ({postgres.first_line(exc)}); nothing was changed.") from None
        except BaseException:
            self.close()
            raise

    def _check_server_schema(self, seed) -> None:
        where = postgres.safe_url(self.url)
        with self._db.atomic():
            if self.mode != "read":  # held to the end of this transaction: creators and migrators queue
                self._db.execute_sql("SELECT pg_advisory_xact_lock(%s, %s)", postgres.SCHEMA_LOCK)
            tables = set(self._db.get_tables())
            if "schema_info" not in tables:
                if tables:
                    raise KnowledgeBaseError(f"{where} is not a teachbot knowledge base (it holds other tables); "
                                             "it was left untouched. Use --db to choose another database.")
                if self.mode == "read":
                    raise NoKnowledgeBaseYet(f"there is no knowledge base in {where} yet.")
                self._create_and_seed(seed)
                return
            row = SchemaInfo.get_or_none(SchemaInfo.key == "version")
            version = _usable_schema_version(row.value if row else None, where)
            if self.mode == "read":
                if version < migrations.SCHEMA_VERSION:
                    raise KnowledgeBaseError(f"{where} has an older schema (version {version}); open it once "
                                             "to teach (or with this teachbot's other commands) to upgrade it.")
                return
            self._check_and_migrate(seed)

    def _pragmas(self) -> dict[str, Any]:
        if self.mode == "read" and self._scratch is None:
            return {"query_only": 1}
        # a rollback journal (not a write-ahead log): a reader then never needs to create files beside
        # the base, so `teachbot knowledge` works on a read-only one and leaves every byte as it was
        return {"foreign_keys": 1, "journal_mode": "delete", "synchronous": "full"}

    def _prepare_file(self, path: Path, seed) -> str | Path:
        """Make sure a complete knowledge base is at ``path`` (built whole or not at all) and checked
        before anything writes to it; returns what SQLite should open."""
        if path.is_dir():
            raise KnowledgeBaseError(f"{path} is a folder, not a knowledge base file.")
        if not path.exists() or path.stat().st_size == 0:
            if self.mode == "read" and not path.exists():
                raise KnowledgeBaseError(f"there is no knowledge base at {path} yet.")
            if self.mode == "scratch":  # nothing to copy: a new base that is thrown away at the end
                self._scratch = files.private_folder() / path.name
                self._build(self._scratch, seed)
                return self._scratch
            self._build(path, seed)
        files.check_sqlite_header(path)
        version = self._check_schema_read_only(path)
        if self.mode == "read" and version == migrations.SCHEMA_VERSION:
            return files.read_only_uri(path)
        if self.mode in ("read", "scratch"):  # (an older schema is read from a migrated private copy)
            self._scratch = files.private_copy(path)
            return self._scratch
        problem = files.unwritable(path)
        if problem:
            raise KnowledgeBaseReadOnly(f"the knowledge base {path} is read-only ({problem}).")
        if self.mode == "exclusive":
            self._lock = files.WriterLock.acquire(path)
            if self._lock is None:
                raise KnowledgeBaseInUse(path, files.WriterLock.holder(path))
        return path

    def _build(self, path: Path, seed) -> None:
        """A new knowledge base is created and seeded in a private file that appears at ``path`` whole,
        so a process killed meanwhile leaves no half-seeded base (and two creating it at once agree)."""
        problem = files.uncreatable(path)
        if problem:
            raise KnowledgeBaseReadOnly(f"cannot create a knowledge base at {path} ({problem}). "
                                        "Use --db to choose a file in a folder you may write to.")
        files.remove_abandoned_builds(path)
        tmp = files.build_path(path)
        self._db = SqliteDatabase(str(tmp), pragmas=self._pragmas())  # opened on ``path`` afterwards
        try:
            self._db.connect()
            with self.bound():
                self._create_and_seed(seed)
            self._db.close()
            files.publish(tmp, path)
        finally:
            self._db.close()
            tmp.unlink(missing_ok=True)

    @staticmethod
    def _check_schema_read_only(path: Path) -> int:
        """The schema version of the base at ``path``; another program's database, a newer or broken
        schema are refused without writing a byte."""
        try:
            con = sqlite3.connect(files.read_only_uri(path), uri=True)
        except sqlite3.Error as exc:
            raise KnowledgeBaseError(f"{path} cannot be opened ({exc}); it was left untouched.") from None
        try:
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            if "schema_info" not in tables:
                raise KnowledgeBaseError(f"{path} is not a teachbot knowledge base (it has no schema version); "
                                         "it was left untouched. Use --db to choose another file.")
            row = con.execute("SELECT value FROM schema_info WHERE key='version'").fetchone()
            # every page, not only those opening reads: a damaged table would fail a later turn instead
            verdict = con.execute("PRAGMA quick_check(1)").fetchone()
            if verdict is None or verdict[0] != "ok":
                raise sqlite3.DatabaseError("SQLite's own check of its pages found damage")
        except sqlite3.DatabaseError as exc:
            raise KnowledgeBaseError(f"{path} is not a teachbot knowledge base or is damaged ({exc}); "
                                     "it was left untouched. Use --db to choose another file.") from None
        finally:
            con.close()
        return _usable_schema_version(row[0] if row else None, path)

    # ------------------------------------------------------------------ plumbing
    @contextmanager
    def bound(self) -> Iterator[None]:
        """The models work on this knowledge base's database in this thread for the block."""
        before = BOUND.obj
        BOUND.initialize(self._db)
        try:
            yield
        finally:
            BOUND.initialize(before)

    @contextmanager
    def _tx(self) -> Iterator[None]:
        outermost = self._db.transaction_depth() == 0
        with self.bound(), self._db.atomic():
            yield
        if outermost:
            self.commits += 1

    @contextmanager
    def transaction(self) -> Iterator[None]:
        """Several changes that belong together (the answers of one confirmation, what one learning
        produced) are committed together or not at all; the calls inside nest as savepoints. On a
        server, a connection lost inside is restored (or the session must end) and the whole block is
        reported as not saved (:class:`KnowledgeBaseConnectionLost`): it cannot be run again here."""
        self._depth += 1
        try:
            with self._tx():
                yield
        except (peewee.OperationalError, peewee.InterfaceError) as exc:
            if self._depth > 1 or not self._lost(exc):
                raise
            self._reconnect(exc)
            raise KnowledgeBaseConnectionLost(
                "the connection to the knowledge base server dropped while I was saving; I reconnected, but "
                "that last change was not saved. Everything confirmed before it is kept.", ended=False) from None
        finally:
            self._depth -= 1

    # ------------------------------------------------------------------ a server connection
    def _lost(self, exc: BaseException) -> bool:
        return self.url is not None and postgres.connection_lost(self._db, exc)

    def _reconnect(self, cause: BaseException) -> None:
        """A bounded number of attempts to connect again, re-claiming the tasks this teaching held;
        :class:`KnowledgeBaseConnectionLost` with ``ended`` when it cannot be restored."""
        where = postgres.safe_url(self.url)
        try:
            self._db.close()
        except Exception:  # the broken connection cannot even be closed politely
            self._db._state.reset()
        problem = postgres.first_line(cause)
        for delay in self._reconnect_delays:
            time.sleep(delay)
            try:
                self._db.connect()
            except peewee.DatabaseError as exc:
                problem = postgres.first_line(exc)
                continue
            break
        else:
            raise KnowledgeBaseConnectionLost(
                f"I lost the connection to the knowledge base server {where} ({problem}) and could not "
                f"reconnect after {len(self._reconnect_delays)} tries. Everything you confirmed before is "
                "saved there; this session ends now. Start teachbot again when the server is back.", ended=True)
        for task_id in sorted(self._claimed):
            if not postgres.try_lock(self._db, (postgres.TASK_LOCK_CLASS, task_id)):
                self._claimed.discard(task_id)
                holder = postgres.lock_holder(self._db, (postgres.TASK_LOCK_CLASS, task_id))
                raise KnowledgeBaseConnectionLost(
                    "the connection to the knowledge base server dropped, and while it was down "
                    f"{holder.describe() if holder else 'another teacher'} took over this task. Everything you "
                    "confirmed before is saved; this session ends now.", ended=True)
        self.reconnections += 1

    # ------------------------------------------------------------------ holding a task while teaching it
    def claim_task(self, task_id: int) -> None:
        """This teaching holds ``task_id`` until :meth:`release_task` or :meth:`close` (on a server, an
        advisory lock that the server drops with the connection); :class:`TaskInUse` says who holds
        it when another teachbot does. A file is held whole (mode ``exclusive``), so there it always
        succeeds."""
        if task_id in self._claimed:
            return
        if self.url is not None:
            key = (postgres.TASK_LOCK_CLASS, task_id)
            if not postgres.try_lock(self._db, key):
                holder = postgres.lock_holder(self._db, key)
                if holder is not None or not postgres.try_lock(self._db, key):  # (released meanwhile: retried)
                    name = self.task(task_id).name
                    raise TaskInUse(task_id, name, holder or postgres.holder_of(None))
        self._claimed.add(task_id)

    def release_task(self, task_id: int) -> None:
        if task_id not in self._claimed:
            return
        self._claimed.discard(task_id)
        if self.url is not None and self._db.is_connection_usable():
            postgres.unlock(self._db, (postgres.TASK_LOCK_CLASS, task_id))

    def task_holder(self, task_id: int) -> "postgres.TaskHolder | None":
        """Who else is teaching ``task_id`` right now (None: nobody, or this teaching)."""
        if self.url is None or task_id in self._claimed:
            return None
        return postgres.lock_holder(self._db, (postgres.TASK_LOCK_CLASS, task_id))

    def close(self) -> None:
        self._claimed.clear()
        if getattr(self, "_db", None) is not None and not self._db.is_closed():
            try:
                self._db.close()
            except peewee.DatabaseError:  # a server that went away: its side is gone already
                self._db._state.reset()
        if self._lock is not None:
            self._lock.release()
            self._lock = None
        if self._scratch is not None:
            files.remove_private_copy(self._scratch)
            self._scratch = None

    @property
    def saves(self) -> bool:
        """False for a scratch copy: what is taught is thrown away when the session ends."""
        return self.mode != "scratch"

    def _create_and_seed(self, seed) -> None:
        """Tables, schema version, seed knowledge and the mark that seeding finished: one transaction."""
        with self._db.atomic():
            self._db.create_tables(MODELS)
            SchemaInfo.create(key="version", value=str(migrations.SCHEMA_VERSION))
            if seed is not None:
                seed(self)
            SchemaInfo.create(key=SEEDED_KEY, value="1")

    def _check_and_migrate(self, seed) -> None:
        row = SchemaInfo.get_or_none(SchemaInfo.key == "version")
        version = int(row.value)  # checked before the file was opened for writing
        if self.mode == "read" and self._scratch is None:
            return
        with self._db.atomic():
            if version < migrations.SCHEMA_VERSION:
                migrations.migrate(self._db, version)
                SchemaInfo.update(value=str(migrations.SCHEMA_VERSION)).where(SchemaInfo.key == "version").execute()
            if SchemaInfo.get_or_none(SchemaInfo.key == SEEDED_KEY) is None:
                # an older teachbot seeded in several transactions: a base killed while it was created
                # holds none (or part) of its seed knowledge; complete it, keeping what is there
                if seed is not None and not ObjectKnowledge.select().exists():
                    seed(self)
                SchemaInfo.create(key=SEEDED_KEY, value="1")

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
                            docking_poses=list(row.docking_poses or []), grasping_poses=list(row.grasping_poses or []),
                            symmetry=row.symmetry or "none")

    def objects(self) -> list[ObjectRecord]:
        with self.bound():
            return [self._object(r) for r in ObjectKnowledge.select().order_by(ObjectKnowledge.id)]

    def get_object(self, name: str) -> ObjectRecord | None:
        with self.bound():
            row = ObjectKnowledge.get_or_none(ObjectKnowledge.name == name)
            return self._object(row) if row else None

    def add_object(self, record: ObjectRecord) -> None:
        values = dict(name=record.name, color=record.color, roles=record.roles, places=record.places,
                      identifiable=record.identifiable, features=record.features,
                      docking_poses=record.docking_poses, grasping_poses=record.grasping_poses,
                      symmetry=record.symmetry)
        with self._tx():
            query = ObjectKnowledge.insert(**values)
            if self.url is None:
                query = query.on_conflict_replace()
            else:  # the same replacement, as PostgreSQL says it
                update = {getattr(ObjectKnowledge, k): v for k, v in values.items() if k != "name"}
                query = query.on_conflict(conflict_target=[ObjectKnowledge.name], update=update)
            query.execute()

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
                _delete_subtree(extra)
            for pos in range(len(children), count or 0):
                TaskNode.create(task=node.task_id, parent=node, position=pos)

    def copy_subtree(self, source_id: int, target_id: int) -> None:
        """Make node ``target_id`` (of any task) a copy of node ``source_id`` and everything below it:
        names, slots, steps, hand actions and relationships; the target's own children are replaced."""
        with self._tx():
            source = TaskNode.get_by_id(source_id)
            target = TaskNode.get_by_id(target_id)

            def fill(src: TaskNode, dst: TaskNode) -> None:
                dst.name, dst.slots, dst.child_count = src.name, src.slots, src.child_count
                dst.hand_actions, dst.relationship = src.hand_actions, src.relationship
                dst.save()
                for old in TaskNode.select().where(TaskNode.parent == dst):
                    _delete_subtree(old)
                for child in TaskNode.select().where(TaskNode.parent == src).order_by(TaskNode.position, TaskNode.id):
                    fill(child, TaskNode.create(task=dst.task_id, parent=dst, position=child.position))

            fill(source, target)

    def insert_node(self, parent_id: int, position: int) -> int:
        """A new, empty child of ``parent_id`` at ``position`` (the later ones move one on); its id."""
        with self._tx():
            parent = TaskNode.get_by_id(parent_id)
            later = list(TaskNode.select().where((TaskNode.parent == parent) & (TaskNode.position >= position)))
            for node in later:
                node.position += 1
                node.save()
            row = TaskNode.create(task=parent.task_id, parent=parent, position=position)
            parent.child_count = (parent.child_count or 0) + 1
            parent.hand_actions = None
            parent.save()
            return row.id

    def delete_node(self, node_id: int) -> None:
        """Remove a node and everything below it; its parent counts one step less, the later ones move up."""
        with self._tx():
            node = TaskNode.get_by_id(node_id)
            parent = TaskNode.get_by_id(node.parent_id)
            _delete_subtree(node)
            siblings = list(TaskNode.select().where(TaskNode.parent == parent).order_by(TaskNode.position, TaskNode.id))
            for i, sibling in enumerate(siblings):
                if sibling.position != i:
                    sibling.position = i
                    sibling.save()
            parent.child_count = len(siblings)
            parent.save()

    def find_node_in(self, node_id: int) -> NodeRecord:
        """The node ``node_id`` with everything below it."""
        with self.bound():
            task_id = TaskNode.get_by_id(node_id).task_id
        return self.task(task_id).root.find(node_id)

    def node_arrays(self, task_id: int, kind: str) -> list[tuple[int | None, Any, dict | None]]:
        """(node id, array, meta) of every artefact of ``kind`` of the task, oldest first."""
        with self.bound():
            rows = list(Artefact.select().where((Artefact.task == task_id) & (Artefact.kind == kind))
                        .order_by(Artefact.id))
        return [(r.node_id, np.load(io.BytesIO(r.data), allow_pickle=False) if r.data is not None else None, r.meta)
                for r in rows]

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

    def records(self, task_id: int, kind: str) -> list[dict]:
        """Every JSON record of ``kind`` kept for the task, oldest first."""
        with self.bound():
            return [row.meta for row in Artefact.select().where((Artefact.task == task_id) & (Artefact.kind == kind))
                    .order_by(Artefact.id)]

    def load_record(self, task_id: int, kind: str) -> dict | None:
        with self.bound():
            row = (Artefact.select().where((Artefact.task == task_id) & (Artefact.kind == kind))
                   .order_by(Artefact.id.desc()).first())
        return None if row is None else row.meta

    def save_array(self, task_id: int, kind: str, array, node_id: int | None = None, meta: dict | None = None) -> None:
        buf = io.BytesIO()
        np.save(buf, np.asarray(array), allow_pickle=False)
        with self._tx():
            Artefact.create(task=task_id, node=node_id, kind=kind, data=buf.getvalue(), meta=meta, created=_now())

    def load_array(self, task_id: int, kind: str):
        with self.bound():
            row = (Artefact.select().where((Artefact.task == task_id) & (Artefact.kind == kind))
                   .order_by(Artefact.id.desc()).first())
        return None if row is None else np.load(io.BytesIO(row.data), allow_pickle=False)

    def load_array_with_meta(self, task_id: int, kind: str):
        """(array, meta) of the newest artefact of ``kind``, or None."""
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

    def unfinished_sessions(self) -> list[SessionRecord]:
        """Every unfinished teaching, the most recently saved first."""
        with self.bound():
            rows = (TeachingSession.select().where(TeachingSession.finished == False)  # noqa: E712
                    .order_by(TeachingSession.updated.desc(), TeachingSession.id.desc()))
            return [self._session(r) for r in rows]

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


#: what a lost server connection is restored for and run again (every query of the base)
_RESTORED = ("schema_version", "add_word", "learned_words", "objects", "get_object", "add_object",
             "set_object_attribute", "rename_object", "create_task", "task", "tasks", "find_task", "set_node_name",
             "set_child_count", "set_hand_actions", "set_relationship", "set_task_goal", "set_learned",
             "import_structure", "delete_task", "add_demonstration", "demonstrations", "demonstration_entries",
             "save_record", "load_record", "save_array", "load_array", "load_array_with_meta", "start_session",
             "session", "unfinished_session", "unfinished_sessions", "update_session", "claim_task", "task_holder")
for _name in _RESTORED:
    setattr(KnowledgeBase, _name, _restored_on_loss(getattr(KnowledgeBase, _name)))


def _delete_subtree(node: TaskNode) -> None:
    """Delete a node with everything below it, by the database's own ON DELETE rules (children, their
    artefacts and step demonstrations go with it; a session's cursor on it is cleared). peewee's
    ``delete_instance(recursive=True)`` would instead set the nullable references to NULL, which made
    the children of a removed node roots of their own and a removed node's step demonstration a whole one."""
    TaskNode.delete().where(TaskNode.id == node.id).execute()


def _usable_schema_version(value, where) -> int:
    """The stored schema version ``value`` as a number this teachbot can open, or a
    ``KnowledgeBaseError`` saying why the base at ``where`` is left untouched."""
    try:
        version = int(value) if value is not None else -1
    except (TypeError, ValueError):
        version = -1
    if version < 1:
        raise KnowledgeBaseError(f"{where} has a broken schema version; it was left untouched.")
    if version > migrations.SCHEMA_VERSION:
        raise KnowledgeBaseError(
            f"{where} was written by a newer teachbot (schema {version}; this one knows up to "
            f"{migrations.SCHEMA_VERSION}). It was left untouched: update teachbot or use --db.")
    return version
