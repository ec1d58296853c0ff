"""Which motion phases each primitive subtask covers (the brief's "What a primitive covers").

The contract reads a primitive's ``action`` slot (and direction preposition and target),
its hand actions and its neighbours:

| verb kind | covers |
| --- | --- |
| approach X, move to X (no hand action) | reach |
| grasp / grab / pick X (close) | fine grasp; the reach too when no approach comes before |
| pick up / take / lift X (close) | reach (unless an approach came before), fine grasp, lift |
| move up / raise X | lift |
| move / carry / bring X to Y | transport (and the lift when the primitive before ended at the close); the descent too when the next primitive releases onto Y; the pour when Y is what X pours into |
| move X down to Y | transport and descent |
| place / put / set / lay / release X onto Y (open) | fine place and release; the transport and descent no earlier primitive covered |
| pour … | pour |

The retreat after a release may belong to the place primitive or to the next one. A
verb outside the table is ``VerbKind.UNKNOWN``: the learner then falls back on the
reference's motion expectations (``matching``), speed minima, gripper events and cues.

``compatibility`` turns this into numbers per sample: c_j(t) ∈ [0, 1] says how well
sample t fits primitive S_j given the phase it lies in (1 covered, ``NEUTRAL`` when no
primitive of its pick-and-place claims the phase or S_j's verb is unknown, ``LOW``
otherwise); inside a transition zone both neighbouring phases fit, and so they do between a
change's other plausible instants (``PhaseChange.options``), where the cues decide.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Sequence

import numpy as np

from teachbot.learning.phases import Phase, PhaseTimeline
from teachbot.learning.task import PrimitiveSubtask

LOW = 0.05
NEUTRAL = 0.5
#: the retreat fits the release's primitive a little less than the next one, so a boundary
#: there goes where the open hand starts to move away
RETREAT_OF_PLACE = 0.9
#: inside a transition zone the far side's fit is lowered by this much (ties break at the change)
ZONE_PREFERENCE = 0.01


class VerbKind(str, Enum):
    APPROACH = "approach"
    GRASP = "grasp"
    PICK_UP = "pick up"
    MOVE_UP = "move up"
    CARRY = "carry"
    MOVE_DOWN = "move down"
    PLACE = "place"
    POUR = "pour"
    UNKNOWN = "unknown"


APPROACH_VERBS = frozenset({"approach", "reach", "go", "come", "get"})
GRASP_VERBS = frozenset({"grasp", "grab", "grip", "hold", "pick", "seize", "clutch", "catch"})
PICK_UP_VERBS = frozenset({"pick up", "take", "lift", "take up", "lift up", "get"})
RAISE_VERBS = frozenset({"raise", "lift", "lift up", "raise up"})
CARRY_VERBS = frozenset({"move", "carry", "bring", "transport", "take", "transfer", "convey", "deliver", "go"})
LOWER_VERBS = frozenset({"lower"})
PLACE_VERBS = frozenset({"place", "put", "set", "lay", "release", "drop", "put down", "set down", "lay down",
                         "deposit", "leave", "let go"})
DOWN_PREPS = frozenset({"down to", "down", "down onto", "down into", "down on", "down in"})


@dataclass(frozen=True)
class Coverage:
    """What one primitive covers: its verb kind, the phases it claims (a transport as
    (TRANSPORT, leg)), and its pick-and-place (``cycle``: releases introduced before it)."""

    kind: VerbKind
    claims: frozenset
    cycle: int
    holding: bool


def verb_kind(primitive: PrimitiveSubtask, holding: bool) -> VerbKind:
    """The contract's kind of the primitive's verb, given whether the hand holds the object."""
    s = primitive.slots
    action = " ".join((s.action or "").lower().split())
    prep = " ".join((s.dir_prep or "").lower().split())
    hands = primitive.hand_actions
    if not action:
        return VerbKind.UNKNOWN
    if action.startswith("pour"):
        return VerbKind.POUR
    if "open" in hands:
        return VerbKind.PLACE if action in PLACE_VERBS or action.split()[0] in PLACE_VERBS else VerbKind.UNKNOWN
    if "close" in hands:
        if action in PICK_UP_VERBS or (prep == "up" and action.split()[0] in GRASP_VERBS | PICK_UP_VERBS):
            return VerbKind.PICK_UP
        if action in GRASP_VERBS:
            return VerbKind.GRASP
        return VerbKind.UNKNOWN
    if not holding:
        if action in APPROACH_VERBS or action in CARRY_VERBS:
            return VerbKind.APPROACH
        return VerbKind.UNKNOWN
    if prep in DOWN_PREPS or action in LOWER_VERBS:
        return VerbKind.MOVE_DOWN
    if prep == "up" or action in RAISE_VERBS:
        return VerbKind.MOVE_UP
    if action in CARRY_VERBS:
        return VerbKind.CARRY
    return VerbKind.UNKNOWN


def task_coverage(primitives: Sequence[PrimitiveSubtask]) -> list[Coverage]:
    """Each primitive's coverage, by the contract's table and its neighbours, in task order."""
    kinds: list[VerbKind] = []
    cycles: list[int] = []
    holding: list[bool] = []
    closes = opens = 0
    for p in primitives:
        held = closes > opens
        holding.append(held)
        cycles.append(opens)
        kinds.append(verb_kind(p, held))
        closes += p.hand_actions.count("close")
        opens += p.hand_actions.count("open")
    claims: list[set] = [set() for _ in primitives]
    for j, (p, kind) in enumerate(zip(primitives, kinds)):
        prev = j - 1 if j > 0 and cycles[j - 1] == cycles[j] else None
        nxt = j + 1 if j + 1 < len(primitives) else None
        prev_reach = prev is not None and Phase.REACH in claims[prev]
        if kind == VerbKind.APPROACH:
            claims[j] |= {Phase.REACH}
        elif kind == VerbKind.GRASP:
            claims[j] |= {Phase.FINE_GRASP} | (set() if prev_reach else {Phase.REACH})
        elif kind == VerbKind.PICK_UP:
            claims[j] |= {Phase.FINE_GRASP, Phase.LIFT} | (set() if prev_reach else {Phase.REACH})
        elif kind == VerbKind.MOVE_UP:
            claims[j] |= {Phase.LIFT}
        elif kind == VerbKind.MOVE_DOWN:
            # "move X down to Y" after "move X to Y": the carry brought X above Y, this one lowers it
            carried = any((Phase.TRANSPORT, "place") in claims[i] for i in range(j)
                          if cycles[i] == cycles[j] and kinds[i] == VerbKind.CARRY)
            claims[j] |= {Phase.DESCENT} | (set() if carried else {(Phase.TRANSPORT, "place")})
        elif kind == VerbKind.POUR:
            claims[j] |= {Phase.POUR}
        elif kind == VerbKind.CARRY:
            target = p.slots.target
            nxt_p = primitives[nxt] if nxt is not None else None
            to_pour, pour_named = _pours_into(primitives, j)
            if to_pour:
                claims[j] |= {(Phase.TRANSPORT, "pour")} | (set() if pour_named else {Phase.POUR})
            else:
                claims[j].add((Phase.TRANSPORT, "place"))
            if prev is not None and "close" in primitives[prev].hand_actions and Phase.LIFT not in claims[prev]:
                claims[j].add(Phase.LIFT)
            if (not to_pour and nxt_p is not None and "open" in nxt_p.hand_actions
                    and (nxt_p.slots.target in (None, target) or target is None)):
                claims[j].add(Phase.DESCENT)
        elif kind == VerbKind.PLACE:
            claims[j].add(Phase.FINE_PLACE)
            earlier: set = set()
            for i in range(j - 1, -1, -1):
                if cycles[i] != cycles[j] or not holding[i] and "close" not in primitives[i].hand_actions:
                    break
                earlier |= claims[i]
            for phase in ((Phase.TRANSPORT, "place"), Phase.DESCENT):
                if phase not in earlier:
                    claims[j].add(phase)
    return [Coverage(k, frozenset(c), cy, h) for k, c, cy, h in zip(kinds, claims, cycles, holding)]


def _pours_into(primitives: Sequence[PrimitiveSubtask], j: int) -> tuple[bool, bool]:
    """Whether "move X to Y" brings X to what it pours into, and whether a pour primitive of its
    own takes the pour: a pour primitive comes after it before the release, or Y is not where the
    cycle's release puts X down (then the move covers the pour too)."""
    target = primitives[j].slots.target
    if not target:
        return False, False
    for p in primitives[j + 1:]:
        if verb_kind(p, True) == VerbKind.POUR:
            return True, True
        if "open" in p.hand_actions:
            return p.slots.target is not None and p.slots.target != target, False
    return False, False


