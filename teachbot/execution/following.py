"""Progress-driven path following (§3.3.4.4), online one control period at a time or offline.

* :class:`PathFollower` — each control period the progress factor s(t) moves to the first
  path point that the taught linear or angular speed cannot reach in one period, and the
  robot steps toward it no faster than the (scaled) taught speeds; outside critical
  episodes the limits are relaxed gradually while the robot lags behind.
* :func:`follow` — the same over the whole path, offline (the hand acting at once at every
  engagement).

Poses are (x, y, z, qx, qy, qz, qw) in metres, scipy's quaternion order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teachbot.learning.adaptation import AdaptationError, TaskPath, as_pose
from teachbot.learning.motion import consistent_signs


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
        y = as_pose(start_pose) if start_pose is not None else np.concatenate(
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
