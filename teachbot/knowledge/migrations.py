"""Schema versions of the knowledge base and the steps between them.

Each step takes the database from version N to N+1 inside the caller's transaction.
A file from a newer teachbot is refused, never rewritten.
"""

from __future__ import annotations

from typing import Callable

from peewee import CharField, SqliteDatabase
from playhouse.migrate import SqliteMigrator, migrate as run_migration

SCHEMA_VERSION = 2


def _v1_to_v2(db: SqliteDatabase) -> None:
    """Version 2 records how a node's children relate (sequential, any order, optional; §3.3.3.2)."""
    columns = {c.name for c in db.get_columns("task_node")}
    if "relationship" not in columns:
        run_migration(SqliteMigrator(db).add_column("task_node", "relationship", CharField(default="sequential")))


STEPS: dict[int, Callable[[SqliteDatabase], None]] = {1: _v1_to_v2}


def migrate(db: SqliteDatabase, from_version: int) -> None:
    for version in range(from_version, SCHEMA_VERSION):
        STEPS[version](db)
