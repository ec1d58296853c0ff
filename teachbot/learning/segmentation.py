"""Vote-based segmentation (§3.3.1.1): votes (eqs. 3-3, 3-4) and segmentation points (eq. 3-5)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.learning.demonstration import Demonstration
from teachbot.learning.motion import (
    average_positions,
    average_quaternions,
    cumulative_distance,
    linear_velocity,
    msv,
    pose_distance_sq,
    rotation_angle_between,
    window_samples,
)
from teachbot.learning.parameters import LearningParameters
from teachbot.learning.signals import Candidate, SegmentationSignal, SignalContext, default_signals


@dataclass
class SignalVote:
    """One signal's candidates and its vote v_k(t) (eq. 3-3, before the weight w_k)."""

    kind: str
    weight: float
    key_event: bool
    candidates: list[Candidate]
    vote: np.ndarray


@dataclass
class Votes:
    """Everything eq. 3-5 needs: individual votes, total vote v(t) (eq. 3-4), MSV, mean speed."""

    context: SignalContext
    signals: list[SignalVote]
    total: np.ndarray
    mean_speed: float
    cumulative_distance: np.ndarray  # d_i, path length before sample i
    #: η-weighted speed √MSV of the filtered motion (m/s), per sample
    speed: np.ndarray | None = None

    def of(self, kind: str) -> SignalVote | None:
        return next((s for s in self.signals if s.kind == kind), None)


@dataclass
class SegmentationPoints:
    """Segmentation points T_i (sample indices) and those excluded by the docking regions."""

    indices: list[int]
    excluded: list[int] = field(default_factory=list)
    threshold: float = 0.0


def signal_context(demo: Demonstration, params: LearningParameters) -> SignalContext:
    """Filter the recorded trajectory (averaging filter, §5.2.3) and compute MSV (eq. 3-1)."""
    w = window_samples(params.filter_window_s, demo.rate_hz)
    pos = average_positions(demo.positions, w)
    quat = average_quaternions(demo.quaternions, w)
    return SignalContext(demo=demo, positions=pos, quaternions=quat,
                         msv=msv(demo.t, pos, quat, params.eta), params=params)


def mean_linear_speed(context: SignalContext) -> float:
    """V̄ of §5.2.3: mean linear speed of the end effector (m/s), never zero."""
    v = np.linalg.norm(linear_velocity(context.demo.t, context.positions), axis=1)
    return max(float(np.mean(v)), 1e-6)


def signal_vote(candidates: Sequence[Candidate], context: SignalContext, c: float) -> np.ndarray:
    """Eq. 3-3: v_k(t) = μ_i^k exp(−c_k (X(t) − X(T_i^k))²) on the window around T_i^k.

    The window of candidate i runs from the midpoint with the previous candidate to
    the midpoint with the next one (the first and last windows reach the ends).
    (X(t) − X(T))² is the squared pose difference: position in m², rotation angle
    weighted by η as in eq. 3-1; c_k = 1/(spread · V̄²) with the time unit 1 s.
    """
    n = len(context.demo.t)
    vote = np.zeros(n)
    if not candidates:
        return vote
    cands = sorted(candidates, key=lambda k: k.index)
    t = context.demo.t
    times = np.array([t[k.index] for k in cands])
    edges = [t[0] - 1.0] + list((times[1:] + times[:-1]) / 2.0) + [t[-1] + 1.0]
    for i, cand in enumerate(cands):
        lo = int(np.searchsorted(t, edges[i], side="left"))
        hi = int(np.searchsorted(t, edges[i + 1], side="left"))
        if hi <= lo:
            continue
        idx = np.arange(lo, hi)
        d2 = pose_distance_sq(context.positions, context.quaternions, cand.index, context.params.eta, idx)
        vote[lo:hi] = cand.mu * np.exp(-c * d2)
    return vote


def compute_votes(demo: Demonstration, params: LearningParameters | None = None,
                  signals: Sequence[SegmentationSignal] | None = None) -> Votes:
    """All individual votes and the total vote v(t) = Σ w_k v_k(t) (eq. 3-4)."""
    params = params or LearningParameters()
    signals = list(signals) if signals is not None else default_signals(params)
    ctx = signal_context(demo, params)
    vbar = mean_linear_speed(ctx)
    out = []
    total = np.zeros(demo.n)
    for sig in signals:
        sp = sig.parameters
        c = 1.0 / (sp.spread * vbar * vbar)
        cands = sig.candidates(ctx)
        vote = signal_vote(cands, ctx, c)
        out.append(SignalVote(sig.kind, sp.weight, sig.key_event, cands, vote))
        total += sp.weight * vote
    return Votes(context=ctx, signals=out, total=total, mean_speed=vbar,
                 cumulative_distance=cumulative_distance(ctx.positions), speed=np.sqrt(ctx.msv))


