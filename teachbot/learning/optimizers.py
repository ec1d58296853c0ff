"""Optimal episode-to-subtask assignment χ* = argmax J(χ) (eq. 3-8a), three ways.

* ``brute_force``: every assignment obeying the order constraint (small cases, for tests);
* ``coarse_to_fine``: the reference's search of Table 3-1 — hypotheses anchor
  episodes with hand actions to the subtasks they were introduced for, groups
  overlapping by one subtask are solved by brute force and joined;
* ``dynamic_program``: the exact optimum over the same J in O(m n²).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from math import comb
from typing import Sequence

import numpy as np

from teachbot.learning.objective import HAND_EVENTS, AssignmentProblem, JTerms, evaluate


@dataclass(frozen=True)
class AssignmentResult:
    assignment: tuple[int, ...]  # primitive index of each episode
    terms: JTerms
    method: str
    hypotheses: int = 1

    @property
    def score(self) -> float:
        return self.terms.total


class SearchTooLarge(Exception):
    """A brute-force group would need more evaluations than allowed."""


def brute_force(problem: AssignmentProblem, limit: int = 2_000_000) -> AssignmentResult:
    """Evaluate J on every non-decreasing assignment (eq. 3-8a by enumeration)."""
    n, m = problem.n_episodes, problem.n_primitives
    if comb(n + m - 1, n) > limit:
        raise SearchTooLarge(f"{comb(n + m - 1, n)} assignments")
    best = None
    for a in itertools.combinations_with_replacement(range(m), n):
        t = evaluate(problem, a)
        if best is None or t.total > best[1].total + 1e-12:
            best = (a, t)
    return AssignmentResult(tuple(best[0]), best[1], "brute force")


def dynamic_program(problem: AssignmentProblem) -> AssignmentResult:
    """Exact maximum of J by dynamic programming over (subtask j, episodes covered L).

    Every term of J decomposes over the contiguous runs of episodes given to each
    subtask (eq. 3-8a makes them runs): the match and H sums over a run, Ψ from the
    hand-action counts of the run, Φ at the run's end; Ω needs only one extra bit
    of state ("some subtask was left empty"). Prefix sums give each run in O(1),
    so the program costs O(m n²) additions (vectorised over the run start).
    """
    n, m = problem.n_episodes, problem.n_primitives
    k1, k2, k3, k4 = problem.kappa
    neg = -np.inf
    close = np.concatenate([[0], np.cumsum([h.count("close") for h in problem.hands])])
    opened = np.concatenate([[0], np.cumsum([h.count("open") for h in problem.hands])])
    bonus = np.zeros(n + 1)
    bonus[1:n] = k3 * np.asarray(problem.cue_after[: n - 1], dtype=float)
    lo = np.arange(n + 1)[:, None]
    hi = np.arange(n + 1)[None, :]
    valid = lo < hi
    f0 = np.full(n + 1, neg)
    f0[0] = 0.0
    f1 = np.full(n + 1, neg)
    back = []  # per primitive: (arg0, src0, arg1, src1)
    for j in range(m):
        cj = np.concatenate([[0.0], np.cumsum(problem.joint[:, j])])
        hj = np.concatenate([[0.0], np.cumsum(problem.named[:, j])])
        req = problem.required[j]
        seg = (cj[hi] - cj[lo]) + k4 * (hj[hi] - hj[lo]) + bonus[hi]
        if req:
            short = (req.count("close") > close[hi] - close[lo]) | (req.count("open") > opened[hi] - opened[lo])
            seg = seg - k2 * short
        seg = np.where(valid, seg, neg)
        empty_cost = k2 if req else 0.0
        t0 = f0[:, None] + seg
        t1 = f1[:, None] + seg
        arg0 = np.argmax(t0, axis=0)
        arg1 = np.argmax(t1, axis=0)
        n0 = t0[arg0, np.arange(n + 1)]
        r1 = t1[arg1, np.arange(n + 1)]
        e0 = f0 - empty_cost
        e1 = f1 - empty_cost
        new1 = np.maximum(r1, np.maximum(e0, e1))
        src1 = np.where(r1 >= np.maximum(e0, e1), 0, np.where(e0 >= e1, 1, 2))
        back.append((arg0, arg1, src1))
        f0, f1 = n0, new1
    use_flag = (f1[n] - k1) > f0[n]
    # backtrack
    a = [0] * n
    L, flag = n, int(use_flag)
    for j in range(m - 1, -1, -1):
        arg0, arg1, src1 = back[j]
        if flag == 0:
            start = int(arg0[L])
            a[start:L] = [j] * (L - start)
            L = start
        else:
            s = int(src1[L])
            if s == 0:
                start = int(arg1[L])
                a[start:L] = [j] * (L - start)
                L = start
            elif s == 1:
                flag = 0
            # s == 2: stays with flag 1, subtask j empty
    result = tuple(a)
    return AssignmentResult(result, evaluate(problem, result), "dynamic program")


def hand_action_anchors(problem: AssignmentProblem, max_hypotheses: int = 8) -> list[list[tuple[int, int]]]:
    """Coarse hypotheses (Table 3-1, line 1): order-preserving pairings of observed hand
    actions with introduced ones, as (episode, subtask) anchors. All pairings with the
    most matches are returned (up to ``max_hypotheses``)."""
    seen = [(i, h) for i, hs in enumerate(problem.hands) for h in hs if h in HAND_EVENTS]
    want = [(j, h) for j, hs in enumerate(problem.required) for h in hs]
    if not seen or not want:
        return [[]]
    p, q = len(seen), len(want)
    best = np.zeros((p + 1, q + 1), dtype=int)
    for x in range(p - 1, -1, -1):
        for y in range(q - 1, -1, -1):
            opts = [best[x + 1, y], best[x, y + 1]]
            if seen[x][1] == want[y][1]:
                opts.append(1 + best[x + 1, y + 1])
            best[x, y] = max(opts)
    out: list[list[tuple[int, int]]] = []

    def walk(x: int, y: int, acc: list[tuple[int, int]]) -> None:
        if len(out) >= max_hypotheses:
            return
        if x == p or y == q or best[x, y] == 0:
            out.append(list(acc))
            return
        if seen[x][1] == want[y][1] and best[x, y] == 1 + best[x + 1, y + 1]:
            walk(x + 1, y + 1, acc + [(seen[x][0], want[y][0])])
        if best[x + 1, y] == best[x, y]:
            walk(x + 1, y, acc)
        if best[x, y + 1] == best[x, y] and len(out) < max_hypotheses:
            walk(x, y + 1, acc)

    walk(0, 0, [])
    cleaned = []
    for anchors in out:
        clean: list[tuple[int, int]] = []
        for i, j in anchors:
            if clean and clean[-1][0] == i:
                clean[-1] = (i, j)  # one episode can belong to one subtask only
            elif clean and clean[-1][1] == j:
                clean[-1] = (i, j)
            else:
                clean.append((i, j))
        if clean not in cleaned:
            cleaned.append(clean)
    return cleaned


def _group_best(problem: AssignmentProblem, episodes: range, prims: range, overlap_first: bool,
                limit: int) -> tuple[int, ...]:
    """Brute-force the group's assignment with J restricted to the group (Table 3-1, line 4)."""
    k1, k2, k3, k4 = problem.kappa
    ne, npr = len(episodes), len(prims)
    if ne == 0:
        return ()
    if comb(ne + npr - 1, ne) > limit:
        raise SearchTooLarge(f"group of {ne} episodes and {npr} subtasks")
    best, best_a = -np.inf, None
    for rel in itertools.combinations_with_replacement(range(npr), ne):
        score = 0.0
        counts = [dict(close=0, open=0) for _ in range(npr)]
        used = set(rel)
        for x, r in enumerate(rel):
            i = episodes[x]
            j = prims[r]
            score += problem.joint[i, j] + k4 * problem.named[i, j]
            for h in problem.hands[i]:
                if h in counts[r]:
                    counts[r][h] += 1
            if x + 1 < ne and rel[x + 1] != r:
                score += k3 * problem.cue_after[i]
        if overlap_first and rel[0] != 0 and episodes[0] > 0:
            score += k3 * problem.cue_after[episodes[0] - 1]
        for r in range(npr):
            if overlap_first and r == 0:
                continue
            req = problem.required[prims[r]]
            if req and (req.count("close") > counts[r]["close"] or req.count("open") > counts[r]["open"]):
                score -= k2
            if r not in used:
                score -= k1
        if score > best + 1e-12:
            best, best_a = score, rel
    return tuple(prims[r] for r in best_a)


