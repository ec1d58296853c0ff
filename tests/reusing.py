"""A new teaching that reaches the introduction on a base already holding a learned task (the reuse tests)."""

import json
from pathlib import Path

from teachbot.app import build_manager

TASKS = Path(__file__).resolve().parents[1] / "teachbot" / "data" / "tasks"
STRUCTURE = json.loads((TASKS / "lay_out_table.json").read_text(encoding="utf-8"))


def say(manager, text: str) -> str:
    """What the robot answers to ``text``, lower case, its utterances joined."""
    return " ".join(manager.handle_text(text).utterances).lower()


def new_introduction(kb, steps: str):
    """A manager in the introduction of "set table" with ``steps`` (for example "two") steps."""
    manager = build_manager(kb)
    for line in ("hi robot", "i would like to teach you a task", "it is ready", "no"):
        manager.handle_text(line)
    assert manager.current == "introduction"
    say(manager, f"the task name is set table and it has {steps} steps")
    say(manager, "yes")
    return manager
