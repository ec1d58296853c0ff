"""The motion phases of a demonstration (the brief's contract "What a primitive covers").

A pick-and-place shows, in order: reach, fine grasp (the slow adjustment around the
object and the close), lift (until the object is clear of its support), transport,
descent, fine place and release, retreat (the open hand moving away), and a pour
(tilt, hold, turn back) where the robot was told to pour. This module finds them in a
recording from the speed, the height, the distances to where the hand grasped and
released, the gripper and the pour commands — not from any subtask name — and the
transition zone of every change: where the teacher slows down, pauses and starts
again, any instant of which is a right boundary.

Speed: |ṗ| of the averaged positions (§5.2.3's filter), m/s, shape (n,). The motion is
cut into *movements* at clear speed valleys (the speed falls to half of both
neighbouring peaks, Lieberman's slow-down between action episodes that eq. 3-2
uses). A change of phase is placed at a valley, never inside a movement, except where
a rising movement turns into a level one (lift → transport) or a level one into a
falling one (transport → descent) without slowing down.

Fine adjustments are told from gross movements by speed and place: the last run of
bursts of motion (movements with no rest between them) before a hand action that are
slow — below half the stretch's fastest movement (before a grasp: or below the geometric
mean of the fastest movement and the teacher's fine speed) and below twice the teacher's
fine speed (the last movement before each hand action) — and begin near where the hand
acts; where the last movement before the hand acts is not slow by these rules (but like
the teacher's other last movements), the movements no faster than it are. A quick
corrective sub-movement after an undershoot thus stays with its reach, and so does a slow
one that follows the reach more closely than the next movement follows it and goes on where the
reach was aimed instead of heading for where the hand closes (the fine grasp closes in on that
point).
A fine adjustment that creeps on at the level of the tracking noise is found by its
progress toward where the hand acts (``progress_knee``), not by its speed; a gross movement's
own slow end that creeps a little closer and then rests (``settle_point``) is not one, nor is a
movement that takes the hand away from where it acts, nor, before a release, one much faster
than every fine step after it (a descent running into the fine place).

After a hand action the change is the action's own instant (the reference segments at
gripper events, §3.3.1.1, and the execution keeps each hand action at the end of its
subtask); its zone runs on to where the next motion starts (through the retreat's
start after a release). Everywhere else the change is the middle of its zone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from scipy.ndimage import uniform_filter1d

from teachbot.learning.motion import rotation_angle_between
from teachbot.learning.parameters import PhaseParameters
from teachbot.learning.signals import significant_minima


class Phase(str, Enum):
    REACH = "reach"
    FINE_GRASP = "fine grasp"
    LIFT = "lift"
    TRANSPORT = "transport"
    DESCENT = "descent"
    FINE_PLACE = "fine place"
    RETREAT = "retreat"
    POUR = "pour"


@dataclass(frozen=True)
class PhaseSegment:
    """One phase: samples ``start`` ≤ i < ``end`` (the ends are the changes' instants).

    ``cycle`` counts the pick-and-places (0-based, by observed grasps); a retreat belongs
    to the cycle of the release it leaves. ``leg`` says where a transport goes: "pour"
    (to where the pour happens) or "place" (to where the object is put down).
    """

    phase: Phase
    start: int
    end: int
    cycle: int
    leg: str | None = None


@dataclass(frozen=True)
class PhaseChange:
    """A change of phase: its instant (sample) and its transition zone (first, last sample).

    ``options`` are other plausible instants of the same change, each with its zone (a fine
    adjustment's onset can be read at more than one pause before the hand acts): the motion
    alone does not decide between them, so the learner lets the vocal cues choose
    (``cues``); ``index`` is the motion's own best reading.
    """

    index: int
    zone: tuple[int, int]
    before: Phase
    after: Phase
    options: tuple[tuple[int, tuple[int, int]], ...] = ()

    @property
    def span(self) -> tuple[int, int]:
        """First and last sample the change may lie at: its zone and every option's zone."""
        lo, hi = self.zone
        for at, (z0, z1) in self.options:
            lo, hi = min(lo, at, z0), max(hi, at, z1)
        return (lo, hi)


@dataclass(frozen=True)
class HandEvents:
    """The hand actions that count (a re-grasp's first close and its open do not)."""

    grasps: tuple[int, ...]
    releases: tuple[int, ...]
    ignored: tuple[int, ...] = ()


@dataclass
class PhaseTimeline:
    """The phases covering a demonstration, in order, and the changes between them."""

    segments: list[PhaseSegment]
    changes: list[PhaseChange]
    speed: np.ndarray  # (n,) m/s
    hands: HandEvents
    pours: list[tuple[int, int]] = field(default_factory=list)  # (first, last sample) of each pour
    first_motion: int = 0  # the sample where the hand first starts to move

    @property
    def n(self) -> int:
        return len(self.speed)

    def labels(self) -> np.ndarray:
        """Index of the segment each sample belongs to, shape (n,)."""
        out = np.zeros(self.n, dtype=int)
        for k, s in enumerate(self.segments):
            out[s.start:s.end] = k
        if self.segments:
            out[self.segments[-1].end:] = len(self.segments) - 1
        return out

    def zone_of(self, index: int) -> tuple[int, int] | None:
        """The zone of the change (or of the option of a change) at sample ``index``."""
        for c in self.changes:
            if c.index == index:
                return c.zone
        for c in self.changes:
            for at, zone in c.options:
                if at == index:
                    return zone
        return None

    @property
    def option_points(self) -> list[int]:
        """The instants of every change's options (``PhaseChange.options``)."""
        return sorted({at for c in self.changes for at, _ in c.options})

    def phase_at(self, index: int) -> Phase:
        return self.segments[int(self.labels()[index])].phase


# --------------------------------------------------------------------------- movements


@dataclass(frozen=True)
class Movement:
    """A movement between two speed valleys: ``first``..``last`` samples, ``peak`` m/s at ``top``."""

    first: int
    last: int
    top: int
    peak: float


def phase_speed(t: np.ndarray, positions: np.ndarray, window: int = 1) -> np.ndarray:
    """|ṗ| (m/s) of the (already averaged) positions, lightly smoothed; shape (n,)."""
    v = np.linalg.norm(np.gradient(np.asarray(positions, dtype=float), np.asarray(t, dtype=float), axis=0),
                       axis=1)
    return uniform_filter1d(v, size=max(1, window), mode="nearest") if window > 1 else v


def rest_floor(speed: np.ndarray, params: PhaseParameters) -> float:
    """Speeds below this are rest: the tracking noise (twice the 5th percentile) or a small
    fraction of the fast movements, whichever is larger."""
    if len(speed) == 0:
        return 0.0
    return max(2.0 * float(np.percentile(speed, 5)), params.floor_fraction * float(np.percentile(speed, 99)),
               1e-5)


def movements(speed: np.ndarray, lo: int, hi: int, floor: float, params: PhaseParameters) -> list[Movement]:
    """The movements of samples lo..hi (inclusive), cut at valleys below 1/ratio of both peaks.

    Speeds under ``floor`` count as rest (clipped to it), so the tracking noise of a pause
    makes no valleys; a stretch at rest throughout has no movement.
    """
    if hi - lo < 2:
        return []
    v = np.maximum(speed[lo:hi + 1], floor)
    if float(np.max(v)) <= floor * params.valley_depth_ratio:
        return []
    cuts = [0] + [int(k) for k in significant_minima(v, params.valley_depth_ratio) if 0 < k < len(v) - 1]
    cuts.append(len(v) - 1)
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        top = a + int(np.argmax(v[a:b + 1]))
        peak = float(v[top])
        if peak > floor * params.valley_depth_ratio:
            out.append(Movement(lo + a, lo + b, lo + top, peak))
    return out


def onset(speed: np.ndarray, m: Movement, fraction: float = 0.2) -> int:
    """The sample where movement ``m`` starts: the speed last below ``fraction`` of its peak before it."""
    below = np.flatnonzero(speed[m.first:m.top + 1] <= fraction * m.peak)
    return m.first + int(below[-1]) if len(below) else m.first


def offset(speed: np.ndarray, m: Movement, fraction: float = 0.2) -> int:
    """The sample where movement ``m`` has stopped: the speed first below ``fraction`` of its peak after it."""
    below = np.flatnonzero(speed[m.top:m.last + 1] <= fraction * m.peak)
    return m.top + int(below[0]) if len(below) else m.last


def zone_between(speed: np.ndarray, a: Movement | None, b: Movement | None, lo: int, hi: int,
                 floor: float, params: PhaseParameters) -> tuple[int, int]:
    """The transition zone between movement ``a`` and the next movement ``b`` (either may be
    None: the stretch's end lo/hi). The zone is the valley between them where the speed stays
    low: below its minimum plus ``zone_fraction`` of the way up to the lower peak."""
    z0 = a.top if a is not None else lo
    z1 = b.top if b is not None else hi
    if z1 <= z0:
        return (z0, z0)
    seg = speed[z0:z1 + 1]
    k = int(np.argmin(seg))
    vmin = float(seg[k])
    peaks = [m.peak for m in (a, b) if m is not None]
    ref = min(peaks) if peaks else vmin
    level = max(vmin + params.zone_fraction * (ref - vmin), floor)
    low = seg <= level
    i0 = k
    while i0 > 0 and low[i0 - 1]:
        i0 -= 1
    i1 = k
    while i1 < len(seg) - 1 and low[i1 + 1]:
        i1 += 1
    return (z0 + i0, z0 + i1)


def transition(speed: np.ndarray, a: Movement | None, b: Movement | None, lo: int, hi: int,
               floor: float, rate: float, params: PhaseParameters) -> tuple[int, int]:
    """The transition zone from movement ``a`` to the next movement ``b`` (None: the stretch's
    ends lo/hi): from where ``a`` has come to a stop to where the hand leaves the rest that
    follows. When the hand pauses, that is the pause; when it creeps on slowly at once (a
    fine adjustment straight after a gross movement), it is the instant ``a`` stopped."""
    start = lo
    if a is not None:
        stop = max(params.rest_floor_factor * floor, params.stop_fraction * a.peak)
        after = np.flatnonzero(speed[a.top:hi + 1] <= stop)
        start = a.top + int(after[0]) if len(after) else a.last
    end = b.top if b is not None else hi
    if end <= start:
        return (min(start, end), min(start, end)) if b is not None else (start, start)
    level = params.rest_floor_factor * floor
    need = max(1, int(round(params.rest_s * rate)))
    moving = speed[start:end + 1] > level
    k = 0
    run = 0
    leave = end
    for k, m in enumerate(moving):
        run = run + 1 if m else 0
        if run >= need:
            leave = start + k - need + 1
            break
    return (start, max(start, leave))


def _hinge_fit(tt: np.ndarray, d: np.ndarray, settle: bool) -> tuple[int, float, float] | None:
    """Least-squares hinge fits of d(tt), one per knee tt[k] (k < n − 2): d ≈ c − s · max(0, tt − tt_k)
    (level, then closing in) or, with ``settle``, d ≈ c + s · max(0, tt_k − tt) (closing in, then
    level), s > 0. Returns (best k, its s, its residual sum of squares), or None when no fit has s > 0."""
    knots = tt[:-2]
    h = np.maximum(0.0, knots[:, None] - tt[None, :]) if settle else np.maximum(0.0, tt[None, :] - knots[:, None])
    n = len(tt)
    sh, shh = h.sum(axis=1), (h * h).sum(axis=1)
    sd, shd = d.sum(), (h * d[None, :]).sum(axis=1)
    det = n * shh - sh * sh
    ok = det > 1e-12
    slope = np.where(ok, (n * shd - sh * sd) / np.where(ok, det, 1.0), 0.0)
    icpt = (sd - slope * sh) / n
    resid = ((d[None, :] - icpt[:, None] - slope[:, None] * h) ** 2).sum(axis=1)
    good = ok & ((slope > 0) if settle else (slope < 0))
    resid = np.where(good, resid, np.inf)
    if not np.isfinite(resid).any():
        return None
    k = int(np.argmin(resid))
    return k, float(abs(slope[k])), float(resid[k])


def progress_knee(t: np.ndarray, distance: np.ndarray, lo: int, hi: int, min_drop: float) -> int | None:
    """Where the hand starts to close in on a point within lo..hi: the knee of a hinge fit
    d(t) ≈ c − s · max(0, t − t_k) (s > 0) to the distance d, or None when the distance does
    not fall by ``min_drop`` after the best knee (the hand rests). A slow creep toward the
    object is told from a rest by its steady progress, not by its speed (both can be at the
    level of the tracking noise)."""
    if hi - lo < 4:
        return None
    tt = t[lo:hi + 1] - t[lo]
    fit = _hinge_fit(tt, distance[lo:hi + 1], settle=False)
    if fit is None:
        return None
    k, s, _ = fit
    return lo + k if s * (tt[-1] - tt[k]) >= min_drop else None


def settle_point(t: np.ndarray, distance: np.ndarray, lo: int, hi: int, min_drop: float) -> int | None:
    """Where a gross movement's slow end (its last corrective creep toward the point) comes to
    rest within lo..hi, when the distance d first falls and then stays level — it fits
    d(t) ≈ c + s · max(0, t_k − t) better than the knee of ``progress_knee`` and falls by
    ``min_drop`` before t_k; None otherwise (the hand closes in from a rest, or rests)."""
    if hi - lo < 4:
        return None
    tt = t[lo:hi + 1] - t[lo]
    d = distance[lo:hi + 1]
    settle = _hinge_fit(tt, d, settle=True)
    if settle is None:
        return None
    k, s, resid = settle
    knee = _hinge_fit(tt, d, settle=False)
    if knee is not None and knee[2] <= resid:
        return None
    return lo + k if s * tt[k] >= min_drop else None


def middle(zone: tuple[int, int]) -> int:
    return (zone[0] + zone[1]) // 2


# --------------------------------------------------------------------------- hand events


def hand_events(t: np.ndarray, positions: np.ndarray, gripper: np.ndarray,
                params: PhaseParameters) -> HandEvents:
    """Closes and opens of the gripper, a re-grasp collapsed to its last close.

    A close, an open and a close again within ``regrasp_s`` and ``regrasp_path_m`` of hand
    travel is one grasp (the teacher tried again); likewise an open, a close and an open
    again is one release. Only well-formed alternations (close first) are returned as grasps
    and releases; everything else is listed in ``ignored``.
    """
    g = np.asarray(gripper, dtype=int)
    changes = [(int(i) + 1, "close" if g[i + 1] == 1 else "open") for i in np.flatnonzero(np.diff(g) != 0)]
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(positions, axis=0), axis=1))])
    ignored: list[int] = []
    k = 0
    kept: list[tuple[int, str]] = []
    while k < len(changes):
        if k + 2 < len(changes):
            (i0, a), (i1, b), (i2, c) = changes[k:k + 3]
            if a == c != b and t[i2] - t[i0] <= params.regrasp_s and d[i2] - d[i0] <= params.regrasp_path_m:
                ignored += [i0, i1]
                k += 2
                continue
        kept.append(changes[k])
        k += 1
    grasps, releases = [], []
    expect = "close"
    for i, kind in kept:
        if kind != expect:
            ignored.append(i)
            continue
        (grasps if kind == "close" else releases).append(i)
        expect = "open" if kind == "close" else "close"
    return HandEvents(tuple(grasps), tuple(releases), tuple(sorted(ignored)))


