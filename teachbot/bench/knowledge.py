"""`teachbot bench knowledge`: how fast the knowledge base keeps a teacher's answers, on an SQLite
file and on a PostgreSQL server shared by 1, 4 and 16 teachers at once.

Each teacher is the scripted teacher of ``bench dialogue`` introducing Pour Liquid (renamed per
teacher) through the real dialogue manager and knowledge base, every answer committed as it is
confirmed (``teachbot.bench.knowledge_client``). Measured, per backend and number of teachers:

* ``commits_per_s``: transactions committed by all teachers together per second of wall time,
  from the first teacher's first turn to the last teacher's last;
* ``answer_ms_median`` / ``answer_ms_p90`` / ``answer_ms_max``: the duration of a teacher turn that
  committed something (the confirmed-answer latency: parsing, the stage, the commit);
* ``tasks_intact``: how many of the taught trees the base holds exactly as the file says (in
  ``--quick``, where each teacher gives only its first answers: holding nothing but the file's names
  under the teacher's own task name).

Teachers are processes (started, then released together); ``--quick`` runs them as threads of this
process with fewer answers each (same keys, ``"clients": "threads"``). An SQLite file takes one teacher
at a time (a whole-file lock), so there 4 and 16 teachers each teach on a file of their own
(``"layout": "a file each"``); on the server they share one database. The server is
``--server postgresql://…`` or, by default, a temporary one started from the ``pgserver`` wheel.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from teachbot.errors import TeachbotError

POUR = Path(__file__).resolve().parents[1] / "data" / "tasks" / "pour_liquid.json"
COUNTS = (1, 4, 16)
NAMES = ("pour liquid", "pour water", "serve water", "move the cup")


def _structure(i: int) -> dict:
    data = json.loads(POUR.read_text(encoding="utf-8"))
    return {**data, "name": NAMES[i % len(NAMES)]}


class _Server:
    """A PostgreSQL database per run: on the given server (one database, shared by the runs) or on a
    temporary server from pgserver (a new database per run)."""

    def __init__(self, url: str | None) -> None:
        self.url, self.server, self.folder, self.n = url, None, None, 0
        if url is None:
            try:
                import pgserver
            except ImportError:
                raise TeachbotError("bench knowledge needs a PostgreSQL server: give --server "
                                    "postgresql://user@host:port/dbname, or install pgserver "
                                    "(pip install -e '.[test]') for a temporary one.") from None
            self.folder = Path(tempfile.mkdtemp(prefix="teachbot-bench-pg-"))
            print(f"knowledge: starting a temporary PostgreSQL server in {self.folder}", file=sys.stderr)
            self.server = pgserver.get_server(self.folder, cleanup_mode="stop")

    def database(self) -> str:
        if self.server is None:
            return self.url
        from urllib.parse import parse_qs, urlsplit

        import psycopg

        self.n += 1
        host = parse_qs(urlsplit(self.server.get_uri()).query)["host"][0]
        with psycopg.connect(f"postgresql://postgres@/postgres?host={host}", autocommit=True) as con:
            con.execute(f"CREATE DATABASE bench_{self.n}")
        return f"postgresql://postgres@/bench_{self.n}?host={host}"

    def close(self) -> None:
        """The temporary server is thrown away: stopped at once (no checkpoint to write), then deleted."""
        if self.server is not None:
            from pgserver._commands import pg_ctl

            try:
                pg_ctl(["-w", "-m", "immediate", "stop"], pgdata=self.server.pgdata, user=self.server.system_user)
            except Exception:  # already stopped
                pass
            self.server.cleanup()
            shutil.rmtree(self.folder, ignore_errors=True)


def _processes(dbs: list[str], turns: int) -> list[dict]:
    """Teachers as processes: all opened (READY), then released at once."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    procs = []
    for i, db in enumerate(dbs):
        args = [sys.executable, "-m", "teachbot.bench.knowledge_client", db, str(POUR), "--name",
                _structure(i)["name"], "--wait-start"]
        if turns:
            args += ["--turns", str(turns)]
        procs.append(subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True, env=env))
    for p in procs:
        line = p.stdout.readline()
        if not line.startswith("READY"):
            raise TeachbotError(f"a teaching client did not start: {p.stderr.read()[-500:]}")
    for p in procs:
        p.stdin.write("go\n")
        p.stdin.flush()
    results = []
    for p in procs:
        p.stdin.close()
        p.stdin = None
        out, err = p.communicate(timeout=900)
        done = [json.loads(line[5:]) for line in out.splitlines() if line.startswith("DONE ")]
        if p.returncode != 0 or not done:
            raise TeachbotError(f"a teaching client failed: {err[-500:]}")
        results.append(done[0])
    return results


