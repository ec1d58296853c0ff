"""A synthetic human-like teacher: teleoperated demonstrations with ground truth.

Given a task structure (primitive subtasks with their slots and hand actions) and
a scene, the teacher plans the physical phases of the task — reach, hesitant
docking, grasp, lift, transport, descent, hesitant placing, release, retreat, pour —
and performs them the way people teleoperate: minimum-jerk sub-movements that
undershoot and are corrected, slow stepwise fine adjustment before grasps and
releases, pauses of varying length (or none, with overlapping movements), now and
then a pause in the middle of a transport or a re-grasp (close, open, close),
correlated tracking noise, and vocal cues said around the start of a new subtask's
motion, some missing, some repeated, some spurious. Every style parameter is drawn
per seed from a wide range (``TeacherStyle.sample``; the quirks from a second stream
of the same seed, so they leave the main motion of a seed as it was).

The record is a `teachbot-demonstration/1` object plus ``ground_truth``, read by the
brief's contract "What a primitive covers" from the motion this teacher generated,
not from the learner's tables: ``_contract_phases`` reads each subtask's verb,
target, hand actions and neighbours into the physical phases it covers, the phases
of each pick-and-place are split among the subtasks in order, and every boundary
gets its transition zone — the pause (or the overlap) between the motion of the last
phase of one subtask and the first of the next, from the hand action to the next
motion after a grasp, and from the release through the retreat after a place::

    "ground_truth": {"primitives": [{"name", "start", "end"}, …],
                     "zones": [{"after": i, "start": t0, "end": t1}, …], …}

``zones[k]`` is the zone of the boundary after primitive ``after``; it contains that
primitive's ``end``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.learning.task import TaskStructure

CONTAINERS = ("bottle", "teapot", "juice", "water", "container", "jug", "pitcher")


@dataclass(frozen=True)
class TeacherStyle:
    """How one simulated teacher moves and talks (drawn per seed)."""

    rate_hz: float
    gross_speed: float  # mean speed of transfer movements, m/s
    fine_speed: float  # mean speed of docking adjustments, m/s
    undershoot: float  # fraction of a reach left for the corrective sub-movement
    lateral_error: float  # metres of aiming error of a primary sub-movement
    correction_start: float  # the correction starts at this fraction of the primary
    pause_probability: float
    pause_range: tuple[float, float]
    overlap_max: float  # fraction of a movement the next one may start early when there is no pause
    fine_steps: tuple[int, int]
    hesitation: tuple[float, float]  # pauses inside the fine adjustment, s
    grasp_dock: tuple[float, float]  # docking distance along the approach, m
    place_dock: tuple[float, float]  # docking height above the release, m
    lift: tuple[float, float]
    noise_m: float  # correlated tracking noise, standard deviation
    noise_rad: float
    noise_tau: float  # correlation time, s
    cue_rate: float  # probability of a cue at each subtask transition
    cue_delay: tuple[float, float]  # mean, sd of the cue's delay after the transition
    approach_tilt_deg: tuple[float, float]
    # quirks (drawn from the second stream of the seed)
    regrasp_probability: float = 0.0  # a grasp is tried twice (close, open, close)
    transport_pause_probability: float = 0.0  # a transport stops half-way for a moment
    cue_repeat_probability: float = 0.0  # a cue is said twice
    spurious_cues: float = 0.0  # expected number of cues that announce nothing

    def with_quirks(self, rng: np.random.Generator) -> "TeacherStyle":
        """This style with human quirks drawn from ``rng``."""
        from dataclasses import replace

        return replace(self, regrasp_probability=float(rng.uniform(0.0, 0.3)),
                       transport_pause_probability=float(rng.uniform(0.0, 0.5)),
                       cue_repeat_probability=float(rng.uniform(0.0, 0.2)),
                       spurious_cues=float(rng.uniform(0.0, 1.5)))

    @staticmethod
    def sample(rng: np.random.Generator, cue_rate: float | None = None) -> "TeacherStyle":
        return TeacherStyle(
            rate_hz=float(rng.choice([30.0, 40.0, 50.0, 60.0, 75.0, 100.0])),
            gross_speed=float(rng.uniform(0.03, 0.15)),
            fine_speed=float(rng.uniform(0.004, 0.02)),
            undershoot=float(rng.uniform(0.03, 0.2)),
            lateral_error=float(rng.uniform(0.0, 0.03)),
            correction_start=float(rng.uniform(0.65, 1.0)),
            pause_probability=float(rng.uniform(0.2, 0.95)),
            pause_range=(0.15, float(rng.uniform(0.8, 3.0))),
            overlap_max=float(rng.uniform(0.0, 0.3)),
            fine_steps=(1, int(rng.integers(2, 5))),
            hesitation=(0.1, float(rng.uniform(0.3, 1.2))),
            grasp_dock=(0.075, float(rng.uniform(0.09, 0.16))),
            place_dock=(0.03, float(rng.uniform(0.04, 0.09))),
            lift=(0.06, float(rng.uniform(0.1, 0.22))),
            noise_m=float(rng.uniform(0.0003, 0.003)),
            noise_rad=float(np.radians(rng.uniform(0.1, 1.0))),
            noise_tau=float(rng.uniform(0.1, 1.0)),
            cue_rate=float(rng.uniform(0.0, 1.0)) if cue_rate is None else float(cue_rate),
            cue_delay=(float(rng.uniform(0.0, 1.2)), float(rng.uniform(0.2, 0.8))),
            approach_tilt_deg=(float(rng.uniform(55, 75)), 90.0),
        )


@dataclass
class Movement:
    """A minimum-jerk sub-movement: displacement and rotation (world rotation vector)."""

    start: float
    duration: float
    dp: np.ndarray
    dr: np.ndarray

    @property
    def end(self) -> float:
        return self.start + self.duration


@dataclass
class Phase:
    """A physical step of the task; its subtask index is set by ``_assign``."""

    kind: str
    start: float  # its first movement starts
    end: float  # its last movement ends (or its hand action happens)
    event: str | None = None  # "close" / "open" at the end, "pour" at the start
    event_t: float | None = None
    primitive: int = -1


@dataclass
class _Plan:
    rng: np.random.Generator
    style: TeacherStyle
    pos: np.ndarray
    rot: Rotation
    t: float = 0.0
    movements: list[Movement] = field(default_factory=list)
    phases: list[Phase] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)  # gripper changes
    quirks: np.random.Generator | None = None  # the second stream (re-grasps, transport pauses)

    def _duration(self, dist: float, speed: float, angle: float = 0.0) -> float:
        # a minimum-jerk move of mean speed v over dist lasts dist / v
        return max(0.4, dist / speed, angle / np.radians(25.0))

    def move(self, target: np.ndarray, target_rot: Rotation, speed: float, correct: bool = True) -> None:
        """A primary sub-movement aimed short and to the side, corrected before or after it ends."""
        s, rng = self.style, self.rng
        delta = target - self.pos
        dist = float(np.linalg.norm(delta))
        dr = (target_rot * self.rot.inv()).as_rotvec()
        t1 = self._duration(dist, speed * rng.uniform(0.8, 1.25), float(np.linalg.norm(dr)))
        if correct and dist > 0.02:
            aim = self.pos + delta * (1.0 - s.undershoot * rng.uniform(0.3, 1.0))
            aim = aim + rng.normal(0.0, s.lateral_error, 3) * min(1.0, dist / 0.2)
            first = Movement(self.t, t1, aim - self.pos, dr)
            t2 = max(0.3, t1 * rng.uniform(0.25, 0.5))
            second = Movement(self.t + t1 * s.correction_start, t2, target - aim, np.zeros(3))
            self.movements += [first, second]
            end = max(first.end, second.end)
        else:
            self.movements.append(Movement(self.t, t1, delta, dr))
            end = self.t + t1
        self.pos, self.rot, self.t = target.copy(), target_rot, end

    def fine(self, target: np.ndarray, target_rot: Rotation) -> None:
        """Slow, hesitant steps toward ``target`` with small lateral corrections."""
        s, rng = self.style, self.rng
        steps = int(rng.integers(s.fine_steps[0], s.fine_steps[1] + 1))
        start = self.pos.copy()
        start_rot = self.rot
        for k in range(1, steps + 1):
            frac = k / steps
            goal = start + (target - start) * frac
            if k < steps:
                goal = goal + rng.normal(0.0, 0.002, 3)
            goal_rot = Rotation.from_rotvec((target_rot * start_rot.inv()).as_rotvec() * frac) * start_rot
            dist = float(np.linalg.norm(goal - self.pos))
            dur = max(0.3, dist / (s.fine_speed * rng.uniform(0.7, 1.4)))
            self.movements.append(Movement(self.t, dur, goal - self.pos, (goal_rot * self.rot.inv()).as_rotvec()))
            self.pos, self.rot, self.t = goal, goal_rot, self.t + dur
            if k < steps:
                self.t += rng.uniform(*s.hesitation)

    def pause(self, force: bool = False) -> None:
        s, rng = self.style, self.rng
        if force or rng.random() < s.pause_probability:
            self.t += rng.uniform(*s.pause_range)
        else:
            # no pause: the next movement may even start before this one ends
            last = self.movements[-1] if self.movements else None
            if last is not None:
                self.t -= rng.uniform(0.0, s.overlap_max) * last.duration

    def phase(self, kind: str, start: float, event: str | None = None, event_t: float | None = None) -> None:
        self.phases.append(Phase(kind, start, self.t, event, event_t))


def _grasp_rotation(obj_pose: Sequence[float], tilt_deg: float, rng: np.random.Generator) -> Rotation:
    """Tool X (approach) tilted down by ``tilt_deg``, turned to the object's yaw (either way round)."""
    yaw = Rotation.from_quat(obj_pose[3:]).as_euler("xyz")[2] + (np.pi if rng.random() < 0.5 else 0.0)
    yaw = (yaw + np.pi / 2) % (2 * np.pi)  # grip across the long side
    yaw += rng.normal(0.0, np.radians(3.0))
    return Rotation.from_euler("zy", [yaw, np.radians(tilt_deg)])


