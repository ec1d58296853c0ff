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
