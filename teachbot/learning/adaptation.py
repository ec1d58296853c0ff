"""Adaptation of a learned task path to a new setup (§3.3.4), pure numpy/scipy.

* ``adapt`` — the task path X̃_i for the current object poses: Scheme II (object-oriented
  and object frames, eqs. 3-18 and 3-20, the default) or Scheme I (world and object
  frames, eqs. 3-16 and 3-19), weighted by λ1 (eq. 3-17) and λ2 (eq. 3-21). The path
  merges from the robot's current pose before the first engagement and follows the
  demonstrated departure, relative to the object just engaged, after every later one.

Following the path (§3.3.4.4) is the run's business, in :mod:`teachbot.execution.following`.

Poses are (x, y, z, qx, qy, qz, qw) in metres, scipy's quaternion order.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.errors import TeachbotError
from teachbot.learning.generalization import (
    FrameTrajectory,
    GeneralizedTrajectory,
    blending_weights,
)
from teachbot.learning.motion import consistent_signs, cumulative_distance

SCHEMES = ("I", "II")


class AdaptationError(TeachbotError):
    """The task cannot be adapted to the current setup as it stands."""


class MissingObjectError(AdaptationError):
    """An object the task engages is not among the current setup's object poses."""

    def __init__(self, name: str) -> None:
        self.name = name
        super().__init__(f"I cannot find the {name} in the current setup; please put it in my workspace "
                         f"and tell me when it is ready.")


@dataclass
class TaskPath:
    """The task path X̃_i for one setup: one sample per sample of Γ_W.

    ``t`` are Γ_W's taught times; ``linear_speed`` and ``angular_speed`` the taught speed
    magnitudes v_i, ω_i (from sample i to i+1) that the follower keeps; ``segment`` is the
    engagement k (0-based) whose blending a sample belongs to (K for the tail after the last
    engagement); ``engagements`` the samples h_k where the hand acts.
    """

    t: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    lambda1: np.ndarray
    lambda2: np.ndarray
    critical: np.ndarray  # bool per sample
    segment: np.ndarray
    engagements: list[int]
    linear_speed: np.ndarray
    angular_speed: np.ndarray
    scheme: str = "II"
    #: the world pose of every frame used, per engagement: (object frame, object-oriented frame)
    frames: list[tuple[tuple[float, ...], tuple[float, ...]]] = field(default_factory=list)
    #: the Γ_W sample each path point came from (``adapt``: 0..n-1; concatenated paths keep theirs)
    source: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.source is None:
            self.source = np.arange(len(self.t))
        else:
            self.source = np.asarray(self.source, dtype=int)

    @property
    def n(self) -> int:
        return len(self.t)


# ---------------------------------------------------------------- pose helpers

def as_pose(value) -> np.ndarray:
    p = np.asarray(value, dtype=float).reshape(-1)
    if p.shape != (7,) or not np.all(np.isfinite(p)):
        raise AdaptationError(f"a pose must be 7 finite numbers (x, y, z, qx, qy, qz, qw), got {value!r}.")
    norm = np.linalg.norm(p[3:])
    if norm < 1e-9:
        raise AdaptationError(f"the pose {value!r} has a zero quaternion.")
    p[3:] /= norm
    return p


def oriented_frame(pivot: np.ndarray, toward: np.ndarray) -> tuple[float, ...]:
    """Object-oriented frame (Fig 3-5): origin at ``pivot``, Z vertical, X horizontal toward
    ``toward`` (built as the learner builds it, so the demonstration setup gives the same frame)."""
    dx, dy = float(toward[0] - pivot[0]), float(toward[1] - pivot[1])
    yaw = float(np.arctan2(dy, dx)) if abs(dx) + abs(dy) > 1e-9 else 0.0
    return tuple(float(v) for v in np.concatenate([np.asarray(pivot, dtype=float),
                                                   Rotation.from_euler("z", yaw).as_quat()]))


def _blend(pa: np.ndarray, ra: Rotation, pb: np.ndarray, rb: Rotation, w: np.ndarray):
    """(1 − w)·A + w·B per sample: positions linearly, orientations along the shortest arc."""
    w = np.asarray(w, dtype=float)
    pos = (1.0 - w)[:, None] * pa + w[:, None] * pb
    rot = ra * Rotation.from_rotvec(w[:, None] * (ra.inv() * rb).as_rotvec())
    return pos, rot