def _object_top(model: str) -> float:
    """Grip height above an object's bottom face (objects on 11 cm foam blocks, bottle 57 mm wide)."""
    return {"bottle": 0.12, "cup": 0.09, "placemat": 0.005, "platform": 0.109}.get(model, 0.075)


@dataclass(frozen=True)
class _Cycle:
    """One pick-and-place: the subtasks from the previous release up to this release."""

    prims: list[int]
    close_at: int  # primitive index holding the close
    open_at: int
    obj: str
    target: str
    pour_target: str | None


def _cycles(task: TaskStructure) -> list[_Cycle]:
    prims = task.primitives
    closes = [j for j, p in enumerate(prims) if "close" in p.hand_actions]
    opens = [j for j, p in enumerate(prims) if "open" in p.hand_actions]
    if not closes or len(closes) != len(opens):
        raise ValueError("the synthetic teacher needs subtasks with matching close and open hand actions")
    out = []
    prev = -1
    for c, o in zip(closes, opens):
        if o < c:
            raise ValueError("each close must come before its open")
        group = list(range(prev + 1, o + 1))
        obj = next((prims[j].slots.object for j in range(c, prev, -1) if prims[j].slots.object), None)
        obj = obj or next((prims[j].slots.object for j in group if prims[j].slots.object), None)
        target = prims[o].slots.target or next(
            (prims[j].slots.target for j in range(o, c, -1) if prims[j].slots.target), None) or "table"
        pour = None
        if obj in CONTAINERS or any((prims[j].slots.action or "").startswith("pour") for j in group):
            pour = next((prims[j].slots.target for j in range(c + 1, o) if prims[j].slots.target
                         and prims[j].slots.target != target), None)
        if obj is None:
            raise ValueError(f"no object named in the subtasks up to '{prims[o].name}'")
        out.append(_Cycle(group, c, o, obj, target, pour))
        prev = o
    if prev != len(prims) - 1:
        out[-1] = _Cycle(out[-1].prims + list(range(prev + 1, len(prims))), out[-1].close_at, out[-1].open_at,
                         out[-1].obj, out[-1].target, out[-1].pour_target)
    return out


