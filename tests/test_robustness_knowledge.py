"""The knowledge base's file: built whole, one teacher at a time, never touched when it is not ours."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from teachbot.app import open_knowledge_base
from teachbot.bench.robustness import read_only_folder
from teachbot.knowledge.base import KnowledgeBase, KnowledgeBaseError, KnowledgeBaseInUse, KnowledgeBaseReadOnly

ROOT = Path(__file__).resolve().parents[1]
SEEDED_OBJECTS = {"table", "knife", "fork", "placemat", "bottle", "cup"}


def _folder_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _foreign_wal_database(path: Path) -> None:
    con = sqlite3.connect(path)
    con.execute("PRAGMA journal_mode=wal")  # another program's choice, which teachbot's must not undo
    con.execute("CREATE TABLE accounts (id INTEGER, owner TEXT)")
    con.execute("INSERT INTO accounts VALUES (1, 'someone')")
    con.commit()
    con.close()


def _rollback_journal_database(path: Path) -> None:
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE notes (text TEXT)")
    con.commit()
    con.close()


def _newer_schema(path: Path) -> None:
    KnowledgeBase(path).close()
    con = sqlite3.connect(path)
    con.execute("UPDATE schema_info SET value='99' WHERE key='version'")
    con.commit()
    con.close()


def _broken_version(path: Path) -> None:
    KnowledgeBase(path).close()
    con = sqlite3.connect(path)
    con.execute("UPDATE schema_info SET value='not a number' WHERE key='version'")
    con.commit()
    con.close()


@pytest.mark.parametrize("make", [_foreign_wal_database, _rollback_journal_database, _newer_schema,
                                  _broken_version])
def test_a_file_that_is_not_ours_is_left_byte_for_byte_untouched(tmp_path, make):
    path = tmp_path / "kb.sqlite"
    make(path)
    before = _folder_bytes(tmp_path)
    header = path.read_bytes()[18:20]  # the file format's read/write versions: WAL mode sets both to 2
    with pytest.raises(KnowledgeBaseError):
        KnowledgeBase(path)
    assert _folder_bytes(tmp_path) == before  # no pragma written, no -wal or -shm file left beside it
    assert path.read_bytes()[18:20] == header


def test_creation_and_seeding_are_one_step_and_leave_nothing_behind(tmp_path):
    path = tmp_path / "kb.sqlite"
    kb = open_knowledge_base(path)
    assert SEEDED_OBJECTS <= {o.name for o in kb.objects()}
    kb.close()
    assert not [p for p in tmp_path.iterdir() if ".building-" in p.name]


def test_a_base_an_older_teachbot_left_unseeded_is_completed_on_opening(tmp_path):
    path = tmp_path / "kb.sqlite"
    KnowledgeBase(path).close()  # created without seed knowledge, as a kill used to leave it
    con = sqlite3.connect(path)
    con.execute("DELETE FROM schema_info WHERE key='seeded'")
    con.commit()
    con.close()
    kb = open_knowledge_base(path)
    assert SEEDED_OBJECTS <= {o.name for o in kb.objects()}
    kb.close()


def test_an_abandoned_build_of_a_killed_process_is_cleared(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    leftover = tmp_path / f".kb.sqlite.building-{dead.pid}-0000abcd"
    leftover.write_bytes(b"half a database")
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    kb.close()
    assert not leftover.exists()


_CREATE = """
import sys
from teachbot.app import open_knowledge_base
from teachbot.bench.robustness import read_only_folder
kb = open_knowledge_base(sys.argv[1])
print(len(kb.objects()), flush=True)
kb.close()
"""


def test_two_processes_creating_one_base_at_once_agree(tmp_path):
    path = tmp_path / "kb.sqlite"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([sys.executable, "-c", _CREATE, str(path)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for _ in range(3)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [o[1] for o in outs]
    counts = {int(o[0]) for o in outs}
    assert len(counts) == 1 and counts.pop() >= len(SEEDED_OBJECTS)


def test_a_kill_while_the_base_is_created_never_leaves_it_half_seeded(tmp_path):
    """SIGKILL at moments spread over the creation: afterwards the base is absent or complete."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for i, delay in enumerate([0.05, 0.4, 0.8, 1.2, 1.6, 2.0, 2.5, 3.0]):
        path = tmp_path / f"kb{i}.sqlite"
        proc = subprocess.Popen([sys.executable, "-c", _CREATE, str(path)], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=env)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if path.exists():  # it appeared: it must be whole
            con = sqlite3.connect(path)
            names = {r[0] for r in con.execute("SELECT name FROM object_knowledge")}
            con.close()
            assert SEEDED_OBJECTS <= names, f"killed after {delay} s: {sorted(names)}"
        kb = open_knowledge_base(path)  # and opening it again always gives a complete base
        assert SEEDED_OBJECTS <= {o.name for o in kb.objects()}
        kb.close()