def known(coverage: Sequence[Coverage]) -> bool:
    """True when the contract applies: some primitive's verb is in the table."""
    return any(c.kind != VerbKind.UNKNOWN for c in coverage)


#: the order of the phases in a pick-and-place (a transport to a pour comes before the pour)
PHASE_ORDER = {Phase.REACH: 0, Phase.FINE_GRASP: 1, Phase.LIFT: 2, (Phase.TRANSPORT, "pour"): 3, Phase.POUR: 4,
               (Phase.TRANSPORT, "place"): 5, Phase.DESCENT: 6, Phase.FINE_PLACE: 7}


def _heir(key, members: Sequence[int], coverage: Sequence[Coverage]) -> int | None:
    """Who takes a phase no primitive of its pick-and-place claims: the primitive whose verb is
    unknown, else the first one that claims a later phase (the contract's "before that … no
    earlier primitive covered"), else the last one that claims an earlier phase."""
    unknown = [j for j in members if coverage[j].kind == VerbKind.UNKNOWN]
    if unknown:
        return unknown[0] if len(unknown) == 1 else None
    order = PHASE_ORDER.get(key, 0)
    later = [j for j in members if any(PHASE_ORDER.get(c, -1) > order for c in coverage[j].claims)]
    if later:
        return later[0]
    earlier = [j for j in members if any(PHASE_ORDER.get(c, 99) < order for c in coverage[j].claims)]
    return earlier[-1] if earlier else None