def coarse_to_fine(problem: AssignmentProblem, extra_hypotheses: Sequence[Sequence[tuple[int, int]]] = (),
                   limit: int = 200_000) -> AssignmentResult:
    """Table 3-1: coarse hypotheses, brute force per overlapping group, best hypothesis by J.

    ``extra_hypotheses`` are further anchor lists, e.g. from step-by-step teaching
    (line 1, way 3). Raises SearchTooLarge when no hypothesis has small enough groups.
    """
    n, m = problem.n_episodes, problem.n_primitives
    hyps = [list(h) for h in extra_hypotheses] + hand_action_anchors(problem)
    best: AssignmentResult | None = None
    tried = 0
    for anchors in hyps:
        anchors = [(i, j) for i, j in anchors if 0 <= i < n and 0 <= j < m]
        cuts = [(-1, 0)] + anchors + [(n - 1, m - 1)]
        assignment: list[int] = []
        try:
            for g in range(len(cuts) - 1):
                (i0, j0), (i1, j1) = cuts[g], cuts[g + 1]
                if g == len(cuts) - 2 and i0 == n - 1:
                    break
                first = g == 0
                prims = range(j0, j1 + 1)
                assignment += _group_best(problem, range(i0 + 1, i1 + 1), prims, overlap_first=not first,
                                          limit=limit)
        except SearchTooLarge:
            continue
        if len(assignment) != n or any(y < x for x, y in zip(assignment, assignment[1:])):
            continue
        tried += 1
        terms = evaluate(problem, assignment)
        if best is None or terms.total > best.terms.total + 1e-12:
            best = AssignmentResult(tuple(assignment), terms, "coarse-to-fine", tried)
    if best is None:
        raise SearchTooLarge("no coarse hypothesis gives groups small enough for brute force")
    return AssignmentResult(best.assignment, best.terms, best.method, tried)