def test_one_teacher_at_a_time_and_reading_still_works(tmp_path):
    path = tmp_path / "kb.sqlite"
    first = open_knowledge_base(path, mode="exclusive")
    first.create_task("lay out table")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    probe = subprocess.run([sys.executable, "-c", """
import sys
from teachbot.app import open_knowledge_base
from teachbot.bench.robustness import read_only_folder
from teachbot.knowledge.base import KnowledgeBaseInUse
try:
    open_knowledge_base(sys.argv[1], mode="exclusive")
except KnowledgeBaseInUse as exc:
    print("IN USE", exc.pid, exc)
kb = open_knowledge_base(sys.argv[1], mode="read")
print("READ", [t.name for t in kb.tasks()])
""", str(path)], capture_output=True, text=True, env=env, timeout=120)
    assert f"IN USE {os.getpid()}" in probe.stdout, probe.stderr
    assert f"pid {os.getpid()}" in probe.stdout
    assert "'lay out table'" in probe.stdout
    first.close()
    again = open_knowledge_base(path, mode="exclusive")  # released on close
    again.close()


def test_a_killed_teacher_leaves_the_base_free(tmp_path):
    path = tmp_path / "kb.sqlite"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    holder = subprocess.Popen([sys.executable, "-c", """
import sys, time
from teachbot.app import open_knowledge_base
from teachbot.bench.robustness import read_only_folder
kb = open_knowledge_base(sys.argv[1], mode="exclusive")
print("holding", flush=True)
time.sleep(600)
""", str(path)], stdout=subprocess.PIPE, text=True, env=env)
    assert holder.stdout.readline().strip() == "holding"
    with pytest.raises(KnowledgeBaseInUse, match=f"pid {holder.pid}"):
        open_knowledge_base(path, mode="exclusive")
    holder.kill()
    holder.wait()
    open_knowledge_base(path, mode="exclusive").close()


def test_the_read_mode_never_writes(tmp_path):
    path = tmp_path / "kb.sqlite"
    open_knowledge_base(path).close()
    before = _folder_bytes(tmp_path)
    kb = open_knowledge_base(path, mode="read")
    assert kb.find_task("pour juice") is not None
    with pytest.raises(Exception):
        kb.create_task("not allowed")
    kb.close()
    assert _folder_bytes(tmp_path) == before


def test_a_read_only_base_is_said_to_be_read_only_and_can_be_taught_on_a_copy(tmp_path):
    folder = tmp_path / "shared"
    folder.mkdir()
    open_knowledge_base(folder / "kb.sqlite").close()
    before = _folder_bytes(folder)
    with read_only_folder(folder) as view:
        with pytest.raises(KnowledgeBaseReadOnly, match="read-only"):
            open_knowledge_base(view / "kb.sqlite", mode="exclusive")
        reader = open_knowledge_base(view / "kb.sqlite", mode="read")
        assert reader.find_task("pour juice") is not None
        reader.close()
        copy = open_knowledge_base(view / "kb.sqlite", mode="scratch")
        assert not copy.saves
        copy.create_task("taught without saving")
        assert copy.find_task("taught without saving") is not None
        copy.close()
        with pytest.raises(KnowledgeBaseReadOnly, match="cannot create"):
            open_knowledge_base(view / "new.sqlite")
    assert _folder_bytes(folder) == before


def test_the_repl_offers_a_copy_of_a_read_only_base_and_says_nothing_is_saved(tmp_path):
    folder = tmp_path / "shared"
    folder.mkdir()
    open_knowledge_base(folder / "kb.sqlite").close()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "XDG_DATA_HOME": str(tmp_path / "data"),
           "XDG_STATE_HOME": str(tmp_path / "state")}
    with read_only_folder(folder) as view:
        said = subprocess.run([sys.executable, "-m", "teachbot.cli", "--db", str(view / "kb.sqlite"),
                               "--text-only"], input="yes\nhi robot\nquit\n", capture_output=True,
                              text=True, env=env, timeout=300)
        refused = subprocess.run([sys.executable, "-m", "teachbot.cli", "--db", str(view / "kb.sqlite"),
                                  "--text-only"], input="no\n", capture_output=True, text=True, env=env,
                                 timeout=300)
    assert said.returncode == 0, said.stderr
    assert "read-only" in said.stdout and "not saved" in said.stdout
    assert "robot: Hi, what can I do for you?" in said.stdout
    assert "Traceback" not in said.stdout + said.stderr
    assert refused.returncode == 1 and "nothing was changed" in refused.stdout


def test_an_older_schema_is_read_from_a_migrated_copy_and_left_as_it_was(tmp_path):
    path = tmp_path / "old.sqlite"
    open_knowledge_base(path).close()
    con = sqlite3.connect(path)
    con.execute("ALTER TABLE task_node DROP COLUMN relationship")
    con.execute("UPDATE schema_info SET value='1' WHERE key='version'")
    con.commit()
    con.close()
    before = _folder_bytes(tmp_path)
    kb = open_knowledge_base(path, mode="read")
    assert kb.find_task("pour juice").root.relationship == "sequential"
    kb.close()
    assert _folder_bytes(tmp_path) == before


@pytest.mark.parametrize("page", [2, 5])
def test_a_base_with_a_damaged_page_is_refused_and_left_untouched(tmp_path, page):
    db = tmp_path / "kb.sqlite"
    open_knowledge_base(db).close()
    data = bytearray(db.read_bytes())
    size = int.from_bytes(data[16:18], "big")  # the page size, from the file's header
    assert len(data) >= page * size
    data[(page - 1) * size:page * size] = bytes(size)  # a page the opening itself may never read
    db.write_bytes(bytes(data))
    before = _folder_bytes(tmp_path)
    with pytest.raises(KnowledgeBaseError, match="damaged"):
        open_knowledge_base(db)
    assert _folder_bytes(tmp_path) == before
