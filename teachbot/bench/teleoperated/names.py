"""Reading primitive names the way the brief's contract "What a primitive covers" does.

The teleoperated source needs, for each primitive of a ``teachbot-task/1`` structure,
which motion phases of the demonstration its name covers. This module holds its own
verb table (written from the contract's table, not from the learner's), a small reader
of the name's slots, and :func:`claim_phases`, which hands each physical phase of the
demonstration to exactly one primitive.

Slots (action, direction preposition, object, target) come from the product's name
parser (:func:`teachbot.grammar.parse_name`, §3.2.2) when it accepts the name; names it
refuses because a verb is not in ``vocab/actions.txt`` ("pick fork", "raise knife",
"lay fork on placemat", names the reference's subjects used) are read by a small
fallback here, so the operator can still demonstrate them.

Phases of one engagement (an object picked up and put down), in time order (contract):
``reach, fine_grasp, lift, transport[, pour, transport2], descent, fine_place``; the
retreat after a release is not a phase of its own: it lies in the transition zone
between the place primitive and the next one ("the retreat after a release may belong
to the place primitive or to the next one").
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum


class Kind(Enum):
    """What a primitive's name says it covers (the contract's rows)."""

    APPROACH = "approach"  # approach X, move to X: reach
    GRASP = "grasp"  # grasp / grab / pick X (close): fine grasp (+ reach without an approach)
    PICK_UP = "pick_up"  # pick up / take / lift X (close): reach, fine grasp, lift
    LIFT = "lift"  # move up / raise X: lift
    MOVE_TO = "move_to"  # move / carry / bring X to Y: transport (+ lift, + descent, + pour)
    MOVE_DOWN = "move_down"  # move X down to Y: transport and descent
    PLACE = "place"  # place / put / set / lay / release X onto Y (open): fine place and release
    POUR = "pour"  # pour ...: pour
    OTHER = "other"  # a verb the contract does not name


#: The contract's verbs (longest phrases first when matched against a name's start).
VERBS: dict[str, Kind] = {
    "approach": Kind.APPROACH, "reach": Kind.APPROACH, "go to": Kind.APPROACH,
    "grasp": Kind.GRASP, "grab": Kind.GRASP, "pick": Kind.GRASP, "grip": Kind.GRASP, "hold": Kind.GRASP,
    "pick up": Kind.PICK_UP, "take": Kind.PICK_UP, "lift": Kind.PICK_UP,
    "move up": Kind.LIFT, "raise": Kind.LIFT, "lift up": Kind.LIFT,
    "move": Kind.MOVE_TO, "carry": Kind.MOVE_TO, "bring": Kind.MOVE_TO, "transport": Kind.MOVE_TO,
    "move down": Kind.MOVE_DOWN, "lower": Kind.MOVE_DOWN,
    "place": Kind.PLACE, "put": Kind.PLACE, "set": Kind.PLACE, "lay": Kind.PLACE, "release": Kind.PLACE,
    "put down": Kind.PLACE, "drop": Kind.PLACE, "lay out": Kind.PLACE,
    "pour": Kind.POUR,
}
#: Direction prepositions the fallback reader knows (a subset of ``vocab/dir_preps.txt``).
PREPOSITIONS = ("down to", "down onto", "up to", "next to", "onto", "into", "on", "in", "to", "over", "above",
                "towards", "beside", "near", "up", "down")
#: Words that modify a noun and are skipped ("place this fork onto placemat").
MODIFIERS = {"this", "that", "the", "a", "an", "these", "those", "my", "its"}
#: Receivers a held object pours into, and objects that hold what is poured.
POUR_RECEIVERS = {"cup", "glass", "mug", "bowl", "container", "teapot", "pot", "jar"}
POURABLES = {"bottle", "juice", "water", "liquid", "beads", "drink", "teapot", "container", "jar"}


@dataclass(frozen=True)
class Reading:
    """What one primitive's name and hand actions say."""

    name: str
    kind: Kind
    verb: str | None
    obj: str | None
    target: str | None
    dir_prep: str | None
    hand_actions: tuple[str, ...] = ()
    parsed_by: str = "grammar"  # "grammar" or "fallback" (the product grammar refused the name)


def _product_slots(name: str):
    try:
        from teachbot.grammar import parse_name
    except ImportError:  # pragma: no cover - the product always has its grammar
        return None
    return parse_name(name)


