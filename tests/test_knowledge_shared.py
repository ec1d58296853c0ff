"""A shared knowledge base on a real PostgreSQL server (started by the tests, tests/pg_server.py):
several teachers at once, two wanting one task, a teacher killed, the server killed (the tests that
crash the server start it again before they end), and the quick mode of `bench knowledge`.

Each teacher is its own process (``teachbot.bench.knowledge_client``): the dialogue manager on the
server's base, answering the introduction of a ``teachbot-task/1`` file like the dialogue bench's
scripted teacher. What the base must hold afterwards comes from the task files, not from the code.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from teachbot.app import open_knowledge_base
from teachbot.knowledge.errors import TaskInUse

ROOT = Path(__file__).resolve().parents[1]
POUR = ROOT / "teachbot" / "data" / "tasks" / "pour_liquid.json"
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def _expected(name: str) -> dict:
    """The pour liquid file's tree under another task name, in the knowledge command's shape."""
    data = json.loads(POUR.read_text())
    return {"name": name, "children": [{"name": c["name"], "hand_actions": c["hand_actions"]}
                                       for c in data["children"]]}


class Teacher:
    """One scripted teacher process; ``step`` ones wait for ``go()`` before each turn."""

    def __init__(self, db: str, name: str, *extra: str) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "teachbot.bench.knowledge_client", db, str(POUR),
                                      "--name", name, *extra], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=ENV, cwd=ROOT)
        self.said: list[str] = []
        ready = self.proc.stdout.readline().split()
        assert ready[:1] == ["READY"], self.proc.stderr.read()
        self.pid = int(ready[1])

    def go(self) -> list[str]:
        """One teacher turn (step mode): what the robot said."""
        self.proc.stdin.write("go\n")
        self.proc.stdin.flush()
        while True:
            line = self.proc.stdout.readline()
            assert line, f"the teacher process ended: {self.proc.stderr.read()}"
            if line.startswith("SAID "):
                said = json.loads(line[5:])
                self.said.extend(said)
            elif line.startswith("TURN "):
                return said

    def finish(self, timeout: float = 240) -> tuple[int, dict | None, str]:
        """Run to the end: (exit status, the DONE record or None, stderr)."""
        self.proc.stdin.close()  # a step-mode teacher reads end-of-file: it runs on by itself
        self.proc.stdin = None
        out, err = self.proc.communicate(timeout=timeout)
        done = None
        for line in out.splitlines():
            if line.startswith("SAID "):
                self.said.extend(json.loads(line[5:]))
            elif line.startswith("DONE "):
                done = json.loads(line[5:])
        return self.proc.returncode, done, err


def _tree(db: str, task_id: int) -> dict:
    kb = open_knowledge_base(db, mode="read")
    try:
        return kb.task(task_id).root.to_structure()
    finally:
        kb.close()


def test_four_teachers_teach_four_tasks_at_once(pg_server):
    db = pg_server.new_database()
    open_knowledge_base(db).close()  # created and seeded once, as a lab would
    names = ["pour liquid", "pour water", "serve water", "move the cup"]
    teachers = [Teacher(db, name) for name in names]
    results = [t.finish() for t in teachers]
    for name, (status, done, err) in zip(names, results):
        assert status == 0 and done is not None, err
        assert done["structure"] == _expected(name)
        assert "Traceback" not in err
    ids = [done["task_id"] for _, done, _ in results]
    assert len(set(ids)) == 4
    reader = open_knowledge_base(db, mode="read")  # another station sees every task at once
    try:
        listed = {t.name: t.root.to_structure() for t in reader.tasks()}
    finally:
        reader.close()
    for name in names:
        assert listed[name] == _expected(name)


def test_two_teachers_one_task_and_a_killed_teacher(pg_server):
    db = pg_server.new_database()
    first = Teacher(db, "pour liquid", "--step")
    for _ in range(8):  # greeting, teach, ready, no, the task's name and its steps, each confirmed
        first.go()
    kb = open_knowledge_base(db)
    held = kb.find_task("pour liquid")
    assert held is not None and held.root.child_count == 3
    with pytest.raises(TaskInUse) as caught:  # the structured error beneath the sentence
        kb.claim_task(held.id)
    assert caught.value.holder.pid == first.pid and caught.value.task_id == held.id
    kb.close()

    second = Teacher(db, "pour water", "--step")  # asks to teach while the first one holds pour liquid
    second.go()
    said = second.go()
    told = [s for s in said if "being taught right now" in s]
    assert told and "pour liquid" in told[0] and f"pid {first.pid}" in told[0]
    for _ in range(4):  # a new task of its own: named, confirmed, its steps
        second.go()

    first.proc.kill()  # the first teacher's process dies mid-introduction
    first.proc.wait()
    kept = _tree(db, held.id)
    assert kept["name"] == "pour liquid" and len(kept["children"]) == 3  # what it had confirmed

    third = Teacher(db, "pour liquid", "--continue")  # pour water is held, pour liquid is free again
    status, done, err = third.finish()
    assert status == 0 and done is not None, err
    assert any("pour water is being taught right now" in s and f"pid {second.pid}" in s for s in third.said)
    assert any("pour liquid, has not been completely taught" in s for s in third.said)
    assert done["task_id"] == held.id and _tree(db, held.id) == _expected("pour liquid")

    status, done, err = second.finish()
    assert status == 0 and done is not None, err
    assert done["task_id"] != held.id and done["structure"] == _expected("pour water")


def test_the_server_killed_mid_teaching_comes_back_and_nothing_is_lost(pg_server):
    db = pg_server.new_database()
    teacher = Teacher(db, "pour liquid", "--step")
    for _ in range(9):
        teacher.go()
    pg_server.crash()
    pg_server.start()  # back within the teacher's reconnection attempts
    said = teacher.go()
    assert any("dropped" in s for s in said), said
    status, done, err = teacher.finish()
    assert status == 0 and done is not None, (teacher.said[-6:], err[-3000:])
    assert done["structure"] == _expected("pour liquid") and "Traceback" not in err


def test_the_server_killed_inside_a_statement_loses_nothing_confirmed(pg_server):
    """The teacher's answer is being written (its statement waits for a lock another client holds)
    when the server dies; after the restart the teaching goes on and the tree is whole."""
    import time

    import psycopg

    db = pg_server.new_database()
    teacher = Teacher(db, "pour liquid", "--step")
    for _ in range(9):
        teacher.go()
    blocker = psycopg.connect(pg_server.url(pg_server.dbname(db)))
    blocker.execute("LOCK TABLE task_node, teaching_session IN ACCESS EXCLUSIVE MODE")  # held: no commit
    teacher.proc.stdin.write("go\n")  # the next answer: its write waits inside its statement
    teacher.proc.stdin.flush()
    waiting = "SELECT count(*) FROM pg_stat_activity WHERE wait_event_type = 'Lock' AND datname = %s"
    deadline = time.monotonic() + 120
    while pg_server.sql(waiting, params=(pg_server.dbname(db),))[0][0] == 0:
        assert time.monotonic() < deadline, "the teacher's statement never waited for the lock"
        time.sleep(0.1)
    pg_server.crash()  # mid-statement, for the teacher and for the blocker
    blocker.close()
    pg_server.start()
    said = []
    while True:  # the turn that was cut ends once the teacher has reconnected
        line = teacher.proc.stdout.readline()
        assert line, teacher.proc.stderr.read()
        if line.startswith("SAID "):
            said.extend(json.loads(line[5:]))
        elif line.startswith("TURN "):
            break
    assert any("dropped" in s for s in said), said
    status, done, err = teacher.finish()
    assert status == 0 and done is not None, (teacher.said[-6:], err[-3000:])
    assert done["structure"] == _expected("pour liquid") and "Traceback" not in err


def test_the_server_down_for_good_ends_the_teaching_cleanly(pg_server):
    db = pg_server.new_database()
    teacher = Teacher(db, "pour liquid", "--step")
    for _ in range(9):  # ... up to the first subtask's name, confirmed
        teacher.go()
    pg_server.crash()
    try:
        said = teacher.go()
    finally:
        pg_server.start()
    assert any("could not reconnect" in s and "saved" in s for s in said), said
    teacher.proc.wait(timeout=60)
    assert teacher.proc.returncode == 3  # the session ended, it did not crash
    assert "Traceback" not in teacher.proc.stderr.read()
    kb = open_knowledge_base(db, mode="read")
    try:
        task = kb.find_task("pour liquid")
        assert task is not None and task.root.child_count == 3
        assert task.root.children[0].name == "pick up bottle"
    finally:
        kb.close()


def test_bench_knowledge_quick_measures_both_backends_side_by_side(pg_server, capsys):
    from teachbot.cli import main

    assert main(["bench", "knowledge", "--quick", "--json", "--server", pg_server.new_database()]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    result = json.loads(out)
    for backend in ("sqlite", "postgresql"):
        for n in (1, 4, 16):
            entry = result[backend][str(n)]
            assert entry["clients"] == n and entry["tasks_intact"] == n, (backend, n, entry)
            assert entry["commits"] >= 3 * n and entry["commits_per_s"] > 0  # each teacher's turns committed
            assert 0 < entry["answer_ms_median"] <= entry["answer_ms_p90"] <= entry["answer_ms_max"]