#: the generator's reading of the brief's table "What a primitive covers": verbs of each row
_APPROACH = {"approach", "reach", "go", "move"}
_GRASP = {"grasp", "grab", "grip", "pick", "hold"}
_PICK_UP = {"pick up", "take", "lift"}
_RAISE = {"raise", "lift"}
_CARRY = {"move", "carry", "bring", "transport", "take"}
_PLACE = {"place", "put", "set", "lay", "release", "drop"}


def _contract_phases(task: TaskStructure, j: int, pour_target: str | None) -> set[str]:
    """The physical phases (this generator's names) that subtask ``j`` covers by the contract.

    reach · dock_grasp (fine grasp and close) · lift · via (transport to the pour) · pour ·
    transfer (transport to above the target) · lower (descent) · dock_place (fine place
    and release). The retreat after a release is either neighbour's and is not listed.
    """
    prims = task.primitives
    p = prims[j]
    verb = (p.slots.action or "").lower()
    prep = (p.slots.dir_prep or "").lower()
    hands = p.hand_actions
    closes_before = sum(q.hand_actions.count("close") for q in prims[:j])
    opens_before = sum(q.hand_actions.count("open") for q in prims[:j])
    holding = closes_before > opens_before
    prev = prims[j - 1] if j > 0 else None
    nxt = prims[j + 1] if j + 1 < len(prims) else None
    prev_reaches = prev is not None and not prev.hand_actions and not (
        sum(q.hand_actions.count("close") for q in prims[:j - 1]) > sum(q.hand_actions.count("open")
                                                                          for q in prims[:j - 1]))
    if verb.startswith("pour"):
        return {"pour"}
    if "close" in hands:
        if verb in _PICK_UP or prep == "up":
            return {"dock_grasp", "lift"} | (set() if prev_reaches else {"reach"})
        if verb in _GRASP:
            return {"dock_grasp"} | (set() if prev_reaches else {"reach"})
        return {"dock_grasp"}
    if "open" in hands:
        if verb not in _PLACE:
            return {"dock_place"}
        out = {"dock_place"}
        # the transport and the descent that no earlier subtask of this carry covered
        covered: set[str] = set()
        for i in range(j - 1, -1, -1):
            if "open" in prims[i].hand_actions:
                break
            covered |= _contract_phases(task, i, pour_target) if i != j else set()
            if "close" in prims[i].hand_actions:
                break
        return out | ({"transfer", "lower"} - covered)
    if not holding:
        return {"reach"} if verb in _APPROACH else set()
    if prep.startswith("down") or verb == "lower":
        return {"transfer", "lower"}
    if prep == "up" or verb in _RAISE:
        return {"lift"}
    if verb in _CARRY:
        target = p.slots.target
        if pour_target is not None and target == pour_target:
            out = {"via", "pour"}
        else:
            out = {"transfer"}
            if nxt is not None and "open" in nxt.hand_actions and nxt.slots.target in (None, target):
                out.add("lower")
        if prev is not None and "close" in prev.hand_actions and "lift" not in _contract_phases(task, j - 1,
                                                                                                 pour_target):
            out.add("lift")
        return out
    return set()


