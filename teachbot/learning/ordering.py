"""Any-order subtasks executed in the order the current setup favours (beyond §3.3.4).

The reference always replays the subtasks in the demonstrated order. When the task
structure says that sibling subtasks may be done in any order (``TaskKnowledge.relationships``,
e.g. "lay out knife" and "lay out fork" under "lay out table"), the robot may instead
do them in the order whose adapted path is shortest for the objects as they lie now.

* ``slice_generalized`` — the part of Γ_W over a range of samples, re-based so that
  ``adapt`` treats its first engagement as the first one (merging from a given pose);
* ``adapt_in_order`` — the task path with the blocks of an any-order node in a given
  order, each piece adapted from the pose where the previous one ended;
* ``shortest_order`` — the order with the shortest adapted path;
* ``any_order_blocks`` — the sample ranges of the children of every any-order node,
  from the task tree, the relationships and the primitive spans of the learning result.

How a piece is joined to the previous one: a piece that starts at Γ_W sample s > 0 is
adapted over the samples [s−1, end) from the previous end pose Y, and its first point
(which is Y itself) is dropped, so the first point kept is one taught step away from Y
and every Γ_W sample appears once in the path. A piece that starts at sample 0 but is not
executed first keeps its first point (a repetition of Y). The first piece starts at the
robot's pose, as ``adapt`` does. The first engagement of every piece is blended as
``adapt`` blends the first engagement of a task: its object-oriented frame pivots on the
pose it starts from and its λ2 merges from that pose (Fig 3-5, eqs. 3-17, 3-21); its
p and q indices are recomputed from the piece's start (§5.2.3). In the demonstration
setup with the taught order this gives Γ_W back whatever the blocks.

Pure numpy/scipy. Poses are (x, y, z, qx, qy, qz, qw) in metres, scipy's quaternion order.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import fields, replace

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.learning.adaptation import (
    AdaptationError,
    TaskPath,
    adapt,
    as_pose,
    frame_pairs,
    oriented_frame,
    taught_speeds,
)
from teachbot.learning.generalization import (
    Blending,
    BlendingIndices,
    FrameTrajectory,
    GeneralizedTrajectory,
    blending_indices,
    blending_weights,
    express_in,
)
from teachbot.learning.motion import consistent_signs, cumulative_distance
from teachbot.learning.parameters import LearningParameters
from teachbot.learning.task import TaskNode, TaskStructure

#: metres of path that one radian of end-effector rotation counts as in ``shortest_order``
ROTATION_WEIGHT_M_PER_RAD = 0.02
#: relative margin by which another order must be shorter than the taught one to be preferred
_TIE = 1e-9


# ---------------------------------------------------------------- slicing Γ_W

def _full_blending(gen: GeneralizedTrajectory) -> Blending:
    if gen.blending is not None:
        return gen.blending
    return blending_weights(cumulative_distance(np.asarray(gen.positions, dtype=float)), gen.indices)


def _cut_frame(frame: FrameTrajectory, lo: int, hi: int, k: int) -> FrameTrajectory:
    return replace(frame, engagement=k, positions=np.asarray(frame.positions[lo:hi], dtype=float).copy(),
                   quaternions=np.asarray(frame.quaternions[lo:hi], dtype=float).copy())


def _slice(gen: GeneralizedTrajectory, start: int, end: int, keep_from: int,
           engagement_samples: Sequence[int] | None, params: LearningParameters | None) -> GeneralizedTrajectory:
    """Γ_W over [start, end); engagements (and their docking poses) are kept when
    keep_from ≤ h < end."""
    n = len(gen.t)
    if not (0 <= start <= keep_from < end <= n):
        raise AdaptationError(f"the sample range [{start}, {end}) does not lie within Γ_W's {n} samples.")
    params = params or LearningParameters()
    pos = np.asarray(gen.positions, dtype=float)[start:end].copy()
    quat = np.asarray(gen.quaternions, dtype=float)[start:end].copy()
    full = _full_blending(gen)
    lam1 = np.asarray(full.lambda1, dtype=float)[start:end].copy()
    lam2 = np.asarray(full.lambda2, dtype=float)[start:end].copy()
    kept = [(ix, of, gf) for ix, of, gf in frame_pairs(gen, engagement_samples) if keep_from <= ix.h < end]
    indices: list[BlendingIndices] = []
    object_frames: list[FrameTrajectory] = []
    oriented_frames: list[FrameTrajectory] = []
    for k, (ix, of, gf) in enumerate(kept):
        if k == 0 and start > 0:
            # the first engagement inside becomes the task's first: its segment runs from the
            # slice's first sample, its object-oriented frame pivots on the pose there (Fig 3-5)
            # and p, q are measured from there (§5.2.3)
            b, h = max(ix.b - start, 0), ix.h - start
            d = cumulative_distance(pos)
            first = blending_indices(d, [(b, h)], params.blend_p_fraction, params.blend_q_fraction)[0]
            weights = blending_weights(d, [first])
            lam1[:h + 1], lam2[:h + 1] = weights.lambda1[:h + 1], weights.lambda2[:h + 1]
            indices.append(first)
            frame = oriented_frame(pos[0], np.asarray(of.frame, dtype=float)[:3])
            gp, gq = express_in(frame, pos, quat)
            oriented_frames.append(FrameTrajectory(gf.kind, gf.object_index, 0, frame, gp, gq))
        else:
            indices.append(BlendingIndices(previous=max(ix.previous - start, 0), p=ix.p - start, q=ix.q - start,
                                           b=ix.b - start, h=ix.h - start))
            oriented_frames.append(_cut_frame(gf, start, end, k))
        object_frames.append(_cut_frame(of, start, end, k))
    critical = [(max(b, start) - start, min(h, end - 1) - start) for b, h in gen.critical
                if h >= keep_from and b < end]
    docking = [replace(dk, start=max(dk.start - start, 0), end=dk.end - start) for dk in gen.docking
               if keep_from <= dk.end < end]
    return GeneralizedTrajectory(t=np.asarray(gen.t, dtype=float)[start:end].copy(), positions=pos,
                                 quaternions=quat, docking=docking, critical=critical,
                                 object_frames=object_frames, oriented_frames=oriented_frames, indices=indices,
                                 blending=Blending(lam1, lam2), time_scale=gen.time_scale,
                                 derivative_window=gen.derivative_window)


def slice_generalized(gen: GeneralizedTrajectory, start: int, end: int, *,
                      engagement_samples: Sequence[int] | None = None,
                      params: LearningParameters | None = None) -> GeneralizedTrajectory:
    """The part of Γ_W over the samples [start, end), ready for ``adapt``.

    Every per-sample array (positions, quaternions, λ1, λ2, the frame trajectories) is cut
    to the range; sample indices (critical ranges, docking starts and ends, blending
    indices) count from ``start``; ``t`` keeps the taught times of the samples. Only the
    engagements whose h lies in the range are kept, each with its object and
    object-oriented frames, one to one with the blending indices (so ``adapt`` needs no
    engagement samples for the slice) and numbered from 0. ``engagement_samples`` pairs
    ``gen``'s frames with its engagements as in ``adapt`` (needed when they are not one to
    one, as for a LearningResult: the samples of its engagements that name an object).

    When ``start`` > 0 the first engagement inside becomes the first one of the task: its
    segment begins at the slice's first sample, its p and q are recomputed from there with
    ``params``' fractions (§5.2.3) and its λ1, λ2 with them (eqs. 3-17, 3-21), and its
    object-oriented frame pivots on Γ_W's position there (Fig 3-5), so ``adapt`` merges it
    from the pose it is given, and started from Γ_W's own pose there it gives Γ_W back.
    Critical ranges that reach into the slice are clipped to it. A slice that holds no
    engagement is valid but ``adapt`` refuses it (nothing to adapt to).
    """
    return _slice(gen, int(start), int(end), int(start), engagement_samples, params)


# ---------------------------------------------------------------- adapting pieces

def _carried(sub: GeneralizedTrajectory, y: np.ndarray, scheme: str) -> TaskPath:
    """A piece that engages nothing: the taught motion carried to start at ``y`` (translation
    added, rotation composed in place, as ``adapt`` carries the motion before a first engagement)."""
    n = len(sub.t)
    base_p = np.asarray(sub.positions, dtype=float)
    base_r = Rotation.from_quat(sub.quaternions)
    pos = base_p + (y[:3] - base_p[0])
    quat = consistent_signs((Rotation.from_quat(y[3:]) * base_r[0].inv() * base_r).as_quat())
    critical = np.zeros(n, dtype=bool)
    for b, h in sub.critical:
        critical[b:h + 1] = True
    v, w = taught_speeds(np.asarray(sub.t, dtype=float), base_p, np.asarray(sub.quaternions, dtype=float))
    return TaskPath(t=np.asarray(sub.t, dtype=float).copy(), positions=pos, quaternions=quat,
                    lambda1=np.zeros(n), lambda2=np.ones(n), critical=critical, segment=np.zeros(n, dtype=int),
                    engagements=[], linear_speed=v, angular_speed=w, scheme=scheme, frames=[])


class _Pieces:
    """Adapts pieces of Γ_W from given start poses, remembering what it computed."""

    def __init__(self, gen: GeneralizedTrajectory, objects: Mapping, names, scheme: str, engagement_samples,
                 params: LearningParameters | None = None) -> None:
        self.gen, self.objects, self.names, self.scheme = gen, objects, names, scheme
        self.engagement_samples = engagement_samples
        self.params = params
        self._memo: dict = {}

    def piece(self, start: int, end: int, y: np.ndarray, first: bool) -> tuple[TaskPath, np.ndarray, int]:
        """(adapted path, Γ_W sample of each of its points, points to drop in front)."""
        overlap = (not first) and start > 0
        key = (start, end, overlap, y.tobytes())
        if key not in self._memo:
            lo = start - 1 if overlap else start
            sub = _slice(self.gen, lo, end, start, self.engagement_samples, self.params)
            if sub.indices:
                path = adapt(sub, self.objects, y, names=self.names, scheme=self.scheme)
            else:
                path = _carried(sub, y, self.scheme)
            self._memo[key] = (path, np.arange(lo, end), 1 if overlap else 0)
        return self._memo[key]


def _end_pose(path: TaskPath) -> np.ndarray:
    return np.concatenate([path.positions[-1], path.quaternions[-1]])


def _plan(gen: GeneralizedTrajectory, blocks: Sequence[tuple[int, int]], order: Sequence[int]) -> list[tuple[int, int]]:
    """Prefix, blocks in ``order``, suffix, as sample ranges (empty prefix/suffix left out)."""
    n = len(gen.t)
    blocks = [(int(a), int(b)) for a, b in blocks]
    if not blocks:
        raise AdaptationError("there are no blocks to order.")
    for a, b in blocks:
        if not 0 <= a < b <= n:
            raise AdaptationError(f"the block [{a}, {b}) is empty or lies outside Γ_W's {n} samples.")
    for (_, b), (a, _) in itertools.pairwise(blocks):
        if a != b:
            raise AdaptationError("the blocks must be adjacent sample ranges, in the taught order.")
    for cut in {a for a, _ in blocks} | {blocks[-1][1]}:
        for b, h in gen.critical:
            # an approach that starts right at the previous release (b = cut − 1) loses only that sample
            if b < cut - 1 and cut <= h:
                raise AdaptationError(f"a block boundary at sample {cut} cuts the critical episode [{b}, {h}]; "
                                      f"blocks must keep each approach and its engagement together.")
    order = [int(i) for i in order]
    if sorted(order) != list(range(len(blocks))):
        raise AdaptationError(f"the order {tuple(order)} is not a permutation of the {len(blocks)} blocks.")
    out = [(0, blocks[0][0])] if blocks[0][0] > 0 else []
    out += [blocks[i] for i in order]
    if blocks[-1][1] < n:
        out.append((blocks[-1][1], n))
    return out


def _concatenate(gen: GeneralizedTrajectory, parts: list[tuple[TaskPath, np.ndarray, int]], scheme: str) -> TaskPath:
    t_all = np.asarray(gen.t, dtype=float)
    ts, cols, engagements, frames, sources = [], {k: [] for k in ("positions", "quaternions", "lambda1", "lambda2",
                                                                  "critical", "segment", "linear_speed",
                                                                  "angular_speed")}, [], [], []
    count = 0  # path points so far
    k_offset = 0  # engagements so far
    clock = None
    for path, src, drop in parts:
        keep = src[drop:]
        if clock is None:  # the path starts at the taught start time
            offset = float(t_all[0] - t_all[keep[0]])
        else:  # continue the clock by the taught spacing before the first point kept
            s = int(keep[0])
            gap = t_all[s] - t_all[s - 1] if s > 0 else (t_all[1] - t_all[0] if len(t_all) > 1 else 0.0)
            offset = float(clock + gap - t_all[s])
        times = t_all[keep] + offset
        ts.append(times)
        clock = float(times[-1])
        for name, values in cols.items():
            values.append(np.asarray(getattr(path, name))[drop:])
        cols["segment"][-1] = cols["segment"][-1] + k_offset
        engagements += [count + h - drop for h in path.engagements]
        frames += list(path.frames)
        sources.append(keep)
        count += len(keep)
        k_offset += len(path.engagements)
    if engagements and engagements[-1] == count - 1 and len(parts) > 1:
        # the hand acts at the last point (a block that ends at its engagement was done last):
        # hold the pose one more sample, so that the end of the path is not the engagement
        last = int(sources[-1][-1])
        gap = t_all[last] - t_all[last - 1] if last > 0 else (t_all[1] - t_all[0] if len(t_all) > 1 else 0.0)
        ts.append(np.array([clock + gap]))
        for name, value in (("lambda1", 0.0), ("lambda2", 1.0), ("critical", False), ("segment", k_offset),
                            ("linear_speed", 0.0), ("angular_speed", 0.0)):
            cols[name].append(np.array([value]))
        cols["positions"].append(cols["positions"][-1][-1:].copy())
        cols["quaternions"].append(cols["quaternions"][-1][-1:].copy())
        sources.append(np.array([last]))
    quat = consistent_signs(np.concatenate(cols["quaternions"]))
    source = np.concatenate(sources).astype(int)
    kwargs = {name: np.concatenate(values) for name, values in cols.items()}
    kwargs.update(quaternions=quat, critical=kwargs["critical"].astype(bool), segment=kwargs["segment"].astype(int),
                  t=np.concatenate(ts), engagements=engagements, scheme=scheme, frames=frames)
    if "source" in {f.name for f in fields(TaskPath)}:
        return TaskPath(**kwargs, source=source)
    out = TaskPath(**kwargs)
    out.source = source  # until TaskPath declares the field
    return out


def adapt_in_order(gen: GeneralizedTrajectory, objects: Mapping, robot_pose, blocks: Sequence[tuple[int, int]],
                   order: Sequence[int], *, names: Sequence[str | None] | None = None, scheme: str = "II",
                   engagement_samples: Sequence[int] | None = None,
                   params: LearningParameters | None = None) -> TaskPath:
    """The task path with the any-order ``blocks`` executed in ``order``.

    ``blocks`` are adjacent sample ranges (start, end) of Γ_W in the taught order (the
    children of one any-order node, e.g. from ``any_order_blocks``); ``order`` is a
    permutation of range(len(blocks)), e.g. (1, 0) to do the second child first. The samples
    before the first block and after the last are pieces of their own that stay in place.
    Each piece is adapted with ``adapt`` (its slice from ``slice_generalized``) from the
    pose where the previous piece ended (the first from ``robot_pose``); a piece that
    engages no object is the taught motion carried to that pose. ``objects``, ``names``,
    ``scheme`` and ``engagement_samples`` are as for ``adapt``.

    The pieces are joined into one TaskPath: ``t`` starts at Γ_W's first time and
    continues the clock from piece to piece with the taught sample spacing; ``engagements``
    are indices into the path, in execution order; ``segment`` counts the engagements of
    the whole path (a piece's tail belongs to the next engagement's segment, the last tail
    to K); λ1, λ2, critical and the taught speeds are the pieces'; ``frames`` follow the
    execution order; ``source`` holds the Γ_W sample of every path point. When the path
    would end at an engagement (a block that ends where its hand acts was done last), one
    point holding that pose is appended (same source, λ1 = 0, not critical), so that the
    end of the path is not an engagement. Block boundaries must not cut a critical episode
    (``AdaptationError``). With one block covering all of Γ_W the result is ``adapt``'s path.
    """
    pieces = _Pieces(gen, objects, names, scheme, engagement_samples, params)
    y = as_pose(robot_pose)
    parts = []
    for i, (a, b) in enumerate(_plan(gen, blocks, order)):
        part = pieces.piece(a, b, y, first=(i == 0))
        parts.append(part)
        y = _end_pose(part[0])
    return _concatenate(gen, parts, scheme)


# ---------------------------------------------------------------- choosing the order

def path_cost(positions: np.ndarray, quaternions: np.ndarray,
              rotation_weight: float = ROTATION_WEIGHT_M_PER_RAD) -> float:
    """Translation length (m) of a path plus ``rotation_weight`` metres per radian turned."""
    positions = np.asarray(positions, dtype=float)
    if len(positions) < 2:
        return 0.0
    length = float(np.sum(np.linalg.norm(np.diff(positions, axis=0), axis=1)))
    q = np.asarray(quaternions, dtype=float)
    cos = np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=1)), 0.0, 1.0)
    return length + rotation_weight * float(np.sum(2.0 * np.arccos(cos)))


def shortest_order(gen: GeneralizedTrajectory, objects: Mapping, robot_pose, blocks: Sequence[tuple[int, int]], *,
                   names: Sequence[str | None] | None = None, scheme: str = "II",
                   engagement_samples: Sequence[int] | None = None, max_permutations: int = 720,
                   rotation_weight: float = ROTATION_WEIGHT_M_PER_RAD,
                   params: LearningParameters | None = None, margin_m: float = 0.0,
                   margin_fraction: float = 0.0) -> tuple[int, ...]:
    """The order of ``blocks`` (as for ``adapt_in_order``) whose adapted path is shortest.

    The taught order stays unless another is shorter by at least ``margin_m`` and
    ``margin_fraction`` of the taught order's cost (a teacher would not want the order changed
    for a few centimetres, and a moved block meets the setup in a state it was not taught in).

    The cost is ``path_cost`` of the whole path (prefix and suffix included): its length
    plus ``rotation_weight`` metres per radian of rotation. Every order is tried when
    there are at most ``max_permutations`` of them; beyond, a greedy order is built (each
    next block the one whose adapted piece, from where the previous ended, exceeds its
    taught length the least) and kept only if it beats the taught order. Another order must be shorter by more than a relative 1e-9 to replace the
    taught one; among equal others the one closest to it (lexicographically) is kept.
    """
    n = len(gen.t)
    m = len(blocks)
    _plan(gen, blocks, range(m))  # validates the blocks
    pieces = _Pieces(gen, objects, names, scheme, engagement_samples, params)
    y0 = as_pose(robot_pose)
    blocks = [(int(a), int(b)) for a, b in blocks]
    prefix = (0, blocks[0][0]) if blocks[0][0] > 0 else None
    suffix = (blocks[-1][1], n) if blocks[-1][1] < n else None
    cost_memo: dict = {}

    def step(rng: tuple[int, int], y: np.ndarray, first: bool) -> tuple[float, np.ndarray]:
        key = (rng, first, y.tobytes())
        if key not in cost_memo:
            path, _, _ = pieces.piece(rng[0], rng[1], y, first)
            cost_memo[key] = (path_cost(path.positions, path.quaternions, rotation_weight), _end_pose(path))
        return cost_memo[key]

    if prefix is not None:
        head_cost, head_end = step(prefix, y0, True)
    else:
        head_cost, head_end = 0.0, y0

    def total(order: Sequence[int]) -> float:
        cost, y, first = head_cost, head_end, prefix is None
        for i in order:
            c, y = step(blocks[i], y, first)
            cost, first = cost + c, False
        if suffix is not None:
            cost += step(suffix, y, False)[0]
        return cost

    taught = tuple(range(m))
    taught_cost = total(taught)
    best, best_cost = taught, taught_cost

    def worth(order: tuple[int, ...], cost: float) -> tuple[int, ...]:
        saving = taught_cost - cost
        if saving > _TIE * max(abs(taught_cost), 1.0) and saving >= margin_m and saving >= margin_fraction * taught_cost:
            return order
        return taught

    if math.factorial(m) <= max_permutations:
        for order in itertools.permutations(range(m)):
            c = total(order)
            if c < best_cost - _TIE * max(abs(best_cost), 1.0):
                best, best_cost = tuple(order), c
        return worth(best, best_cost)
    order: list[int] = []
    y, first = head_end, prefix is None
    left = list(range(m))
    # a block's own taught length is paid in any order: choose by what comes on top of it
    own = [path_cost(gen.positions[a:b], gen.quaternions[a:b], rotation_weight) for a, b in blocks]
    while left:
        extra = [step(blocks[i], y, first)[0] - own[i] for i in left]
        i = left[int(np.argmin(extra))]  # ties: the earliest taught block
        order.append(i)
        left.remove(i)
        y, first = step(blocks[i], y, first)[1], False
    return worth(tuple(order), total(order))


# ---------------------------------------------------------------- blocks from the task structure

def _sample_after(t: np.ndarray, time: float) -> int:
    """Samples up to and including the one nearest ``time`` (a span's end belongs to it)."""
    if time <= t[0]:
        return 0
    i = int(np.clip(np.searchsorted(t, time), 0, len(t) - 1))
    if i > 0 and abs(t[i - 1] - time) <= abs(t[i] - time):
        i -= 1
    return i + 1


def any_order_blocks(relationships, spans: Sequence, t: np.ndarray,
                     task: TaskStructure | TaskNode) -> list[list[tuple[int, int]]]:
    """Sample ranges of the children of every any-order node of ``task``.

    ``relationships``: node name → "sequential" | "any_order" | "optional"
    (``TaskKnowledge.relationships``, as the teacher confirmed them; a TaskKnowledge is
    accepted too). ``spans``: one span per primitive subtask in task order, with ``start``
    and ``end`` in seconds (``LearningResult.spans``). ``t``: the demonstration's sample
    times (``LearningResult.demo.t``; Γ_W has the same samples, but retiming may have
    changed its times). ``task``: the TaskStructure (or its root TaskNode) the spans belong to.

    A child's range runs from its first primitive's start to its last primitive's end,
    [start, end) in samples; a sample belongs to the span whose end is nearest at or after
    it, so the sample where a span's last hand action happens stays in that span and the
    children's ranges are adjacent. One list per any-order node, in pre-order of the tree,
    each in the taught order; children whose spans are empty are left out, and a node with
    fewer than two children left is skipped.
    """
    rel = getattr(relationships, "relationships", relationships) or {}
    root = task.root if isinstance(task, TaskStructure) else task
    t = np.asarray(t, dtype=float)
    spans = list(spans)
    out: list[list[tuple[int, int]] | None] = []
    counter = [0]

    def walk(node: TaskNode) -> tuple[int, int]:
        """(first, last) primitive index of ``node``'s subtree; collects any-order nodes in pre-order."""
        if node.primitive:
            j = counter[0]
            counter[0] += 1
            return j, j
        slot = len(out)
        out.append(None)  # this node's place, before its descendants'
        ranges = [walk(c) for c in node.children]
        if rel.get(node.name) == "any_order" and len(ranges) > 1:
            blocks = []
            for first, last in ranges:
                if last >= len(spans):
                    raise AdaptationError("there are fewer primitive spans than primitive subtasks.")
                a, b = _sample_after(t, float(spans[first].start)), _sample_after(t, float(spans[last].end))
                if b > a:
                    blocks.append((a, b))
            if len(blocks) > 1:
                out[slot] = blocks
        return ranges[0][0], ranges[-1][1]

    walk(root)
    return [blocks for blocks in out if blocks is not None]
