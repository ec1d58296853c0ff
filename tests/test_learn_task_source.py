"""`teachbot learn --task NAME` prefers the task the knowledge base holds and says which definition it used."""

import json
import subprocess
import sys
from pathlib import Path

from teachbot.app import open_knowledge_base

ROOT = Path(__file__).resolve().parents[1]


def _learn(*args):
    return subprocess.run([sys.executable, "-m", "teachbot.cli", "learn", *args, "--json"], capture_output=True,
                          text=True, cwd=ROOT, timeout=300)


def test_the_taught_task_is_preferred_to_the_bundled_example(tmp_path):
    demo = tmp_path / "demo.json"
    gen = subprocess.run([sys.executable, "-m", "teachbot.cli", "demo-gen", "--task", "lay_out_table", "--scene",
                          "lay_out_table_demo", "--seed", "2", "-o", str(demo)], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert gen.returncode == 0, gen.stderr
    db = tmp_path / "kb.sqlite"
    kb = open_knowledge_base(db)
    taught = {"name": "lay out table", "children": [  # as a teacher taught it: two primitives, not the bundled seven
        {"name": "pick up knife", "hand_actions": ["close"]},
        {"name": "place knife onto placemat", "hand_actions": ["open"]}]}
    kb.import_structure(taught, slots=lambda n: None)
    kb.close()
    out = _learn(str(demo), "--task", "lay out table", "--db", str(db))
    assert "the task 'lay out table' of the knowledge base" in out.stderr
    assert [a["primitive"] for a in json.loads(out.stdout)["assignment"]] == ["pick up knife",
                                                                             "place knife onto placemat"]
    out = _learn(str(demo), "--task", "lay out table", "--db", str(tmp_path / "empty.sqlite"))
    assert "the bundled example 'lay out table'" in out.stderr
    assert len(json.loads(out.stdout)["assignment"]) > 2
    assert not (tmp_path / "empty.sqlite").exists()  # looking for a task never creates a knowledge base
