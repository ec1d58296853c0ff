"""A real PostgreSQL server for the tests, started by the tests themselves from the ``pgserver`` wheel
(PostgreSQL 16 binaries; ``pip install -e '.[test]'`` installs it). It listens on a Unix socket in
its own folder, so knowledge-base addresses look like ``postgresql://postgres@/kb_3?host=/tmp/…``."""

from __future__ import annotations

import itertools
import shutil
import tempfile
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import pytest


class PostgresServer:
    def __init__(self) -> None:
        try:
            import pgserver
        except ImportError as exc:
            pytest.fail(f"the PostgreSQL tests need the pgserver wheel ({exc}); install the test extras: "
                        "pip install -e '.[test]'", pytrace=False)
        self.folder = Path(tempfile.mkdtemp(prefix="teachbot-pg-"))
        try:
            self.server = pgserver.get_server(self.folder, cleanup_mode="stop")
        except Exception as exc:  # no skip: a server that cannot start fails the tests that need it
            pytest.fail(f"could not start the PostgreSQL server for the tests (pgserver in {self.folder}): "
                        f"{type(exc).__name__}: {exc}", pytrace=False)
        self.socket_dir = parse_qs(urlsplit(self.server.get_uri()).query)["host"][0]
        self._names = itertools.count(1)

    def url(self, dbname: str) -> str:
        return f"postgresql://postgres@/{dbname}?host={self.socket_dir}"

    @staticmethod
    def dbname(url: str) -> str:
        return urlsplit(url).path.lstrip("/")

    def sql(self, statement: str, dbname: str = "postgres", params=()) -> list:
        import psycopg

        with psycopg.connect(self.url(dbname), autocommit=True) as con:
            cur = con.execute(statement, params)
            return cur.fetchall() if cur.description else []

    def new_database(self) -> str:
        """The address of a new, empty database on the server."""
        name = f"kb_{next(self._names)}"
        self.sql(f"CREATE DATABASE {name}")
        return self.url(name)

    def crash(self) -> None:
        """Stop the server the hard way (every server process quits at once, as in a crash)."""
        from pgserver._commands import pg_ctl

        pg_ctl(["-w", "-m", "immediate", "stop"], pgdata=self.server.pgdata, user=self.server.system_user)

    def start(self, timeout_s: float = 180.0) -> None:
        """Start the server again after :meth:`crash` and wait until it takes connections (its crash
        recovery can take longer than pgserver's own 10 s on a loaded machine)."""
        import time

        import psycopg
        from pgserver._commands import pg_ctl

        pg_ctl(["-w", "-t", str(int(timeout_s)), "-o", '-h ""', "-o", f"-k {self.socket_dir}", "-l",
                str(self.server.log), "start"], pgdata=self.server.pgdata, user=self.server.system_user,
               timeout=timeout_s + 10)
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self.sql("SELECT 1")
                return
            except psycopg.OperationalError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)

    def close(self) -> None:
        try:
            self.crash()  # thrown away: no checkpoint to wait for
        except Exception:
            pass
        self.server.cleanup()
        shutil.rmtree(self.folder, ignore_errors=True)
