"""P(S_j | E_i): how well an episode matches a primitive subtask (§3.3.2, factors 1–4).

The relation between words and motion is data: ``MOTION_TABLE`` maps a verb or a
direction preposition to the motion features and events it leads one to expect.
A new verb is a new row; the scoring code does not change.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Mapping, Sequence

import numpy as np

from teachbot.learning.episodes import Episode
from teachbot.learning.task import PrimitiveSubtask


@dataclass(frozen=True)
class MotionExpectation:
    """What a word predicts about an episode of its subtask.

    direction  world unit vector the motion mostly follows, or None
    closer_to  "object" or "target": the hand ends much closer to that slot's object
    events     key events ("close", "open", "pour") one of the subtask's episodes shows
    holding    True/False: the hand holds something / is empty; "if_object": holding
               when the name has an object slot; None: no expectation
    scale      "fine" (short, slow adjustment), "gross" (large transfer) or None
    not_rising the hand does not go up (it may travel level, then descend)
    """

    direction: tuple[float, float, float] | None = None
    not_rising: bool = False
    closer_to: str | None = None
    events: tuple[str, ...] = ()
    holding: bool | str | None = None
    scale: str | None = None

    def merged(self, other: "MotionExpectation") -> "MotionExpectation":
        """``other`` (a preposition) refines this one (a verb) where it says something."""
        return replace(
            self,
            direction=other.direction if other.direction is not None else self.direction,
            not_rising=other.not_rising or self.not_rising,
            closer_to=other.closer_to or self.closer_to,
            events=tuple(dict.fromkeys(self.events + other.events)),
            holding=other.holding if other.holding is not None else self.holding,
            scale=other.scale or self.scale,
        )


UP = (0.0, 0.0, 1.0)
DOWN = (0.0, 0.0, -1.0)

#: verbs and direction prepositions → expected motion features and events
MOTION_TABLE: Mapping[str, MotionExpectation] = {
    # verbs
    "approach": MotionExpectation(closer_to="object", holding=False, scale="gross"),
    "reach": MotionExpectation(closer_to="object", holding=False, scale="gross"),
    "go": MotionExpectation(closer_to="target"),
    "grasp": MotionExpectation(closer_to="object", events=("close",), holding=False, scale="fine"),
    "grab": MotionExpectation(closer_to="object", events=("close",), holding=False, scale="fine"),
    "grip": MotionExpectation(closer_to="object", events=("close",), holding=False, scale="fine"),
    "hold": MotionExpectation(events=("close",), holding=False, scale="fine"),
    "pick": MotionExpectation(closer_to="object", events=("close",), holding=False),
    "pick up": MotionExpectation(closer_to="object", events=("close",), holding=False),
    "take": MotionExpectation(closer_to="object", events=("close",), holding=False),
    "lift": MotionExpectation(direction=UP, holding=True),
    "raise": MotionExpectation(direction=UP, holding=True),
    "retreat": MotionExpectation(direction=UP),
    "lower": MotionExpectation(direction=DOWN, holding=True),
    "move": MotionExpectation(holding="if_object", scale="gross"),
    "carry": MotionExpectation(holding=True, scale="gross"),
    "bring": MotionExpectation(closer_to="target", holding=True, scale="gross"),
    "transport": MotionExpectation(closer_to="target", holding=True, scale="gross"),
    "place": MotionExpectation(closer_to="target", events=("open",), holding=True),
    "put": MotionExpectation(closer_to="target", events=("open",), holding=True),
    "put down": MotionExpectation(direction=DOWN, events=("open",), holding=True),
    "set": MotionExpectation(closer_to="target", events=("open",), holding=True),
    "drop": MotionExpectation(events=("open",), holding=True),
    "release": MotionExpectation(events=("open",), holding=True, scale="fine"),
    "lay": MotionExpectation(closer_to="target", events=("open",), holding=True),
    "lay out": MotionExpectation(events=("close", "open")),
    "pour": MotionExpectation(closer_to="target", events=("pour",), holding=True),
    # direction prepositions
    "up": MotionExpectation(direction=UP),
    "down": MotionExpectation(direction=DOWN),
    "down to": MotionExpectation(not_rising=True, closer_to="target"),
    "to": MotionExpectation(closer_to="target"),
    "towards": MotionExpectation(closer_to="target"),
    "toward": MotionExpectation(closer_to="target"),
    "onto": MotionExpectation(closer_to="target"),
    "on": MotionExpectation(closer_to="target"),
    "into": MotionExpectation(closer_to="target"),
    "in": MotionExpectation(closer_to="target"),
    "over": MotionExpectation(closer_to="target"),
    "above": MotionExpectation(closer_to="target"),
    "from": MotionExpectation(),
    "away from": MotionExpectation(),
}

HAND_EVENTS = ("close", "open")


def expectation_for(primitive: PrimitiveSubtask,
                    table: Mapping[str, MotionExpectation] = MOTION_TABLE) -> MotionExpectation:
    """Merge the verb's row with the preposition's row (unknown words expect nothing)."""
    s = primitive.slots
    verb = (s.action or "").lower().strip()
    base = table.get(verb)
    if base is None and verb:
        base = table.get(verb.split()[0], MotionExpectation())
    base = base or MotionExpectation()
    prep = (s.dir_prep or "").lower().strip()
    if prep:
        base = base.merged(table.get(prep, MotionExpectation()))
    if base.holding == "if_object":
        base = replace(base, holding=bool(s.object))
    return base


def _slot_named(primitive: PrimitiveSubtask, which: str | None) -> str | None:
    s = primitive.slots
    return s.target if which == "target" else s.object if which == "object" else None


def task_expectations(primitives: Sequence[PrimitiveSubtask],
                      table: Mapping[str, MotionExpectation] = MOTION_TABLE) -> list[MotionExpectation]:
    """Each subtask's expectation, refined by its neighbour in the task (§3.3.3.1).

    A subtask with a hand action that follows a subtask without one bringing the hand
    closer to the same object ("approach knife" → "grasp knife", "move knife down to
    placemat" → "place knife onto placemat") is left with the critical episode only:
    the docking motion from the docking pose to the engagement, slow and short
    (scale "fine"). When the predecessor heads elsewhere ("move bottle to cup" →
    "place bottle onto table") the subtask keeps its own expectation.
    """
    out = [expectation_for(p, table) for p in primitives]
    for j in range(1, len(primitives)):
        prev, cur = primitives[j - 1], primitives[j]
        if not cur.hand_actions or prev.hand_actions or out[j].scale is not None:
            continue
        engaged = cur.slots.object if "close" in cur.hand_actions else (cur.slots.target or cur.slots.object)
        if engaged and _slot_named(prev, out[j - 1].closer_to) == engaged:
            out[j] = replace(out[j], scale="fine")
    return out


@dataclass(frozen=True)
class EpisodeScene:
    """Context for scoring: positions of named objects, mean episode length, hand positions."""

    object_positions: Mapping[str, np.ndarray]
    mean_path_length: float
    hand_positions: np.ndarray  # filtered positions of the demonstration
    gripper_length: float = 0.07  # √η: converts a rotation angle to a distance
    mean_speed: float = 0.0  # V̄ of the demonstration, m/s


FLOOR = 0.1


def _blend(score: float, weight: float) -> float:
    """Pull a score toward the uninformative ½ when the episode moved too little to tell."""
    return 0.5 + weight * (score - 0.5)


def match_probability(ep: Episode, primitive: PrimitiveSubtask, expectation: MotionExpectation,
                      scene: EpisodeScene, engaged_names: tuple[str | None, ...]) -> float:
    """P(S_j | E_i) = Πr / (1 + Πr) of the factor likelihood ratios (see ``match_log_odds``)."""
    odds = float(np.exp(match_log_odds(ep, primitive, expectation, scene, engaged_names)))
    return odds / (1.0 + odds)


def match_log_odds(ep: Episode, primitive: PrimitiveSubtask, expectation: MotionExpectation,
                   scene: EpisodeScene, engaged_names: tuple[str | None, ...]) -> float:
    """ln of the odds of P(S_j | E_i), combining the factor scores as independent evidence.

    Each factor gives a score f ∈ [0, 1] where ½ says nothing; it contributes the
    likelihood ratio r = 2 max(f, FLOOR), and P = Πr / (1 + Πr) (prior odds 1).
    (1) motion vs verb and preposition: share of the path along ``direction``;
        share of the path spent closing in on the object/target (½ + share,
        so moving away is evidence against); not rising;
        holding state; fine (slow) or gross (fast): the episode's peak speed √MSV
        against 2V̄ (V̄ the demonstration's mean speed), r²/(1 + r²).
        Motion scores of an episode that hardly moved drift to ½;
    (2) salient events vs the verb: expected and present 1; a hand action that
        neither the verb nor the teacher expects 0;
    (3) engaged objects named by the subtask 1, other named objects 0;
    (4) hand actions: observed ones all introduced for the subtask 1, an observed
        hand action not introduced 0.
    Expected events that do not happen in this episode say nothing: they may
    happen in another episode of the same subtask (Ψ of eq. 3-10 checks that).
    """
    scores: list[float] = []
    moved = ep.path_length / (ep.path_length + 0.25 * scene.mean_path_length) if scene.mean_path_length > 0 else 1.0
    path = max(ep.path_length, 1e-9)
    if expectation.direction is not None:
        along = float(np.dot(ep.displacement, expectation.direction)) / path
        scores.append(_blend(float(np.clip(along, 0.0, 1.0)), moved))
    if expectation.not_rising:
        scores.append(_blend(1.0 - float(np.clip(ep.displacement[2] / path, 0.0, 1.0)), moved))
    if expectation.closer_to:
        name = primitive.slots.target if expectation.closer_to == "target" else primitive.slots.object
        where = scene.object_positions.get(name) if name else None
        if where is not None:
            d0 = float(np.linalg.norm(scene.hand_positions[ep.start] - where))
            d1 = float(np.linalg.norm(scene.hand_positions[ep.end] - where))
            closing = float(np.clip((d0 - d1) / path, -1.0, 1.0))
            scores.append(_blend(float(np.clip(0.5 + closing, 0.0, 1.0)), moved))
    if expectation.holding is not None:
        scores.append(ep.holding if expectation.holding else 1.0 - ep.holding)
    if expectation.scale is not None and scene.mean_speed > 0 and ep.duration > 0:
        # a gross movement reaches well beyond the demonstration's mean speed somewhere; a
        # docking adjustment never does (its pauses do not count against it)
        if ep.peak_speed > 0:
            ratio = ep.peak_speed / (2.0 * scene.mean_speed)
        else:
            extent = ep.path_length + scene.gripper_length * ep.rotation_angle  # turning counts as moving
            ratio = (extent / ep.duration) / (0.5 * scene.mean_speed)
        gross = ratio * ratio / (1.0 + ratio * ratio)
        scores.append(gross if expectation.scale == "gross" else 1.0 - gross)
    happened = set(ep.events)
    expected = set(expectation.events) | set(primitive.hand_actions)
    if happened & set(HAND_EVENTS) - expected:
        scores.append(0.0)
    elif happened & set(expectation.events):
        scores.append(1.0)
    names = set(primitive.slots.object_names())
    known = [n for n in engaged_names if n]
    if known:
        scores.append(1.0 if all(n in names for n in known) else 0.0)
    hands_seen = [e for e in ep.events if e in HAND_EVENTS]
    if hands_seen:
        scores.append(0.0 if any(h not in primitive.hand_actions for h in hands_seen) else 1.0)
    return float(np.sum(np.log([2.0 * max(f, FLOOR) for f in scores]))) if scores else 0.0


#: β of ``phase_log_odds``: a whole episode in a phase its primitive covers has odds e^β
PHASE_EVIDENCE = 3.0


def phase_log_odds(ep: Episode, primitive: PrimitiveSubtask, fit: float,
                   engaged_names: tuple[str | None, ...]) -> float:
    """ln odds of P(S_j | E_i) when the contract tells which phases S_j covers (``coverage``).

    Factor (1) of §3.3.2 becomes the phase fit f ∈ [0, 1] — the mean over the episode's
    samples of c_j(t) (``coverage.compatibility``) — contributing β (2f − 1), so a covered
    episode has odds e^β, a foreign one e^−β; factors (2)–(4) are those of
    ``match_log_odds``: hand actions the subtask was not introduced with and engaged
    objects it does not name count against it.
    """
    score = PHASE_EVIDENCE * (2.0 * float(np.clip(fit, 0.0, 1.0)) - 1.0)
    factors: list[float] = []
    hands_seen = [e for e in ep.events if e in HAND_EVENTS]
    if hands_seen:
        factors.append(0.0 if any(h not in primitive.hand_actions for h in hands_seen) else 1.0)
    names = set(primitive.slots.object_names())
    known = [n for n in engaged_names if n]
    if known:
        factors.append(1.0 if all(n in names for n in known) else 0.0)
    if factors:
        score += float(np.sum(np.log([2.0 * max(f, FLOOR) for f in factors])))
    return score