def _assign(phases: list[Phase], prims: list[int], task: TaskStructure, pour_target: str | None,
            hands: dict[str, int] | None = None) -> None:
    """Split the phases (in order) among the subtasks, each at least one phase, so that every
    subtask gets the phases the contract says it covers; a phase no subtask covers goes to
    the later candidate (so the earlier subtask ends where its own motion ends)."""
    n, m = len(phases), len(prims)
    if n < m:
        raise ValueError("more subtasks than physical steps in one pick-and-place")
    cover = [_contract_phases(task, j, pour_target) for j in prims]
    pref = np.array([[(2.0 if ph.kind in cover[r] else 0.0) + 1e-3 * r for ph in phases] for r in range(m)])
    for k, ph in enumerate(phases):  # a subtask with a hand action contains it
        owner = (hands or {}).get(ph.event or "")
        if owner in prims:
            pref[[r for r in range(m) if prims[r] != owner], k] = -1e6
    best = np.full((m + 1, n + 1), -np.inf)
    arg = np.zeros((m + 1, n + 1), dtype=int)
    best[0, 0] = 0.0
    cum = np.concatenate([np.zeros((m, 1)), np.cumsum(pref, axis=1)], axis=1)
    for j in range(1, m + 1):
        for b in range(j, n - (m - j) + 1):
            for a in range(j - 1, b):
                v = best[j - 1, a] + cum[j - 1, b] - cum[j - 1, a]
                if v > best[j, b]:
                    best[j, b], arg[j, b] = v, a
    b = n
    for j in range(m, 0, -1):
        a = arg[j, b]
        for k in range(a, b):
            phases[k].primitive = prims[j - 1]
        b = a


