"""Knowledge base: seeding, round trips, migration, refusing files it must not touch.

The tests taking ``new_base`` run on both backends: an SQLite file and a database on the tests'
own PostgreSQL server (``pg_server`` in conftest)."""

import json
import sqlite3
from pathlib import Path

import pytest

from teachbot.app import open_knowledge_base
from teachbot.knowledge import migrations
from teachbot.knowledge.base import KnowledgeBase, KnowledgeBaseError

DATA = Path(__file__).resolve().parents[1] / "teachbot" / "data" / "tasks"


def test_seeded_with_the_reference_initial_knowledge(new_base):
    kb = open_knowledge_base(new_base())
    objects = {o.name: o for o in kb.objects()}
    assert {n for n, o in objects.items() if o.identifiable} == {"table", "knife", "fork", "placemat", "bottle", "cup"}
    assert {"spoon", "spatula", "teapot", "banana"} <= {n for n, o in objects.items() if not o.identifiable}
    tasks = {t.name: t for t in kb.tasks()}
    assert set(tasks) == {"set the table", "pour juice"} and not any(t.learned for t in tasks.values())  # no motion
    pour = tasks["pour juice"].root
    assert [c.name for c in pour.children] == ["pick up bottle", "move bottle to cup", "place bottle onto table"]
    assert pour.children[1].slots["target"] == "cup"
    kb.close()


def test_task_structure_round_trip(new_base):
    structure = json.loads((DATA / "lay_out_table.json").read_text())
    where = new_base()
    kb = KnowledgeBase(where)
    kb.import_structure(structure)
    kb.close()
    again = KnowledgeBase(where)
    out = again.find_task("lay out table").root.to_structure()

    def strip(n):
        return {"name": n["name"], **({"children": [strip(c) for c in n["children"]]} if "children" in n
                                      else {"hand_actions": n["hand_actions"]})}

    assert out == strip(structure)
    again.close()


def test_object_attributes_change_and_report_the_old_value(new_base):
    kb = open_knowledge_base(new_base())
    assert kb.set_object_attribute("knife", "color", "blue") == "pink"
    assert kb.get_object("knife").color == "blue"
    kb.set_object_attribute("gizmo", "places", ["table"])
    assert kb.get_object("gizmo").places == ["table"]


def test_child_count_keeps_built_children_and_can_be_forgotten(new_base):
    kb = KnowledgeBase(new_base())
    task = kb.create_task("lay out table")
    kb.set_child_count(task.root.id, 2)
    first = kb.task(task.id).root.children[0]
    kb.set_node_name(first.id, "lay out knife", {"action": "lay out", "object": "knife"})
    kb.set_child_count(task.root.id, 3)
    root = kb.task(task.id).root
    assert [c.name for c in root.children] == ["lay out knife", None, None]
    kb.set_child_count(task.root.id, None)
    assert kb.task(task.id).root.children == [] and kb.task(task.id).root.child_count is None


def test_arrays_round_trip(new_base):
    import numpy as np

    where = new_base()
    kb = KnowledgeBase(where)
    task = kb.create_task("t")
    kb.save_array(task.id, "trajectory", np.arange(12.0).reshape(3, 4), meta={"frame": "world"})
    kb.close()
    again = KnowledgeBase(where, mode="read")
    array, meta = again.load_array_with_meta(task.id, "trajectory")
    assert array.dtype == np.float64 and (array == np.arange(12.0).reshape(3, 4)).all() and meta == {"frame": "world"}
    again.close()


def test_migrates_an_older_schema(tmp_path):
    path = tmp_path / "old.sqlite"
    KnowledgeBase(path).close()
    con = sqlite3.connect(path)
    con.execute("ALTER TABLE task_node DROP COLUMN relationship")
    con.execute("UPDATE schema_info SET value='1' WHERE key='version'")
    con.commit()
    con.close()
    kb = KnowledgeBase(path)
    assert kb.schema_version() == migrations.SCHEMA_VERSION
    task = kb.create_task("x")
    assert kb.task(task.id).root.relationship == "sequential"


