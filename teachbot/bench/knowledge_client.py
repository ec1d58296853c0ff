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
between two turns). It ends early, exit status 3, when the robot ends the session (``quit``).
``bench knowledge`` and the shared-knowledge-base tests run it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path


def _strip(node: dict) -> dict:
    out = {"name": node["name"]}
    if "children" in node:
        out["children"] = [_strip(c) for c in node["children"]]
    else:
        out["hand_actions"] = list(node.get("hand_actions", []))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="knowledge_client")
    parser.add_argument("db")
    parser.add_argument("task_file")
    parser.add_argument("--name", help="the task's name (default: the file's)")
    parser.add_argument("--step", action="store_true", help="wait for a line on stdin before each turn")
    parser.add_argument("--continue", dest="resume", action="store_true",
                        help="accept the offer to continue an unfinished teaching")
    parser.add_argument("--turns", type=int, default=0, help="stop after this many introduction answers")
    args = parser.parse_args(argv)

    from teachbot.app import build_manager, open_knowledge_base
    from teachbot.bench.dialogue import ScriptedTeacher

    structure = json.loads(Path(args.task_file).read_text(encoding="utf-8"))
    if args.name:
        structure = {**structure, "name": args.name}
    kb = open_knowledge_base(args.db, mode="exclusive")
    manager = build_manager(kb, {"confirm": "adaptive"})
    print("READY", os.getpid(), flush=True)
    turn = 0

    def say(text: str) -> list[str]:
        nonlocal turn
        if args.step:
            sys.stdin.readline()
        turn += 1
        commits = kb.commits
        start = time.perf_counter()
        reply = manager.handle_text(text)
        ms = (time.perf_counter() - start) * 1000.0
        print("SAID", json.dumps(reply.utterances), flush=True)
        print("TURN", turn, f"{ms:.3f}", kb.commits - commits, flush=True)
        if reply.quit:
            manager.close()
            sys.exit(3)
        return reply.utterances

    say("hi robot")
    said = say("i would like to teach you a task")
    if said and said[-1].endswith("continue this teaching?"):
        said = say("yes" if args.resume else "no")
    if manager.current == "exploration":
        said = say("it is ready")
    if manager.current == "background":
        said = say("no")
    teacher = ScriptedTeacher(structure)
    if args.resume and manager.ctx.session is not None:
        built = kb.task(manager.ctx.session.task_id).root
        teacher = _resumed_teacher(structure, built, said)
    answers = 0
    while manager.current == "introduction" and turn < 500:
        said = say(teacher.answer(said))
        answers += 1
        if args.turns and answers >= args.turns:
            break
    task_id = manager.ctx.session.task_id if manager.ctx.session else None
    built = kb.task(task_id) if task_id is not None else kb.find_task(structure["name"])
    out = {"task_id": built.id, "structure": built.root.to_structure(),
           "matches": _strip(built.root.to_structure()) == _strip(structure), "turns": turn,
           "stage": manager.current}
    print("DONE", json.dumps(out), flush=True)
    manager.close()
    return 0


def _resumed_teacher(structure: dict, built, said: list[str]):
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