def _split_phase(phases: list[Phase], need: int) -> None:
    """Give a cycle enough phases for its subtasks by splitting the longest transfer in two labels."""
    while len(phases) < need:
        k = max(range(len(phases)), key=lambda i: phases[i].end - phases[i].start)
        ph = phases[k]
        mid = 0.5 * (ph.start + ph.end)
        phases[k:k + 1] = [Phase(ph.kind, ph.start, mid), Phase(ph.kind, mid, ph.end, ph.event, ph.event_t)]


def plan_demonstration(task: TaskStructure, scene, style: TeacherStyle, rng: np.random.Generator,
                       quirks: np.random.Generator | None = None):
    """Plan the movements, phases and key events of one demonstration of ``task`` in ``scene``."""
    start = np.asarray(scene.robot_start, dtype=float)
    plan = _Plan(rng, style, start[:3].copy(), Rotation.from_quat(start[3:]), quirks=quirks)
    plan.t = float(rng.uniform(0.5, 2.5))
    commands: list[tuple[float, str]] = []
    moved: dict[str, np.ndarray] = {}
    for cycle in _cycles(task):
        obj = scene.find(cycle.obj)
        target = scene.find(cycle.target)
        if obj is None:
            raise ValueError(f"the scene has no {cycle.obj}")
        first_phase = len(plan.phases)
        opos = moved.get(cycle.obj, np.asarray(obj.pose[:3]))
        grip_rot = _grasp_rotation(obj.pose, rng.uniform(*style.approach_tilt_deg), rng)
        grasp = opos + np.array([0, 0, _object_top(obj.model)]) + rng.normal(0, 0.003, 3)
        approach = grip_rot.apply([1.0, 0.0, 0.0])
        dock = grasp - approach * rng.uniform(*style.grasp_dock)
        t0 = plan.t
        if plan.pos[2] < dock[2] + 0.03:  # leave the last object upward first
            up = plan.pos + np.array([0, 0, rng.uniform(0.05, 0.12)])
            plan.move(up, plan.rot, style.gross_speed, correct=False)
            if plan.phases:  # the open hand moving away from what it released
                plan.phase("retreat", t0)
                t0 = plan.t
        plan.move(dock, grip_rot, style.gross_speed)
        plan.phase("reach", t0)
        plan.pause()
        t0 = plan.t
        plan.fine(grasp, grip_rot)
        close_t = plan.t + rng.uniform(0.0, 0.3)
        q = plan.quirks
        if q is not None and q.random() < style.regrasp_probability:
            # not happy with the grip: open again, adjust a little, close again
            plan.events.append((close_t, "close"))
            plan.t = close_t + q.uniform(0.4, 1.0)
            plan.events.append((plan.t, "open"))
            plan.t += q.uniform(0.3, 0.8)
            nudge = q.normal(0.0, 0.003, 3)
            dur = q.uniform(0.5, 1.5)
            plan.movements.append(Movement(plan.t, dur, nudge, np.zeros(3)))
            plan.pos = plan.pos + nudge
            plan.t += dur
            close_t = plan.t + q.uniform(0.1, 0.4)
        plan.events.append((close_t, "close"))
        plan.t = close_t
        plan.phase("dock_grasp", t0, "close", close_t)
        plan.t += rng.uniform(0.3, 1.2)  # the fingers close
        t0 = plan.t
        lifted = grasp + np.array([rng.normal(0, 0.01), rng.normal(0, 0.01), rng.uniform(*style.lift)])
        plan.move(lifted, plan.rot, style.gross_speed * 0.7)
        plan.phase("lift", t0)
        plan.pause()
        if cycle.pour_target:
            cup = scene.find(cycle.pour_target)
            cpos = np.asarray(cup.pose[:3])
            side = plan.pos[:2] - cpos[:2]
            side = side / (np.linalg.norm(side) + 1e-9)
            pour_pos = cpos + np.array([*(side * rng.uniform(0.05, 0.09)), _object_top(cup.model) + 0.12])
            t0 = plan.t
            plan.move(pour_pos, plan.rot, style.gross_speed)
            plan.phase("via", t0)
            plan.pause(force=True)
            cmd_t = plan.t
            commands.append((cmd_t, "start to pour to " + rng.choice(["right", "left"])))
            plan.t += rng.uniform(0.3, 1.0)  # the robot starts its pour skill
            t0 = plan.t
            tilt = Rotation.from_rotvec(plan.rot.apply([1.0, 0.0, 0.0]) * np.radians(rng.uniform(95, 130))
                                        * rng.choice([-1, 1]))
            before = plan.rot
            plan.movements.append(Movement(plan.t, rng.uniform(2.0, 4.0), np.zeros(3), tilt.as_rotvec()))
            plan.t = plan.movements[-1].end + rng.uniform(1.0, 3.0)
            plan.movements.append(Movement(plan.t, rng.uniform(2.0, 4.0), np.zeros(3), tilt.inv().as_rotvec()))
            plan.t = plan.movements[-1].end
            plan.rot = before
            plan.phase("pour", t0, "pour", cmd_t)
            plan.pause()
        if target is None:
            raise ValueError(f"the scene has no {cycle.target}")
        tpos = np.asarray(target.pose[:3])
        if target.model == "platform":
            spot = opos[:2] + rng.normal(0, 0.03, 2)
            release = np.array([*spot, tpos[2] + _object_top("platform") + _object_top(obj.model)])
        else:
            tyaw = Rotation.from_quat(target.pose[3:])
            offset = tyaw.apply([0.0, rng.choice([-1, 1]) * rng.uniform(0.05, 0.12), 0.0])
            release = tpos + offset + np.array([0, 0, _object_top(target.model) + _object_top(obj.model)])
        place_rot = Rotation.from_euler("z", rng.normal(0, 0.3)) * plan.rot
        pdock = release + np.array([0, 0, rng.uniform(*style.place_dock)])
        above = pdock + np.array([0, 0, rng.uniform(0.05, 0.15)])
        t0 = plan.t
        q = plan.quirks
        if q is not None and q.random() < style.transport_pause_probability:
            # a moment's stop on the way (the teacher looks where to go)
            way = plan.pos + (above - plan.pos) * q.uniform(0.35, 0.7)
            way[2] = max(way[2], plan.pos[2])
            plan.move(way, plan.rot, style.gross_speed, correct=False)
            plan.t += q.uniform(0.4, 1.5)
        plan.move(above, place_rot, style.gross_speed)
        plan.phase("transfer", t0)
        plan.pause()
        t0 = plan.t
        plan.move(pdock, place_rot, style.gross_speed * 0.6)
        plan.phase("lower", t0)
        plan.pause()
        t0 = plan.t
        plan.fine(release, place_rot)
        open_t = plan.t + rng.uniform(0.0, 0.3)
        plan.events.append((open_t, "open"))
        plan.t = open_t
        plan.phase("dock_place", t0, "open", open_t)
        moved[cycle.obj] = release - np.array([0, 0, _object_top(obj.model)])
        plan.t += rng.uniform(0.3, 1.0)
        phases = plan.phases[first_phase:]
        lead = [ph for ph in phases if ph.kind == "retreat"]  # either neighbour's: see render
        body = [ph for ph in phases if ph.kind != "retreat"]
        own = [j for j in cycle.prims if j <= cycle.open_at]
        _split_phase(body, len(own))
        _assign(body, own, task, cycle.pour_target, {"close": cycle.close_at, "open": cycle.open_at})
        for ph in lead:
            ph.primitive = own[0]
        plan.phases[first_phase:] = lead + body
    # leave the last object
    t0 = plan.t
    plan.move(plan.pos + np.array([0, 0, rng.uniform(0.06, 0.15)]), plan.rot, style.gross_speed * 0.6,
              correct=False)
    plan.phase("retreat", t0)
    last_open = max(j for j, p in enumerate(task.primitives) if "open" in p.hand_actions)
    trailing = list(range(last_open + 1, len(task.primitives)))
    if trailing:
        tail = plan.phases[-1:]
        _split_phase(tail, len(trailing))
        _assign(tail, trailing, task, None)
        plan.phases[-1:] = tail
    else:
        plan.phases[-1].primitive = last_open
    plan.t += rng.uniform(0.5, 2.0)
    return plan, commands


