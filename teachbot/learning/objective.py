"""The assignment objective J (eqs. 3-8 … 3-12) over precomputed episode/subtask tables."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Sequence

import numpy as np

HAND_EVENTS = ("close", "open")


@dataclass(frozen=True)
class JTerms:
    """The parts of J for one assignment."""

    match: float  # Σ_j P(S_j, {E_i^j})
    omega: int  # eq. 3-9
    psi: int  # Σ_j Ψ (eq. 3-10)
    phi: float  # Σ_l Φ (eq. 3-11), cues weighted by how well their timing fits
    eta_h: int  # Σ_q H (eq. 3-12)
    total: float


@dataclass
class AssignmentProblem:
    """Everything J needs, as arrays indexed [episode, primitive].

    joint[i, j]   P(E_i, S_j) = P(S_j | E_i) P(E_i)      (eq. 3-7)
    hands[i]      hand actions (close/open) that happened in E_i
    required[j]   hand actions the teacher introduced for S_j
    cue_after[i]  Φ weight (0..1) when the boundary after E_i is the segmentation point of a vocal cue
    named[i, j]   number of objects engaged in E_i that S_j's name mentions
    """

    joint: np.ndarray
    hands: list[tuple[str, ...]]
    required: list[tuple[str, ...]]
    cue_after: np.ndarray
    named: np.ndarray
    kappa: tuple[float, float, float, float] = (10000.0, 100.0, 1.0, 5.0)
    #: P(S_j | E_i) alone (without P(E_i)), for diagnostics; not part of J
    likelihood: np.ndarray | None = None

    @property
    def n_episodes(self) -> int:
        return self.joint.shape[0]

    @property
    def n_primitives(self) -> int:
        return self.joint.shape[1]


def psi(required: Sequence[str], happened: Counter) -> int:
    """Eq. 3-10: 1 when S_j has introduced hand actions not all among those that happened."""
    if not required:
        return 0
    need = Counter(required)
    return int(any(happened[k] < c for k, c in need.items()))


def evaluate(problem: AssignmentProblem, assignment: Sequence[int]) -> JTerms:
    """J(χ) of eq. 3-8 for χ given as the primitive index of each episode.

    J = Σ_j P(S_j,{E_i^j}) − κ1 Ω − κ2 Σ_j Ψ_j + κ3 Σ_l Φ_l + κ4 Σ_q H_q.
    Ω (eq. 3-9) is 1 when some primitive has no episode; Φ_l (eq. 3-11) is 1 when
    the cue segmentation point after E_i separates episodes of different subtasks;
    H_q (eq. 3-12) counts the engaged objects named by their episode's subtask.
    Raises ValueError for an assignment breaking the order constraint of eq. 3-8a.
    """
    a = list(assignment)
    n, m = problem.n_episodes, problem.n_primitives
    if len(a) != n or any(not 0 <= x < m for x in a) or any(y < x for x, y in zip(a, a[1:])):
        raise ValueError("an assignment gives each episode a subtask, in non-decreasing order")
    k1, k2, k3, k4 = problem.kappa
    match = float(sum(problem.joint[i, a[i]] for i in range(n)))
    omega = int(len(set(a)) < m)
    per = [Counter() for _ in range(m)]
    for i, j in enumerate(a):
        per[j].update(h for h in problem.hands[i] if h in HAND_EVENTS)
    psi_sum = sum(psi(problem.required[j], per[j]) for j in range(m))
    phi = float(sum(problem.cue_after[i] for i in range(n - 1) if a[i] != a[i + 1]))
    h = int(sum(problem.named[i, a[i]] for i in range(n)))
    total = match - k1 * omega - k2 * psi_sum + k3 * phi + k4 * h
    return JTerms(match, omega, psi_sum, phi, h, total)
