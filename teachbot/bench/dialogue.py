"""`teachbot bench dialogue`: teacher responses needed to introduce a task (§5.5, Fig 6-1).

A scripted teacher answers the robot's questions from a ``teachbot-task/1`` file,
one answer per question (a primitive's steps and hand action together), and says
"yes" to every correct read-back or proposal. It is run with both confirmation
policies; the count is what the introduction stage itself counted.

The ``misheard`` block (``bench.misheard``) runs a careful teacher whose answers are misheard as the recognizer
misheard them on the speech benchmark's held-out voices, at 5, 10 and 20 % utterance errors, catching every wrong
read-back or missing 10 % of them; the real channel (every answer synthesized and recognized) is
``python -m teachbot.bench.misheard_real``.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from teachbot.errors import TeachbotError

TASKS = {"lay_out_table": 62, "pour_liquid": 22}  # the reference's minimum responses (§5.5)
DATA = Path(__file__).resolve().parents[1] / "data" / "tasks"


def _nodes_in_dialogue_order(structure: dict) -> list[dict]:
    out = [structure]

    def families(node):
        kids = node.get("children", [])
        out.extend(kids)
        for k in kids:
            families(k)

    families(structure)
    return out


def _hand_words(actions) -> str:
    return " and ".join(f"{a} gripper" for a in actions)


class ScriptedTeacher:
    """Answers the introduction's questions for one task structure."""

    def __init__(self, structure: dict) -> None:
        self.order = _nodes_in_dialogue_order(structure)
        self.index = -1

    def answer(self, robot_said: list[str]) -> str:
        last = robot_said[-1] if robot_said else ""
        low = last.lower()
        if "name of this" in low:
            self.index += 1
            kind = "task" if self.index == 0 else "subtask"
            return f"the {kind} name is {self.order[self.index]['name']}"
        node = self.order[self.index]
        if low.startswith("how many steps"):
            if "children" in node:
                return f"it has {len(node['children'])} steps"
            acts = node.get("hand_actions", [])
            hand = f"the hand action is {_hand_words(acts)}" if acts else "there is no hand action"
            return f"it is a primitive subtask and {hand}"
        if low.startswith("i think"):
            proposed = re.findall(r"\b(open|close) gripper", low)
            return "yes" if proposed == list(node.get("hand_actions", [])) else self._hand(node)
        if "hand action involved" in low:
            return self._hand(node)
        if low.endswith("is this right?"):
            return "yes it is"
        raise TeachbotError(f"the scripted teacher has no answer to: {last!r}")

    @staticmethod
    def _hand(node: dict) -> str:
        acts = node.get("hand_actions", [])
        return f"the hand action is {_hand_words(acts)}" if acts else "there is no hand action"


def count_responses(structure: dict, confirm: str) -> dict:
    from teachbot.app import build_manager, open_knowledge_base

    kb = open_knowledge_base(":memory:")
    manager = build_manager(kb, {"confirm": confirm})
    for line in ("hi robot", "i would like to teach you a task", "it is ready", "no"):
        reply = manager.handle_text(line)
    teacher = ScriptedTeacher(structure)
    turns = 0
    while manager.current == "introduction":
        turns += 1
        if turns > 500:
            raise TeachbotError("the introduction did not finish within 500 teacher turns")
        reply = manager.handle_text(teacher.answer(reply.utterances))
    result = dict(manager.ctx.memory.introduction_result or {})
    built = kb.task(manager.ctx.session.task_id if manager.ctx.session else kb.tasks()[-1].id)
    result["structure_matches"] = comparable_structure(built.root.to_structure()) == comparable_structure(structure)
    kb.close()
    return result


def comparable_structure(node: dict) -> dict:
    """A task structure with only what a taught tree must match: names, children, hand actions."""
    out = {"name": node["name"]}
    if "children" in node:
        out["children"] = [comparable_structure(c) for c in node["children"]]
    else:
        out["hand_actions"] = list(node.get("hand_actions", []))
    return out


MISHEARD_SEEDS = 50  # seeded runs per task, policy, error rate and miss rate (``--quick``: QUICK_SEEDS)
QUICK_SEEDS = 2
QUICK_ROWS = [(0.0, 0.0, True), (0.05, 0.10, True), (0.10, 0.0, True), (0.10, 0.10, False), (0.20, 0.0, True)]
"""``--quick``: five of the block's nine rows (clean; 5 % errors, 10 % missed; 10 %, none missed; 10 %, 10 % of the
read-backs said in passing missed; 20 %, none missed)."""


def measure(args) -> dict:
    """Both tasks, both policies, typed (the brief's keys), then the ``misheard`` block: the same teacher heard
    through the confusion channel (``bench.misheard``) at 5, 10 and 20 % utterance errors, missing 0 or 10 % of
    the wrong read-backs, both policies on the same seeded draws (seeds ``misheard.REPORTED_FIRST_SEED`` on).
    ``--quick``: the misheard block with a few seeds and rows (``QUICK_ROWS``)."""
    quick = bool(getattr(args, "quick", False))
    result: dict = {}
    structures = {}
    for task, minimum in TASKS.items():
        structure = json.loads((DATA / f"{task}.json").read_text(encoding="utf-8"))
        structures[task] = structure
        entry = {"reference_minimum": minimum}
        for policy in ("always", "adaptive"):
            print(f"dialogue: {task} with confirm={policy}", file=sys.stderr)
            counted = count_responses(structure, policy)
            if not counted.get("structure_matches"):
                raise TeachbotError(f"the introduced {task} structure differs from the file")
            entry[policy] = counted["responses"]
        result[task] = entry
    from teachbot.bench.misheard import measure_block

    clean = {task: {p: result[task][p] for p in ("always", "adaptive")} for task in TASKS}
    result["misheard"] = measure_block(structures, clean, seeds=QUICK_SEEDS if quick else MISHEARD_SEEDS,
                                       rows=QUICK_ROWS if quick else None, progress=lambda m: print(m, file=sys.stderr))
    result["quick"] = quick
    return result


def report(result: dict) -> str:
    lines = ["Teacher responses needed to introduce a task (reference: §5.5 minimum):"]
    for task in TASKS:
        e = result[task]
        lines.append(f"  {task:15s} reference minimum {e['reference_minimum']:3d} | confirm=always {e['always']:3d}"
                     f" | adaptive {e['adaptive']:3d} (target: <= {40 if task == 'lay_out_table' else 14})")
    if "misheard" in result:
        from teachbot.bench.misheard import report_block

        lines.append(report_block(result["misheard"]))
    return "\n".join(lines)