def taught_speeds(t: np.ndarray, positions: np.ndarray, quaternions: np.ndarray):
    """v_i and ω_i: linear and angular speed magnitudes from sample i to i+1 (the last repeats)."""
    dt = np.maximum(np.diff(t), 1e-9)
    lin = np.linalg.norm(np.diff(positions, axis=0), axis=1) / dt
    q = consistent_signs(quaternions)
    cos = np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=1)), 0.0, 1.0)
    ang = 2.0 * np.arccos(cos) / dt
    return np.append(lin, lin[-1] if len(lin) else 0.0), np.append(ang, ang[-1] if len(ang) else 0.0)


# ---------------------------------------------------------------- task path

def _frame_pose(frame: FrameTrajectory, objects: Mapping, names: Sequence[str | None] | None) -> np.ndarray:
    idx = frame.object_index
    name = names[idx] if names is not None and idx is not None and idx < len(names) else None
    for key in (name, idx):
        if key is not None and key in objects:
            return as_pose(objects[key])
    raise MissingObjectError(name or f"object {idx}")


def frame_pairs(gen: GeneralizedTrajectory, engagement_samples: Sequence[int] | None):
    """(BlendingIndices, object frame, object-oriented frame) per blended engagement, in order."""
    if engagement_samples is not None:
        by_h = {}
        for h, of, gf in zip(engagement_samples, gen.object_frames, gen.oriented_frames):
            by_h.setdefault(int(h), (of, gf))
        out = []
        for ix in gen.indices:
            if ix.h not in by_h:
                raise AdaptationError(f"no frame is known for the engagement at sample {ix.h}.")
            out.append((ix, *by_h[ix.h]))
        return out
    if len(gen.indices) != len(gen.object_frames) or len(gen.oriented_frames) != len(gen.object_frames):
        raise AdaptationError("the blending indices do not pair with the object frames one to one; "
                              "give the engagement samples.")
    return list(zip(gen.indices, gen.object_frames, gen.oriented_frames))