# --------------------------------------------------------------------------- the detector


def bursts(speed: np.ndarray, moves: list[Movement], floor: float, rate: float,
           params: PhaseParameters) -> list[list[int]]:
    """Movements grouped into bursts of motion: consecutive movements with no rest between
    them (the speed does not stay below the rest level for ``rest_s``) form one burst, as a
    corrective sub-movement does with the movement it corrects. Lists of indices into ``moves``."""
    out: list[list[int]] = []
    need = max(1, int(round(params.rest_s * rate)))
    for k, m in enumerate(moves):
        if out:
            prev = moves[k - 1]
            level = max(params.rest_floor_factor * floor, params.rest_fraction * min(prev.peak, m.peak))
            low = speed[prev.top:m.top + 1] <= level
            run = longest_run(low)
            if run < need:
                out[-1].append(k)
                continue
        out.append([k])
    return out


def longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of True in a boolean array."""
    if not np.any(mask):
        return 0
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return int(np.max(np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)))


def fine_speed(speed: np.ndarray, positions: np.ndarray, events: list[int], floor: float,
               params: PhaseParameters) -> float:
    """This teacher's fine-adjustment speed: the median peak of the last movement before each
    hand action (when it begins near where the hand acts), m/s; 0 when there is none."""
    peaks = []
    prev = 0
    for e in sorted(events):
        moves = movements(speed, prev, e, floor, params)
        if moves and np.linalg.norm(positions[moves[-1].first] - positions[e]) <= params.fine_reach_m:
            peaks.append(moves[-1].peak)
        prev = e
    return float(np.median(peaks)) if peaks else 0.0


def _fine_split(moves: list[Movement], positions: np.ndarray, where: np.ndarray, speed: np.ndarray,
                floor: float, rate: float, params: PhaseParameters, teacher_fine: float = 0.0,
                tried: tuple[np.ndarray, ...] = (), grasp: bool = False) -> int:
    """Index into ``moves`` of the first fine movement (len(moves) when none is fine).

    The fine adjustment is the last run of bursts of motion before the hand acts that are
    slow — each peaks below ``fine_fraction`` of the fastest movement of the stretch (with
    ``grasp`` and ``fine_geometric``: or below the geometric mean of that movement and the fine
    speed, so a teacher whose fine steps are nearly as quick as the reach still has them judged
    against their own speeds) and below ``fine_speed_factor`` times the fine speed: the peak of
    the last movement before this hand action, or the teacher's usual one (``fine_speed``) when
    that is higher — and begin within ``fine_reach_m`` of ``where`` (the position where the hand
    acts). When that last movement is itself not slow by these rules but within
    ``fine_speed_factor`` of the teacher's usual fine speed (``fine_own_last``), the movements no
    faster than it are the slow ones: it is the teacher's fine speed by definition. A slow
    corrective sub-movement that joins a fast one without a rest stays with it (a reach, a
    transport). When no burst of its own is slow, the slow movements that end the last
    burst are the fine adjustment.
    """
    if not moves:
        return 0
    top = max(m.peak for m in moves)
    last = moves[-1]
    own = last.peak if np.linalg.norm(positions[last.first] - where) <= params.fine_reach_m else 0.0
    v_fine = max(own, teacher_fine) or np.inf
    groups = bursts(speed, moves, floor, rate, params)

    slow = params.fine_fraction * top
    if grasp and params.fine_geometric and np.isfinite(v_fine):
        slow = max(slow, float(np.sqrt(top * v_fine)))
    slow = min(slow, params.fine_speed_factor * v_fine)

    def fine(m: Movement, slow: float = slow) -> bool:
        return m.peak <= slow and np.linalg.norm(positions[m.first] - where) <= params.fine_reach_m

    def closes_in(m: Movement, a: int, share: float) -> bool:
        """Whether the hand, from sample ``a`` to the end of ``m``, does not back off from where it acts
        and either starts ``m`` near it or comes closer to it (or to where a re-grasp first tried) by
        ``share`` of its displacement."""
        away = float(np.linalg.norm(positions[m.last] - where)) - float(np.linalg.norm(positions[a] - where))
        if away >= params.fine_retreat_m:
            return False
        if np.linalg.norm(positions[m.first] - where) <= params.fine_free_m:
            return True
        need = share * float(np.linalg.norm(positions[m.last] - positions[a]))
        return any(float(np.linalg.norm(positions[a] - w)) - float(np.linalg.norm(positions[m.last] - w))
                   >= need for w in (where, *tried))

    def progresses(m: Movement, share: float = params.fine_progress_share, since: int | None = None) -> bool:
        """Near where the hand acts any movement is fine; farther, it brings the hand closer to it by
        ``share`` of its displacement (``closes_in``). With ``since`` (the sample where the movement
        before it ended) it may instead do so together with the hand's creep through the rest before
        it: a teacher who crept in on the object and then steps aside is adjusting."""
        starts = (m.first,) if since is None else (m.first, since)
        return any(closes_in(m, a, share) for a in starts)

    def much_faster(split: int) -> bool:
        """Before a release: a movement at least ``fine_gross_ratio`` times as fast as every fine step
        after it is the descent running into the fine place (before a grasp there is no descent)."""
        later = max(m.peak for m in moves[split + 1:])
        return not grasp and moves[split].peak >= params.fine_gross_ratio * later

    def descends(split: int) -> bool:
        """Before a release: a movement, not the last, that lowers the hand by more than
        ``fine_place_max_drop_m``, mostly straight down, is the descent however slow it is (a fine
        place adjusts the last centimetres)."""
        if grasp or split >= len(moves) - 1:
            return False
        path = positions[moves[split].last] - positions[moves[split].first]
        drop = -float(path[2])
        return (drop > params.fine_place_max_drop_m
                and drop >= params.fine_place_drop_share * float(np.linalg.norm(path)))

    def rest(a: Movement, b: Movement) -> int:
        """Samples of the longest rest between movements a and b (``bursts``' rest level)."""
        level = max(params.rest_floor_factor * floor, params.rest_fraction * min(a.peak, b.peak))
        return longest_run(speed[a.top:b.top + 1] <= level)

    def correction(split: int) -> bool:
        """Whether the movement opening the fine run follows the gross movement before it more
        closely than the next movement follows it (no pause of its own before it, a pause after):
        before a grasp it must then head for where the hand closes (``fine_grasp_progress_share``),
        or it is the reach's own correction, going on where the reach was aimed."""
        if not grasp or not 0 < split < len(moves) - 1:
            return False
        if rest(moves[split - 1], moves[split]) >= rest(moves[split], moves[split + 1]):
            return False
        return not progresses(moves[split], max(params.fine_progress_share, params.fine_grasp_progress_share),
                              since=moves[split - 1].last)

    def first_progressing(split: int) -> int:
        # slow movements that open the fine run without closing in (past, around or away from the
        # object), a movement much faster than all the fine steps after it and anything up to a long
        # drop (the descent) still belong to the gross movement before, and so does the reach's own
        # slow correction
        if correction(split):
            split += 1
        # the fine place comes after the descent: slow movements before a long drop are the transport's
        drops = [k for k in range(split, len(moves) - 1) if descends(k)]
        if drops:
            split = drops[-1] + 1
        while split < len(moves) - 1 and (not progresses(moves[split], since=moves[split - 1].last if split else None)
                                          or much_faster(split)):
            split += 1
        return split

    def split_at(slow: float) -> int:
        k = len(groups)
        while k > 0 and all(fine(moves[i], slow) for i in groups[k - 1]):
            k -= 1
        if k < len(groups):
            return first_progressing(groups[k][0])
        last = groups[-1]
        i = len(last)
        while i > 0 and fine(moves[last[i - 1]], slow):
            i -= 1
        return first_progressing(last[i]) if 0 < i < len(last) else len(moves)

    split = split_at(slow)
    if split == len(moves) and params.fine_own_last and slow < own <= params.fine_speed_factor * teacher_fine:
        split = split_at(own)
    return split


def _fine_start(t, pos, speed, gross: Movement, fine: Movement | None, lo: int, event: int, floor: float,
                rate: float, params: PhaseParameters) -> tuple[int, int]:
    """The zone where the fine adjustment before the hand action at ``event`` begins: from where
    the last gross movement stopped — or from where the hand stops backing off from the point where
    it acts (``fine_backoff_m``), or, when the movement crept on a little further and then rested,
    from where that creep came to rest (``settle_point``) — to where the hand starts to close in on the
    point where it acts (``progress_knee``), or to the first fine movement (or the hand action)
    when it rests."""
    zone = transition(speed, gross, fine, lo, event, floor, rate, params)
    end = onset(speed, fine) if fine is not None else event
    if end > zone[0]:
        d = np.linalg.norm(pos - pos[event], axis=1)
        start = zone[0]
        far = start + int(np.argmax(d[start:end + 1]))
        if d[far] - d[start] >= params.fine_backoff_m:
            # the hand still backs off from where it acts: the fine adjustment begins after that
            start = far
            zone = (start, max(start, zone[1]))
        if params.settle:
            # the gross movement's own slow end (a correction creeping on, then a rest) is no fine step
            settled = settle_point(t, d, start, end, params.creep_min_m)
            if settled is not None and d[start] - d[settled] <= params.settle * d[start]:
                start = settled
                zone = (start, max(start, zone[1]))
        knee = progress_knee(t, d, start, end, params.creep_min_m)
        if knee is not None:
            return (start, max(start, knee))
    return zone


def _fine_options(t, pos, speed, moves: list[Movement], split: int, lo: int, event: int, floor: float,
                  rate: float, params: PhaseParameters) -> list[tuple[int, tuple[int, int]]]:
    """Other plausible onsets of the fine adjustment before the hand action at ``event``: every
    valley between two movements of the stretch (and the rest before the hand acts) whose next
    motion begins within ``fine_reach_m`` of where the hand acts, and every pause (``pauses``)
    that ends within that distance, as (instant, zone) pairs.
    The speed alone does not tell a slow transport from a fine placing; the cues decide."""
    out = []
    where = pos[event]
    for s in range(1, len(moves) + 1):
        if s == split:
            continue
        fine = moves[s] if s < len(moves) else None
        begin = pos[fine.first] if fine is not None else pos[moves[-1].last]
        if np.linalg.norm(begin - where) > params.fine_reach_m:
            continue
        zone = _fine_start(t, pos, speed, moves[s - 1], fine, lo, event, floor, rate, params)
        out.append((_fine_at(zone, fine, params), zone))
    # the pauses: where the hand rests near the object before the fine adjustment sets in
    for a, b in pauses(speed, lo, event, floor, rate, params):
        if np.linalg.norm(pos[b] - where) <= params.fine_reach_m and lo < a and b < event:
            out.append((middle((a, b)), (a, b)))
    return [o for o in out if _opens_slower(speed, o, out, lo, event, params)]


def _opens_slower(speed: np.ndarray, option: tuple[int, tuple[int, int]],
                  others: list[tuple[int, tuple[int, int]]], lo: int, event: int,
                  params: PhaseParameters) -> bool:
    """Whether the hand moves slower after an option than in the movement that led into it (from
    the option before it): a fine adjustment follows a gross movement, a pause inside the fine
    adjustment itself opens nothing new."""
    at, (z0, z1) = option
    before = [o for o, _ in others if o < at]
    start = max(before) if before else lo
    if z0 <= start or event <= z1:
        return False
    return float(np.max(speed[start:z0 + 1])) >= params.option_slowdown * float(np.max(speed[z1:event + 1]))


def pauses(speed: np.ndarray, lo: int, hi: int, floor: float, rate: float,
           params: PhaseParameters) -> list[tuple[int, int]]:
    """The rests within lo..hi: runs of at least ``rest_s`` where the speed stays at the rest
    level (``rest_floor_factor`` times the floor), as (first, last) samples."""
    if hi - lo < 2:
        return []
    low = speed[lo:hi + 1] <= params.rest_floor_factor * floor
    edges = np.diff(np.concatenate([[0], low.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    need = max(1, int(round(params.rest_s * rate)))
    return [(lo + int(a), lo + int(b)) for a, b in zip(starts, ends) if b - a + 1 >= need]


def _settles(pos: np.ndarray, m: Movement, params: PhaseParameters) -> bool:
    """Whether movement ``m`` right after a close is the hand settling, not the lift: it moves the
    hand less than ``lift_clear_m`` and does not go mostly up (``lift_vertical_share``)."""
    disp = pos[m.last] - pos[m.first]
    path = float(np.linalg.norm(disp))
    return path < params.lift_clear_m and disp[2] < params.lift_vertical_share * max(path, 1e-9)


def _fine_at(zone: tuple[int, int], fine: Movement | None, params: PhaseParameters) -> int:
    """The change's instant in its zone: ``fine_onset_share`` of the way into a pause before a fine
    movement (a slow movement is seen to begin late); the start of a rest that lasts until the hand
    acts (no fine movement of its own: the teacher stopped, then acted)."""
    if fine is None:
        return zone[0]
    return zone[0] + int(round(params.fine_onset_share * (zone[1] - zone[0])))


@dataclass
class _Builder:
    """Collects phases in time order; a change closes the running phase."""

    n: int
    segments: list[PhaseSegment] = field(default_factory=list)
    changes: list[PhaseChange] = field(default_factory=list)
    current: Phase = Phase.REACH
    cycle: int = 0
    leg: str | None = None
    since: int = 0

    def change(self, to: Phase, zone: tuple[int, int], at: int | None = None, cycle: int | None = None,
               leg: str | None = None, options: list[tuple[int, tuple[int, int]]] = ()) -> None:
        at = middle(zone) if at is None else at
        at = int(np.clip(at, self.since, self.n - 1))
        if at <= self.since and self.segments:
            # a phase of no duration: the new phase replaces it
            self.current, self.leg = to, leg
            self.cycle = self.cycle if cycle is None else cycle
            prev = self.changes[-1]
            self.changes[-1] = PhaseChange(prev.index, prev.zone, prev.before, to)
            return
        if at <= self.since:  # at the very start
            self.current, self.leg = to, leg
            self.cycle = self.cycle if cycle is None else cycle
            return
        self.segments.append(PhaseSegment(self.current, self.since, at, self.cycle, self.leg))
        lo, hi = min(zone[0], at), max(zone[1], at)
        # an option lies past the zone of the change before (where the running phase has begun)
        begun = max(self.since, self.changes[-1].zone[1] if self.changes else 0)
        kept = tuple(sorted({(int(o), (int(min(z[0], o)), int(max(z[1], o)))) for o, z in options
                             if begun < o < self.n - 1 and o != at}))
        self.changes.append(PhaseChange(at, (int(lo), int(hi)), self.current, to, kept))
        self.current, self.since, self.leg = to, at, leg
        self.cycle = self.cycle if cycle is None else cycle

    def finish(self) -> tuple[list[PhaseSegment], list[PhaseChange]]:
        self.segments.append(PhaseSegment(self.current, self.since, self.n, self.cycle, self.leg))
        # merge neighbours of the same phase (a zero-length phase between them vanished)
        segs, chs = [self.segments[0]], []
        for s, c in zip(self.segments[1:], self.changes):
            last = segs[-1]
            if s.phase == last.phase and s.cycle == last.cycle and s.leg == last.leg:
                segs[-1] = PhaseSegment(last.phase, last.start, s.end, last.cycle, last.leg)
                continue
            segs.append(s)
            chs.append(PhaseChange(c.index, c.zone, last.phase, s.phase, c.options))
        return segs, chs


def _pour_interval(quaternions: np.ndarray, command: int, lo: int, hi: int,
                   params: PhaseParameters) -> tuple[int, int] | None:
    """(tilt start, turned back) samples of the pour commanded at ``command``, within lo..hi."""
    if hi - command < 3:
        return None
    angle = rotation_angle_between(quaternions[command:hi + 1], quaternions[command])
    peak = int(np.argmax(angle))
    if angle[peak] < params.pour_min_angle_rad:
        return None
    low = params.pour_back_fraction * angle[peak]
    before = np.flatnonzero(angle[:peak + 1] <= low)
    start = command + (int(before[-1]) if len(before) else 0)
    after = np.flatnonzero(angle[peak:] <= low)
    end = command + peak + (int(after[0]) if len(after) else len(angle) - 1 - peak)
    return max(start, lo), min(end, hi)


def detect_phases(t: np.ndarray, positions: np.ndarray, quaternions: np.ndarray, gripper: np.ndarray,
                  pour_commands: list[int] | None = None,
                  params: PhaseParameters | None = None) -> PhaseTimeline | None:
    """The phases of a demonstration, or None when its hand actions do not form pick-and-places.

    ``positions`` (n, 3) and ``quaternions`` (n, 4) are the averaged samples; ``gripper``
    (n,) 0/1; ``pour_commands`` sample indices of "start to pour" commands.
    """
    p = params or PhaseParameters()
    t = np.asarray(t, dtype=float)
    pos = np.asarray(positions, dtype=float)
    n = len(t)
    hands = hand_events(t, pos, gripper, p)
    if not hands.grasps:
        return None
    rate = (n - 1) / max(t[-1] - t[0], 1e-9)
    speed = phase_speed(t, pos, max(1, int(round(0.1 * rate))))
    floor = rest_floor(speed, p)
    b = _Builder(n)
    pours: list[tuple[int, int]] = []
    v_fine = fine_speed(speed, pos, list(hands.grasps) + list(hands.releases), floor, p)
    start_moves = movements(speed, 0, hands.grasps[0], floor, p)
    first_motion = onset(speed, start_moves[0]) if start_moves else 0
    releases = list(hands.releases)
    prev_release = None
    for k, g in enumerate(hands.grasps):
        r = releases[k] if k < len(releases) else None
        # --- empty hand: retreat (after a release), reach, fine grasp
        lo = prev_release if prev_release is not None else 0
        moves = movements(speed, lo, g, floor, p)
        if prev_release is not None and moves:
            first = moves[0]
            zone = (lo, max(lo, zone_between(speed, None, first, lo, g, floor, p)[1]))
            b.change(Phase.RETREAT, zone, at=lo, cycle=k - 1)
            disp = pos[first.last] - pos[first.first]
            path = max(float(np.linalg.norm(disp)), 1e-9)
            toward = np.linalg.norm(pos[first.first] - pos[g]) - np.linalg.norm(pos[first.last] - pos[g])
            if disp[2] >= 0.6 * path or toward < 0.3 * path:
                nxt = moves[1] if len(moves) > 1 else None
                b.change(Phase.REACH, zone_between(speed, first, nxt, lo, g, floor, p), cycle=k)
                moves = moves[1:]
            else:
                b.change(Phase.REACH, (b.since, b.since), at=b.since, cycle=k)
        elif prev_release is not None:
            b.change(Phase.REACH, (b.since, b.since), at=b.since, cycle=k)
        tried = tuple(pos[i] for i in hands.ignored if lo < i < g)  # a re-grasp's first try
        split = _fine_split(moves, pos, pos[g], speed, floor, rate, p, v_fine, tried, grasp=True)
        gross = moves[split - 1] if split > 0 else None
        fine = moves[split] if split < len(moves) else None
        if gross is None:
            b.change(Phase.FINE_GRASP, (b.since, b.since), at=b.since)
        else:
            zone = _fine_start(t, pos, speed, gross, fine, lo, g, floor, rate, p)
            b.change(Phase.FINE_GRASP, zone, at=_fine_at(zone, fine, p),
                     options=_fine_options(t, pos, speed, moves, split, lo, g, floor, rate, p))
        if r is None:
            break
        # --- holding: lift, transport legs, pours, descent, fine place
        held = movements(speed, g, r, floor, p)
        # the hand settling as it closes (a small movement that does not rise) is not the lift's
        # start: the lift is looked for after it
        while len(held) > 1 and _settles(pos, held[0], p):
            held = held[1:]
        first = held[0] if held else None
        # the grasp ends with its close (the reference segments at the hand action, §3.3.1.1);
        # the zone runs on to where the lift starts
        zone = (g, onset(speed, first)) if first is not None else (g, r)
        b.change(Phase.LIFT, zone, at=g)
        lift_end = b.since
        if held:
            burst_of = {k: n for n, group in enumerate(bursts(speed, held, floor, rate, p)) for k in group}
            rising = 0
            while rising < len(held):
                m = held[rising]
                disp = pos[m.last] - pos[m.first]
                path = max(float(np.linalg.norm(disp)), 1e-9)
                if disp[2] < p.lift_vertical_share * path:
                    # a small correction that joins the lift without a rest is the lift's own
                    if (p.lift_corrections and rising and burst_of[rising] == burst_of[rising - 1]
                            and path < p.lift_clear_m):
                        rising += 1
                        continue
                    break
                # once the object is clear of its support, a movement that goes more sideways than up,
                # and further sideways than the object has been lifted, carries it on: the transport
                # has begun (a small correction of the lift's height stays the lift)
                side = float(np.linalg.norm(disp[:2]))
                risen = pos[m.first, 2] - pos[g, 2]
                if rising and risen >= p.lift_clear_m and disp[2] < side and side > risen:
                    break
                rising += 1
            if rising:
                after = held[rising] if rising < len(held) else None
                zone = zone_between(speed, held[rising - 1], after, g, r, floor, p)
                lift_end = middle(zone)
                b.change(Phase.TRANSPORT, zone, leg="place")
                rest = held[rising:]
            else:
                m = held[0]
                z0 = pos[g, 2]
                risen = np.flatnonzero((pos[m.first:m.last + 1, 2] - z0 >= p.lift_clear_m))
                v = np.gradient(pos[m.first:m.last + 1], axis=0)
                level = np.linalg.norm(v[:, :2], axis=1) > np.abs(v[:, 2])
                ok = [i for i in risen if level[i]]
                at = m.first + (int(ok[0]) if ok else 0)
                at = max(at, b.since)
                lift_end = at
                b.change(Phase.TRANSPORT, (at, at), at=at, leg="place")
                rest = held
        else:
            rest = []
        # pours commanded while holding
        legs_end = lift_end
        for c in sorted(i for i in (pour_commands or []) if g < i < r):
            span = _pour_interval(quaternions, c, max(c - int(rate), legs_end), r, p)
            if span is None:
                continue
            s0, s1 = span
            before = [m for m in rest if m.top < s0]
            after = [m for m in rest if m.top > s1]
            arrive = zone_between(speed, before[-1] if before else None, None, legs_end, s0, floor, p)
            z_in = (arrive[0], max(arrive[0], s0))
            # the transport before the pour goes to where the pour happens
            if b.current == Phase.TRANSPORT:
                b.leg = "pour"
            b.change(Phase.POUR, z_in, at=max(middle(z_in), b.since + 1))
            leave = zone_between(speed, None, after[0] if after else None, s1, r, floor, p)
            b.change(Phase.TRANSPORT, (s1, max(s1, leave[1])), at=middle((s1, max(s1, leave[1]))), leg="place")
            pours.append((s0, s1))
            legs_end = b.since
            rest = after
        rest = [m for m in rest if m.top > legs_end]
        tried = tuple(pos[i] for i in hands.ignored if legs_end < i < r)
        split = _fine_split(rest, pos, pos[r], speed, floor, rate, p, v_fine, tried)
        gross = rest[split - 1] if split > 0 else None
        fine = rest[split] if split < len(rest) else None
        place_options: list[tuple[int, tuple[int, int]]] = []
        if gross is None:
            place_zone = (b.since, b.since)
        else:
            place_zone = _fine_start(t, pos, speed, gross, fine, legs_end, r, floor, rate, p)
            place_options = _fine_options(t, pos, speed, rest, split, legs_end, r, floor, rate, p)
        place_at = _fine_at(place_zone, fine, p)
        # descent: the gross movements before the fine place that go mostly down; else the last
        # part of the last one that falls more than it moves sideways
        fine_at = max(place_at, b.since)
        before_fine = rest[:split]
        down = len(before_fine)
        while down > 0:
            m = before_fine[down - 1]
            disp = pos[m.last] - pos[m.first]
            if -disp[2] < p.lift_vertical_share * max(float(np.linalg.norm(disp)), 1e-9):
                break
            down -= 1
        if 0 < down < len(before_fine):
            zone = zone_between(speed, before_fine[down - 1], before_fine[down], legs_end, r, floor, p)
            if middle(zone) > b.since:
                b.change(Phase.DESCENT, zone)
        elif down == len(before_fine) and fine_at > b.since:
            drop = pos[b.since:fine_at + 1, 2] - pos[fine_at, 2]
            side = np.linalg.norm(pos[b.since:fine_at + 1, :2] - pos[fine_at, :2], axis=1)
            falling = side <= p.descent_slope * drop + p.descent_slack_m
            k0 = len(falling) - 1
            while k0 > 0 and falling[k0 - 1]:
                k0 -= 1
            if drop[k0] >= p.descent_min_m and k0 > 0:
                at = b.since + k0
                b.change(Phase.DESCENT, (at, at), at=at)
        b.change(Phase.FINE_PLACE, place_zone, at=place_at, options=place_options)
        prev_release = r
        if k == len(hands.grasps) - 1:
            after_moves = movements(speed, r, n - 1, floor, p)
            zone = zone_between(speed, None, after_moves[0], r, n - 1, floor, p) if after_moves else (r, r)
            b.change(Phase.RETREAT, (r, max(r, zone[1])), at=r, cycle=k)
    segments, changes = b.finish()
    return PhaseTimeline(segments, changes, speed, hands, pours, first_motion)