def docking_exclusions(demo: Demonstration, positions: np.ndarray, quaternions: np.ndarray,
                       params: LearningParameters) -> np.ndarray:
    """Mask of samples in the immediate region before a grasp or a placement (eq. 3-5).

    Before a grasp (gripper closes at g) a sample j is excluded while
    D_A(t_j) = (p_g − p_j)·x_E(g) < δ_A, walking back from g: x_E is the approach
    direction (tool X) at the grasp. Before a placement (gripper opens at r) while
    D_N(t_j) = (p_j − p_r)·z_W < δ_N, the target normal being world Z (§5.2.3).
    The walk stops at the previous gripper change.
    """
    g = demo.gripper
    mask = np.zeros(demo.n, dtype=bool)
    changes = np.flatnonzero(np.diff(g) != 0) + 1
    prev = 0
    for c in changes:
        if g[c] == 1:
            axis = Rotation.from_quat(quaternions[c]).as_matrix()[:, 0]
            dist = (positions[c] - positions[prev:c]) @ axis
            limit = params.delta_a
        else:
            dist = positions[prev:c, 2] - positions[c, 2]
            limit = params.delta_n
        j = c - prev - 1
        while j >= 0 and dist[j] < limit:
            mask[prev + j] = True
            j -= 1
        prev = c
    return mask


def skill_exclusions(votes: Votes, min_angle_rad: float = 0.35) -> np.ndarray:
    """Mask of samples inside a pour skill: from the pour command until the tool has
    turned back (below a fifth of the largest turn since the command). The robot
    performs the pour itself, so its motion is one piece, not a subtask boundary."""
    ctx = votes.context
    n = len(ctx.demo.t)
    mask = np.zeros(n, dtype=bool)
    pour = votes.of("pour")
    if pour is None:
        return mask
    changes = list(np.flatnonzero(np.diff(ctx.demo.gripper) != 0) + 1)
    for k in pour.candidates:
        c = k.index
        stop = min([i for i in changes if i > c] + [n])
        angle = rotation_angle_between(ctx.quaternions[c:stop], ctx.quaternions[c])
        if len(angle) == 0 or angle.max() < min_angle_rad:
            continue
        peak = int(np.argmax(angle))
        back = np.flatnonzero(angle[peak:] < 0.2 * angle[peak])
        end = c + peak + (int(back[0]) if len(back) else len(angle) - 1 - peak)
        mask[c + 1:end + 1] = True
    return mask


def segmentation_points(votes: Votes, threshold_factor: float | None = None) -> SegmentationPoints:
    """Eq. 3-5: the overall segmentation points T_i among all signals' candidates.

    A candidate T_j^k of any signal becomes a segmentation point when the total
    vote there exceeds δ_T = factor · mean v(t) and it lies outside the docking
    regions before a grasp (D_A < δ_A) or a placement (D_N < δ_N). Candidates of
    key-event signals (gripper changes, pour command) are always kept; nor is a
    point placed inside the robot's own pour skill (``skill_exclusions``). The first
    and last samples are the ends of the demonstration, not segmentation points.
    """
    ctx = votes.context
    params = ctx.params
    factor = params.vote_threshold_factor if threshold_factor is None else threshold_factor
    v = votes.total
    n = len(v)
    delta_t = factor * float(np.mean(v))
    excluded_mask = docking_exclusions(ctx.demo, ctx.positions, ctx.quaternions, params) | skill_exclusions(votes)
    points: set[int] = set()
    excluded: set[int] = set()
    for s in votes.signals:
        for k in s.candidates:
            i = k.index
            if not 0 < i < n - 1:
                continue
            if s.key_event:
                points.add(i)
            elif v[i] > delta_t:
                (excluded if excluded_mask[i] else points).add(i)
    return SegmentationPoints(indices=sorted(points), excluded=sorted(excluded - points), threshold=delta_t)