def _fallback_slots(name: str) -> tuple[str | None, str | None, str | None, str | None]:
    """(verb, dir_prep, object, target) of a name the product grammar refuses."""
    words = [w for w in re.sub(r"[^a-z ]", " ", name.lower()).split() if w]
    verb = None
    for phrase in sorted(VERBS, key=lambda p: -len(p.split())):
        n = len(phrase.split())
        if words[:n] == phrase.split():
            verb, words = phrase, words[n:]
            break
    words = [w for w in words if w not in MODIFIERS]
    dir_prep, obj_words, target_words = None, [], []
    i = 0
    while i < len(words):
        for prep in PREPOSITIONS:
            n = len(prep.split())
            if words[i:i + n] == prep.split() and dir_prep is None:
                dir_prep = prep
                target_words = words[i + n:]
                i = len(words)
                break
        else:
            obj_words.append(words[i])
            i += 1
    obj = obj_words[-1] if obj_words else None
    target = target_words[-1] if target_words else None
    if obj is None and target is not None:  # "move to knife": the object is the one approached
        obj, target = target, None
    return verb, dir_prep, obj, target


def read_name(name: str, hand_actions: Sequence[str] = ()) -> Reading:
    """The contract's reading of a primitive's name (and of its hand actions)."""
    actions = tuple(a.lower() for a in hand_actions)
    slots = _product_slots(name)
    if slots is not None:
        verb, prep, obj, target, by = slots.action, slots.dir_prep, slots.object, slots.target, "grammar"
    else:
        verb, prep, obj, target = _fallback_slots(name)
        by = "fallback"
    prep = prep.lower() if prep else None
    phrase = verb.lower() if verb else None
    if phrase == "move" and prep in ("up", "up to") and target is None:
        phrase = "move up"
    if phrase == "move" and prep and prep.startswith("down"):
        phrase = "move down"
    kind = VERBS.get(phrase or "", Kind.OTHER)
    if kind == Kind.MOVE_TO and target is None and prep == "to":
        kind = Kind.APPROACH  # "move to knife"
    if kind == Kind.PICK_UP and "close" not in actions:
        kind = Kind.LIFT  # "lift fork" with no hand action: the lift only
    if kind == Kind.GRASP and phrase == "hold" and "close" not in actions:
        kind = Kind.OTHER
    if kind == Kind.OTHER:  # the hand actions say what kind of primitive it is
        if "close" in actions:
            kind = Kind.GRASP
        elif "open" in actions:
            kind = Kind.PLACE
    return Reading(name, kind, phrase, obj, target, prep, actions, by)


def primitives_of(task: dict) -> list[tuple[str, tuple[str, ...]]]:
    """(name, hand actions) of the primitive subtasks of a ``teachbot-task/1`` tree, in order."""
    out: list[tuple[str, tuple[str, ...]]] = []

    def walk(node) -> None:
        if not isinstance(node, dict) or not isinstance(node.get("name"), str):
            raise ValueError("every node of the task structure needs a name")
        if node.get("children"):
            for child in node["children"]:
                walk(child)
        else:
            out.append((node["name"], tuple(node.get("hand_actions") or ())))

    walk(task)
    return out


# --------------------------------------------------------------------------- engagements and phases


@dataclass
class Engagement:
    """One object picked up, carried (perhaps poured from) and put down."""

    index: int
    obj: str
    pour_into: str | None = None
    place_on: str | None = None

    def phases(self) -> list[str]:
        names = ["reach", "fine_grasp", "lift", "transport"]
        if self.pour_into is not None:
            names += ["pour", "transport2"]
        return names + ["descent", "fine_place"]


PhaseKey = tuple[int, str]  # (engagement index, phase name)


@dataclass
class Claims:
    """Which phases each primitive covers, and the engagements of the task."""

    readings: list[Reading]
    engagements: list[Engagement]
    owner: dict[PhaseKey, int]  # phase → index of the primitive that covers it
    engagement_of: list[int]  # primitive index → engagement index

    def phases_of(self, i: int) -> list[PhaseKey]:
        return [key for key in self.order() if self.owner[key] == i]

    def order(self) -> list[PhaseKey]:
        return [(e.index, p) for e in self.engagements for p in e.phases()]

    def boundaries(self) -> list[tuple[PhaseKey, PhaseKey]]:
        """For primitive i → i+1: (last phase of i, first phase of i+1)."""
        out = []
        for i in range(len(self.readings) - 1):
            out.append((self.phases_of(i)[-1], self.phases_of(i + 1)[0]))
        return out


def _is_pour_pair(obj: str | None, target: str | None) -> bool:
    return target in POUR_RECEIVERS and (obj in POURABLES or obj is None)


