"""A scripted teacher introducing one task on a knowledge base, as a process of its own:
``python -m teachbot.bench.knowledge_client DB TASK_FILE [--name NAME] [--step] [--continue]``.

It greets, asks to teach a task (starting a new one, or with ``--continue`` accepting the offer to
go on with an unfinished one), and answers the introduction's questions from the
``teachbot-task/1`` file (the dialogue bench's scripted teacher, the task renamed to NAME), all
through the real dialogue manager on the knowledge base DB (a file or a ``postgresql://``
address). It prints, one line each, flushed:

- ``READY <pid>`` once the base is open;
- ``SAID <json list>`` what the robot said in answer to each teacher turn;
- ``TURN k <ms> <commits>`` after teacher turn k: its duration and the transactions it committed;
- ``DONE <json>`` at the end: the task id, the structure built, whether it matches the file.

With ``--step`` it waits for a line on stdin before each teacher turn (so a test can do something
between two turns), with ``--wait-start`` only before the first (so a benchmark starts them together). It ends early, exit status 3, when the robot ends the session (``quit``).
``bench knowledge`` and the shared-knowledge-base tests run it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Callable


def _names(node: dict) -> set:
    return {node.get("name")} | {n for c in node.get("children", []) for n in _names(c)} - {None}


def teach(db: str, structure: dict, *, resume: bool = False, turns: int = 0,
          before_turn: Callable[[], None] = lambda: None, emit: Callable[..., None] = lambda *a: None,
          setup_lock=None) -> dict:
    """One scripted teaching on the base ``db``; ``emit(kind, *values)`` reports READY, SAID, TURN as
    the process prints them; returns the DONE record (or ``{"ended": True, …}`` when the robot ended
    the session). ``before_turn`` runs before every teacher turn; ``setup_lock`` (teachers as threads
    of one process) makes them open their base and build their dialogue one at a time."""
    from contextlib import nullcontext

    from teachbot.app import build_manager, open_knowledge_base
    from teachbot.bench.dialogue import ScriptedTeacher, comparable_structure

    with setup_lock or nullcontext():
        kb = open_knowledge_base(db, mode="exclusive")
        manager = build_manager(kb, {"confirm": "adaptive"})
    emit("READY", os.getpid())
    opened_commits = kb.commits
    turn = 0
    latencies: list[tuple[float, int]] = []  # (ms, commits) of each introduction answer

    class Ended(Exception):
        pass

    def say(text: str, answer: bool = False) -> list[str]:
        nonlocal turn, started
        before_turn()
        if started is None:
            started = time.time()
        turn += 1
        commits = kb.commits
        start = time.perf_counter()
        reply = manager.handle_text(text)
        ms = (time.perf_counter() - start) * 1000.0
        emit("SAID", reply.utterances)
        emit("TURN", turn, ms, kb.commits - commits)
        if answer:
            latencies.append((ms, kb.commits - commits))
        if reply.quit:
            raise Ended
        return reply.utterances

    started: float | None = None
    try:
        say("hi robot")
        said = say("i would like to teach you a task")
        if said and said[-1].endswith("continue this teaching?"):
            said = say("yes" if resume else "no")
        if manager.current == "exploration":
            said = say("it is ready")
        if manager.current == "background":
            said = say("no")
        teacher = ScriptedTeacher(structure)
        if resume and manager.ctx.session is not None:
            teacher = _resumed_teacher(structure, kb.task(manager.ctx.session.task_id).root)
        answers = 0
        while manager.current == "introduction" and turn < 500:
            said = say(teacher.answer(said), answer=True)
            answers += 1
            if turns and answers >= turns:
                break
    except Ended:
        manager.close()
        return {"ended": True, "turns": turn}
    finished = time.time()
    task_id = manager.ctx.session.task_id if manager.ctx.session else None
    built = kb.task(task_id) if task_id is not None else kb.find_task(structure["name"])
    out = {"task_id": built.id, "structure": built.root.to_structure(),
           "matches": comparable_structure(built.root.to_structure()) == comparable_structure(structure),
           "consistent": built.root.name == structure["name"] and _names(built.root.to_structure()) <= _names(structure),
           "turns": turn,
           "stage": manager.current, "answers": latencies, "started": started, "finished": finished,
           "commits": kb.commits - opened_commits}
    manager.close()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="knowledge_client")
    parser.add_argument("db")
    parser.add_argument("task_file")
    parser.add_argument("--name", help="the task's name (default: the file's)")
    parser.add_argument("--step", action="store_true", help="wait for a line on stdin before each turn")
    parser.add_argument("--wait-start", action="store_true", help="wait for one line on stdin before the first turn")
    parser.add_argument("--continue", dest="resume", action="store_true",
                        help="accept the offer to continue an unfinished teaching")
    parser.add_argument("--turns", type=int, default=0, help="stop after this many introduction answers")
    args = parser.parse_args(argv)

    structure = json.loads(Path(args.task_file).read_text(encoding="utf-8"))
    if args.name:
        structure = {**structure, "name": args.name}
    waiting = [args.wait_start]

    def before_turn() -> None:
        if args.step or waiting[0]:
            sys.stdin.readline()
            waiting[0] = False

    def emit(kind: str, *values) -> None:
        if kind == "SAID":
            print("SAID", json.dumps(values[0]), flush=True)
        elif kind == "TURN":
            print("TURN", values[0], f"{values[1]:.3f}", values[2], flush=True)
        else:
            print(kind, *values, flush=True)

    done = teach(args.db, structure, resume=args.resume, turns=args.turns, before_turn=before_turn, emit=emit)
    if done.get("ended"):
        return 3
    print("DONE", json.dumps(done), flush=True)
    return 0


def _resumed_teacher(structure: dict, built):
    """The scripted teacher placed where a resumed introduction goes on: after the last node (in the
    dialogue's order) whose name the base already holds."""
    from teachbot.bench.dialogue import ScriptedTeacher

    teacher = ScriptedTeacher(structure)
    ordered = [built]

    def families(node):
        ordered.extend(node.children)
        for child in node.children:
            families(child)

    families(built)
    teacher.index = sum(1 for n in ordered if n.name is not None) - 1
    return teacher


if __name__ == "__main__":
    sys.exit(main())
