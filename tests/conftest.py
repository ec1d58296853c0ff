"""Fixtures several test modules share."""

import pytest


@pytest.fixture(scope="session")
def learned_lay_out_table():
    """Lay out Table learned from a generated demonstration in the demonstration setup (seed 5)."""
    from teachbot.bench.synthetic_demo import generate
    from teachbot.tasks import load_task
    from teachbot.hardware.scene import load_scene
    from teachbot.learning.demonstration import demonstration_from_dict
    from teachbot.learning.learner import Learner

    tk = load_task("lay_out_table")
    demo = demonstration_from_dict(generate(tk, load_scene("lay_out_table_demo"), 5))
    result = Learner().learn(demo, tk)
    assert result.success
    return result


@pytest.fixture
def learned_table_base(tmp_path, learned_lay_out_table):
    """A knowledge base file holding Lay out Table (the reference's Fig 6-1 tree, as its data file has it)
    with the motion learned in ``learned_lay_out_table``: (knowledge base, the task's id)."""
    import json
    from pathlib import Path

    from teachbot.app import open_knowledge_base
    from teachbot.execution.learned import save_learned
    from teachbot.grammar import Grammar
    from teachbot.learning.storage import learned_task_from_result

    structure = json.loads((Path(__file__).resolve().parents[1] / "teachbot" / "data" / "tasks"
                            / "lay_out_table.json").read_text(encoding="utf-8"))
    grammar = Grammar()
    kb = open_knowledge_base(tmp_path / "kb.sqlite")
    slots = lambda name: (s.as_dict() if (s := grammar.parse_name(name)) else None)  # noqa: E731
    task = kb.import_structure(structure, slots=slots, learned=True)
    save_learned(kb, task.id, learned_task_from_result(learned_lay_out_table))
    return kb, task.id


@pytest.fixture(scope="session")
def pg_server():
    """A PostgreSQL server of the tests' own (tests/pg_server.py); a server that cannot start fails."""
    from pg_server import PostgresServer

    server = PostgresServer()
    yield server
    server.close()


@pytest.fixture(params=["sqlite", "postgresql"])
def new_base(request, tmp_path):
    """Makes the location of a new, empty knowledge base on each backend: a file, or a database on the
    tests' PostgreSQL server (started only when a PostgreSQL case runs)."""
    if request.param == "sqlite":
        names = iter(range(1, 1000))
        return lambda: tmp_path / f"kb{next(names)}.sqlite"
    server = request.getfixturevalue("pg_server")
    return server.new_database


@pytest.fixture()
def rig():
    """An arm in the Lay out Table workcell and its Teleoperation Agent; no safety violation by the end."""
    from teachbot.hardware.arm import SimulatedArm
    from teachbot.hardware.scene import load_scene
    from teachbot.hardware.teleoperation import TeleoperationAgent
    from teachbot.hardware.workcell import Workcell, WorkcellConfig

    with Workcell(WorkcellConfig(beads=0), load_scene("lay_out_table_demo")) as cell:
        arm = SimulatedArm(cell)
        yield arm, TeleoperationAgent(arm)
        assert arm.violations == []
