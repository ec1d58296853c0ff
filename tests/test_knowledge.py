"""Knowledge base: seeding, round trips, migration, refusing files it must not touch."""

import json
import sqlite3
from pathlib import Path

import pytest

from teachbot.app import open_knowledge_base
from teachbot.knowledge import migrations
from teachbot.knowledge.base import KnowledgeBase, KnowledgeBaseError

DATA = Path(__file__).resolve().parents[1] / "teachbot" / "data" / "tasks"


def test_seeded_with_the_reference_initial_knowledge(tmp_path):
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    objects = {o.name: o for o in kb.objects()}
    assert {n for n, o in objects.items() if o.identifiable} == {"table", "knife", "fork", "placemat", "bottle", "cup"}
    assert {"spoon", "spatula", "teapot", "banana"} <= {n for n, o in objects.items() if not o.identifiable}
    tasks = {t.name: t for t in kb.tasks()}
    assert set(tasks) == {"set the table", "pour juice"} and not any(t.learned for t in tasks.values())  # no motion
    pour = tasks["pour juice"].root
    assert [c.name for c in pour.children] == ["pick up bottle", "move bottle to cup", "place bottle onto table"]
    assert pour.children[1].slots["target"] == "cup"
    kb.close()


def test_task_structure_round_trip(tmp_path):
    structure = json.loads((DATA / "lay_out_table.json").read_text())
    kb = KnowledgeBase(tmp_path / "kb.sqlite")
    kb.import_structure(structure)
    kb.close()
    again = KnowledgeBase(tmp_path / "kb.sqlite")
    out = again.find_task("lay out table").root.to_structure()

    def strip(n):
        return {"name": n["name"], **({"children": [strip(c) for c in n["children"]]} if "children" in n
                                      else {"hand_actions": n["hand_actions"]})}

    assert out == strip(structure)
    again.close()


def test_object_attributes_change_and_report_the_old_value(tmp_path):
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    assert kb.set_object_attribute("knife", "color", "blue") == "pink"
    assert kb.get_object("knife").color == "blue"
    kb.set_object_attribute("gizmo", "places", ["table"])
    assert kb.get_object("gizmo").places == ["table"]


def test_child_count_keeps_built_children_and_can_be_forgotten(tmp_path):
    kb = KnowledgeBase(tmp_path / "kb.sqlite")
    task = kb.create_task("lay out table")
    kb.set_child_count(task.root.id, 2)
    first = kb.task(task.id).root.children[0]
    kb.set_node_name(first.id, "lay out knife", {"action": "lay out", "object": "knife"})
    kb.set_child_count(task.root.id, 3)
    root = kb.task(task.id).root
    assert [c.name for c in root.children] == ["lay out knife", None, None]
    kb.set_child_count(task.root.id, None)
    assert kb.task(task.id).root.children == [] and kb.task(task.id).root.child_count is None


def test_arrays_round_trip(tmp_path):
    import numpy as np

    kb = KnowledgeBase(tmp_path / "kb.sqlite")
    task = kb.create_task("t")
    kb.save_array(task.id, "trajectory", np.arange(12.0).reshape(3, 4))
    assert (kb.load_array(task.id, "trajectory") == np.arange(12.0).reshape(3, 4)).all()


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


def test_two_knowledge_bases_in_one_process_do_not_mix(tmp_path):
    a = KnowledgeBase(tmp_path / "a.sqlite")
    b = KnowledgeBase(tmp_path / "b.sqlite")
    a.create_task("only in a")
    assert [t.name for t in b.tasks()] == []
    assert [t.name for t in a.tasks()] == ["only in a"]
