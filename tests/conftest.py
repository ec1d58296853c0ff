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
