"""Second pass of the segmentation: the assignment's evidence chooses among candidate points.

Eq. 3-5 keeps a candidate instant only when the total vote there exceeds δ_T, and
the votes of the weak MSV signal rarely do so far from a gripper change or a cue.
A transition between two motion subtasks ("approach" | "grasp", "move up" |
"move down to") is then often missed, and the optimal assignment (eq. 3-8a) can
only put the boundary at the nearest surviving point. §3.3.1.1 names the remedy
(lower δ_T, at the cost of false points) and §3.3.2 applies it globally on failure.

This pass applies the same remedy locally, once the subtask of every episode is
known: each subtask boundary that is not a key event may move to any candidate
instant of the non-key signals (MSV minima, vocal cues) between the neighbouring
key events, outside the docking and pour regions of eq. 3-5. The chosen
boundaries maximise Σ_j ln O(S_j | span_j), the log odds of the match (§3.3.2,
factors 1–4) of each subtask with the whole span given to it — the evidence the verbs
and prepositions provide about where one subtask ends and the next begins (log odds,
not ln P, because P saturates near 1 and would hide that evidence). The motion after
the last hand action (the hand withdrawing) is not scored. Boundaries at key events
(gripper changes, the pour command) never move, nor do the key events change
subtask, so Ω, Ψ and H of eq. 3-8 are unchanged. The problem is a chain over the
ordered boundaries, solved exactly by dynamic programming.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from teachbot.learning.episodes import Episode, KeyEvent, build_episodes
from teachbot.learning.matching import EpisodeScene, MotionExpectation, match_log_odds
from teachbot.learning.segmentation import Votes
from teachbot.learning.task import PrimitiveSubtask


@dataclass(frozen=True)
class Refinement:
    """Subtask boundaries (sample indices, one per pair of neighbouring subtasks) before and after."""

    before: tuple[int, ...]
    after: tuple[int, ...]
    log_match_before: float
    log_match_after: float

    @property
    def moved(self) -> list[tuple[int, int]]:
        return [(a, b) for a, b in zip(self.before, self.after) if a != b]


def span_boundaries(episodes: Sequence[Episode], assignment: Sequence[int], m: int) -> list[int] | None:
    """The sample index where each subtask ends (all but the last), or None when one is empty."""
    ends: list[int | None] = [None] * m
    for e, j in zip(episodes, assignment):
        ends[j] = e.end
    if any(x is None for x in ends):
        return None
    return [int(x) for x in ends[:-1]]


def episode_between(votes: Votes, a: int, b: int, events: list[KeyEvent]) -> Episode:
    """The episode from sample ``a`` to sample ``b``, with its motion features."""
    last = len(votes.total) - 1
    eps = build_episodes(votes, [x for x in (a, b) if 0 < x < last], events)
    return next(e for e in eps if e.start == a)


class _SpanScorer:
    """ln O(S_j | span), the log odds of the match, for arbitrary spans, cached."""

    def __init__(self, votes: Votes, events: list[KeyEvent], prims: Sequence[PrimitiveSubtask],
                 expectations: Sequence[MotionExpectation], scene: EpisodeScene,
                 engaged: Sequence[tuple[int, str | None]]) -> None:
        self.votes, self.events, self.prims = votes, events, prims
        self.expectations, self.scene, self.engaged = expectations, scene, engaged
        self.cache: dict[tuple[int, int, int], float] = {}

    def __call__(self, j: int, a: int, b: int) -> float:
        key = (j, a, b)
        if key not in self.cache:
            ep = episode_between(self.votes, a, b, self.events)
            names = tuple(nm for idx, nm in self.engaged if a < idx <= b or (a == 0 and idx == 0))
            self.cache[key] = match_log_odds(ep, self.prims[j], self.expectations[j], self.scene, names)
        return self.cache[key]


def refine_boundaries(votes: Votes, events: list[KeyEvent], episodes: Sequence[Episode],
                      assignment: Sequence[int], prims: Sequence[PrimitiveSubtask],
                      expectations: Sequence[MotionExpectation], scene: EpisodeScene,
                      engaged: Sequence[tuple[int, str | None]], candidates: Sequence[int]) -> Refinement | None:
    """Move the free subtask boundaries to the candidates that best explain every subtask.

    ``engaged`` lists (sample, object name) of the engagements; ``candidates`` are the
    admissible instants (sample indices). Returns None when some subtask has no episode.
    """
    m = len(prims)
    bounds = span_boundaries(episodes, assignment, m)
    if bounds is None or m < 2:
        return None
    last = len(votes.total) - 1
    key_close = sorted(e.index for e in events if e.kind != "pour")
    key_pour = sorted(e.index for e in events if e.kind == "pour")
    fixed = set(key_close) | set(key_pour)
    cand = np.array(sorted(set(int(c) for c in candidates if 0 < c < last)), dtype=int)
    scorer = _SpanScorer(votes, events, prims, expectations, scene, engaged)
    options: list[list[int]] = []
    full = [0] + bounds + [last]
    for j, b in enumerate(bounds):
        if b in fixed:
            options.append([b])
            continue
        # the key events of subtasks j and j+1 must stay in them
        lo, hi = full[j], full[j + 2]
        own = [e for e in key_close if lo < e <= b] + [e for e in key_pour if lo <= e < b]
        nxt = [e for e in key_close if b < e <= hi] + [e for e in key_pour if b <= e < hi]
        left = max(own) if own else lo
        right = min(nxt) if nxt else hi
        # between the neighbouring fixed boundaries, or the key events themselves
        prev_fixed = max([x for x in full[:j + 1] if x in fixed or x == 0] or [0])
        next_fixed = min([x for x in full[j + 2:] if x in fixed or x == last] or [last])
        left = max(left, prev_fixed)
        right = min(right, next_fixed)
        inside = set(cand[(cand > left) & (cand < right)].tolist()) | {b}
        if left in key_close and left > lo:
            inside.add(left)  # the subtask may end with its hand action
        options.append(sorted(inside))
    # the motion after the last hand action (the hand withdrawing) is no part of what the
    # last subtask's words describe; it stays in that subtask but is not scored
    after_last = [e for e in key_close if e > full[-2]]
    tail = max(after_last) if after_last else last
    # chain dynamic program: state = choice for boundary j; subtask j spans (choice j-1, choice j).
    # A boundary left where the assignment put it earns a negligible bonus, so ties keep it.
    keep = 1e-9

    def stay(j: int, x: int) -> float:
        return keep if x == bounds[j] else 0.0

    layer: dict[int, tuple[float, list[int]]] = {x: (scorer(0, 0, x) + stay(0, x), [x]) for x in options[0]}
    for j in range(1, m - 1):
        new: dict[int, tuple[float, list[int]]] = {}
        for x in options[j]:
            top = None
            for a, (s, path) in layer.items():
                if a < x:
                    v = s + scorer(j, a, x) + stay(j, x)
                    if top is None or v > top[0]:
                        top = (v, path + [x])
            if top is not None:
                new[x] = top
        layer = new
        if not layer:
            return None
    final = max(((s + scorer(m - 1, a, tail), path) for a, (s, path) in layer.items()), key=lambda r: r[0])
    before = sum(scorer(j, a, b) for j, (a, b) in enumerate(zip([0] + bounds, bounds + [tail])))
    after = sum(scorer(j, a, b) for j, (a, b) in enumerate(zip([0] + final[1], final[1] + [tail])))
    return Refinement(tuple(bounds), tuple(final[1]), before, after)
