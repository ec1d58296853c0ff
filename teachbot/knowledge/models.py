"""Peewee models of the knowledge base (SQLite).

The models are not bound to a database at import time: :class:`KnowledgeBase`
binds them to its own database for the duration of each operation, in the thread doing it
(:class:`ThreadBoundDatabase`), so several knowledge bases can live in one process (tests,
replays, the knowledge bench's teachers) without mixing.
"""

from __future__ import annotations

import json
import threading

from peewee import (BlobField, DatabaseProxy, BooleanField, CharField, DateTimeField, FloatField, ForeignKeyField, IntegerField,
                    Model, TextField)


class JSONField(TextField):
    """A JSON value stored as text."""

    def db_value(self, value):
        return None if value is None else json.dumps(value)

    def python_value(self, value):
        return None if value is None else json.loads(value)


class ThreadBoundDatabase(DatabaseProxy):
    """The models' database: in each thread, the one its :class:`KnowledgeBase` bound last
    (``KnowledgeBase.bound``), so knowledge bases used by several threads at once never mix."""

    __slots__ = ("_local",)

    def __init__(self) -> None:
        object.__setattr__(self, "_local", threading.local())
        super().__init__()

    @property
    def obj(self):
        return getattr(self._local, "obj", None)

    def __setattr__(self, attr, value):
        if attr == "obj":
            self._local.obj = value
        else:
            object.__setattr__(self, attr, value)


BOUND = ThreadBoundDatabase()


class BaseModel(Model):
    class Meta:
        database = BOUND
        legacy_table_names = False


class SchemaInfo(BaseModel):
    key = CharField(primary_key=True)
    value = TextField()


class Word(BaseModel):
    """A vocabulary word learned in conversation (the bundled lists live in ``vocab/``)."""

    text = CharField()
    category = CharField()  # action, object, dir_prep, modifier, color

    class Meta:
        indexes = ((("text", "category"), True),)


class ObjectKnowledge(BaseModel):
    name = CharField(unique=True)
    color = CharField(null=True)
    roles = TextField(null=True)
    places = JSONField(default=list)
    identifiable = BooleanField(default=False)
    features = JSONField(null=True)  # visual features from the vision agent
    docking_poses = JSONField(default=list)  # [[x,y,z,qx,qy,qz,qw], ...] relative to the object
    grasping_poses = JSONField(default=list)
    symmetry = CharField(default="none")  # of its footprint about the vertical: none | half_turn | round


class Task(BaseModel):
    """The root of a task tree; ``learned`` once the robot has learned it (stage 5)."""

    name = CharField(null=True)
    goal = TextField(null=True)
    learned = BooleanField(default=False)
    created = DateTimeField()


class TaskNode(BaseModel):
    """One node of a hierarchical task structure (§4.1); the root node has no parent."""

    task = ForeignKeyField(Task, backref="nodes", on_delete="CASCADE")
    parent = ForeignKeyField("self", null=True, backref="children", on_delete="CASCADE")
    position = IntegerField(default=0)
    name = CharField(null=True)
    slots = JSONField(null=True)
    child_count = IntegerField(null=True)  # None: not yet told; 0: primitive subtask
    hand_actions = JSONField(null=True)  # None: not yet told (primitives only)
    relationship = CharField(default="sequential")  # of its children: sequential, any_order, optional
    pre_conditions = JSONField(null=True)
    until_conditions = JSONField(null=True)
    trajectory_range = JSONField(null=True)  # [first, last] sample index in the generalized trajectory


class Artefact(BaseModel):
    """A learned array or record (generalized trajectories, votes …) stored as .npy bytes or JSON."""

    task = ForeignKeyField(Task, backref="artefacts", on_delete="CASCADE")
    node = ForeignKeyField(TaskNode, null=True, on_delete="CASCADE")
    kind = CharField()
    data = BlobField(null=True)
    meta = JSONField(null=True)
    created = DateTimeField()


class Demonstration(BaseModel):
    task = ForeignKeyField(Task, backref="demonstrations", on_delete="CASCADE")
    node = ForeignKeyField(TaskNode, null=True, on_delete="CASCADE")  # set for a step-by-step demonstration
    record = JSONField()  # teachbot-demonstration/1
    created = DateTimeField()


class TeachingSession(BaseModel):
    """Teaching progress: committed after every confirmed answer so a killed process resumes (§4.2.5)."""

    task = ForeignKeyField(Task, backref="sessions", on_delete="CASCADE")
    stage = CharField(default="background")
    cursor = ForeignKeyField(TaskNode, null=True, on_delete="SET NULL")  # node the introduction is at
    state = JSONField(default=dict)
    finished = BooleanField(default=False)
    updated = DateTimeField()
    responses = IntegerField(default=0)  # teacher responses recognized in the introduction
    score = FloatField(null=True)


MODELS = [SchemaInfo, Word, ObjectKnowledge, Task, TaskNode, Artefact, Demonstration, TeachingSession]