def test_a_newer_schema_is_refused_and_left_untouched(tmp_path):
    path = tmp_path / "new.sqlite"
    KnowledgeBase(path).close()
    con = sqlite3.connect(path)
    con.execute("UPDATE schema_info SET value='99' WHERE key='version'")
    con.commit()
    con.close()
    before = path.read_bytes()
    with pytest.raises(KnowledgeBaseError, match="newer teachbot"):
        KnowledgeBase(path)
    assert path.read_bytes() == before


@pytest.mark.parametrize("content", [b"this is not a database at all", b"SQLite format 3\x00" + b"\x13" * 200])
def test_a_broken_file_is_refused_and_left_untouched(tmp_path, content):
    path = tmp_path / "broken.sqlite"
    path.write_bytes(content)
    with pytest.raises(KnowledgeBaseError):
        KnowledgeBase(path)
    assert path.read_bytes() == content


def test_a_foreign_sqlite_database_is_refused(tmp_path):
    path = tmp_path / "other.sqlite"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE accounts (id INTEGER)")
    con.commit()
    con.close()
    with pytest.raises(KnowledgeBaseError, match="not a teachbot knowledge base"):
        KnowledgeBase(path)


def test_two_knowledge_bases_in_one_process_do_not_mix(new_base):
    a = KnowledgeBase(new_base())
    b = KnowledgeBase(new_base())
    a.create_task("only in a")
    assert [t.name for t in b.tasks()] == []
    assert [t.name for t in a.tasks()] == ["only in a"]


def test_a_seed_knowledge_replaced_object_keeps_one_row(new_base):
    from teachbot.knowledge.base import ObjectRecord

    kb = open_knowledge_base(new_base())
    kb.add_object(ObjectRecord(name="knife", color="green", places=["drawer"]))
    assert [o.name for o in kb.objects()].count("knife") == 1
    assert kb.get_object("knife").color == "green" and kb.get_object("knife").places == ["drawer"]
    kb.close()


# ---------------------------------------------------------------- PostgreSQL only: what a file test does with sqlite3


def test_a_server_base_migrates_an_older_schema(pg_server):
    url = pg_server.new_database()
    KnowledgeBase(url).close()
    name = pg_server.dbname(url)
    pg_server.sql("ALTER TABLE task_node DROP COLUMN relationship", name)
    pg_server.sql("ALTER TABLE object_knowledge DROP COLUMN symmetry", name)
    pg_server.sql("UPDATE schema_info SET value='1' WHERE key='version'", name)
    with pytest.raises(KnowledgeBaseError, match="older schema"):
        KnowledgeBase(url, mode="read")  # a reader never upgrades it
    kb = KnowledgeBase(url)
    assert kb.schema_version() == migrations.SCHEMA_VERSION
    task = kb.create_task("x")
    assert kb.task(task.id).root.relationship == "sequential"
    kb.close()
    columns = {r[0] for r in pg_server.sql("SELECT column_name FROM information_schema.columns "
                                           "WHERE table_name = 'object_knowledge'", name)}
    assert "symmetry" in columns


def test_a_server_base_of_a_newer_schema_is_refused_and_left_untouched(pg_server):
    url = pg_server.new_database()
    KnowledgeBase(url).close()
    name = pg_server.dbname(url)
    pg_server.sql("UPDATE schema_info SET value='99' WHERE key='version'", name)
    before = pg_server.sql("SELECT key, value FROM schema_info ORDER BY key", name)
    with pytest.raises(KnowledgeBaseError, match="newer teachbot"):
        KnowledgeBase(url)
    assert pg_server.sql("SELECT key, value FROM schema_info ORDER BY key", name) == before


