"""A teaching killed at random moments loses nothing it had confirmed and resumes where it was.

The teaching (exploration, introduction, a teleoperated demonstration and learning, from
``transcripts/demonstration_lay_out_table.transcript``) runs as its own process
(``tests/kill_driver.py``), first uncut, printing what the knowledge base holds after every
turn, then again and again, killed with SIGKILL at moments chosen from what it prints: while
it creates and seeds the knowledge base, twice inside the learning turn, inside two other
turns chosen at random (a seeded draw). After
each kill the base must open, hold its seed knowledge, hold every fact of the last turn that
had finished and nothing that the next turn would not have written, and the robot must offer
to resume the right task in the right stage.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from teachbot.app import build_manager, open_knowledge_base
from teachbot.dialogue.transcript import parse_transcript

ROOT = Path(__file__).resolve().parents[1]
DRIVER = Path(__file__).resolve().parent / "kill_driver.py"
TRANSCRIPT = ROOT / "transcripts" / "demonstration_lay_out_table.transcript"
SEEDED_OBJECTS = {"table", "knife", "fork", "placemat", "bottle", "cup"}
LEARNING_TURN = "yes i am"


def _run(db: Path, kill: tuple[str, int, float] | None = None) -> list[tuple[float, str]]:
    """Run the driver; return its output lines with the time each arrived. ``kill`` = (word, turn,
    delay): SIGKILL ``delay`` seconds after the driver printed ``word turn`` (OPENING 0, BEGIN k)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, str(DRIVER), str(db), str(TRANSCRIPT)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    start = time.monotonic()
    lines: list[tuple[float, str]] = []
    for line in proc.stdout:
        lines.append((time.monotonic() - start, line.rstrip("\n")))
        if kill is not None and line.split(" ")[:2] == [kill[0], str(kill[1])]:
            time.sleep(kill[2])
            proc.send_signal(signal.SIGKILL)
            break
    proc.wait(timeout=600)
    if kill is None:
        assert proc.returncode == 0, proc.stderr.read()
    proc.stdout.close()
    proc.stderr.close()
    return lines


def _driver():
    import importlib.util

    spec = importlib.util.spec_from_file_location("kill_driver", DRIVER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _facts(state: list) -> set[str]:
    return {json.dumps(f) for f in state}


@pytest.fixture(scope="module")
def uncut(tmp_path_factory):
    """States after each turn and when each turn began and ended, from one run that is not killed."""
    lines = _run(tmp_path_factory.mktemp("uncut") / "kb.sqlite")
    states, began, ended = {0: []}, {}, {}
    for t, line in lines:
        word, turn, *rest = line.split(" ", 2)
        if word == "BEGIN":
            began[int(turn)] = t
        elif word == "DONE":
            ended[int(turn)] = t
            states[int(turn)] = json.loads(rest[0])
    teacher = [i.text.lower() for i in parse_transcript(TRANSCRIPT) if i.kind == "T"]
    learning = teacher.index(LEARNING_TURN) + 1
    opening = next(t for t, line in lines if line.startswith("OPENING"))
    return {"states": states, "began": began, "ended": ended, "opening": opening, "learning": learning}


def test_a_killed_teaching_keeps_every_confirmed_answer_and_resumes_right(uncut, tmp_path):
    rng = random.Random(17)
    began, ended, learning = uncut["began"], uncut["ended"], uncut["learning"]
    creation = began[1] - uncut["opening"]  # opening, creating and seeding the base
    kills = [("OPENING", 0, f * creation) for f in (0.1, 0.3, 0.5, 0.8)]  # while the base is created
    kills += [("BEGIN", learning, f * (ended[learning] - began[learning])) for f in (0.3, 0.7)]  # learning
    for turn in sorted(rng.sample(sorted(began), 2)):  # and inside two other turns, anywhere in them
        kills.append(("BEGIN", turn, rng.uniform(0.0, ended[turn] - began[turn])))
    states = uncut["states"]
    for n, kill in enumerate(kills):
        db = tmp_path / f"kb{n}.sqlite"
        lines = _run(db, kill)
        moment = f"{kill[2]:.2f} s after {kill[0]} {kill[1]}"
        done = max([int(line.split(" ")[1]) for _, line in lines if line.startswith("DONE")], default=0)
        kb = open_knowledge_base(db)  # opens (the killed process's lock went with it), seeded
        assert SEEDED_OBJECTS <= {o.name for o in kb.objects()}, f"killed {moment}"
        now = _facts(_driver().state(kb))
        assert _facts(states[done]) <= now, f"killed {moment}: lost " \
                                            f"{_facts(states[done]) - now}"
        upper = _facts(states.get(done + 1, states[done]))
        assert now <= upper | _facts(states[done]), f"killed {moment}: {now - upper} was never said"
        session = kb.unfinished_session()
        manager = build_manager(kb)
        reply = manager.handle_text("I would like to teach you a task")
        if session is not None and kb.task(session.task_id).name:
            name = kb.task(session.task_id).name
            assert any(f"The last task, {name}, has not been completely taught" in u for u in reply.utterances)
            stage = kb.session(session.id).stage
            reply = manager.handle_text("yes")
            assert any("we continue where we stopped" in u for u in reply.utterances), reply.utterances
            assert manager.current == stage
        else:
            assert not any("has not been completely taught" in u for u in reply.utterances)
        manager.close()