def claim_phases(readings: Sequence[Reading]) -> Claims:
    """Engagements of the task and the phases each primitive covers, by the contract's table.

    Raises ValueError when the names do not describe a demonstrable sequence (a primitive
    with nothing to cover, or one that would have to cover time before an earlier one).
    """
    readings = list(readings)
    if not readings:
        raise ValueError("the task has no primitive subtasks")
    engagements: list[Engagement] = []
    engagement_of: list[int] = []
    placed = True
    for r in readings:
        starts = r.kind in (Kind.APPROACH, Kind.GRASP, Kind.PICK_UP)
        current = engagements[-1] if engagements else None
        if starts and (current is None or placed or (r.obj and r.obj != current.obj)):
            if current is not None and not placed:
                raise ValueError(f"'{r.name}' engages a new object before '{current.obj}' is put down")
            if r.obj is None:
                raise ValueError(f"'{r.name}' names no object")
            engagements.append(Engagement(len(engagements), r.obj))
            placed = False
        elif current is None:
            raise ValueError(f"'{r.name}' comes before any object is picked up")
        e = engagements[-1]
        engagement_of.append(e.index)
        if r.kind == Kind.POUR:
            e.pour_into = r.target or e.pour_into or "cup"
        elif r.kind == Kind.MOVE_TO and r.target is not None and _is_pour_pair(e.obj, r.target):
            e.pour_into = e.pour_into or r.target
        if r.kind == Kind.PLACE:
            e.place_on = r.target or next((q.target for q, kk in zip(readings, engagement_of)
                                           if kk == e.index and q.kind in (Kind.MOVE_TO, Kind.MOVE_DOWN)
                                           and q.target and q.target != e.pour_into), None)
            placed = True
    if not placed:
        raise ValueError(f"'{engagements[-1].obj}' is never put down (no primitive releases it)")
    for e in engagements:
        if e.place_on is None:
            raise ValueError(f"the task does not say where '{e.obj}' goes")

    owner: dict[PhaseKey, int] = {}

    def claim(i: int, phase: str) -> None:
        key = (engagement_of[i], phase)
        if key in [(e.index, p) for e in engagements for p in e.phases()] and key not in owner:
            owner[key] = i

    n = len(readings)
    for i, r in enumerate(readings):
        k = engagement_of[i]
        e = engagements[k]
        prev = readings[i - 1] if i > 0 and engagement_of[i - 1] == k else None
        nxt = readings[i + 1] if i + 1 < n and engagement_of[i + 1] == k else None
        after_approach = prev is not None and prev.kind == Kind.APPROACH
        if r.kind == Kind.APPROACH:
            claim(i, "reach")
        elif r.kind == Kind.GRASP:
            if not after_approach:
                claim(i, "reach")
            claim(i, "fine_grasp")
        elif r.kind == Kind.PICK_UP:
            if not after_approach:
                claim(i, "reach")
            claim(i, "fine_grasp")
            claim(i, "lift")
        elif r.kind == Kind.LIFT:
            claim(i, "lift")
        elif r.kind == Kind.MOVE_TO:
            if prev is not None and prev.kind == Kind.GRASP:
                claim(i, "lift")
            to_receiver = e.pour_into is not None and r.target == e.pour_into
            leg = "transport2" if (e.pour_into is not None and not to_receiver) else "transport"
            claim(i, leg)
            pour_named = any(q.kind == Kind.POUR for q, kk in zip(readings, engagement_of) if kk == k)
            if to_receiver and not pour_named:
                claim(i, "pour")  # "a pour when Y is what X pours into"
            if not to_receiver and nxt is not None and nxt.kind == Kind.PLACE and nxt.target in (None, r.target):
                claim(i, "descent")  # "the descent too when the next primitive is the release"
        elif r.kind == Kind.MOVE_DOWN:
            claim(i, "descent")
        elif r.kind == Kind.PLACE:
            claim(i, "fine_place")
        elif r.kind == Kind.POUR:
            claim(i, "pour")
    # Phases no name claimed go to the next primitive of the same engagement that moves the
    # object on ("place X onto Y: before that the transport and descent that no earlier
    # primitive covered"), otherwise to the previous primitive.
    order = [(e.index, p) for e in engagements for p in e.phases()]
    movers = {Kind.MOVE_TO, Kind.MOVE_DOWN, Kind.PLACE, Kind.POUR, Kind.OTHER, Kind.LIFT}
    for pos, key in enumerate(order):
        if key in owner:
            continue
        later = [owner[q] for q in order[pos + 1:] if q in owner and q[0] == key[0]]
        earlier = [owner[q] for q in order[:pos] if q in owner]
        if later and readings[later[0]].kind in movers:
            owner[key] = later[0]
        elif earlier:
            owner[key] = earlier[-1]
        elif later:
            owner[key] = later[0]
        else:
            raise ValueError(f"no primitive covers the {key[1]} of '{engagements[key[0]].obj}'")
    sequence = [owner[q] for q in order]
    if any(b < a for a, b in itertools.pairwise(sequence)):
        raise ValueError("the names would cover the motion out of order")
    missing = [readings[i].name for i in range(n) if i not in sequence]
    if missing:
        raise ValueError(f"nothing in the demonstration would belong to '{missing[0]}'")
    return Claims(readings, engagements, owner, engagement_of)


__all__ = ["Claims", "Engagement", "Kind", "Reading", "claim_phases", "primitives_of", "read_name"]
