"""The Task-Performing Agent (§4.2.6): executes an adapted task path on the simulated arm.

A workcell controller, like the Teleoperation Agent: once per control period it asks the
progress-driven :class:`~teachbot.execution.following.PathFollower` for the next pose,
turns it into joints (closed-form IK nearest to the joints it commanded last) and commands
them through the arm, whose safety unit checks every configuration before it is sent.

Before a run, :meth:`TaskPerformer.check` examines every path point: IK along the whole
path from the start joints, always the solution nearest to the previous one (branch
continuity). A point without a safe solution is unreachable; a step between neighbouring
points that would turn a joint (the forearm roll and wrist roll, q4 and q6, or the elbow)
by more than ``flip_threshold`` is a flip. Critical episodes are planned first — from every
IK solution at their start, the first one that follows the whole episode continuously —
and the non-critical stretches in between are re-planned where needed: the good ends
(forward from the previous anchor, backward from the next one) are joined by joint-space
interpolation, each configuration checked by the safety unit. An unreachable or
discontinuous critical episode (or engagement pose) makes the check fail and names the
engagement, so the dialogue can ask the teacher to move that object.

At an engagement the follower stands still: "close"/"open" set the gripper and wait for
the fingers to settle (before "open", a hand holding an object that nothing else supports
yet goes on down slowly, 20 mm at most, until the support takes it: a guarded put-down;
after "open", an object that one pad still touches is cleared by a sideways move of at most
6 mm, kept for the first part of the way on);
"pour" starts the pour skill (position held at the pour pose, orientation rolled by the
skill), holds the full angle as long as the demonstration did, stops, waits until the skill
has turned back, then skips the path to where the demonstrated pour had turned back. A run
is recorded as a ``teachbot-demonstration/1`` record with the progress s(t) per sample.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.hardware import kinematics as kin
from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.interfaces import GripperState, Verdict
from teachbot.hardware.pour import PourSkill
from teachbot.hardware.teleoperation import empty_record
from teachbot.execution.following import FollowerSettings, PathFollower
from teachbot.learning.adaptation import TaskPath

#: joints whose jump between neighbouring path points counts as a flip: elbow, forearm roll, wrist roll
FLIP_JOINTS = (2, 3, 5)


@dataclass(frozen=True)
class SkillAction:
    """A primitive skill at a path index: the hand acts when the follower stands there."""

    index: int
    kind: str  # "close" | "open" | "pour"
    direction: str = "right"
    hold_s: float = 0.0  # pour: demonstrated time from the pour command to "stop pouring"
    resume_index: int | None = None  # pour: path index where the demonstrated pour had turned back


@dataclass(frozen=True)
class PerformerEvent:
    kind: str  # "primitive", "skill", "finished", "refused", "stopped"
    t: float
    index: int
    text: str = ""


class ReachProblem(str, Enum):
    """Why (part of) a path cannot be performed."""

    CRITICAL_UNREACHABLE = "critical stretch unreachable"  # an engagement's critical stretch
    NO_ROOM_TO_JOIN = "no room to join"  # no safe joint-space join before a critical stretch
    STRETCH_UNSAFE = "stretch cannot be re-planned"  # a non-critical stretch has no safe re-plan
    POUR_BLOCKED = "pour cannot roll"  # the pour cannot reach its full angle


@dataclass
class Reachability:
    """The check of a path before a run: ``ok`` (a verdict field, not words) and why not."""

    ok: bool
    unreachable_critical: list[int]  # engagement numbers k (0-based, as in TaskPath.engagements)
    replanned: list[tuple[int, int]]  # path index ranges [a, b] followed in joint space
    joints: np.ndarray  # (n, 6) planned joints per path point (nan where unreachable)
    flips: int  # flips found along the path as generated (before re-planning)
    problems: list[tuple[ReachProblem, str]] = field(default_factory=list)  # (what, in words)
    joint_mode: np.ndarray | None = None  # bool per path point: commanded from ``joints``
    #: (n, 7) the path's poses as checked: feedback given later is carried into ``joints``
    checked_poses: np.ndarray | None = None

    @property
    def reasons(self) -> list[str]:
        return [text for _, text in self.problems]


def _jump(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(a)[list(FLIP_JOINTS)] - np.asarray(b)[list(FLIP_JOINTS)])))


def count_flips(joints: np.ndarray, poses: np.ndarray | None = None, window: int = 100,
                joint_turn: float = math.radians(135.0), tool_turn: float = math.radians(45.0)) -> int:
    """Flips in an executed joint trajectory: within ``window`` samples the forearm roll or wrist
    roll turns by more than ``joint_turn`` while the tool turns by less than ``tool_turn``
    (the arm reconfigures instead of moving the tool). Each flip is counted once."""
    q = np.asarray(joints, float)
    n = len(q)
    if n < 2:
        return 0
    roll = [3, 5]  # forearm and wrist roll: the elbow turns legitimately as the reach changes
    rots = Rotation.from_quat(np.asarray(poses, float)[:, 3:7]) if poses is not None else None
    flips, i = 0, 0
    while i < n - 1:
        hi = min(n, i + window + 1)
        turn = np.max(np.abs(q[i + 1:hi][:, roll] - q[i, roll]), axis=1)
        over = np.flatnonzero(turn > joint_turn)
        if len(over):
            k = i + 1 + int(over[0])
            tool = (rots[i].inv() * rots[k]).magnitude() if rots is not None else 0.0
            if tool < tool_turn:
                flips += 1
                i = k
                continue
        i += max(1, window // 4)
    return flips


@dataclass(frozen=True)
class RunProgress:
    """Where a run of a learned task stands: simulated seconds since it started, the share of the
    task path done (0..1), the primitive subtask announced last and whether it is held."""

    elapsed_s: float
    fraction: float
    subtask: str
    paused: bool


class TaskPerformer:
    """Executes a TaskPath on the SimulatedArm in simulated time (a workcell controller)."""

    NAME = "performer"

    def __init__(self, arm: SimulatedArm, pour: PourSkill | None = None, rate_hz: float = 50.0,
                 flip_threshold: float = 0.35) -> None:
        self.arm = arm
        self.workcell = arm.workcell
        self.pour = pour or PourSkill()
        self.rate_hz = float(rate_hz)
        self.flip_threshold = float(flip_threshold)
        self.settle_s = (0.3, 0.8)  # the fingers settle in this time window
        self.departure_m = 0.06  # departures are followed as taught until this far from the engagement
        self.joint_lag_rad = 0.08  # a re-planned stretch waits while the arm lags its plan by more
        # guarded put-down: lower at this speed, at most this far, until the support bears this much
        self.touch_down_speed = 0.02  # m/s
        self.touch_down_depth = 0.02  # m
        self.touch_down_n = 0.3  # N
        # release clearance: an object one open finger still touches after a release is left by a
        # sideways move of the hand, at most this far at this speed; the move is kept for the first
        # release_hold_m of the way on and faded out over the next release_fade_m
        self.release_clear_m = 0.006
        self.release_clear_speed = 0.01  # m/s
        self.release_hold_m = 0.05
        self.release_fade_m = 0.05
        self._release_offset: tuple[np.ndarray, np.ndarray] | None = None  # (offset (3,), from (3,)), world
        self.follower: PathFollower | None = None
        self.checking = False  # a path is being examined before a run (check)
        self.running = False
        self.paused = False
        self.path: TaskPath | None = None
        self.reachability: Reachability | None = None
        self.path_version = 0
        self._started_version = 0  # path_version when the run started: later ones carry feedback
        self.applied_version = -1
        self.applied_at: float | None = None
        self.objects: list[dict[str, Any]] = []
        self.executed_flips = 0
        self.refusals: list[str] = []
        #: the measured tool pose when the hand began to act at each engagement (path index)
        self.engaged_poses: dict[int, tuple[float, ...]] = {}
        self._events: list[PerformerEvent] = []
        self._skills: dict[int, SkillAction] = {}
        self._primitives: list[tuple[int, str]] = []
        self._announced = 0
        self._action: dict[str, Any] | None = None
        self._q_last: np.ndarray | None = None
        self._record: dict[str, Any] | None = None
        self._t0 = 0.0
        self._next_sample = 0.0
        self._joint_log: list[np.ndarray] = []
        self._pose_log: list[tuple[float, ...]] = []
        self._misses = 0
        self._lag_periods = 0  # control periods the re-planned stretch has waited for the arm
        self.workcell.add_controller(self._control, first=True)

    # ------------------------------------------------------------------ reachability

    def _solve(self, pose, near: np.ndarray) -> np.ndarray | None:
        for solution in kin.inverse_kinematics_all(pose, near):
            if self.arm.safety.check(solution.joints):
                return np.asarray(solution.joints)
        return None

    def _propagate(self, poses: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, int]:
        """IK along ``poses`` nearest to the previous solution from ``q0``; returns the joints and
        the first bad index (unreachable or a flip), len(poses) if none."""
        out = np.full((len(poses), 6), np.nan)
        prev = np.asarray(q0, float)
        for i, pose in enumerate(poses):
            q = self._solve(pose, prev)
            if q is None or _jump(q, prev) > self.flip_threshold:
                return out, i
            out[i] = q
            prev = q
        return out, len(poses)

    def _interpolation_safe(self, qa: np.ndarray, qb: np.ndarray, samples: int) -> bool:
        steps = max(2, samples, int(np.max(np.abs(qb - qa)) / 0.02) + 2)
        for a in np.linspace(0.0, 1.0, steps):
            if not self.arm.safety.check(tuple(qa + a * (qb - qa))):
                return False
        return True

    def _via(self, poses: np.ndarray, q_lo: np.ndarray, q_hi: np.ndarray) -> np.ndarray | None:
        """A configuration for the middle of a re-planned stretch, raised to its highest point."""
        mid = poses[len(poses) // 2].copy()
        mid[2] = float(np.max(poses[:, 2])) + 0.02
        q = self._solve(mid, 0.5 * (q_lo + q_hi))
        if q is None or _jump(q, 0.5 * (q_lo + q_hi)) > math.pi / 2:
            return None
        return q

    def _keep_height(self, path_q: list[np.ndarray], poses: np.ndarray, tolerance: float = 0.005,
                     max_lifts: int = 16) -> list[np.ndarray]:
        """Raise a joint-space detour wherever it sags below the path it replaces.

        Interpolating joints between two configurations lets the tool dip (the shoulder and
        elbow swing while the base turns), and what the hand carries or has just released
        would be dragged over what stands below. Where the tool point sinks more than
        ``tolerance`` below the replaced path's height at the same sample, the configuration
        there is replaced by the IK solution nearest to it with the same orientation and the
        tool point raised toward that height — as far as the arm reaches, drawn up to 9 cm
        toward the base if that lets it reach higher (re-planned stretches are often at the edge
        of the reach) — and the change is spread linearly over the detour back to its
        neighbouring fixed points (its ends and earlier lifts), so the detour keeps its shape
        and branch. Every changed configuration passes the safety unit;
        a lift that would not is not made.
        """
        m = len(path_q)
        qs = np.array([np.asarray(q, float) for q in path_q])
        if m < 3:
            return list(qs)
        goal = np.asarray(poses[:, 2], float).copy()
        fixed = {0, m - 1}
        for _ in range(max_lifts):
            heights = np.array([kin.forward_kinematics(q)[2] for q in qs])
            sag = goal - heights
            sag[list(fixed)] = 0.0
            k = int(np.argmax(sag))
            if sag[k] <= tolerance:
                break
            fk = kin.forward_kinematics(qs[k])
            radial = math.hypot(fk[0], fk[1])
            lifted = None
            for fraction in (1.0, 0.75, 0.5, 0.3, 0.15):
                for pull in (0.0, 0.03, 0.06, 0.09):  # toward the base, where the arm reaches higher
                    shrink = max(0.0, 1.0 - pull / max(radial, 1e-6))
                    target = (fk[0] * shrink, fk[1] * shrink, heights[k] + fraction * sag[k], *fk[3:])
                    q = self._solve(target, qs[k])
                    if q is not None and _jump(q, qs[k]) <= self.flip_threshold:
                        lifted = q
                        break
                if lifted is not None:
                    break
            fixed.add(k)
            if lifted is None:
                continue
            lo = max(i for i in fixed if i < k)
            hi = min(i for i in fixed if i > k)
            change = lifted - qs[k]
            trial = qs.copy()
            for j in range(lo + 1, hi):
                w = (j - lo) / (k - lo) if j <= k else (hi - j) / (hi - k)
                trial[j] = qs[j] + w * change
            if all(self.arm.safety.check(tuple(trial[j])) for j in range(lo + 1, hi)):
                qs = trial
        return list(qs)

    def check(self, path: TaskPath, start_joints=None, skills: Sequence[SkillAction] = ()) -> Reachability:
        """Examine (and where needed re-plan) the whole path before it is performed (``checking`` is
        True meanwhile, for a progress display)."""
        self.checking = True
        try:
            return self._check(path, start_joints, skills)
        finally:
            self.checking = False

    def _check(self, path: TaskPath, start_joints, skills: Sequence[SkillAction]) -> Reachability:
        n = path.n
        poses = np.hstack([path.positions, path.quaternions])
        q_start = np.asarray(start_joints if start_joints is not None else self.arm.commanded_joints(), float)
        joints = np.full((n, 6), np.nan)
        joint_mode = np.zeros(n, dtype=bool)
        problems: list[tuple[ReachProblem, str]] = []
        bad_critical: list[int] = []
        replanned: list[tuple[int, int]] = []
        # samples a pour skill covers are not followed: the skill's own roll is checked instead
        covered = np.zeros(n, dtype=bool)
        for sk in skills:
            if sk.kind == "pour" and sk.resume_index is not None and sk.resume_index > sk.index + 1:
                covered[sk.index + 1:sk.resume_index] = True
        critical = np.asarray(path.critical, bool) & ~covered
        for h in path.engagements:
            if 0 <= h < n:
                critical[h] = True
        truly_critical = critical.copy()
        # the first part of each departure (until the tool is ``departure_m`` from where the hand
        # acted) is followed as taught too: a joint-space detour there would drag the fingers
        # over what they just released or grasped
        for h in path.engagements:
            if not 0 <= h < n - 1:
                continue
            far = np.flatnonzero(np.linalg.norm(path.positions[h + 1:] - path.positions[h], axis=1) >= self.departure_m)
            end = h + 1 + (int(far[0]) if len(far) else n - h - 2)
            critical[h + 1:end + 1] |= ~covered[h + 1:end + 1]
        # flips along the path as generated, for the report
        raw, flips, prev = np.full((n, 6), np.nan), 0, q_start
        for i in range(n):
            if covered[i]:
                continue
            q = self._solve(poses[i], prev)
            if q is None:
                continue
            if _jump(q, prev) > self.flip_threshold:
                flips += 1
            raw[i], prev = q, q
        # 1. critical runs first
        runs: list[tuple[int, int]] = []
        i = 0
        while i < n:
            if critical[i]:
                j = i
                while j + 1 < n and critical[j + 1]:
                    j += 1
                runs.append((i, j))
                i = j + 1
            else:
                i += 1
        used_runs: list[tuple[int, int]] = []
        for b, e in runs:
            ref = raw[b] if np.all(np.isfinite(raw[b])) else (raw[b - 1] if b > 0 and np.all(np.isfinite(raw[b - 1])) else q_start)
            candidates = kin.inverse_kinematics_all(poses[b], ref)
            done = False
            true_idx = np.flatnonzero(truly_critical[b:e + 1])
            ends = [e] + ([b + int(true_idx[-1])] if len(true_idx) and b + int(true_idx[-1]) < e else [])
            for end in ends:  # with its departure, else the critical part alone
                for sol in candidates:
                    if not self.arm.safety.check(sol.joints):
                        continue
                    seg, bad = self._propagate(poses[b:end + 1], np.asarray(sol.joints))
                    if bad == end + 1 - b:
                        joints[b:end + 1] = seg
                        done = True
                        used_runs.append((b, end))
                        break
                if done:
                    break
            if not done and not truly_critical[b:e + 1].any():
                continue  # only a departure: re-planned with the stretch it belongs to
            if not done:
                k = int(path.segment[b]) if b < len(path.segment) else 0
                k = min(k, len(path.engagements) - 1)
                if k not in bad_critical:
                    bad_critical.append(k)
                problems.append((ReachProblem.CRITICAL_UNREACHABLE,
                                 f"the critical stretch {b}..{e} of engagement {k} cannot be followed"))
        # 2. the stretches in between, from anchor to anchor
        ok_runs = used_runs
        gaps = []
        prev_end, prev_q = -1, q_start
        for b, e in ok_runs + [(n, n)]:
            gaps.append((prev_end + 1, b - 1, prev_q, joints[b] if b < n else None))
            if b < n:
                prev_end, prev_q = e, joints[e]
        for a, z, qa, qb in gaps:
            if a > z:
                if qb is not None and a < n and _jump(qa, qb) > self.flip_threshold:
                    # two anchors meet without a stretch between: cannot join in joint space
                    problems.append((ReachProblem.NO_ROOM_TO_JOIN,
                                     f"no room to join the configurations before sample {a}"))
                continue
            idx = np.arange(a, z + 1)
            follow_idx = idx[~covered[idx]]
            fw, bad = self._propagate(poses[follow_idx], qa)
            if qb is None and bad == len(follow_idx):
                joints[follow_idx] = fw
                continue
            if qb is not None and bad == len(follow_idx) and _jump(fw[-1] if len(fw) else qa, qb) <= self.flip_threshold:
                joints[follow_idx] = fw
                continue
            if qb is None:
                # the tail: keep what can be followed, then hold the last good configuration
                good = bad
                joints[follow_idx[:good]] = fw[:good]
                last = fw[good - 1] if good else qa
                joints[follow_idx[good:]] = last
                joint_mode[follow_idx[good:]] = True
                replanned.append((int(follow_idx[good]), int(follow_idx[-1])))
                continue
            bw_poses = poses[follow_idx][::-1]
            bw, bad_b = self._propagate(bw_poses, qb)
            bw = bw[::-1]
            m = len(follow_idx)
            f_good = bad  # fw valid on [0, f_good)
            b_good = m - bad_b  # bw valid on [b_good, m)
            # a join where the two agree, else joint-space interpolation across the bad part
            joined = False
            if b_good < f_good:
                d = [np.max(np.abs(fw[k] - bw[k])) for k in range(b_good, f_good)]
                k = b_good + int(np.argmin(d))
                if min(d) <= self.flip_threshold / 2:
                    joints[follow_idx[:k]] = fw[:k]
                    joints[follow_idx[k:]] = bw[k:]
                    joined = True
            if joined:
                continue
            lo = max(0, min(f_good, m) - 1)
            hi = min(m - 1, max(b_good, lo + 1))
            if f_good >= b_good:  # overlap without agreement: interpolate around the middle
                mid = (b_good + f_good) // 2
                lo, hi = max(0, mid - 25), min(m - 1, mid + 25)
            q_lo = fw[lo] if lo < f_good else qa
            q_hi = bw[hi] if hi >= b_good else qb
            if not (np.all(np.isfinite(q_lo)) and np.all(np.isfinite(q_hi))):
                q_lo, q_hi, lo, hi = qa, qb, 0, m - 1
            span = max(1, hi - lo)
            via = self._via(poses[follow_idx[lo:hi + 1]], q_lo, q_hi) if span >= 4 else None
            half = span // 2 or 1
            if via is not None and self._interpolation_safe(q_lo, via, half) and self._interpolation_safe(via, q_hi, half):
                # through the stretch's middle, lifted to its highest point: the joint-space
                # detour does not sweep lower than the path it replaces
                path_q = [q_lo + (k / half) * (via - q_lo) for k in range(half + 1)]
                path_q += [via + (k / (span - half)) * (q_hi - via) for k in range(1, span - half + 1)]
            elif self._interpolation_safe(q_lo, q_hi, span):
                path_q = [q_lo + (k / span) * (q_hi - q_lo) for k in range(span + 1)]
            else:
                # via the start configuration (known to be safe) when the straight joint line is not
                half = span // 2 or 1
                if not (self._interpolation_safe(q_lo, q_start, half) and self._interpolation_safe(q_start, q_hi, half)):
                    problems.append((ReachProblem.STRETCH_UNSAFE,
                                     f"the stretch {follow_idx[lo]}..{follow_idx[hi]} cannot be re-planned safely"))
                    k = min(int(path.segment[follow_idx[hi]]), len(path.engagements) - 1)
                    if k not in bad_critical:
                        bad_critical.append(k)
                    continue
                path_q = [q_lo + (k / half) * (q_start - q_lo) for k in range(half + 1)]
                path_q += [q_start + (k / (span - half)) * (q_hi - q_start) for k in range(1, span - half + 1)]
            path_q = self._keep_height(path_q, poses[follow_idx[lo:hi + 1]])
            if lo > 0:
                joints[follow_idx[:lo]] = fw[:lo]
            joints[follow_idx[lo:hi + 1]] = np.asarray(path_q)
            joint_mode[follow_idx[lo:hi + 1]] = True
            if hi + 1 < m:
                joints[follow_idx[hi + 1:]] = bw[hi + 1:]
            replanned.append((int(follow_idx[lo]), int(follow_idx[hi])))
        # the pour skill's roll at the pour pose, in the direction and to the angle the skill turns
        for sk in skills:
            if sk.kind != "pour" or not (0 <= sk.index < n) or not np.all(np.isfinite(joints[sk.index])):
                continue
            base = Rotation.from_quat(poses[sk.index][3:])
            sign = PourSkill.sign_of(sk.direction)
            prev = joints[sk.index]
            for ang in np.linspace(0.0, self.pour.angle_target, 40):
                rot = base * Rotation.from_rotvec([sign * ang, 0.0, 0.0])
                q = self._solve((*poses[sk.index][:3], *rot.as_quat()), prev)
                if q is None or _jump(q, prev) > self.flip_threshold:
                    k = path.engagements.index(sk.index) if sk.index in path.engagements else 0
                    if k not in bad_critical:
                        bad_critical.append(k)
                    problems.append((ReachProblem.POUR_BLOCKED,
                                     f"the pour at sample {sk.index} cannot roll to its full angle"))
                    break
                prev = q
        for i in np.flatnonzero(covered):
            if not np.all(np.isfinite(joints[i])):
                joints[i] = joints[max(0, i - 1)]
        result = Reachability(ok=not bad_critical and not problems,
                              unreachable_critical=sorted(bad_critical), replanned=replanned, joints=joints,
                              flips=flips, problems=problems, joint_mode=joint_mode, checked_poses=poses.copy())
        return result

    # ------------------------------------------------------------------ commands

    def set_objects(self, objects: Sequence[Any]) -> None:
        """The objects the exploration found (for the run's record)."""
        self.objects = [o.to_record() if hasattr(o, "to_record") else dict(o) for o in objects]

    def start(self, path: TaskPath, skills: Sequence[SkillAction] = (), primitives: Sequence[tuple[int, str]] = (),
              settings: FollowerSettings | None = None, reachability: Reachability | None = None) -> Verdict:
        """Check the path and start performing it from the arm's present pose."""
        if self.running:
            return Verdict(False, "I am already performing a task")
        if not self.arm.acquire(self.NAME):
            return Verdict(False, f"the arm is busy ({self.arm.controller} controls it)")
        start_q = np.asarray(self.arm.commanded_joints(), float)
        reach = reachability or self.check(path, start_q, skills)
        self.reachability = reach
        now = self.workcell.time
        if not reach.ok:
            self.arm.release(self.NAME)
            reason = "; ".join(reach.reasons) or "part of the task cannot be reached"
            self._events.append(PerformerEvent("refused", now, 0, reason))
            return Verdict(False, reason)
        st = settings or FollowerSettings()
        limits = self.arm.limits
        st = replace(st, period_s=self.workcell.control_period,
                     max_linear_m_s=min(st.max_linear_m_s, limits.linear_speed),
                     max_angular_rad_s=min(st.max_angular_rad_s, limits.angular_speed))
        self.path = path
        self._started_version = self.path_version
        self.follower = PathFollower(path, self.arm.commanded_pose(), st)
        self._skills = {int(s.index): s for s in skills}
        self._primitives = sorted((int(i), str(name)) for i, name in primitives)
        self._announced = 0
        self._action = None
        self._release_offset = None
        self._q_last = start_q
        self._misses = 0
        self.running, self.paused = True, False
        self.executed_flips = 0
        self.refusals = []
        self.engaged_poses = {}
        self._joint_log, self._pose_log = [], []
        self.pour.stop()
        self.pour.angle = 0.0
        self._t0 = now
        self._next_sample = 0.0
        self._record = {**empty_record(self.rate_hz, self.arm.pose(), self.objects), "progress": []}
        self._announce()
        return Verdict(True)

    def progress(self) -> RunProgress | None:
        """How far the present run is (for a progress line), None when no task runs."""
        follower, path = self.follower, self.path
        if not self.running or follower is None or path is None:
            return None
        done = int(follower.progress)
        announced = self._primitives[:self._announced]
        return RunProgress(elapsed_s=float(self._elapsed()), fraction=min(1.0, done / max(1, path.n - 1)),
                           subtask=announced[-1][1] if announced else "", paused=self.paused)

    def pause(self) -> None:
        if self.running and not self.paused:
            self.paused = True
            self.arm.halt()

    def resume(self) -> None:
        self.paused = False

    def abort(self) -> None:
        """Halt now (the arm stands still from the next control period on) and release the arm."""
        if not self.running:
            return
        self._finish("stopped", "aborted")

    def path_changed(self) -> None:
        """The path's arrays were changed in place (feedback): the follower re-reads them."""
        self.path_version += 1
        if self.follower is not None:
            self.follower.refresh()

    def drain_events(self) -> list[PerformerEvent]:
        out, self._events = self._events, []
        return out

    def recording(self) -> dict[str, Any] | None:
        return self._record

    @property
    def executed_joints(self) -> np.ndarray:
        return np.asarray(self._joint_log)

    # ------------------------------------------------------------------ control period

    def _finish(self, kind: str, text: str = "") -> None:
        self.running = False
        self.paused = False
        self.arm.halt()
        self.pour.stop()
        self.pour.angle = 0.0
        if self._joint_log:
            self.executed_flips = count_flips(np.asarray(self._joint_log), np.asarray(self._pose_log))
        self.arm.release(self.NAME)
        index = self.follower.progress if self.follower is not None else 0
        self._events.append(PerformerEvent(kind, self.workcell.time, index, text))

    def _announce(self) -> None:
        s = self.follower.progress
        while self._announced < len(self._primitives) and self._primitives[self._announced][0] <= s:
            index, name = self._primitives[self._announced]
            self._events.append(PerformerEvent("primitive", self.workcell.time, index, name))
            if self._record is not None:  # when each primitive subtask began, for the run's record
                self._record.setdefault("primitives", []).append({"t": round(self._elapsed(), 4), "name": name})
            self._announced += 1

    def _elapsed(self) -> float:
        return self.workcell.time - self._t0

    def _command(self, q: np.ndarray) -> bool:
        verdict = self.arm.move_joints(self.NAME, tuple(float(v) for v in q))
        if not verdict:
            if not self.refusals or self.refusals[-1] != verdict.reason:
                self.refusals.append(verdict.reason)
            return False
        self._q_last = np.asarray(q, float)
        return True

    def _command_pose(self, pose, index: int) -> None:
        reach = self.reachability
        if self._joint_mode_at(index):
            self._release_offset = None  # a re-planned stretch follows its planned joints
            q = self._with_feedback(reach, index)
        else:
            q = None
            pose = self._with_release_offset(pose)
            for solution in kin.inverse_kinematics_all(pose, self._q_last):
                if self.arm.safety.check(solution.joints):
                    q = np.asarray(solution.joints)
                    break
            if q is not None and _jump(q, self._q_last) > self.flip_threshold and reach is not None:
                planned = reach.joints[index] if 0 <= index < len(reach.joints) else None
                if planned is not None and np.all(np.isfinite(planned)):
                    q = planned  # the plan's configuration, approached in joint space
        if q is None:
            self._misses += 1
            if self._misses > int(1.0 / self.workcell.control_period):
                self._finish("refused", "the arm cannot reach the task path here")
            return
        self._misses = 0
        self._command(q)

    def _joint_mode_at(self, index: int) -> bool:
        """Whether the path point ``index`` is commanded from the re-planned joints."""
        mode = self.reachability.joint_mode if self.reachability is not None else None
        return mode is not None and 0 <= index < len(mode) and bool(mode[index])

    def _with_feedback(self, reach: Reachability, index: int) -> np.ndarray:
        """The planned joints of a re-planned point, carrying any correction given since the check.

        Feedback right-multiplies the path's poses by a tool-frame offset (``learning/feedback.py``);
        the same offset is applied to the planned configuration's tool pose, solved nearest to it.
        If that has no safe, continuous solution the plan stands.
        """
        q = np.asarray(reach.joints[index], float)
        path = self.path
        if (self.path_version == self._started_version or reach.checked_poses is None or path is None
                or index >= len(reach.checked_poses)):
            return q  # no correction since the run started
        old = reach.checked_poses[index]
        new_p, new_q = path.positions[index], path.quaternions[index]
        r_old, r_new = Rotation.from_quat(old[3:]), Rotation.from_quat(new_q)
        if np.allclose(old[:3], new_p, atol=1e-6) and (r_old.inv() * r_new).magnitude() < 1e-6:
            return q
        d_p = r_old.inv().apply(np.asarray(new_p) - old[:3])  # the offset in the tool frame
        d_r = r_old.inv() * r_new
        fk = kin.forward_kinematics(q)
        r_fk = Rotation.from_quat(fk[3:])
        target = (*(np.asarray(fk[:3]) + r_fk.apply(d_p)), *(r_fk * d_r).as_quat())
        solved = self._solve(target, q)
        if solved is None or _jump(solved, q) > self.flip_threshold:
            return q
        return solved

    def _control(self, _t: float) -> None:
        if not self.running:
            return
        if self.arm.controller != self.NAME:
            self._finish("stopped", "the control right was taken")
            return
        self.applied_version = self.path_version
        self.applied_at = self.workcell.time
        if self.paused:
            self._record_sample()
            return
        f = self.follower
        if self._action is None and f.waiting_at is not None:
            self._begin_action(f.waiting_at)
        if self._action is not None:
            self._run_action()
        elif f.finished:
            if not self.arm.moving:
                self._record_sample()
                self._finish("finished")
                return
        elif self._joint_mode_at(f.progress) and self._joint_mode_at(f.progress + 1):
            # a re-planned stretch keeps the taught time, as fast as the arm follows its plan
            # (waiting for it 1 s at most)
            lag = 0.0 if self._q_last is None else float(np.max(np.abs(np.asarray(self.arm.joints()) - self._q_last)))
            if lag > self.joint_lag_rad and self._lag_periods * self.workcell.control_period < 1.0:
                self._lag_periods += 1
            else:
                self._lag_periods = 0
                f.step_by_time()
                self._announce()
            self._command_pose(f.pose, f.progress)
        else:
            pose = f.step()
            self._announce()
            self._command_pose(pose, f.progress)  # at an engagement, the hand acts from the next period on
        self._record_sample()

    def _begin_action(self, index: int) -> None:
        skill = self._skills.get(index)
        now = self.workcell.time
        if skill is None:
            self.follower.proceed()
            return
        self._events.append(PerformerEvent("skill", now, index, skill.kind))
        self.engaged_poses[index] = tuple(self.arm.pose())
        self._action = {"skill": skill, "t0": now, "phase": "start", "fingers": None, "still": 0}
        self._release_offset = None  # the hand acts where the path says
        held = self.workcell.held_body() if skill.kind == "open" else None
        self._action["released"] = held
        if held is not None and self.workcell.support_force(held) < self.touch_down_n:
            # a guarded put-down: the hand goes on down until the support takes the object
            self._action.update(phase="lower", held=held, pose=tuple(self.follower.pose), lowered=0.0)
        elif skill.kind in ("close", "open"):
            state = GripperState.CLOSED if skill.kind == "close" else GripperState.OPEN
            self.arm.set_gripper(self.NAME, state)
        elif skill.kind == "pour":
            pose = self.follower.pose
            self._action["pose"] = pose
            self.pour.start(skill.direction, Rotation.from_quat(pose[3:]))
            word = "right" if self.pour.direction > 0 else "left"
            self._add_event("command", f"start to pour to {word}", skill="pour", action="start", direction=word)

    def _run_action(self) -> None:
        act = self._action
        skill: SkillAction = act["skill"]
        now = self.workcell.time
        dt = self.workcell.control_period
        f = self.follower
        if act["phase"] == "lower":
            self._lower_to_support(act, dt)
            return
        if skill.kind in ("close", "open"):
            fingers = self.workcell.finger_positions()
            if act["fingers"] is not None and float(np.max(np.abs(fingers - act["fingers"]))) < 2e-4:
                act["still"] += 1
            else:
                act["still"] = 0
            act["fingers"] = fingers
            waited = now - act["t0"]
            lo, hi = self.settle_s
            if (waited >= lo and act["still"] >= 3) or waited >= hi:
                if skill.kind == "open" and self._clear_release(act, dt):
                    return
                self._action = None
                f.proceed()
            return
        # pour: hold the position, roll as the skill says
        self.pour.update(dt)
        pose = act["pose"]
        rot = self.pour.orientation(Rotation.from_quat(pose[3:]))
        self._command_pose((*pose[:3], *rot.as_quat()), -1)
        if act["phase"] == "start" and self.pour.holding and now - act["t0"] >= skill.hold_s:
            self.pour.stop()
            self._add_event("command", "stop pouring", skill="pour", action="stop")
            act["phase"] = "back"
        elif act["phase"] == "back" and not self.pour.active:
            self._action = None
            if skill.resume_index is not None:
                f.skip_to(skill.resume_index)
            f.proceed()

    def _clear_release(self, act: dict[str, Any], dt: float) -> bool:
        """One period of the release clearance; False once there is nothing (more) to do.

        An object released in the open fingers can stay against one pad (a bottle held 4 mm off
        centre, 57 mm wide between pads 68 mm apart when open); the way on from the release, a
        retreat up along the bottle, then carried it up by that pad and dropped it on its side
        (bench adaptation, Pour Liquid on its demonstration setup). While exactly one finger touches
        what was released, the hand moves across toward the free finger's side, at
        ``release_clear_speed`` and ``release_clear_m`` at most, before it goes on. Measured in the
        simulator, not derived: moving the other way (the touching pad away from the bottle) the
        bottle followed the pad at 2, 5 and 10 mm/s and was carried up as before; this way it stayed
        on the table and the retreat left it standing. Touch is the pads' contact, as a tactile pad
        would read it."""
        body = act.get("released")
        if body is None:
            return False
        left, right = self.workcell.touching(body)
        moved = float(act.get("cleared", 0.0))
        if left == right or moved >= self.release_clear_m - 1e-9:
            return False
        base = act.setdefault("clear_from", tuple(self.follower.pose))
        across = Rotation.from_quat(base[3:]).apply([0.0, 1.0, 0.0])  # the fingers move along the tool's y
        finger = np.asarray(self.workcell.link_pose("finger_left" if left else "finger_right")[:3])
        out = -across if float(np.dot(finger - np.asarray(base[:3]), across)) >= 0 else across  # to the free finger's side
        moved = min(self.release_clear_m, moved + self.release_clear_speed * dt)
        offset = out * moved
        q = self._solve((*(np.asarray(base[:3]) + offset), *base[3:]), self._q_last)
        if q is None or not self._command(q):
            return False
        act["cleared"] = moved
        self._release_offset = (offset, np.asarray(base[:3], dtype=float))
        return True

    def _with_release_offset(self, pose) -> tuple[float, ...]:
        """``pose`` moved by what the release clearance moved the hand: all of it within
        ``release_hold_m`` of where the hand released, fading to nothing over ``release_fade_m``."""
        if self._release_offset is None:
            return tuple(pose)
        offset, at = self._release_offset
        d = float(np.linalg.norm(np.asarray(pose[:3], dtype=float) - at))
        weight = 1.0 if d <= self.release_hold_m else 1.0 - (d - self.release_hold_m) / self.release_fade_m
        if weight <= 0.0:
            self._release_offset = None
            return tuple(pose)
        return (*(np.asarray(pose[:3], dtype=float) + weight * offset), *pose[3:])

    def _lower_to_support(self, act: dict[str, Any], dt: float) -> None:
        """One period of a guarded put-down: lower the hand at ``touch_down_speed`` until the
        support carries the held object (or ``touch_down_depth`` below the taught release
        pose), then open. A release taught a few millimetres above the support, or an object
        that sits a little higher in the fingers than it did in the demonstration, then does
        not drop (a tilted bottle dropped on its rim falls over)."""
        q = None
        if self.workcell.support_force(act["held"]) < self.touch_down_n and act["lowered"] < self.touch_down_depth:
            lowered = min(self.touch_down_depth, act["lowered"] + self.touch_down_speed * dt)
            pose = act["pose"]
            q = self._solve((pose[0], pose[1], pose[2] - lowered, *pose[3:]), self._q_last)
        if q is None or not self._command(q):  # down, as deep as allowed, or nothing safe further down
            self.arm.set_gripper(self.NAME, GripperState.OPEN)
            act.update(phase="start", t0=self.workcell.time, fingers=None, still=0)
            return
        act["lowered"] = lowered

    def add_event(self, kind: str, text: str) -> None:
        """Something the teacher said during the run (a correction), kept in its record at this time."""
        self._add_event(kind, text)

    def _add_event(self, kind: str, text: str, **command: str) -> None:
        if self._record is not None:
            self._record["events"].append({"t": round(self._elapsed(), 4), "kind": kind, "text": text, **command})

    def _record_sample(self) -> None:
        q = np.asarray(self.arm.joints())
        pose = self.arm.forward_kinematics(q)
        self._joint_log.append(q)
        self._pose_log.append(pose)
        now = self._elapsed()
        if self._record is None or now + 1e-9 < self._next_sample:
            return
        samples = self._record["samples"]
        samples["t"].append(round(now, 4))
        samples["pose"].append([round(v, 6) for v in pose])
        samples["gripper"].append(1 if self.arm.gripper == GripperState.CLOSED else 0)
        self._record["progress"].append(int(self.follower.progress) if self.follower is not None else 0)
        self._next_sample += 1.0 / self.rate_hz


# --------------------------------------------------------------------------- from a learning result


def path_index(path: TaskPath, sample: int) -> int:
    """The first path point that came from Γ_W sample ``sample`` (or the next later one)."""
    source = np.asarray(path.source)
    hits = np.flatnonzero(source >= sample)
    return int(hits[0]) if len(hits) else path.n - 1


__all__ = [
    "PerformerEvent",
    "Reachability",
    "SkillAction",
    "TaskPerformer",
    "count_flips",
    "path_index",
    "ReachProblem",
]
