"""A teaching run as a separate process, for the kill probes of ``bench robustness`` and the kill
test: ``python -m teachbot.bench.robustness_driver DB TRANSCRIPT``.

It plays the teacher's side of a transcript (T, T@, @scene, @teleop, @wait) on a dialogue over
the knowledge base DB, printing ``OPENING 0`` as it opens (creates and seeds) the base, and
``BEGIN k`` before and ``DONE k <state>`` after teacher turn k,
where <state> is :func:`state` of the knowledge base as JSON. A test kills it at random moments
and checks the knowledge base against the states it printed when it ran uncut.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def state(kb) -> list:
    from teachbot.execution.learned import has_learned_motion

    """What the latest teaching has stored, as a sorted list of facts: each answered field of each
    node of its task tree (by the node's path of positions), whether its motion is learned, how many
    demonstrations it kept."""
    session = kb.unfinished_session()
    if session is None:
        return []
    task = kb.task(session.task_id)
    facts = []

    def walk(node, path):
        if node.name is not None:
            facts.append(["name", path, node.name])
        if node.child_count is not None:
            facts.append(["steps", path, node.child_count])
        if node.hand_actions is not None:
            facts.append(["hand", path, list(node.hand_actions)])
        for child in node.children:
            walk(child, path + [child.position])

    walk(task.root, [])
    if has_learned_motion(kb, task.id):
        facts.append(["learned_motion"])
    facts.append(["demonstrations", len(kb.demonstrations(task.id))])
    return sorted(facts, key=json.dumps)


def main(db: str, transcript: str) -> None:
    from teachbot.app import build_manager, open_knowledge_base
    from teachbot.dialogue.transcript import parse_transcript

    path = Path(transcript)
    print("OPENING", 0, flush=True)
    manager = build_manager(open_knowledge_base(db, mode="exclusive"), {})
    turn = 0
    for item in parse_transcript(path):
        if item.kind == "@scene":
            manager.set_option("scene", item.text)
        elif item.kind == "@option":
            key, _, value = item.text.partition("=")
            manager.set_option(key.strip(), value.strip())
        elif item.kind == "T":
            turn += 1
            print("BEGIN", turn, flush=True)
            if item.time is not None:
                manager.advance_teleop_to(item.time)
            manager.handle_text(item.text)
            print("DONE", turn, json.dumps(state(manager.kb)), flush=True)
        elif item.kind == "@teleop":
            manager.teleop(path.parent / item.text)
        elif item.kind == "@wait":
            manager.wait(item.text)
    manager.close()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