def adapt(gen: GeneralizedTrajectory, objects: Mapping, robot_pose, *, names: Sequence[str | None] | None = None,
          scheme: str = "II", engagement_samples: Sequence[int] | None = None) -> TaskPath:
    """The task path for the current setup (§3.3.4.2, §3.3.4.3).

    ``objects`` maps an object's name (``names[object_index]``, the demonstration's object
    names) or its object index to its current pose; ``robot_pose`` is the robot's current
    pose Y(t) where the task starts. Per engagement k, over h_{k-1} < i ≤ h_k:

    * eq. 3-19 (Scheme I): X̃ = (1−λ1)·(λ2·A + (1−λ2)·X_i) + λ1·ᴼX̄ᵢᵏ,
    * eq. 3-20 (Scheme II): the same with X_i replaced by ᴳX̄ᵢᵏ,

    where A is ᴼX̄ᵢᵏ⁻¹ (the departure as demonstrated, relative to the object just
    engaged) for k > 1. For the first engagement A stands for the robot's current pose Y(t):
    the taught motion from the start (X_i, or ᴳX̄ᵢ¹ in Scheme II) shifted by the offset of Y
    from its first sample (translation added, rotation composed in place, so no lever arm
    swings the path). A = Y at i = 0, so the path starts at the robot; with the robot where
    the demonstration started A = X_i, and the demonstration setup gives Γ_W back. λ1 is
    eq. 3-17 (1 in the critical episodes, so they keep their pose relative to their object
    exactly), λ2 eq. 3-21 (1 at the start and at each departure). The object-oriented frame
    of the first engagement pivots on the robot's current position, later ones on the
    previous object (Fig 3-5).
    After the last engagement the path keeps the demonstrated departure relative to the
    last object (λ2 = 1): no later object would take over.
    """
    if scheme not in SCHEMES:
        raise AdaptationError(f"the blending scheme must be one of {', '.join(SCHEMES)}, not {scheme!r}.")
    if not gen.indices:
        raise AdaptationError("the learned task engages no object, so there is nothing to adapt.")
    y = as_pose(robot_pose)
    pairs = frame_pairs(gen, engagement_samples)
    n = len(gen.t)
    world_p = np.asarray(gen.positions, dtype=float)
    world_r = Rotation.from_quat(gen.quaternions)
    blending = gen.blending or blending_weights(cumulative_distance(world_p), gen.indices)
    lam1, lam2 = np.asarray(blending.lambda1, dtype=float), np.asarray(blending.lambda2, dtype=float)
    pos = np.zeros((n, 3))
    quat = np.zeros((n, 4))
    l1 = np.zeros(n)
    l2 = np.zeros(n)
    segment = np.zeros(n, dtype=int)
    frames: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
    prev_obj: FrameTrajectory | None = None
    prev_pose: np.ndarray | None = None
    for k, (ix, of, gf) in enumerate(pairs):
        obj_pose = _frame_pose(of, objects, names)
        pivot = y[:3] if prev_pose is None else prev_pose[:3]
        g_frame = oriented_frame(pivot, obj_pose[:3])
        o_frame = tuple(float(v) for v in obj_pose)
        frames.append((o_frame, g_frame))
        lo = 0 if k == 0 else ix.previous + 1
        seg = np.arange(lo, ix.h + 1)
        op, orr = of.to_world(o_frame)
        if scheme == "II":
            bp, bq = gf.to_world(g_frame)
        else:
            bp, bq = world_p, world_r.as_quat()
        base_p, base_r = bp[seg], Rotation.from_quat(bq[seg])
        if prev_obj is None:  # the robot's current pose: the taught start carried to it
            a_p = base_p + (y[:3] - base_p[0])
            a_r = Rotation.from_quat(y[3:]) * base_r[0].inv() * base_r
        else:
            pp, pq = prev_obj.to_world(tuple(float(v) for v in prev_pose))
            a_p, a_r = pp[seg], Rotation.from_quat(pq[seg])
        w1, w2 = lam1[seg].copy(), lam2[seg].copy()
        if k == 0:
            w2[0] = 1.0  # λ2(0) = 1: the path starts at the robot
        inner_p, inner_r = _blend(base_p, base_r, a_p, a_r, w2)
        p, r = _blend(inner_p, inner_r, op[seg], Rotation.from_quat(orr[seg]), w1)
        pos[seg], quat[seg] = p, r.as_quat()
        l1[seg], l2[seg], segment[seg] = w1, w2, k
        prev_obj, prev_pose = of, obj_pose
    last = pairs[-1][0].h
    if last + 1 < n:  # tail: the departure from the last object as demonstrated
        tail = np.arange(last + 1, n)
        tp, tq = prev_obj.to_world(tuple(float(v) for v in prev_pose))
        pos[tail], quat[tail] = tp[tail], tq[tail]
        l1[tail], l2[tail], segment[tail] = 0.0, 1.0, len(pairs)
    quat = consistent_signs(quat)
    critical = np.zeros(n, dtype=bool)
    for b, h in gen.critical:
        critical[b:h + 1] = True
    v, w = taught_speeds(np.asarray(gen.t, dtype=float), world_p, np.asarray(gen.quaternions, dtype=float))
    return TaskPath(t=np.asarray(gen.t, dtype=float).copy(), positions=pos, quaternions=quat, lambda1=l1,
                    lambda2=l2, critical=critical, segment=segment, engagements=[ix.h for ix, _, _ in pairs],
                    linear_speed=v, angular_speed=w, scheme=scheme, frames=frames,
                    source=np.arange(n))


# ---------------------------------------------------------------- frames of symmetric objects

def _yaw_of(pose) -> float:
    return float(Rotation.from_quat(np.asarray(pose, float)[3:7]).as_euler("xyz")[2])


def _with_yaw(pose, yaw: float) -> tuple[float, ...]:
    p = np.asarray(pose, float)
    return (*map(float, p[:3]), *map(float, Rotation.from_euler("z", yaw).as_quat()))


def nearest_symmetric(pose, reference_yaw: float, period: float = np.pi) -> tuple[float, ...]:
    """``pose`` of an object that looks the same turned by ``period`` (a placemat: π), with its
    yaw turned by a multiple of ``period`` to lie nearest ``reference_yaw`` (the demonstration's):
    the frame the vision happens to report is replaced by the equivalent one nearest the taught."""
    yaw = _yaw_of(pose)
    k = round((reference_yaw - yaw) / period)
    return _with_yaw(pose, yaw + k * period)


def round_frame(pose, demo_pose) -> tuple[float, ...]:
    """The frame of a round object (bottle, cup: any yaw describes it), turned from the
    demonstration's frame by the change of the object's direction from the robot's base, so a
    grasp or a pour relative to it keeps the taught geometry relative to the robot."""
    p, d = np.asarray(pose, float), np.asarray(demo_pose, float)
    turn = float(np.arctan2(p[1], p[0]) - np.arctan2(d[1], d[0]))
    return _with_yaw(p, _yaw_of(d) + turn)
