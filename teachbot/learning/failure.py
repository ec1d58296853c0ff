"""Why a learning failed, as a structured value the stages can say in the teacher's words.

The reference fails when J(χ*) < −κ2/2 (§3.3.2) and asks for help. Beyond it, a
demonstration is also not learned when it cannot honestly be the introduced task:
an object the task grasps was not found by the exploration, or was never grasped.
``diagnose`` names the first such problem: the subtask, the object or hand action
concerned and the likely cause.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from enum import Enum
from typing import Sequence

from teachbot.learning.coverage import GRASP_VERBS, PICK_UP_VERBS, PLACE_VERBS, RAISE_VERBS
from teachbot.learning.demonstration import Demonstration
from teachbot.learning.engagement import EngagedObject
from teachbot.learning.task import PrimitiveSubtask

HAND_ACTIONS = ("close", "open")


class FailureCause(str, Enum):
    #: the task grasps an object the exploration did not find (and no unnamed object can be it)
    OBJECT_NOT_SEEN = "object not seen"
    #: the object was there but the demonstration never grasped it (no grasp near it)
    OBJECT_NOT_ENGAGED = "object not engaged"
    #: a hand action introduced for the subtask does not happen in the demonstration
    HAND_ACTION_NOT_SHOWN = "hand action not shown"
    #: the demonstration shows a hand action no subtask was introduced with
    HAND_ACTION_NOT_INTRODUCED = "hand action not introduced"
    #: a subtask was introduced with the hand action its verb undoes ("pick up" with open gripper)
    HAND_ACTION_AGAINST_VERB = "hand action against verb"
    #: more subtasks than the demonstration has segments (Ω of eq. 3-9)
    TOO_FEW_SEGMENTS = "too few segments"
    #: the assignment scored too low for another reason
    UNCLEAR = "unclear"


@dataclass(frozen=True)
class LearningFailure:
    """Which subtask could not be matched and the likely cause."""

    cause: FailureCause
    primitive: str | None = None
    object: str | None = None
    hand_action: str | None = None  # "close" or "open"
    introduced: int = 0  # how many of that hand action the task has
    shown: int = 0  # how many the demonstration shows

    def to_json(self) -> dict:
        return {"cause": self.cause.value, "primitive": self.primitive, "object": self.object,
                "hand_action": self.hand_action, "introduced": self.introduced, "shown": self.shown}


def grasped_objects(primitives: Sequence[PrimitiveSubtask]) -> list[tuple[str, str]]:
    """(object, primitive name) of every subtask that closes the hand on a named object."""
    return [(p.slots.object, p.name) for p in primitives if "close" in p.hand_actions and p.slots.object]


def object_problem(demo: Demonstration, primitives: Sequence[PrimitiveSubtask],
                   objects: Sequence[EngagedObject]) -> LearningFailure | None:
    """An object the task grasps that was not seen, or seen but never grasped.

    Seen: an object of that name was found by the exploration, or an object the robot
    cannot name yet (its name comes from the task). Grasped: a close engaged it (or an
    unnamed object that took its name).
    """
    named = {o.name for o in demo.objects if o.name}
    unnamed = sum(1 for o in demo.objects if o.name is None)
    grasped = {o.name for o in objects if o.kind == "close" and o.name}
    missing = list(dict.fromkeys(x for x, _ in grasped_objects(primitives) if x not in named))
    if len(missing) > unnamed:
        x = missing[unnamed]  # the unnamed objects may be the first ones
        p = next(name for obj, name in grasped_objects(primitives) if obj == x)
        return LearningFailure(FailureCause.OBJECT_NOT_SEEN, primitive=p, object=x)
    for x, p in grasped_objects(primitives):
        if x not in grasped:
            return LearningFailure(FailureCause.OBJECT_NOT_ENGAGED, primitive=p, object=x)
    return None


def verb_hand_action(primitive: PrimitiveSubtask) -> str | None:
    """The hand action the primitive's verb itself means (the brief's table: grasp, pick up → close;
    place, put, release → open), or None when the verb says nothing about the hand."""
    action = " ".join((primitive.slots.action or "").lower().split())
    prep = " ".join((primitive.slots.dir_prep or "").lower().split())
    if action in PLACE_VERBS or action.split()[:1] and action.split()[0] in PLACE_VERBS:
        return "open"
    if action in GRASP_VERBS or (action in PICK_UP_VERBS and action not in RAISE_VERBS) or \
            (prep == "up" and action in GRASP_VERBS):
        return "close"
    return None


def hand_action_problem(primitives: Sequence[PrimitiveSubtask], shown: Sequence[str]) -> LearningFailure | None:
    """What is wrong with the hand actions, when the demonstration does not show the introduced ones
    (in order) or shows more: most likely a subtask introduced with the hand action its verb undoes;
    otherwise the first introduced hand action the demonstration does not show, or one it shows that
    no subtask has."""
    problem = _hand_action_mismatch(primitives, shown)
    if problem is None:
        return None
    for p in primitives:
        meant = verb_hand_action(p)
        wrong = [h for h in p.hand_actions if h in HAND_ACTIONS and meant is not None and h != meant]
        if wrong:
            return LearningFailure(FailureCause.HAND_ACTION_AGAINST_VERB, primitive=p.name, hand_action=wrong[0],
                                   introduced=problem.introduced, shown=problem.shown)
    return problem


def _hand_action_mismatch(primitives: Sequence[PrimitiveSubtask], shown: Sequence[str]) -> LearningFailure | None:
    want = [(h, p.name) for p in primitives for h in p.hand_actions if h in HAND_ACTIONS]
    seen = [h for h in shown if h in HAND_ACTIONS]
    k = 0
    for h, name in want:
        while k < len(seen) and seen[k] != h:
            k += 1
        if k == len(seen):
            c_want, c_seen = Counter(x for x, _ in want), Counter(seen)
            return LearningFailure(FailureCause.HAND_ACTION_NOT_SHOWN, primitive=name, hand_action=h,
                                   introduced=c_want[h], shown=c_seen[h])
        k += 1
    c_want, c_seen = Counter(x for x, _ in want), Counter(seen)
    for h in HAND_ACTIONS:
        if c_seen[h] > c_want[h]:
            return LearningFailure(FailureCause.HAND_ACTION_NOT_INTRODUCED, hand_action=h,
                                   introduced=c_want[h], shown=c_seen[h])
    return None