def _min_jerk(s: np.ndarray) -> np.ndarray:
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s * s)


def _correlated_noise(n: int, dt: float, sigma: float, tau: float, rng: np.random.Generator, dims: int) -> np.ndarray:
    a = np.exp(-dt / tau)
    out = np.zeros((n, dims))
    drive = rng.normal(0.0, sigma * np.sqrt(1 - a * a), (n, dims))
    out[0] = rng.normal(0.0, sigma, dims)
    for i in range(1, n):
        out[i] = a * out[i - 1] + drive[i]
    return out


def ground_truth(plan: _Plan, task: TaskStructure, t_end: float):
    """Spans, transition zones and motion onsets of the subtasks, from the planned phases.

    The boundary after subtask j lies between the last phase given to j and the first
    phase of j + 1. Its zone runs from the end of the one's motion (or from its hand
    action) to the start of the other's (an overlap of the two movements is the zone
    when they overlap); after a release, through the retreat to where the next reach
    begins. The span's end is the middle of its zone (after a release: where the open
    hand starts to move away). ``onsets[j]`` is when subtask j's own motion begins.
    """
    prims = task.primitives
    m = len(prims)
    mine = [sorted((ph for ph in plan.phases if ph.primitive == j), key=lambda ph: ph.start) for j in range(m)]
    if any(not x for x in mine):
        raise ValueError("a subtask was given no phase of the motion")
    ends, zones, onsets = [], [], [mine[0][0].start]
    for j in range(m - 1):
        last = max(mine[j], key=lambda ph: ph.end)
        nxt = mine[j + 1]
        first = nxt[0]
        if last.event in ("close", "open"):
            z0 = float(last.event_t)
        else:
            z0 = min(last.end, first.start)
        if first.kind == "retreat":
            after = next((ph for ph in nxt if ph.kind != "retreat"), None)
            z1 = after.start if after is not None else first.end
            end = first.start
            onset = after.start if after is not None else first.start
        else:
            z1 = max(last.end if last.event is None else z0, first.start)
            end = 0.5 * (z0 + z1)
            onset = first.start
        z1 = max(z1, z0)
        ends.append(float(np.clip(end, z0, z1)))
        zones.append({"after": j, "start": float(z0), "end": float(z1)})
        onsets.append(float(onset))
    ends = list(np.maximum.accumulate(ends)) if ends else []
    bounds = [0.0] + [float(e) for e in ends] + [t_end]
    truth = [{"name": prims[j].name, "start": bounds[j], "end": bounds[j + 1]} for j in range(m)]
    return truth, zones, onsets