def _segment_key(seg) -> object:
    return (Phase.TRANSPORT, seg.leg or "place") if seg.phase == Phase.TRANSPORT else seg.phase


def compatibility(timeline: PhaseTimeline, coverage: Sequence[Coverage]) -> np.ndarray:
    """c_j(t): how well each sample fits each primitive by its phase, shape (n, m).

    A sample of a pick-and-place's phase fits the primitives of that pick-and-place that
    claim it (1), fits all of them ``NEUTRAL`` when none claims it, and fits primitives with
    unknown verbs ``NEUTRAL``. A retreat fits the primitive that released
    (``RETREAT_OF_PLACE``) and the first primitive after it (1). Inside a transition zone a
    sample fits whatever either neighbouring phase fits.
    """
    m = len(coverage)
    segs = timeline.segments
    per_seg = np.full((len(segs), m), LOW)
    cycles = [c.cycle for c in coverage]
    last_cycle = max(cycles) if cycles else 0
    for k, seg in enumerate(segs):
        key = _segment_key(seg)
        if seg.phase == Phase.RETREAT:
            placer = [j for j, c in enumerate(coverage) if c.cycle == seg.cycle and c.kind == VerbKind.PLACE]
            after = [j for j, c in enumerate(coverage) if c.cycle == seg.cycle + 1]
            trailing = [j for j, c in enumerate(coverage) if c.cycle > seg.cycle] if seg.cycle >= last_cycle else []
            mine = [j for j, c in enumerate(coverage) if c.cycle == seg.cycle and j > (placer[-1] if placer else -1)]
            for j in placer:
                per_seg[k, j] = RETREAT_OF_PLACE
            for j in (after[:1] or mine or trailing):
                per_seg[k, j] = 1.0
            for j in range(m):
                if coverage[j].kind == VerbKind.UNKNOWN and coverage[j].cycle in (seg.cycle, seg.cycle + 1):
                    per_seg[k, j] = max(per_seg[k, j], NEUTRAL)
            continue
        cycle = min(seg.cycle, last_cycle)
        members = [j for j in range(m) if cycles[j] == cycle]
        claimed = [j for j in members if key in coverage[j].claims]
        heir = None if claimed else _heir(key, members, coverage)
        for j in members:
            if claimed:
                per_seg[k, j] = 1.0 if j in claimed else NEUTRAL if coverage[j].kind == VerbKind.UNKNOWN else LOW
            else:
                per_seg[k, j] = 1.0 if j == heir else NEUTRAL
    labels = timeline.labels()
    comp = per_seg[labels]
    for c in timeline.changes:
        lo, hi = c.span  # the zone, widened to the change's other plausible instants (its options)
        if hi <= lo:
            continue
        a = int(labels[max(c.index - 1, 0)])
        b = int(labels[min(c.index, timeline.n - 1)])
        # either side fits; the change's own instant is preferred by a hair, so the optimum is unique
        comp[lo:c.index + 1] = np.maximum(per_seg[a], per_seg[b] - ZONE_PREFERENCE)[None, :]
        comp[c.index + 1:hi + 1] = np.maximum(per_seg[b], per_seg[a] - ZONE_PREFERENCE)[None, :]
    return comp
