"""Prior evidence from a subtask learned before (issue 20; Table 3-1, line 1, the second source of key events).

When a new task contains a subtask the robot learned in another task — the same subtask reused, or
one of the same kind re-anchored on another object ("pick up spoon" where "pick up knife" was
learned) — the old demonstration says how that subtask went: which key events (hand actions) it
had and where they fell inside its primitive subtasks, how long each primitive took and how many
episodes each one needed. The learner uses the key events and durations as *votes* for the partition
of the new demonstration, never as a boundary of its own (the episode counts are kept for reports and
do not vote):

* the key events of the new demonstration that the reused subtask's hand actions match anchor it
  (the i-th introduced hand action of the task is the i-th one shown, as in the coarse
  hypotheses of ``optimizers.hand_action_anchors``);
* from each anchor, the old durations (scaled by the new demonstration's pace between two anchors
  when the subtask has two) predict where the subtask's primitive boundaries lie, and where the
  subtask itself begins and ends (approach 2: the reused subtask's key events partition the
  demonstration);
* a predicted boundary supports the candidate boundary (an episode end) nearest to it within a
  window, with a Φ weight (eq. 3-11) below a vocal cue's: it decides between readings the new
  demonstration leaves equal (a missing cue, two pauses either of which could open a phase), but a
  cue, a hand action or a clear motion in the new demonstration outweighs it.

Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

HAND_KINDS = ("close", "open")
SKILL_KINDS = {"close hand": "close", "open hand": "open", "close": "close", "open": "open"}


@dataclass(frozen=True)
class PriorKeyEvent:
    """A hand action of the old demonstration: ``kind`` "close"/"open" in the subtask's primitive
    ``primitive`` (0-based inside the subtask), ``offset_s`` after that primitive began."""

    kind: str
    primitive: int
    offset_s: float


@dataclass(frozen=True)
class SubtaskPrior:
    """What an earlier demonstration showed of one subtask, for the primitives ``primitives`` of the
    new task (in order; the old subtask's primitives in the same order, whatever their names now).

    durations_s[k]  seconds the old demonstration gave to primitive k of the subtask
    episodes[k]     episodes the old learning assigned to primitive k
    key_events      the old hand actions, each placed in its primitive (``PriorKeyEvent``)
    source          where it came from, for reports (e.g. "pick up knife in lay out knife")
    """

    primitives: tuple[str, ...]
    durations_s: tuple[float, ...]
    episodes: tuple[int, ...]
    key_events: tuple[PriorKeyEvent, ...]
    source: str = ""

    def to_json(self) -> dict:
        return {"durations_s": list(self.durations_s), "episodes": list(self.episodes),
                "key_events": [{"kind": e.kind, "primitive": e.primitive, "offset_s": e.offset_s}
                               for e in self.key_events], "source": self.source}

    def on(self, primitives: Sequence[str]) -> "SubtaskPrior":
        """The same evidence for the new task's ``primitives`` (as many as the old subtask had)."""
        if len(primitives) != len(self.durations_s):
            raise ValueError("a prior needs one primitive of the new task per primitive of the old subtask")
        return SubtaskPrior(tuple(primitives), self.durations_s, self.episodes, self.key_events, self.source)


def prior_from_json(data: dict, primitives: Sequence[str]) -> SubtaskPrior:
    """``SubtaskPrior.to_json`` read back onto the new task's ``primitives``."""
    events = tuple(PriorKeyEvent(str(e["kind"]), int(e["primitive"]), float(e["offset_s"]))
                   for e in data.get("key_events", []))
    return SubtaskPrior(tuple(primitives), tuple(float(d) for d in data["durations_s"]),
                        tuple(int(k) for k in data.get("episodes", [])), events, str(data.get("source", "")))


def prior_from_learning(record: dict, primitives: Sequence[str], source: str = "") -> SubtaskPrior | None:
    """The prior of the subtask made of ``primitives`` (names in the old task, in order) from the old
    task's `teachbot-learning/1` record (its assignment, episodes and primitive skills); None when
    the record does not hold those primitives as one run."""
    spans = [(str(a["primitive"]), float(a["start"]), float(a["end"])) for a in record.get("assignment", [])]
    names = [s[0] for s in spans]
    wanted = list(primitives)
    first = next((k for k in range(len(names) - len(wanted) + 1) if names[k:k + len(wanted)] == wanted), None)
    if first is None or not wanted:
        return None
    mine = spans[first:first + len(wanted)]
    durations = tuple(max(0.0, b - a) for _, a, b in mine)
    episodes = []
    for _, a, b in mine:
        episodes.append(sum(1 for e in record.get("episodes", [])
                            if a - 1e-6 <= 0.5 * (float(e["start"]) + float(e["end"])) <= b + 1e-6))
    events = []
    for s in record.get("primitive_skills", []):
        kind = SKILL_KINDS.get(str(s.get("skill")))
        t = float(s.get("t", np.nan))
        if kind is None:
            continue
        for k, (_, a, b) in enumerate(mine):
            if a - 1e-6 < t <= b + 1e-6:
                events.append(PriorKeyEvent(kind, k, t - a))
                break
    return SubtaskPrior(tuple(wanted), durations, tuple(episodes), tuple(events), source)


def _anchors(prior: SubtaskPrior, first: int, required: Sequence[Sequence[str]],
             shown: Sequence[tuple[str, float]]) -> list[tuple[PriorKeyEvent, float]]:
    """(old key event, its time in the new demonstration) pairs: the task's introduced hand actions in
    order are paired with the hand actions shown in order; only when they are as many and of the same
    kinds (otherwise the new demonstration is not read in the old one's terms at all)."""
    introduced = [(j, h) for j, hands in enumerate(required) for h in hands if h in HAND_KINDS]
    if len(introduced) != len(shown) or any(h != k for (_, h), (k, _) in zip(introduced, shown)):
        return []
    out = []
    for e in prior.key_events:
        j = first + e.primitive
        ordinal = sum(1 for pe in prior.key_events if pe.primitive == e.primitive and pe.kind == e.kind
                      and pe.offset_s < e.offset_s)
        mine = [n for n, (jj, h) in enumerate(introduced) if jj == j and h == e.kind]
        if ordinal < len(mine):
            out.append((e, shown[mine[ordinal]][1]))
    return out


def predicted_boundaries(prior: SubtaskPrior, names: Sequence[str], required: Sequence[Sequence[str]],
                         shown: Sequence[tuple[str, float]]) -> list[float]:
    """Where the old subtask's timing puts its boundaries in the new demonstration (s): its start, the
    ends of its primitives (the last one: its end), each from the nearest anchoring key event; the
    demonstration's own start and end are left out.

    ``names``/``required``: the new task's primitives and their introduced hand actions;
    ``shown``: the hand actions of the new demonstration, (kind, t) in time order."""
    wanted = list(prior.primitives)
    first = next((k for k in range(len(names) - len(wanted) + 1) if list(names[k:k + len(wanted)]) == wanted), None)
    if first is None:
        return []
    anchors = _anchors(prior, first, required, shown)
    if not anchors:
        return []
    d = np.asarray(prior.durations_s, dtype=float)
    edges = np.concatenate([[0.0], np.cumsum(d)])  # old subtask time of each boundary, from its start
    old_at = [edges[e.primitive] + e.offset_s for e, _ in anchors]
    scale = 1.0
    if len(anchors) >= 2 and old_at[-1] - old_at[0] > 1e-3:
        scale = float(np.clip((anchors[-1][1] - anchors[0][1]) / (old_at[-1] - old_at[0]), 0.5, 2.0))
    out = []
    for q, b in enumerate(edges):
        if (q == 0 and first == 0) or (q == len(edges) - 1 and first + len(wanted) == len(names)):
            continue  # the demonstration's own start or end: no boundary to vote for
        k = int(np.argmin([abs(b - o) for o in old_at]))
        out.append(float(anchors[k][1] + scale * (b - old_at[k])))
    return out


def prior_support(priors: Sequence[SubtaskPrior], names: Sequence[str], required: Sequence[Sequence[str]],
                  shown: Sequence[tuple[str, float]], boundary_t: np.ndarray, window_s: float,
                  weight: float) -> np.ndarray:
    """Φ weight (eq. 3-11) per candidate boundary ``boundary_t`` (the ends of all episodes but the
    last, shape (n-1,)): ``weight`` on the candidate nearest each predicted boundary within
    ``window_s``; demonstration ends predicted by a prior are no candidates and support nothing."""
    b = np.asarray(boundary_t, dtype=float)
    out = np.zeros(len(b))
    if not len(b):
        return out
    for prior in priors:
        for tau in predicted_boundaries(prior, names, required, shown):
            gap = np.abs(b - tau)
            k = int(np.argmin(gap))
            if gap[k] <= window_s:
                out[k] = max(out[k], weight)
    return out
