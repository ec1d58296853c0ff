"""Checking a task or subtask name (§3.2.2), the same way wherever a name is given: in the
introduction, and when a node is renamed in any stage (issue 20)."""

from __future__ import annotations

from typing import Literal

from teachbot.stages.base import StageContext

# Verbs whose primitive subtask must say where the object goes (a primitive with a target names it).
NEEDS_TARGET = frozenset({"place", "put", "insert", "stack", "set", "bring"})

NameProblem = Literal["unknown", "syntax", "target"]


def name_problem(name: str, primitive: bool, ctx: StageContext, *, say_unknown: bool = False) -> NameProblem | None:
    """What is wrong with ``name`` for a node (a primitive one when ``primitive``), None when nothing.

    The problem is said to the teacher, except a word the robot does not know ("unknown"), which the
    introduction asks about itself (the teacher then teaches the word); ``say_unknown`` says it too."""
    if ctx.name_slots(name) is None:
        unknown = ctx.unknown_name_words(name)
        if unknown:
            if say_unknown:
                ctx.say("unknown_word", word=unknown[0])
            return "unknown"
        ctx.say("name_syntax_help", name=name, advice=ctx.name_advice(name))
        return "syntax"
    if primitive and primitive_target_missing(name, ctx):
        return "target"
    return None


def primitive_target_missing(name: str, ctx: StageContext) -> bool:
    """True (after saying so) when a primitive called ``name`` must name where its object goes and does not."""
    slots = ctx.name_slots(name) or {}
    if slots.get("action") in NEEDS_TARGET and not slots.get("target"):
        ctx.say("primitive_needs_target", name=name, action=slots.get("action"), object=slots.get("object"))
        return True
    return False
