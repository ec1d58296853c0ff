"""Trajectory episodes, their validity P(E) and false-episode elimination (§3.3.1.2, eq. 3-6)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from teachbot.learning.motion import rotation_angle_between
from teachbot.learning.segmentation import Votes


@dataclass
class Episode:
    """E_i: samples start..end (inclusive of both boundary samples) with its motion features."""

    start: int
    end: int
    t_start: float
    t_end: float
    displacement: np.ndarray  # world, metres
    path_length: float
    rotation_angle: float  # net rotation, radians
    events: tuple[str, ...] = ()  # "close", "open", "pour" happening in (start, end]
    holding: float = 0.0  # fraction of the episode with the gripper closed
    engaged: tuple[int, ...] = ()  # indices of engagements (see engagement.py) in the episode
    p_valid: float = 1.0
    peak_speed: float = 0.0  # largest η-weighted speed √MSV inside the episode, m/s

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start


@dataclass(frozen=True)
class KeyEvent:
    """A key event at a sample: ``kind`` "close", "open" or "pour"."""

    index: int
    kind: str


@dataclass
class EliminationResult:
    points: list[int]
    removed: list[int] = field(default_factory=list)


def key_events(votes: Votes, ignored: frozenset[int] | set[int] = frozenset()) -> list[KeyEvent]:
    """Gripper closes/opens and pour commands, from the demonstration.

    ``ignored`` are samples of gripper changes that do not count (the first close and the
    open of a re-grasp, ``phases.hand_events``).
    """
    demo = votes.context.demo
    out = [KeyEvent(int(i) + 1, "close" if demo.gripper[i + 1] == 1 else "open")
           for i in np.flatnonzero(np.diff(demo.gripper) != 0) if int(i) + 1 not in ignored]
    pour = votes.of("pour")
    if pour is not None:
        out += [KeyEvent(k.index, "pour") for k in pour.candidates]
    return sorted(out, key=lambda e: e.index)


def build_episodes(votes: Votes, points: list[int], events: list[KeyEvent]) -> list[Episode]:
    """Episodes between consecutive boundaries (demonstration ends and segmentation points).

    A gripper change at a boundary belongs to the episode that ends there (a grasp
    ends with the hand closing); a pour command to the episode it starts (the pour
    begins with the command).
    """
    ctx = votes.context
    t = ctx.demo.t
    pos = ctx.positions
    quat = ctx.quaternions
    d = votes.cumulative_distance
    closed = np.concatenate([[0], np.cumsum(ctx.demo.gripper)])
    speed = votes.speed
    last = len(t) - 1
    bounds = [0] + [p for p in points if 0 < p < last] + [last]
    out = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        ev = tuple(e.kind for e in events
                   if (a < e.index <= b if e.kind != "pour" else (a <= e.index < b or (b == last and e.index == b)))
                   or (a == 0 and e.index == 0))
        angle = float(rotation_angle_between(quat[b:b + 1], quat[a])[0])
        out.append(Episode(start=a, end=b, t_start=float(t[a]), t_end=float(t[b]),
                           displacement=pos[b] - pos[a], path_length=float(d[b] - d[a]),
                           rotation_angle=angle, events=ev,
                           holding=float(closed[b + 1] - closed[a]) / (b - a + 1),
                           peak_speed=float(np.max(speed[a:b + 1])) if speed is not None else 0.0))
    return out


def _self_weighted_mean(values: np.ndarray) -> float:
    """Σx²/Σx: the mean an average sample sees, robust to many tiny episodes."""
    total = float(np.sum(values))
    return float(np.sum(values * values)) / total if total > 0 else 0.0


def _episode_arrays(votes: Votes, bounds: np.ndarray, events: list[KeyEvent]):
    """Length, duration, displacement, rotation and key-event flag of every episode."""
    ctx = votes.context
    a, b = bounds[:-1], bounds[1:]
    t = ctx.demo.t
    d = votes.cumulative_distance
    q = ctx.quaternions
    dots = np.abs(np.sum(q[a] * q[b], axis=1))
    angle = 2.0 * np.arccos(np.clip(dots, 0.0, 1.0))
    flag = np.zeros(len(a), dtype=bool)
    last = len(t) - 1
    for e in events:
        if e.kind == "pour":
            k = np.searchsorted(b, e.index, side="right") if e.index < last else len(a) - 1
        else:
            k = np.searchsorted(b, e.index, side="left") if e.index > 0 else 0
        if 0 <= k < len(a):
            flag[k] = True
    return d[b] - d[a], t[b] - t[a], ctx.positions[b] - ctx.positions[a], angle, flag


def validity(lengths: np.ndarray, durations: np.ndarray, displacements: np.ndarray, angles: np.ndarray,
             key_event: np.ndarray, mean_speed: float, eta: float) -> np.ndarray:
    """P(E_i), the probability that E_i is a valid episode (§3.3.1.2), for arrays of episodes.

    Factors, each in [0, 1] and scaled by this demonstration's own means L̄, D̄ —
    self-weighted (Σx²/Σx), so a swarm of tiny episodes cannot shrink them (no
    fixed minimum duration or length, §7.4):
      f_L = 1 − exp(−L / (0.25 L̄))   spatial length,
      f_D = 1 − exp(−D / (0.25 D̄))   duration,
      f_C = clarity of the dominant characteristic: the largest of the share of the
            path along one world axis, the share of (η-weighted) rotation, and
            how fast it moves (mean speed / 2V̄),
      f_K = 1 if a key event (gripper change, pour) happens in the episode.
    P(E) = 1 − (1 − f_K)(1 − f_L f_D (½ + ½ f_C)).
    """
    if len(lengths) == 0:
        return np.zeros(0)
    l_ref = max(0.25 * _self_weighted_mean(lengths), 1e-9)
    d_ref = max(0.25 * _self_weighted_mean(durations), 1e-9)
    f_l = 1.0 - np.exp(-lengths / l_ref)
    f_d = 1.0 - np.exp(-durations / d_ref)
    safe = np.maximum(lengths, 1e-9)
    axis_share = np.where(lengths > 1e-9, np.max(np.abs(displacements), axis=1) / safe, 0.0)
    turn = np.sqrt(eta) * angles
    turn_share = np.where(turn + lengths > 1e-12, turn / np.maximum(turn + lengths, 1e-12), 0.0)
    speed = np.where(durations > 0, lengths / np.maximum(durations, 1e-9), 0.0)
    f_c = np.maximum.reduce([np.minimum(axis_share, 1.0), turn_share, np.minimum(1.0, speed / (2.0 * mean_speed))])
    g = f_l * f_d * (0.5 + 0.5 * f_c)
    return 1.0 - (1.0 - key_event.astype(float)) * (1.0 - g)


def episode_validity(episodes: list[Episode], mean_speed: float, eta: float) -> np.ndarray:
    """P(E_i) of built episodes (see ``validity``)."""
    if not episodes:
        return np.zeros(0)
    return validity(np.array([e.path_length for e in episodes]), np.array([e.duration for e in episodes]),
                    np.array([e.displacement for e in episodes]), np.array([e.rotation_angle for e in episodes]),
                    np.array([bool(e.events) for e in episodes]), mean_speed, eta)


def eliminate_false_episodes(votes: Votes, points: list[int], events: list[KeyEvent],
                             threshold_factor: float, keep: frozenset[int] | set[int] = frozenset()
                             ) -> EliminationResult:
    """Eq. 3-6: E_k is false if P(E_k) < δ_E = factor · mean P(E); merge and repeat.

    The least probable false episode is merged first: into E_{k−1} (dropping T_{k−1})
    if v(T_{k−1}) > v(T_k), otherwise into E_{k+1} (dropping T_k), as §3.3.1.2 says.
    A boundary carrying a key event (gripper change, pour command), or listed in ``keep``
    (the changes of motion phase), is never dropped: the other boundary goes instead, and
    an episode between two such boundaries stays.
    """
    v = votes.total
    eta = votes.context.params.eta
    last = len(v) - 1
    protected = {e.index for e in events} | set(keep)
    bounds = np.array([0] + sorted(p for p in set(points) if 0 < p < last) + [last])
    removed: list[int] = []
    blocked: set[tuple[int, int]] = set()
    while len(bounds) > 2:
        lengths, durations, disp, angles, flag = _episode_arrays(votes, bounds, events)
        p = validity(lengths, durations, disp, angles, flag, votes.mean_speed, eta)
        delta_e = threshold_factor * float(np.mean(p))
        k = None
        for cand in np.argsort(p, kind="stable"):
            if p[cand] >= delta_e:
                break
            if (int(bounds[cand]), int(bounds[cand + 1])) not in blocked:
                k = int(cand)
                break
        if k is None:
            break
        left = int(bounds[k]) if k > 0 else None  # T_{k-1}
        right = int(bounds[k + 1]) if k + 1 < len(bounds) - 1 else None  # T_k
        if left is not None and right is not None:
            choices = [left, right] if v[left] > v[right] else [right, left]
        else:
            choices = [c for c in (left, right) if c is not None]
        drop = next((c for c in choices if c not in protected), None)
        if drop is None:
            blocked.add((int(bounds[k]), int(bounds[k + 1])))
            continue
        bounds = bounds[bounds != drop]
        removed.append(drop)
    return EliminationResult(points=[int(b) for b in bounds[1:-1]], removed=sorted(removed))
