"""Schema versions of the knowledge base and the steps between them.

Each step takes the database from version N to N+1 inside the caller's transaction, on SQLite
and on PostgreSQL alike (peewee's migrator for that database). A base from a newer teachbot is
refused, never rewritten.
"""

from __future__ import annotations

from typing import Callable

from peewee import CharField, Database
from playhouse.migrate import SchemaMigrator, migrate as run_migration

SCHEMA_VERSION = 3


def _v1_to_v2(db: Database) -> None:
    """Version 2 records how a node's children relate (sequential, any order, optional; §3.3.3.2)."""
    columns = {c.name for c in db.get_columns("task_node")}
    if "relationship" not in columns:
        run_migration(SchemaMigrator.from_database(db).add_column("task_node", "relationship", CharField(default="sequential")))


def _v2_to_v3(db: Database) -> None:
    """Version 3 records each object's symmetry (none, half_turn, round), which the practice uses to
    compare an object's frame with the demonstrated one; the seeded objects get the seed's value."""
    columns = {c.name for c in db.get_columns("object_knowledge")}
    if "symmetry" not in columns:
        run_migration(SchemaMigrator.from_database(db).add_column("object_knowledge", "symmetry", CharField(default="none")))
    for name, symmetry in SEEDED_SYMMETRY.items():
        db.execute_sql(f"UPDATE object_knowledge SET symmetry = {db.param} WHERE name = {db.param}", (symmetry, name))


#: What version 3 knows of the seeded objects' symmetry (as ``vocab/initial_knowledge.json``).
SEEDED_SYMMETRY = {"placemat": "half_turn", "table": "half_turn", "bottle": "round", "cup": "round"}

STEPS: dict[int, Callable[[Database], None]] = {1: _v1_to_v2, 2: _v2_to_v3}


def migrate(db: Database, from_version: int) -> None:
    for version in range(from_version, SCHEMA_VERSION):
        STEPS[version](db)