def test_another_programs_database_on_the_server_is_refused(pg_server):
    url = pg_server.new_database()
    name = pg_server.dbname(url)
    pg_server.sql("CREATE TABLE accounts (id INTEGER)", name)
    with pytest.raises(KnowledgeBaseError, match="not a teachbot knowledge base"):
        KnowledgeBase(url)
    tables = {r[0] for r in pg_server.sql("SELECT tablename FROM pg_tables WHERE schemaname = 'public'", name)}
    assert tables == {"accounts"}


def test_a_server_base_opened_for_reading_refuses_writes(pg_server):
    url = pg_server.new_database()
    open_knowledge_base(url).close()
    kb = open_knowledge_base(url, mode="read")
    assert kb.find_task("pour juice") is not None
    with pytest.raises(Exception, match="read-only"):
        kb.create_task("not allowed")
    kb.close()


def test_an_unreachable_server_is_one_clear_line(tmp_path):
    from teachbot.knowledge.errors import KnowledgeBaseUnavailable

    url = f"postgresql://teacher@/kb?host={tmp_path}"  # no server listens there
    with pytest.raises(KnowledgeBaseUnavailable) as caught:
        KnowledgeBase(url)
    message = str(caught.value)
    assert "\n" not in message and "cannot reach the knowledge base server" in message and str(tmp_path) in message


def test_a_task_bundle_travels_between_bases_and_asks_before_replacing(new_base, tmp_path, capsys):
    """Exported from an SQLite file, imported into a base of either backend: the same tree, its arrays
    (never pickled), its words and objects; a second import must be agreed to; a newer format is refused."""
    import numpy as np

    from teachbot.cli import main

    source = tmp_path / "station1.sqlite"
    kb = open_knowledge_base(source)
    structure = json.loads((DATA / "pour_liquid.json").read_text())
    task = kb.import_structure(structure, learned=True)
    kb.add_word("gizmo", "object")
    kb.set_object_attribute("gizmo", "color", "teal")
    kb.set_node_name(task.root.children[0].id, "pick up gizmo", {"action": "pick up", "object": "gizmo"})
    kb.save_array(task.id, "learned_task", np.linspace(0.0, 1.0, 24).reshape(4, 6), meta={"object_frames": []},
                  node_id=task.root.children[1].id)
    kb.close()
    bundle = tmp_path / "pour.bundle.json"
    assert main(["knowledge", "export", "pour", "liquid", "-o", str(bundle), "--db", str(source)]) == 0
    data = json.loads(bundle.read_text())
    assert data["format"] == "teachbot-task-bundle/1" and {"text": "gizmo", "category": "object"} in data["words"]
    assert [o["color"] for o in data["objects"] if o["name"] == "gizmo"] == ["teal"]
    target = str(new_base())
    open_knowledge_base(target).close()
    capsys.readouterr()
    assert main(["knowledge", "import", str(bundle), "--db", target, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["new_objects"] == ["gizmo"]
    kb = open_knowledge_base(target, mode="read")
    imported = kb.find_task("pour liquid")
    assert imported.learned and [c.name for c in imported.root.children] == [
        "pick up gizmo", "move this bottle to cup", "place this bottle onto table"]
    assert imported.root.children[0].slots["object"] == "gizmo" and kb.get_object("gizmo").color == "teal"
    assert ("gizmo", "object") in kb.learned_words()
    assert (kb.load_array(imported.id, "learned_task") == np.linspace(0.0, 1.0, 24).reshape(4, 6)).all()
    kb.close()
    assert main(["knowledge", "import", str(bundle), "--db", target]) == 2  # not a terminal: nothing asked
    assert "--replace" in capsys.readouterr().err
    assert main(["knowledge", "import", str(bundle), "--db", target, "--replace"]) == 0
    kb = open_knowledge_base(target, mode="read")
    assert [t.name for t in kb.tasks()].count("pour liquid") == 1
    kb.close()
    newer = tmp_path / "newer.bundle.json"
    newer.write_text(json.dumps({**data, "format": "teachbot-task-bundle/2"}))
    capsys.readouterr()
    assert main(["knowledge", "import", str(newer), "--db", target, "--replace"]) == 2
    assert "newer teachbot" in capsys.readouterr().err
