"""Adaptation of a learned task path to a new setup (§3.3.4), pure numpy/scipy.

* ``adapt`` — the task path X̃_i for the current object poses: Scheme II (object-oriented
  and object frames, eqs. 3-18 and 3-20, the default) or Scheme I (world and object
  frames, eqs. 3-16 and 3-19), weighted by λ1 (eq. 3-17) and λ2 (eq. 3-21). The path
  merges from the robot's current pose before the first engagement and follows the
  demonstrated departure, relative to the object just engaged, after every later one.
* ``PathFollower`` / ``follow`` — progress-driven path following (§3.3.4.4), online one
  control period at a time or offline over the whole path: each control period the
  progress factor s(t) moves to the first path point that the taught linear or angular
  speed cannot reach in one period, and the robot steps toward it no faster than the
  (scaled) taught speeds; outside critical episodes the limits are relaxed gradually
  while the robot lags behind.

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


@dataclass(frozen=True)
class FollowerSettings:
    """Settings of the progress-driven follower (§3.3.4.4)."""

    speed_scale: float = 1.0  # 0.5 for the first practice, 1.0 afterwards (§3.3.5)
    period_s: float | None = None  # control period; None: Γ_W's median sampling period
    #: floors on the taught speeds, so that pauses of the demonstration are passed over
    min_linear_m_s: float = 0.002
    min_angular_rad_s: float = 0.1
    #: outside critical episodes the limits grow by this factor per lagging period, up to ``relax_max``
    relax_growth: float = 1.05
    relax_max: float = 1.5
    #: absolute caps (before the speed scale)
    max_linear_m_s: float = 0.5
    max_angular_rad_s: float = 2.0
    #: a stop point (engagement, end) counts as reached within these tolerances
    reach_m: float = 1e-6
    reach_rad: float = 1e-6
    #: how many path points ahead the search for X̃_j looks in one period
    lookahead: int = 400


@dataclass
class FollowedPath:
    """What the follower commanded, one row per control period (row 0: the start)."""

    t: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    progress: np.ndarray  # s(t), index into the task path
    linear_limit: np.ndarray  # per period (row k: the limit used for the step k-1 → k), m/s
    angular_limit: np.ndarray  # rad/s
    reached: list[tuple[int, float]]  # (engagement sample h_k, time the robot stood at X̃_{h_k})
    speed_scale: float
    period_s: float

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


# ---------------------------------------------------------------- pose helpers

def _as_pose(value) -> np.ndarray:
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
            return _as_pose(objects[key])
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
    y = _as_pose(robot_pose)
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


def adapt_learned(result, objects: Mapping, robot_pose, scheme: str = "II") -> TaskPath:
    """``adapt`` for a successful LearningResult: names and engagement samples come from it."""
    gen = result.generalization
    names = [o.name for o in result.demo.objects]
    samples = [g.index for g in result.engagements if g.object_index is not None]
    return adapt(gen, objects, robot_pose, names=names, scheme=scheme, engagement_samples=samples)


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


# ---------------------------------------------------------------- progress-driven following

def _angles(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return 2.0 * np.arccos(np.clip(np.abs(q @ ref), 0.0, 1.0))


def _slerp(qa: np.ndarray, qb: np.ndarray, a: float) -> np.ndarray:
    if qa @ qb < 0:
        qb = -qb
    cos = float(np.clip(qa @ qb, -1.0, 1.0))
    theta = np.arccos(cos)
    if theta < 1e-9:
        out = qa + a * (qb - qa)
    else:
        out = (np.sin((1 - a) * theta) * qa + np.sin(a * theta) * qb) / np.sin(theta)
    return out / np.linalg.norm(out)


class PathFollower:
    """Progress-driven path following (§3.3.4.4), one control period per :meth:`step`.

    Each period, with i = s(t) and the taught speeds v_i, ω_i scaled by ``speed_scale`` (and
    floored, so that the demonstration's pauses are passed over): X̃_j is the first path
    point from i on that the robot, from its commanded pose Y(t), could not reach within one
    period at v_i or ω_i; the robot moves toward X̃_j by the largest fraction keeping both
    speeds within the limits, and s(t+1) = j. The search never passes an engagement h_k or
    the end before the robot stands there: at an engagement the follower waits
    (``waiting_at``) until :meth:`proceed` says the hand has acted. In critical episodes the
    limits are the scaled taught speeds; elsewhere, while the robot lags (the progress has
    gained more than one period less of taught time than the scaled clock), they grow by
    ``relax_growth`` per period up to ``relax_max`` times the taught speeds, and shrink back
    the same way once it has caught up.

    ``speed_scale`` may be changed between periods ("move faster/slower"); after the path's
    arrays were changed in place (feedback), :meth:`refresh` re-reads them. On a stretch the
    robot follows in joint space, :meth:`step_by_time` advances by taught time instead.
    """

    def __init__(self, path: TaskPath, start_pose=None, settings: FollowerSettings | None = None) -> None:
        self.settings = st = settings or FollowerSettings()
        if st.speed_scale <= 0:
            raise AdaptationError("the speed scale must be positive.")
        self.path = path
        self.speed_scale = float(st.speed_scale)
        self.period_s = float(st.period_s or float(np.median(np.diff(path.t))) if path.n > 1 else (st.period_s or 0.02))
        y = _as_pose(start_pose) if start_pose is not None else np.concatenate(
            [np.asarray(path.positions[0], float), consistent_signs(path.quaternions)[0]])
        self._yp, self._yq = y[:3].copy(), y[3:].copy()
        self.progress = 0
        self.waiting_at: int | None = None
        self.finished = False
        self.periods = 0
        self.linear_limit = 0.0  # the limits used by the last step, m/s and rad/s
        self.angular_limit = 0.0
        self._relax = 1.0
        self._owed = 0.0
        self._taught_clock = 0.0  # taught time reached on a stretch followed in joint space
        self._passed: set[int] = set()
        self.refresh()
        self._check_arrival()

    # ------------------------------------------------------------------ state

    @property
    def pose(self) -> np.ndarray:
        """The commanded pose Y(t), (x, y, z, qx, qy, qz, qw)."""
        return np.concatenate([self._yp, self._yq])

    def refresh(self) -> None:
        """Re-read the path's arrays (after they were changed in place or replaced)."""
        path = self.path
        self._P = np.asarray(path.positions, dtype=float)
        self._Q = consistent_signs(np.asarray(path.quaternions, dtype=float))
        self._n = path.n
        self._engagements = {int(h) for h in path.engagements if 0 <= h < self._n}
        self._stops = sorted(self._engagements | {self._n - 1})
        self.progress = min(self.progress, self._n - 1)

    def _next_stop(self) -> int:
        return next(h for h in self._stops if h >= self.progress and h not in self._passed)

    def _at(self, index: int) -> bool:
        st = self.settings
        return (float(np.linalg.norm(self._P[index] - self._yp)) <= st.reach_m
                and float(_angles(self._Q[index:index + 1], self._yq)[0]) <= st.reach_rad)

    def _check_arrival(self) -> None:
        stop = self._next_stop()
        if self.progress == stop and self._at(stop):
            if stop == self._n - 1:
                self.finished = True
                self.waiting_at = None
            elif stop in self._engagements:
                self.waiting_at = stop

    # ------------------------------------------------------------------ commands

    def proceed(self) -> None:
        """The hand has acted at ``waiting_at``: go on toward the next stop."""
        if self.waiting_at is not None:
            self._passed.add(self.waiting_at)
            self.waiting_at = None

    def skip_to(self, index: int) -> None:
        """The progress jumps ahead to ``index`` (a skill covered the samples in between)."""
        index = int(min(max(index, 0), self._n - 1))
        if index > self.progress:
            self._passed.update(h for h in self._stops if h < index)
            self.progress = index
            self._owed = 0.0

    def step(self) -> np.ndarray:
        """One control period: advance s(t) and return the next commanded pose."""
        if self.finished or self.waiting_at is not None:
            return self.pose
        st = self.settings
        path, P, Q = self.path, self._P, self._Q
        s = self.progress
        stop = self._next_stop()
        dt = self.period_s
        scale = self.speed_scale
        crit = bool(path.critical[s])
        grow = 1.0 if crit else min(self._relax, st.relax_max)
        cap_v, cap_w = st.max_linear_m_s * scale, st.max_angular_rad_s * scale
        v_lim = min(scale * max(path.linear_speed[s], st.min_linear_m_s) * grow, cap_v)
        w_lim = min(scale * max(path.angular_speed[s], st.min_angular_rad_s) * grow, cap_w)
        hi = min(stop, s + st.lookahead)
        cand = np.arange(s, hi + 1)
        need_v = np.linalg.norm(P[cand] - self._yp, axis=1) / dt
        need_w = _angles(Q[cand], self._yq) / dt
        beyond = np.nonzero((need_v >= v_lim * (1 - 1e-9)) | (need_w >= w_lim * (1 - 1e-9)))[0]
        j = int(cand[beyond[0]]) if len(beyond) else hi
        dist = float(np.linalg.norm(P[j] - self._yp))
        ang = float(_angles(Q[j:j + 1], self._yq)[0])
        frac = min(1.0, v_lim * dt / dist if dist > 0 else 1.0, w_lim * dt / ang if ang > 0 else 1.0)
        if frac < 1.0:
            self._yp = self._yp + frac * (P[j] - self._yp)
            self._yq = _slerp(self._yq, Q[j], frac)
        else:
            self._yp, self._yq = P[j].copy(), Q[j].copy()
        # taught time owed: the progress should gain speed_scale · period of taught time per period
        self._owed = 0.0 if crit else max(0.0, self._owed + scale * dt - float(path.t[j] - path.t[s]))
        lagging = self._owed > dt
        self.progress = j
        self._relax = (min(self._relax * st.relax_growth, st.relax_max) if lagging
                       else max(1.0, self._relax / st.relax_growth))
        self.linear_limit, self.angular_limit = v_lim, w_lim
        self.periods += 1
        self._check_arrival()
        return self.pose

    def step_by_time(self) -> np.ndarray:
        """One control period on a stretch the robot follows in joint space (a re-planned,
        non-critical stretch: its poses are not where the robot goes, so their speeds say
        nothing): the taught clock gains one period, scaled, and s(t) becomes the last point
        it has reached, never past the next stop; the commanded pose becomes that point's."""
        if self.finished or self.waiting_at is not None:
            return self.pose
        t = np.asarray(self.path.t, float)
        s, stop = self.progress, self._next_stop()
        self._taught_clock = max(self._taught_clock, float(t[s])) + self.speed_scale * self.period_s
        j = s + int(np.searchsorted(t[s:stop + 1], self._taught_clock + 1e-9, side="right")) - 1
        self._yp, self._yq = self._P[j].copy(), self._Q[j].copy()
        self._owed = 0.0
        self.progress = j
        self.periods += 1
        self._check_arrival()
        return self.pose


def follow(path: TaskPath, start_pose=None, settings: FollowerSettings | None = None,
           max_periods: int | None = None) -> FollowedPath:
    """Offline progress-driven following of ``path`` (§3.3.4.4): :class:`PathFollower`
    run period by period, the hand acting at once at every engagement."""
    follower = PathFollower(path, start_pose, settings)
    dt = follower.period_s
    limit = max_periods or 40 * path.n + 2000
    y = follower.pose
    out_p, out_q, out_s, out_v, out_w, out_t = [y[:3]], [y[3:]], [0], [0.0], [0.0], [0.0]
    reached: list[tuple[int, float]] = []
    for step in range(1, limit + 2):
        if follower.waiting_at is not None:
            reached.append((follower.waiting_at, out_t[-1]))
            follower.proceed()
        if follower.finished:
            break
        if step > limit:
            raise AdaptationError("the robot did not reach the end of the task path in the time allowed.")
        y = follower.step()
        out_p.append(y[:3])
        out_q.append(y[3:])
        out_s.append(follower.progress)
        out_v.append(follower.linear_limit)
        out_w.append(follower.angular_limit)
        out_t.append(step * dt)
    return FollowedPath(t=np.array(out_t), positions=np.array(out_p), quaternions=np.array(out_q),
                        progress=np.array(out_s), linear_limit=np.array(out_v), angular_limit=np.array(out_w),
                        reached=reached, speed_scale=follower.speed_scale, period_s=dt)
