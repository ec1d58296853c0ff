"""The knowledge base on a PostgreSQL server: connecting, who holds a task, noticing a lost connection.

A ``postgresql://user@host:port/dbname`` address (libpq's URI form, so ``?host=/socket/dir`` and
``password`` work as usual) opens the same peewee models as a file does. Several teachbot processes
share one server; each teaching holds a session-level advisory lock on its task (key pair
``(TASK_LOCK_CLASS, task id)``), which the server releases by itself when that teachbot's
connection ends, however it ends. Who holds a lock is read from the server's own tables
(``pg_locks`` joined with ``pg_stat_activity``): every teachbot connection names itself in its
``application_name``.
"""

from __future__ import annotations

import getpass
import os
import re
import socket
from dataclasses import dataclass
from urllib.parse import urlsplit, urlunsplit

import peewee

URL_SCHEMES = ("postgresql://", "postgres://")
TASK_LOCK_CLASS = 0x7EAC  # first key of a task's advisory lock (the second is the task's id)
SCHEMA_LOCK = (0x7EAC, 0)  # held while a base is created, seeded or migrated (task ids start at 1)
APPLICATION_PREFIX = "teachbot"
CONNECT_TIMEOUT_S = 5


def is_url(path: object) -> bool:
    return isinstance(path, str) and path.startswith(URL_SCHEMES)


def safe_url(url: str) -> str:
    """The address without its password, for messages."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    netloc = parts.netloc.rsplit("@", 1)
    user = parts.username or ""
    return urlunsplit(parts._replace(netloc=f"{user}:***@{netloc[-1]}"))


@dataclass(frozen=True)
class TaskHolder:
    """The teachbot process teaching a task, as its connection named itself."""

    user: str
    host: str
    pid: int | None

    def describe(self) -> str:
        who = f"{self.user} on {self.host}" if self.user else self.host
        return f"{who} (teachbot pid {self.pid})" if self.pid else who


def application_name() -> str:
    """How this process's connections name themselves: ``teachbot pid N user@host`` (≤ 63 bytes)."""
    try:
        user = getpass.getuser()
    except Exception:  # no user name in this environment
        user = ""
    return f"{APPLICATION_PREFIX} pid {os.getpid()} {user}@{socket.gethostname()}"[:63]


_NAME = re.compile(rf"^{APPLICATION_PREFIX} pid (\d+) (.*)@(.*)$")


def holder_of(application: str | None) -> TaskHolder:
    match = _NAME.match(application or "")
    if not match:
        return TaskHolder(user="", host="another program", pid=None)
    return TaskHolder(user=match.group(2), host=match.group(3), pid=int(match.group(1)))


def database(url: str, *, read_only: bool) -> peewee.PostgresqlDatabase:
    """A peewee database for ``url`` (psycopg 3); a read-only one refuses every write on the server."""
    options = "-c default_transaction_read_only=on" if read_only else None
    params = dict(prefer_psycopg3=True, connect_timeout=CONNECT_TIMEOUT_S, application_name=application_name())
    if options:
        params["options"] = options
    return peewee.PostgresqlDatabase(url.replace("postgres://", "postgresql://", 1), **params)


def connection_lost(db: peewee.Database, exc: BaseException) -> bool:
    """Whether ``exc`` means the server or the network went away (not a bad statement)."""
    if not isinstance(exc, (peewee.OperationalError, peewee.InterfaceError)):
        return False
    original = exc.args[0] if exc.args and isinstance(exc.args[0], BaseException) else exc.__cause__
    sqlstate = getattr(original, "sqlstate", None) or ""
    if sqlstate.startswith("08") or sqlstate in SERVER_GONE:
        return True
    try:
        return not db.is_connection_usable()
    except Exception:
        return True


#: SQLSTATEs of a server shutting down or crashing under a connection (class 08 is the connection's own)
SERVER_GONE = {"57P01", "57P02", "57P03"}


def first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0].removeprefix("connection is bad: ").rstrip(".") if text else type(exc).__name__


def try_lock(db: peewee.Database, key: tuple[int, int]) -> bool:
    return bool(db.execute_sql("SELECT pg_try_advisory_lock(%s, %s)", key).fetchone()[0])


def unlock(db: peewee.Database, key: tuple[int, int]) -> None:
    db.execute_sql("SELECT pg_advisory_unlock(%s, %s)", key)


def lock_holder(db: peewee.Database, key: tuple[int, int]) -> TaskHolder | None:
    """Who holds the advisory lock ``key`` (None: nobody, or it was released meanwhile)."""
    row = db.execute_sql(
        "SELECT a.application_name FROM pg_locks l JOIN pg_stat_activity a ON a.pid = l.pid "
        "WHERE l.locktype = 'advisory' AND l.granted AND l.classid = %s AND l.objid = %s AND l.objsubid = 2 "
        "LIMIT 1", key).fetchone()
    return None if row is None else holder_of(row[0])


def held_keys(db: peewee.Database) -> set[tuple[int, int]]:
    """The task locks this connection holds."""
    rows = db.execute_sql("SELECT classid::bigint, objid::bigint FROM pg_locks WHERE locktype = 'advisory' "
                          "AND granted AND objsubid = 2 AND pid = pg_backend_pid()").fetchall()
    return {(int(a), int(b)) for a, b in rows}
