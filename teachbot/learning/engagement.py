"""Which object was engaged when (§3.3.2, last paragraph) and name inference from the assignment."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teachbot.learning.demonstration import Demonstration
from teachbot.learning.episodes import Episode, KeyEvent
from teachbot.learning.task import PrimitiveSubtask


@dataclass(frozen=True)
class Engagement:
    """An object engaged at a key event: grasped ("close"), placed onto ("open") or poured into ("pour")."""

    index: int  # sample
    t: float
    kind: str
    object_index: int | None  # into demo.objects; None when nothing was near
    held_index: int | None = None  # the object in the hand at a placement or pour


def find_engagements(demo: Demonstration, positions: np.ndarray, events: list[KeyEvent],
                     grasp_radius: float, target_radius: float | None = None) -> list[Engagement]:
    """Locate the engaged object at each key event by proximity.

    A grasp engages the object nearest the hand (within ``grasp_radius``). A
    placement or a pour engages the target: the nearest object in the horizontal
    plane, other than the one held, that lies below the hand (within
    ``target_radius``, default twice the grasp radius).
    """
    target_radius = 2 * grasp_radius if target_radius is None else target_radius
    objs = np.array([o.position for o in demo.objects]) if demo.objects else np.zeros((0, 3))
    out: list[Engagement] = []
    held: int | None = None
    for ev in events:
        p = positions[ev.index]
        if ev.kind == "close":
            pick = None
            if len(objs):
                d = np.linalg.norm(objs - p, axis=1)
                k = int(np.argmin(d))
                pick = k if d[k] <= grasp_radius else None
            held = pick
            out.append(Engagement(ev.index, float(demo.t[ev.index]), "close", pick))
            continue
        target = None
        if len(objs):
            d = np.linalg.norm(objs[:, :2] - p[:2], axis=1)
            d[objs[:, 2] > p[2] + 0.02] = np.inf
            if held is not None:
                d[held] = np.inf
            k = int(np.argmin(d))
            target = k if d[k] <= target_radius else None
        out.append(Engagement(ev.index, float(demo.t[ev.index]), ev.kind, target, held))
        if ev.kind == "open":
            held = None
    return out


def engagement_episode(engagement: Engagement, episodes: list[Episode]) -> int:
    """Index of the episode holding the engagement.

    A grasp or a release on a boundary ends that episode; a pour command starts one.
    """
    for i, e in enumerate(episodes):
        if engagement.kind == "pour":
            if e.start <= engagement.index < e.end:
                return i
        elif e.start < engagement.index <= e.end:
            return i
    return len(episodes) - 1 if engagement.kind == "pour" and episodes else 0


def object_name_slot(engagement: Engagement, primitive: PrimitiveSubtask) -> str | None:
    """The name the primitive's slots give to the engaged object.

    A grasped object is the subtask's object; a target is its target (or its
    object when the name has no target, e.g. "approach cup").
    """
    s = primitive.slots
    if engagement.kind == "close":
        return s.object or s.target
    return s.target or s.object


@dataclass(frozen=True)
class EngagedObject:
    name: str | None
    engaged_at: float
    name_inferred: bool
    object_index: int | None
    kind: str


def infer_object_names(demo: Demonstration, engagements: list[Engagement], episodes: list[Episode],
                       assignment: list[int], primitives: list[PrimitiveSubtask]) -> list[EngagedObject]:
    """Name each engaged object; unnamed ones take the name from their assigned subtask."""
    out = []
    for g in engagements:
        name = demo.objects[g.object_index].name if g.object_index is not None else None
        inferred = False
        if name is None:
            ep = engagement_episode(g, episodes)
            guess = object_name_slot(g, primitives[assignment[ep]]) if assignment else None
            if guess:
                name, inferred = guess, True
        out.append(EngagedObject(name, g.t, inferred, g.object_index, g.kind))
    return out