CUE_WORDS = ("next step", "next step", "next step", "then", "now", "okay next", "next subtask", "and then")


def cue_events(style: TeacherStyle, rng: np.random.Generator, quirks: np.random.Generator | None,
               onsets: list[float], t_end: float) -> list[dict]:
    """Cues as the contract has teachers say them: each subtask after the first is announced
    (with probability ``cue_rate``) from 0.5 s before to 1.5 s after its motion begins; some
    are said twice; some cues announce nothing (``spurious_cues`` on average)."""
    events = []
    if rng.random() < style.cue_rate:
        events.append({"t": float(rng.uniform(0.0, 1.0)), "kind": "cue", "text": "first step"})
    for onset in onsets[1:]:
        if rng.random() < style.cue_rate:
            c = float(np.clip(onset + rng.uniform(-0.5, 1.5), 0.0, t_end))
            events.append({"t": c, "kind": "cue", "text": str(rng.choice(CUE_WORDS))})
            if quirks is not None and quirks.random() < style.cue_repeat_probability:
                events.append({"t": float(min(c + quirks.uniform(0.4, 1.2), t_end)), "kind": "cue",
                               "text": str(quirks.choice(CUE_WORDS))})
    if quirks is not None:
        for _ in range(int(quirks.poisson(style.spurious_cues))):
            events.append({"t": float(quirks.uniform(0.0, t_end)), "kind": "cue",
                           "text": str(quirks.choice(CUE_WORDS[3:]))})
    return events