def _threads(dbs: list[str], turns: int) -> list[dict]:
    from teachbot.bench.knowledge_client import teach

    barrier = threading.Barrier(len(dbs))
    setup = threading.Lock()  # the teachers are made one at a time (building a dialogue is CPU work anyway)
    results: list[dict | BaseException] = [RuntimeError("not run")] * len(dbs)

    def run(i: int) -> None:
        first = [True]

        def before_turn() -> None:
            if first[0]:
                first[0] = False
                barrier.wait(timeout=3600)  # a start gate: a teacher that fails aborts it

        try:
            results[i] = teach(dbs[i], _structure(i), turns=turns, before_turn=before_turn, setup_lock=setup)
        except BaseException as exc:  # reported below, never lost with the thread
            results[i] = exc
            barrier.abort()

    threads = [threading.Thread(target=run, args=(i,), name=f"bench-teacher-{i}") for i in range(len(dbs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    failures = [r for r in results if isinstance(r, BaseException)]
    if failures:  # the first real one (the others may only have seen the start given up)
        first = next((r for r in failures if not isinstance(r, threading.BrokenBarrierError)), failures[0])
        raise TeachbotError(f"a teaching client failed: {type(first).__name__}: {first}")
    return results  # type: ignore[return-value]


def _figures(results: list[dict], partial: bool) -> dict:
    answers = sorted(ms for r in results for ms, commits in r["answers"] if commits > 0)
    wall = max(r["finished"] for r in results) - min(r["started"] for r in results)
    commits = sum(r["commits"] for r in results)
    p90 = answers[min(len(answers) - 1, int(round(0.9 * (len(answers) - 1))))] if answers else None
    return {"clients": len(results), "commits": commits, "seconds": round(wall, 3),
            "commits_per_s": round(commits / wall, 1) if wall > 0 else None,
            "answers": len(answers),
            "answer_ms_median": round(statistics.median(answers), 2) if answers else None,
            "answer_ms_p90": round(p90, 2) if p90 is not None else None,
            "answer_ms_max": round(answers[-1], 2) if answers else None,
            "tasks_intact": sum(1 for r in results if (r["consistent"] if partial else r["matches"]))}


def measure(args) -> dict:
    from teachbot.app import open_knowledge_base

    quick = bool(getattr(args, "quick", False))
    turns = 2 if quick else 0  # quick: the first two answers of each introduction
    run = _threads if quick else _processes
    result: dict = {"task": "pour liquid (renamed per teacher)", "clients_as": "threads" if quick else "processes",
                    "sqlite": {}, "postgresql": {}}
    folder = Path(tempfile.mkdtemp(prefix="teachbot-bench-kb-"))
    server = _Server(getattr(args, "server", None))
    try:
        for n in COUNTS:
            print(f"knowledge: sqlite, {n} teacher(s)", file=sys.stderr)
            dbs = [str(folder / f"sqlite_{n}_{i}.sqlite") for i in range(n)]
            for db in dbs:  # each created and seeded before the teachers come (a copy of the first)
                if db == dbs[0]:
                    open_knowledge_base(db).close()
                else:
                    shutil.copyfile(dbs[0], db)
            entry = _figures(run(dbs, turns), bool(turns))
            entry["layout"] = "one file" if n == 1 else "a file each"
            result["sqlite"][str(n)] = entry
            print(f"knowledge: postgresql, {n} teacher(s)", file=sys.stderr)
            db = server.database()
            open_knowledge_base(db).close()  # created and seeded once, before the teachers come
            entry = _figures(run([db] * n, turns), bool(turns))
            entry["layout"] = "one database"
            result["postgresql"][str(n)] = entry
    finally:
        server.close()
        shutil.rmtree(folder, ignore_errors=True)
    return result


def report(result: dict) -> str:
    lines = [f"Knowledge base: commits and confirmed-answer latency ({result['task']}, teachers as "
             f"{result['clients_as']}); no reference figure (the reference had one robot and one file)",
             f"  {'teachers':>8}  {'backend':10} {'layout':13} {'commits/s':>10} {'answer ms median':>17} "
             f"{'p90':>8} {'max':>8}  intact"]
    for n in COUNTS:
        for backend in ("sqlite", "postgresql"):
            e = result[backend][str(n)]
            lines.append(f"  {n:>8}  {backend:10} {e['layout']:13} {e['commits_per_s']!s:>10} "
                         f"{e['answer_ms_median']!s:>17} {e['answer_ms_p90']!s:>8} {e['answer_ms_max']!s:>8}  "
                         f"{e['tasks_intact']}/{e['clients']}")
    return "\n".join(lines)
