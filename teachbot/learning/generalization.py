"""Generalization of the demonstrated trajectory (§3.3.3.1).

* docking poses for grasps and releases (Fig 3-4) and straight critical episodes;
* the adjacent episodes bent smoothly into the new docking poses;
* smoothing and time scaling under speed, acceleration and jerk limits → Γ_W (eq. 3-13);
* Γ_W in every engaged object's frame (eq. 3-14) and object-oriented frame (eq. 3-15);
* the blending indices h_k, b_k, p_k, q_k (§5.2.3) and weights λ1, λ2 (eqs. 3-17, 3-21).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d
from scipy.spatial.transform import Rotation, Slerp

from teachbot.learning.motion import consistent_signs, cumulative_distance, window_samples
from teachbot.learning.parameters import APPROACH_HOLD_M, DEPARTURE_HOLD_M, LearningParameters


@dataclass(frozen=True)
class DockingPose:
    """The docking pose paired with a grasp or a release (Fig 3-4)."""

    kind: str  # "grasp" or "release"
    object_index: int | None  # into demo.objects: the grasped object or the target
    docking: tuple[float, ...]  # pose (x, y, z, qx, qy, qz, qw)
    engaged: tuple[float, ...]  # grasping or releasing pose
    start: int  # first sample of the critical episode (b_k)
    end: int  # the sample where the hand acts (h_k)
    rotation_kept: bool  # False when the rotation inside the critical episode was unintended (< 5°)
    demonstrations: int = 1  # how many recordings the docking offset averages (step recordings add some)


@dataclass(frozen=True)
class FrameTrajectory:
    """Γ_W expressed in one frame: ``frame`` is that frame's pose in the world."""

    kind: str  # "object" (eq. 3-14) or "object-oriented" (eq. 3-15)
    object_index: int | None
    engagement: int  # k, 0-based
    frame: tuple[float, ...]
    positions: np.ndarray
    quaternions: np.ndarray

    def to_world(self, frame: tuple[float, ...] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Γ back in the world, through ``frame`` (default: the demonstration's own frame)."""
        f = np.asarray(self.frame if frame is None else frame, dtype=float)
        rot = Rotation.from_quat(f[3:])
        pos = rot.apply(self.positions) + f[:3]
        quat = (rot * Rotation.from_quat(self.quaternions)).as_quat()
        return pos, quat


@dataclass(frozen=True)
class BlendingIndices:
    """Sample indices of §5.2.3 for the k-th engagement: h_{k-1} < p_k, q_k < b_k ≤ h_k."""

    previous: int  # h_{k-1} (0 for the first object)
    p: int
    q: int
    b: int
    h: int


@dataclass
class Blending:
    lambda1: np.ndarray  # eq. 3-17
    lambda2: np.ndarray  # eq. 3-21


@dataclass
class GeneralizedTrajectory:
    """Γ_W (eq. 3-13) with everything adaptation needs."""

    t: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    docking: list[DockingPose]
    critical: list[tuple[int, int]]
    object_frames: list[FrameTrajectory] = field(default_factory=list)
    oriented_frames: list[FrameTrajectory] = field(default_factory=list)
    indices: list[BlendingIndices] = field(default_factory=list)
    blending: Blending | None = None
    #: duration of Γ_W over the demonstration's (≥ 1: retiming only ever slows down)
    time_scale: float = 1.0
    #: samples over which speed, acceleration and jerk are smoothed when the limits are checked
    derivative_window: int = 3

    def peaks(self) -> MotionPeaks:
        """Peak speed, acceleration and jerk of Γ_W (within the limits of LearningParameters)."""
        return motion_peaks(self.t, self.positions, self.derivative_window)


def _pose(p: np.ndarray, r: Rotation) -> tuple[float, ...]:
    return tuple(float(v) for v in np.concatenate([p, r.as_quat()]))


def docking_pose_for_grasp(docking_guess: np.ndarray, docking_rot: Rotation, grasp: np.ndarray,
                           grasp_rot: Rotation, unintended_rad: float) -> tuple[np.ndarray, Rotation, bool]:
    """Fig 3-4: the pose X(T_{i-1}) expressed in the grasp frame keeps only its X_E and Z_E
    translations; its rotation is dropped when under ``unintended_rad`` (§6.2.1).
    Returns the docking position, orientation and whether the rotation was kept."""
    rel_t = grasp_rot.inv().apply(docking_guess - grasp)
    rel_r = grasp_rot.inv() * docking_rot
    kept = rel_r.magnitude() >= unintended_rad
    rel_t = np.array([rel_t[0], 0.0, rel_t[2]])
    return grasp + grasp_rot.apply(rel_t), (grasp_rot * rel_r if kept else grasp_rot), bool(kept)


def docking_pose_for_release(docking_guess: np.ndarray, docking_rot: Rotation, release: np.ndarray,
                             release_rot: Rotation, unintended_rad: float,
                             normal: np.ndarray = np.array([0.0, 0.0, 1.0])) -> tuple[np.ndarray, Rotation, bool]:
    """Only a translation along the target surface's normal (world Z, §5.2.3) separates the
    docking pose from the release pose."""
    along = float(np.dot(docking_guess - release, normal))
    rel_r = release_rot.inv() * docking_rot
    kept = rel_r.magnitude() >= unintended_rad
    return release + along * normal, (docking_rot if kept else release_rot), bool(kept)


def docking_offset(kind: str, dock_p: np.ndarray, eng_p: np.ndarray, eng_r: Rotation) -> np.ndarray:
    """The docking position relative to the engagement: in the grasp frame for a grasp
    (X_E, 0, Z_E, Fig 3-4), in the world for a release (0, 0, along the normal)."""
    if kind == "close":
        return eng_r.inv().apply(dock_p - eng_p)
    return dock_p - eng_p


def _from_offset(kind: str, offset: np.ndarray, eng_p: np.ndarray, eng_r: Rotation) -> np.ndarray:
    return eng_p + (eng_r.apply(offset) if kind == "close" else offset)


def _critical_docking(result, g, params: LearningParameters, pos: np.ndarray, quat: np.ndarray):
    """(episode index, docking position, rotation, kept) of the critical episode ending at
    engagement ``g``, or None (§3.3.3.1, Fig 3-4)."""
    ends = {e.end: i for i, e in enumerate(result.episodes)}
    if g.kind not in ("close", "open") or g.index not in ends:
        return None
    k = ends[g.index]
    b, h = result.episodes[k].start, result.episodes[k].end
    if h - b < 2:
        return None
    eng_p, eng_r = pos[h], Rotation.from_quat(quat[h])
    guess_p, guess_r = pos[b], Rotation.from_quat(quat[b])
    make = docking_pose_for_grasp if g.kind == "close" else docking_pose_for_release
    dock_p, dock_r, kept = make(guess_p, guess_r, eng_p, eng_r, params.unintended_rotation_rad)
    return k, dock_p, dock_r, kept


def critical_offsets(result, first: int = 0, params: LearningParameters | None = None) -> dict:
    """Docking offsets of a learned recording, keyed by (primitive index + ``first``, hand action).

    Used to bring step recordings into the generalized trajectory of the whole task.
    """
    params = params or LearningParameters()
    pos, quat = result.votes.context.positions, result.votes.context.quaternions
    out: dict[tuple[int, str], list[np.ndarray]] = {}
    for g in result.engagements:
        hit = _critical_docking(result, g, params, pos, quat)
        if hit is None:
            continue
        k, dock_p, _, _ = hit
        h = result.episodes[k].end
        key = (first + int(result.assignment[k]), g.kind)
        out.setdefault(key, []).append(docking_offset(g.kind, dock_p, pos[h], Rotation.from_quat(quat[h])))
    return out


def _straight(start_p, start_r: Rotation, end_p, end_r: Rotation, progress: np.ndarray):
    """Samples on the straight line start → end at the given progress fractions (0..1)."""
    pos = start_p[None, :] + progress[:, None] * (end_p - start_p)[None, :]
    slerp = Slerp([0.0, 1.0], Rotation.concatenate([start_r, end_r]))
    return pos, slerp(np.clip(progress, 0.0, 1.0))


def _min_jerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s * s)


def blending_indices(d: np.ndarray, engagements: list[tuple[int, int]], p_fraction: float,
                     q_fraction: float) -> list[BlendingIndices]:
    """p_k and q_k: the first samples after h_{k-1} where (d_i − d_{h_{k-1}}) / (d_{b_k} − d_{h_{k-1}})
    reaches ``p_fraction`` (0.4) and ``q_fraction`` (0.25) (§5.2.3). ``engagements`` = [(b_k, h_k)]."""
    out = []
    prev = 0
    for b, h in engagements:
        span = d[b] - d[prev]

        def at(fraction: float) -> int:
            if b - prev <= 2 or span <= 0:
                return min(prev + 1, b)
            rel = (d[prev + 1:b] - d[prev]) / span
            k = int(np.searchsorted(rel, fraction, side="left"))
            return int(np.clip(prev + 1 + k, prev + 1, b - 1))

        out.append(BlendingIndices(previous=prev, p=at(p_fraction), q=at(q_fraction), b=b, h=h))
        prev = h
    return out


def _quintic(f: np.ndarray) -> np.ndarray:
    f = np.clip(f, 0.0, 1.0)
    return 6 * f ** 5 - 15 * f ** 4 + 10 * f ** 3


def blending_weights(d: np.ndarray, indices: list[BlendingIndices],
                     departure_hold_m: float = DEPARTURE_HOLD_M,
                     approach_hold_m: float = APPROACH_HOLD_M) -> Blending:
    """λ1 (eq. 3-17) and λ2 (eq. 3-21) for every sample of Γ_W; ``d`` (n,) is the path distance.

    Beyond the reference, λ2 stays 1 over the first ``departure_hold_m`` of each departure
    (at most half the way to q_k), and eq. 3-21's quintic fade runs over the rest of the way
    to q_k. Without the hold, Scheme I's world-frame path starts to pull the fingers sideways
    while they still straddle what they just released — enough to tip a standing block over
    when the setup differs much from the demonstration's.

    In the same way λ1 is already 1 over the last ``approach_hold_m`` before b_k (at most half
    the way from p_k), and eq. 3-17's quintic rise runs over the rest: the hand comes down onto
    the object as taught instead of sliding across it, low, while the path still blends.
    """
    n = len(d)
    l1 = np.zeros(n)
    l2 = np.zeros(n)
    for ix in indices:
        prev, p, q, b, h = ix.previous, ix.p, ix.q, ix.b, ix.h
        lo = prev + 1 if prev > 0 else 0
        seg = np.arange(lo, h + 1)
        # eq. 3-17, rising to 1 ``approach_hold_m`` before b − 1
        reach = d[b - 1] - d[p] if b - 1 > p else 0.0
        den = reach - min(max(0.0, approach_hold_m), 0.5 * reach)
        f1 = (d[seg] - d[p]) / den if den > 0 else np.ones(len(seg))
        lam1 = np.where(seg <= p, 0.0, np.where(seg <= b - 1, _quintic(f1), 1.0))
        l1[seg] = lam1
        # eq. 3-21
        hold = min(max(0.0, departure_hold_m), 0.5 * (d[q] - d[prev])) if prev > 0 else 0.0
        den2 = d[q] - d[prev] - hold
        f2 = np.clip((d[seg] - d[prev] - hold) / den2, 0.0, None) if den2 > 0 else np.ones(len(seg))
        l2[seg] = np.where(seg <= q, 1.0 - _quintic(f2), 0.0)
        l2[prev] = 1.0
    return Blending(l1, l2)


def _object_oriented_frame(pivot: np.ndarray, toward: np.ndarray) -> tuple[float, ...]:
    """Fig 3-5: Z_G vertical through ``pivot``, X_G horizontal toward ``toward``."""
    dx, dy = toward[0] - pivot[0], toward[1] - pivot[1]
    yaw = float(np.arctan2(dy, dx)) if abs(dx) + abs(dy) > 1e-9 else 0.0
    return _pose(np.asarray(pivot, dtype=float), Rotation.from_euler("z", yaw))


def express_in(frame: tuple[float, ...], positions: np.ndarray, quaternions: np.ndarray):
    """Poses in the world expressed in ``frame`` (eqs. 3-14, 3-15): F⁻¹ X_i."""
    f = np.asarray(frame, dtype=float)
    inv = Rotation.from_quat(f[3:]).inv()
    return inv.apply(positions - f[:3]), (inv * Rotation.from_quat(quaternions)).as_quat()


@dataclass(frozen=True)
class MotionPeaks:
    """Largest speed (m/s), acceleration (m/s²) and jerk (m/s³) of a timed path."""

    speed: float
    acceleration: float
    jerk: float


def derivative_window(t: np.ndarray, window_s: float = 0.1) -> int:
    """Samples (odd, ≥ 3) of the smoothing window of the derivatives: about ``window_s`` at t's rate."""
    return max(3, int(round(window_s / max(float(np.median(np.diff(t))), 1e-6))) | 1)


def _derivatives(t: np.ndarray, pos: np.ndarray, w: int):
    """Velocity, acceleration and jerk (each smoothed over ``w`` samples) of a timed path."""
    v = uniform_filter1d(np.gradient(pos, t, axis=0), size=w, axis=0, mode="nearest")
    a = uniform_filter1d(np.gradient(v, t, axis=0), size=w, axis=0, mode="nearest")
    j = uniform_filter1d(np.gradient(a, t, axis=0), size=w, axis=0, mode="nearest")
    return v, a, j


def motion_peaks(t: np.ndarray, pos: np.ndarray, window: int) -> MotionPeaks:
    """Peaks of speed, acceleration and jerk as the limits of Γ_W are checked."""
    if len(t) < 4:
        return MotionPeaks(0.0, 0.0, 0.0)
    v, a, j = _derivatives(np.asarray(t, dtype=float), np.asarray(pos, dtype=float), window)
    return MotionPeaks(float(np.max(np.linalg.norm(v, axis=1))), float(np.max(np.linalg.norm(a, axis=1))),
                       float(np.max(np.linalg.norm(j, axis=1))))


def _local_factors(t: np.ndarray, pos: np.ndarray, params: LearningParameters, window: int) -> np.ndarray:
    """Per sample: the slow-down k ≥ 1 bringing speed, acceleration and jerk within limits
    (speed scales as 1/k, acceleration 1/k², jerk 1/k³)."""
    v, a, j = _derivatives(t, pos, window)
    return np.maximum.reduce([np.ones(len(t)), np.linalg.norm(v, axis=1) / params.max_speed_m_s,
                              np.sqrt(np.linalg.norm(a, axis=1) / params.max_acceleration_m_s2),
                              np.cbrt(np.linalg.norm(j, axis=1) / params.max_jerk_m_s3)])


def retime(t: np.ndarray, pos: np.ndarray, params: LearningParameters, rounds: int = 12,
           margin: float = 0.98) -> np.ndarray:
    """Resample Γ_W in time under the speed, acceleration and jerk limits (§3.3.3.1).

    The poses stay; their times change. The demonstration's own timing is the start
    (its motion information); where a limit is exceeded, the time steps around are
    stretched by the local slow-down factor, smoothed over a window of 1 s so that the
    warp itself adds no abrupt change of speed, and the check repeats. Parts of the
    demonstration within the limits keep their timing — unlike a uniform slow-down.
    A final uniform stretch (usually 1) guarantees the limits.
    """
    t = np.asarray(t, dtype=float)
    pos = np.asarray(pos, dtype=float)
    if len(t) < 4:
        return t.copy()
    dt = np.diff(t)
    w = window_samples(1.0, 1.0 / max(float(np.median(dt)), 1e-6))
    wd = derivative_window(t)
    new = t.copy()
    for _ in range(rounds):
        k = _local_factors(new, pos, params, wd)
        if float(np.max(k)) <= 1.0:
            break
        k = maximum_filter1d(np.where(k > 1.0, k / margin, 1.0), size=w, mode="nearest")
        step = 0.5 * (k[1:] + k[:-1])
        step = uniform_filter1d(step, size=w, mode="nearest")
        dt = dt * np.maximum(step, 1.0)
        new = np.concatenate([[t[0]], t[0] + np.cumsum(dt)])
    k = float(np.max(_local_factors(new, pos, params, wd)))
    if k > 1.0:
        new = t[0] + (new - t[0]) * k
    return new


def generalize_trajectory(result, params: LearningParameters | None = None,
                          extra_offsets: dict | None = None) -> GeneralizedTrajectory:
    """Γ_W and its frames from a successful LearningResult (§3.3.3.1).

    ``extra_offsets`` (from ``critical_offsets`` of step recordings) are further
    demonstrations of docking: a docking pose is placed at the mean offset of all
    recordings of its subtask's hand action.
    """
    params = params or LearningParameters()
    demo = result.demo
    ctx = result.votes.context
    pos = ctx.positions.copy()
    rot = Rotation.from_quat(ctx.quaternions)
    quat = rot.as_quat()
    episodes = result.episodes
    ends = {e.end: i for i, e in enumerate(episodes)}
    docking: list[DockingPose] = []
    critical: list[tuple[int, int]] = []
    d_demo = cumulative_distance(pos)
    for g in result.engagements:
        if g.kind not in ("close", "open") or g.index not in ends:
            continue
        ep = episodes[ends[g.index]]
        b, h = ep.start, ep.end
        if h - b < 2:
            continue
        prev_start = next((e.start for e in episodes if e.end == b), 0)
        acted_before = [e.index for e in result.engagements if e.index < h]
        if acted_before and b <= max(acted_before):
            # the episode starts where the hand last acted (no segmentation point between): only
            # its final approach is critical, the rest is free motion bent into the docking pose
            prev_start = b
            left = d_demo[h] - d_demo[b:h + 1]
            near = np.nonzero(left >= params.shared_episode_critical_m)[0]
            b = min(h - 2, b + (int(near[-1]) if len(near) else 1))
            if b <= prev_start:
                continue
        eng_p, eng_r = pos[h].copy(), Rotation.from_quat(quat[h])
        guess_p, guess_r = pos[b].copy(), Rotation.from_quat(quat[b])
        if g.kind == "close":
            dock_p, dock_r, kept = docking_pose_for_grasp(guess_p, guess_r, eng_p, eng_r,
                                                          params.unintended_rotation_rad)
        else:
            dock_p, dock_r, kept = docking_pose_for_release(guess_p, guess_r, eng_p, eng_r,
                                                            params.unintended_rotation_rad)
        extra = (extra_offsets or {}).get((int(result.assignment[ends[g.index]]), g.kind), [])
        if extra:
            offsets = [docking_offset(g.kind, dock_p, eng_p, eng_r)] + list(extra)
            dock_p = _from_offset(g.kind, np.mean(offsets, axis=0), eng_p, eng_r)
        # bend the adjacent episode before into the new docking pose
        if b > prev_start:
            idx = np.arange(prev_start, b + 1)
            w = _min_jerk((idx - prev_start) / (b - prev_start))
            delta_p = dock_p - pos[b]
            delta_r = (dock_r * Rotation.from_quat(quat[b]).inv()).as_rotvec()
            pos[idx] += w[:, None] * delta_p[None, :]
            quat[idx] = (Rotation.from_rotvec(w[:, None] * delta_r[None, :]) * Rotation.from_quat(quat[idx])).as_quat()
        # rebuild the critical episode as a straight line, same sample count, demonstrated progress
        span = d_demo[h] - d_demo[b]
        progress = (d_demo[b:h + 1] - d_demo[b]) / span if span > 0 else np.linspace(0.0, 1.0, h - b + 1)
        line_p, line_r = _straight(dock_p, dock_r, eng_p, eng_r, progress)
        pos[b:h + 1] = line_p
        quat[b:h + 1] = line_r.as_quat()
        docking.append(DockingPose("grasp" if g.kind == "close" else "release", g.object_index,
                                   _pose(dock_p, dock_r), _pose(eng_p, eng_r), b, h, kept, 1 + len(extra)))
        critical.append((b, h))
    # smooth outside the critical episodes
    inside = np.zeros(len(pos), dtype=bool)
    for b, h in critical:
        inside[b:h + 1] = True
    w = window_samples(2 * params.filter_window_s, demo.rate_hz)
    smooth_p = uniform_filter1d(pos, size=w, axis=0, mode="nearest")
    signed = consistent_signs(quat)
    smooth_q = uniform_filter1d(signed, size=w, axis=0, mode="nearest")
    smooth_q /= np.linalg.norm(smooth_q, axis=1, keepdims=True)
    pos = np.where(inside[:, None], pos, smooth_p)
    quat = np.where(inside[:, None], signed, smooth_q)
    t = retime(demo.t, pos, params)
    k = (t[-1] - t[0]) / max(float(demo.t[-1] - demo.t[0]), 1e-12)
    out = GeneralizedTrajectory(t=t, positions=pos, quaternions=quat, docking=docking, critical=critical,
                                time_scale=float(k), derivative_window=derivative_window(demo.t))
    # frames (eqs. 3-14, 3-15) for every engagement, in order
    start_p = pos[0]
    prev_obj_p = None
    eng_pairs = []
    for k_idx, g in enumerate(result.engagements):
        if g.object_index is None:
            continue
        obj = demo.objects[g.object_index]
        frame = tuple(obj.pose)
        op, oq = express_in(frame, pos, quat)
        out.object_frames.append(FrameTrajectory("object", g.object_index, k_idx, frame, op, oq))
        pivot = start_p if prev_obj_p is None else prev_obj_p
        oframe = _object_oriented_frame(pivot, obj.position)
        gp, gq = express_in(oframe, pos, quat)
        out.oriented_frames.append(FrameTrajectory("object-oriented", g.object_index, k_idx, oframe, gp, gq))
        prev_obj_p = obj.position
        crit = next(((b, h) for b, h in critical if h == g.index), (g.index, g.index))
        eng_pairs.append(crit)
    d = cumulative_distance(pos)
    eng_pairs = [(b, h) for b, h in eng_pairs if b > 0]
    monotone = []
    for b, h in eng_pairs:
        if not monotone or b > monotone[-1][1]:
            monotone.append((b, h))
    out.indices = blending_indices(d, monotone, params.blend_p_fraction, params.blend_q_fraction)
    out.blending = blending_weights(d, out.indices, params.departure_hold_m, params.approach_hold_m)
    return out