def render(plan: _Plan, scene, commands, task: TaskStructure, rng: np.random.Generator) -> dict:
    """Sample the planned movements at the teacher's rate; add noise, cues, ground truth."""
    style = plan.style
    dt = 1.0 / style.rate_hz
    t = np.arange(0.0, plan.t + dt / 2, dt)
    n = len(t)
    start = np.asarray(scene.robot_start, dtype=float)
    pos = np.tile(start[:3], (n, 1))
    rot = Rotation.from_quat(np.tile(start[3:], (n, 1)))
    for mv in sorted(plan.movements, key=lambda m: m.start):
        s = _min_jerk((t - mv.start) / mv.duration)
        pos += s[:, None] * mv.dp[None, :]
        if np.linalg.norm(mv.dr) > 0:
            rot = Rotation.from_rotvec(s[:, None] * mv.dr[None, :]) * rot
    pos += _correlated_noise(n, dt, style.noise_m, style.noise_tau, rng, 3)
    pos += rng.normal(0.0, 0.0002, (n, 3))
    rot = Rotation.from_rotvec(_correlated_noise(n, dt, style.noise_rad, style.noise_tau, rng, 3)) * rot
    quat = rot.as_quat()
    gripper = np.zeros(n, dtype=int)
    for et, kind in plan.events:
        gripper[t >= et] = 1 if kind == "close" else 0
    truth, zones, onsets = ground_truth(plan, task, float(t[-1]))
    events = cue_events(style, rng, plan.quirks, onsets, float(t[-1]))
    for ct, text in commands:
        events.append({"t": float(ct), "kind": "command", "text": text})
    events.sort(key=lambda e: e["t"])
    unnamed = {o.model for o in scene.objects if o.name is None}
    return {
        "format": "teachbot-demonstration/1",
        "rate_hz": style.rate_hz,
        "robot_start": [float(v) for v in scene.robot_start],
        "objects": [{"name": o.name, "model": o.model, "pose": [float(v) for v in o.pose]} for o in scene.objects],
        "samples": {"t": [round(float(v), 6) for v in t], "pose": np.round(np.hstack([pos, quat]), 7).tolist(),
                    "gripper": gripper.tolist()},
        "events": events,
        "ground_truth": {"primitives": truth, "zones": zones, "unnamed_models": sorted(unnamed),
                         "style": {k: (list(v) if isinstance(v, tuple) else v)
                                   for k, v in style.__dict__.items()}},
    }


def generate(task: TaskStructure, scene, seed: int, cue_rate: float | None = None, human_quirks: bool = False) -> dict:
    """One synthetic demonstration record (with ground truth) of ``task`` in ``scene``.

    ``human_quirks`` adds re-grasps, pauses half-way through a transport, repeated and
    spurious cues (from a second random stream, so the rest of the motion stays the seed's).
    """
    rng = np.random.default_rng(seed)
    style = TeacherStyle.sample(rng, cue_rate)
    quirks = np.random.default_rng([seed, 1]) if human_quirks else None
    if quirks is not None:
        style = style.with_quirks(quirks)
    plan, commands = plan_demonstration(task, scene, style, rng, quirks)
    return render(plan, scene, commands, task, rng)
