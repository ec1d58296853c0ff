"""Ground truth of a teleoperated demonstration, from the simulator's physics.

:class:`PhysicsWatcher` reads the world once per control period while the operator
demonstrates: PyBullet contact points between each finger and each object, between
each object and whatever else it rests on (the platform, a support block, the placemat,
another object — beads excluded), how close the hand is to each object, every object's
pose, the tool's measured pose and the gripper command. Nothing of the operator's plan
goes in.

:func:`ground_truth` turns that log into the physical instants of each engagement
(an object picked up and put down) and maps them to the primitives by the brief's
contract "What a primitive covers", via :func:`~.names.claim_phases`:

========================  ===========================================================
phase change              transition zone [start, end] (the boundary is ``end``: the
                          instant the next phase's motion physically begins)
========================  ===========================================================
reach → fine grasp        from the instant the tool turns slow for good before the
                          first close (speed < ``V_FINE`` until the close) to the end of
                          its last stand-still (< ``V_STILL`` for ``STILL_MIN``) before
                          it has covered ``PROGRESS`` (and ``PROGRESS_MIN``) of the way
                          from its first stand-still to where it closes: slow
                          corrections and the pause at the docking pose
fine grasp → lift         from both fingers gripping the object until it leaves its
                          support for good (its last support contact before it is
                          ``CLEAR`` above where it stood) or, if the squeeze lifted it
                          off, until the rise begins (the end of the last stand-still
                          before it is clear)
lift → transport          from the object being ``CLEAR`` above its support to the end
                          of the last stand-still (else the slowest instant) before it has
                          covered ``PROGRESS`` of its horizontal way to where it goes
transport → pour          from the object arriving within ``ABOVE`` of where it pours
                          until it tilts (``TILT_START`` from vertical, on the way to a
                          tilt of ``TILT_POUR``)
pour → transport          from the object being upright again to the end of the last
                          stand-still (else the slowest instant) before it has covered
                          ``PROGRESS`` of its way to where it is put down
transport → descent       from the object arriving within ``ABOVE`` (horizontally) of
                          where it comes to rest to the end of the last stand-still (else
                          the slowest instant) before the tool turns slow for the fine
                          place (the hover)
descent → fine place      as reach → fine grasp, before the open (toward where it opens)
fine place → next reach   from the fingers leaving the object (no finger contact for
                          ``SUSTAIN`` periods) to the end of the last stand-still (else
                          the slowest instant) after the hand is ``NEAR`` away and before
                          it moves fast (≥ ``V_FINE``) toward the next grasp (within
                          acos(``HEADING``) of its direction): the retreat, which may
                          belong to either neighbour
========================  ===========================================================

The thresholds are physical sizes of the workcell and of the tracker's noise, not tuned to
any learner: ``CLEAR`` 20 mm (lifted clear of the support), ``TRAVEL`` 15 mm, ``ABOVE``
30 mm, ``DESCENT`` 15 mm, ``NEAR`` 20 mm, ``V_FINE`` 50 mm/s and ``V_STILL`` 8 mm/s (speed
of the tool point with the rotation's contribution at the finger length, 70 mm, over
±3 samples), ``STILL_MIN`` 0.1 s, ``PROGRESS`` 25 % and ``PROGRESS_MIN`` 10 mm, ``TILT_START`` 5°, ``TILT_POUR`` 30°,
``HEADING`` cos 37°.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.bench.teleoperated.names import Claims
from teachbot.hardware.interfaces import GripperState

CONTACT = 0.001  # m: a contact point this close counts as touching
NEAR = 0.02  # m: the hand is "at" the object within this distance
SUSTAIN = 3  # periods a change of contact must last
CLEAR = 0.020
TRAVEL = 0.015
ABOVE = 0.030
DESCENT = 0.015
V_FINE = 0.050
LEVER = 0.070
HEADING = 0.8  # cosine of the largest angle between the tool's velocity and the way to the next grasp
V_STILL = 0.008  # m/s: the tool stands still (the tracker's noise stays below it)
STILL_MIN = 0.10  # s a stand-still must last
PROGRESS = 0.25  # the fine motion has begun once the tool has covered this share of the way in
PROGRESS_MIN = 0.010  # m, and at least this much of it (a correction at a low hover is no fine place)
TILT_START = math.radians(5.0)
TILT_POUR = math.radians(30.0)


@dataclass
class _BodyLog:
    uid: int
    name: str
    model: str
    com: tuple[float, float, float]  # centre of mass in the object's frame (PyBullet's base position)
    pose: list = field(default_factory=list)
    left: list = field(default_factory=list)
    right: list = field(default_factory=list)
    hand: list = field(default_factory=list)  # any robot link in contact
    supports: list = field(default_factory=list)  # frozenset of uids it rests on / touches
    near: list = field(default_factory=list)


class PhysicsWatcher:
    """Logs contacts, poses and the tool once per control period (call :meth:`observe`)."""

    def __init__(self, sim) -> None:
        self.cell = sim.workcell
        self.arm = sim.arm
        cell = self.cell
        self.p, self.client, self.robot = cell.p, cell.client, cell.robot
        self.fingers = (cell.links["finger_left"], cell.links["finger_right"])
        self.beads = set(cell.beads)
        self.bodies = [_BodyLog(b.uid, b.scene_object.name or b.spec.model, b.spec.model,
                                tuple(b.spec.centre_of_mass)) for b in cell.bodies if not b.spec.fixed]
        self.names = {b.uid: (b.scene_object.name or b.spec.model) for b in cell.bodies}
        self.names.update({uid: "support" for uid in cell.scenery if uid not in self.names})
        self.t: list[float] = []
        self.tool: list[tuple[float, ...]] = []
        self.closed: list[int] = []

    def observe(self, t: float) -> None:
        p, c = self.p, self.client
        self.t.append(float(t))
        self.tool.append(self.arm.pose())
        self.closed.append(1 if self.arm.gripper == GripperState.CLOSED else 0)
        for log in self.bodies:
            pos, orn = p.getBasePositionAndOrientation(log.uid, physicsClientId=c)
            log.pose.append((*pos, *orn))
            left = right = hand = False
            supports = set()
            for cp in p.getContactPoints(bodyA=log.uid, physicsClientId=c):
                if cp[8] > CONTACT:
                    continue
                other, link = cp[2], cp[4]
                if other == self.robot:
                    hand = True
                    left |= link == self.fingers[0]
                    right |= link == self.fingers[1]
                elif other not in self.beads:
                    supports.add(other)
            log.left.append(left)
            log.right.append(right)
            log.hand.append(hand)
            log.supports.append(frozenset(supports))
            log.near.append(bool(p.getClosestPoints(self.robot, log.uid, NEAR, physicsClientId=c)))


# ----------------------------------------------------------------------------- analysis


def _sustained_true(flags: np.ndarray, start: int, n: int = SUSTAIN) -> int | None:
    """First index ≥ start from which ``flags`` holds for n samples."""
    run = 0
    for i in range(start, len(flags)):
        run = run + 1 if flags[i] else 0
        if run >= n:
            return i - n + 1
    return None


def _first(flags: np.ndarray, start: int, stop: int | None = None) -> int | None:
    stop = len(flags) if stop is None else stop
    idx = np.flatnonzero(flags[start:stop])
    return int(start + idx[0]) if len(idx) else None


def _or(value: int | None, default: int) -> int:
    return default if value is None else value


def _last(flags: np.ndarray, start: int, stop: int) -> int | None:
    idx = np.flatnonzero(flags[start:stop])
    return int(start + idx[-1]) if len(idx) else None


def tool_speed(t: np.ndarray, tool: np.ndarray) -> np.ndarray:
    """Speed (m/s) of the tool point plus the rotation's at the finger length: central
    differences over ±3 samples. Shape (n,)."""
    n = len(t)
    lo = np.clip(np.arange(n) - 3, 0, n - 1)
    hi = np.clip(np.arange(n) + 3, 0, n - 1)
    dt = np.maximum(t[hi] - t[lo], 1e-9)
    lin = np.linalg.norm(tool[hi, :3] - tool[lo, :3], axis=1) / dt
    rel = Rotation.from_quat(tool[lo, 3:]).inv() * Rotation.from_quat(tool[hi, 3:])
    ang = rel.magnitude() / dt
    return np.hypot(lin, LEVER * ang)


@dataclass
class Episode:
    """The physical instants of one engagement (seconds of record time)."""

    obj: str
    grasp_pos: np.ndarray
    instants: dict[str, float]
    zones: dict[tuple[str, str], tuple[float, float]]


class GroundTruthError(RuntimeError):
    """The physics log does not show the engagements the task names."""


def _zone(a: float, b: float) -> tuple[float, float]:
    return (min(a, b), max(a, b))


def episodes(w: PhysicsWatcher, claims: Claims) -> tuple[list[Episode], list[dict[str, Any]]]:
    """Each engagement's physical instants and transition zones; and the events for the audit."""
    t = np.asarray(w.t)
    tool = np.asarray(w.tool, float)
    closed = np.asarray(w.closed, int)
    speed = tool_speed(t, tool)
    slow = speed < V_FINE
    still = speed < V_STILL
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.02
    still_n = max(1, round(STILL_MIN / dt))

    # samples inside a stand-still of at least STILL_MIN
    runs = np.zeros(len(t), bool)
    i = 0
    while i < len(t):
        if still[i]:
            j = i
            while j < len(t) and still[j]:
                j += 1
            if j - i >= still_n:
                runs[i:j] = True
            i = j
        else:
            i += 1

    def fine_onset(i0: int, limit: int, goal) -> int:
        """Where the final slow approach to ``goal`` starts: from the first stand-still after
        ``i0``, the end of the last stand-still before the tool has covered PROGRESS of its
        distance to ``goal`` (slow corrections and the pause before it belong to the
        transition); ``i0`` if the tool never stood still."""
        idx = np.flatnonzero(runs[i0:limit])
        if not len(idx):
            return i0
        i_s = int(i0 + idx[0])
        dist = np.linalg.norm(tool[:, :3] - goal, axis=1)
        i_prog = _or(_first(dist <= min((1.0 - PROGRESS) * dist[i_s], dist[i_s] - PROGRESS_MIN), i_s, limit), limit)
        idx = np.flatnonzero(runs[i_s:i_prog])
        return int(i_s + idx[-1] + 1)

    def way_in(xy: np.ndarray, i0: int, limit: int, goal_xy) -> int:
        """First index from ``i0`` at which ``xy`` (n, 2) has covered PROGRESS of its way to
        ``goal_xy`` (``limit`` if it never does)."""
        d = np.linalg.norm(xy - goal_xy, axis=1)
        return _or(_first(d <= (1.0 - PROGRESS) * d[i0], i0, limit), limit)

    def last_pause_end(i0: int, limit: int) -> int:
        """The end of the last stand-still in [i0, limit), else the slowest instant there."""
        if limit <= i0:
            return i0
        idx = np.flatnonzero(runs[i0:limit])
        if len(idx):
            return int(i0 + idx[-1] + 1)
        return int(i0 + np.argmin(speed[i0:limit]))

    events: list[dict[str, Any]] = []

    def ev(i: int, kind: str, obj: str | None) -> None:
        events.append({"t": round(float(t[i]), 3), "kind": kind, "object": obj})

    for i in range(1, len(t)):
        if closed[i] != closed[i - 1]:
            ev(i, "gripper_close" if closed[i] else "gripper_open", None)
    by_name = {b.name: b for b in w.bodies}
    by_model = {b.model: b for b in w.bodies}
    for log in w.bodies:  # every contact change, for the audit
        fl, fr = np.asarray(log.left), np.asarray(log.right)
        touch, grip = fl | fr, fl & fr
        sup = np.array([bool(s) for s in log.supports])
        for flags, on, off in ((touch, "finger_contact", "finger_contact_end"), (grip, "grip", "grip_end"),
                               (sup, "touch_down", "lift_off")):
            for i in range(1, len(t)):
                if flags[i] and not flags[i - 1]:
                    ev(i, on, log.name)
                elif flags[i - 1] and not flags[i]:
                    ev(i, off, log.name)
    out: list[Episode] = []
    start = 0
    for e in claims.engagements:
        log = by_name.get(e.obj) or by_model.get(e.obj)
        if log is None:
            raise GroundTruthError(f"the workcell has no {e.obj}")
        pose = np.asarray(log.pose, float)
        orientation = Rotation.from_quat(pose[:, 3:])
        pos = pose[:, :3] - orientation.apply(log.com)  # the object's frame: its bottom centre
        com = pose[:, :3]  # its centre of mass: "clear" is measured on it (a block tipped on an edge is not clear)
        fl, fr = np.asarray(log.left), np.asarray(log.right)
        grip = fl & fr
        touch = fl | fr
        supported = np.array([bool(s) for s in log.supports])
        up = orientation.apply([0.0, 0.0, 1.0])
        tilt = np.arccos(np.clip(up[:, 2], -1.0, 1.0))
        # lift-off: the object leaves its support for good on its way up, in the fingers: the
        # first instant after the last support contact before it is CLEAR above where it stood
        gripped = _sustained_true(grip, start)
        if gripped is None:
            raise GroundTruthError(f"the fingers never gripped the {e.obj}")
        z_rest = com[start, 2]
        i_clear = _first((com[:, 2] >= z_rest + CLEAR) & grip, gripped)
        if i_clear is None:
            raise GroundTruthError(f"the {e.obj} was never lifted clear of its support")
        i_lo = _or(_last(supported, gripped, i_clear), gripped - 1) + 1
        i_grip = _last(~grip, start, i_lo)
        i_grip = start if i_grip is None else i_grip + 1
        closes = np.flatnonzero(np.diff(closed[start:i_grip + 1]) > 0) + start + 1
        if not len(closes):
            raise GroundTruthError(f"no close of the gripper before the {e.obj} was gripped")
        i_close = int(closes[0])
        i_travel = _or(_first(np.linalg.norm(pos[:, :2] - pos[i_lo, :2], axis=1) >= TRAVEL, i_lo), i_lo)
        # touch-down: it comes to rest on its target (a brush against something on the way
        # is no touch-down)
        target = by_name.get(e.place_on) if e.place_on else None
        target_uid = target.uid if target is not None else next(
            (uid for uid, n in w.names.items() if n == e.place_on), None)
        on_target = np.array([target_uid in s for s in log.supports])
        i_td = _sustained_true(on_target, i_lo)
        if i_td is None:
            i_td = _sustained_true(supported, max(i_lo, i_travel))
        if i_td is None:
            raise GroundTruthError(f"the {e.obj} never came to rest again")
        opens = np.flatnonzero(np.diff(closed[i_lo:]) < 0) + i_lo + 1
        if not len(opens):
            raise GroundTruthError(f"the gripper never opened on the {e.obj}")
        i_open = int(opens[0])
        i_rel = _sustained_true(~touch, i_open)
        if i_rel is None:
            i_rel = len(t) - 1
        i_clear_hand = _or(_first(~np.asarray(log.near), i_rel), i_rel)
        rest = pos[min(i_clear_hand, len(t) - 1)]
        inst = {"close": i_close, "grip": i_grip, "lift_off": i_lo, "clear": i_clear, "travel": i_travel,
                "touch_down": i_td, "open": i_open, "release": i_rel, "hand_clear": i_clear_hand}
        zones: dict[tuple[str, str], tuple[int, int]] = {}
        # reach → fine grasp: slow for good before the first close, and the pause there
        i_fg = _last(~slow, start, i_close)
        i_fg = start if i_fg is None else i_fg + 1
        zones[("reach", "fine_grasp")] = (i_fg, fine_onset(i_fg, i_close, tool[i_close, :3]))
        # fine grasp → lift: from the grip until the object leaves its support — or, when the
        # squeeze alone lifted it off, until the rise starts (the end of the last stand-still
        # before it is clear)
        zones[("fine_grasp", "lift")] = (i_grip, max(i_lo, last_pause_end(i_grip, i_clear)))
        leg_start = i_travel
        first_goal = rest[:2]
        if e.pour_into is not None:
            peak = _first(tilt >= TILT_POUR, i_lo, i_td)
            if peak is None:
                raise GroundTruthError(f"the {e.obj} never tilted to pour")
            i_tb = _last(tilt <= TILT_START, i_lo, peak)
            i_tb = peak if i_tb is None else i_tb + 1
            i_te = _or(_first(tilt <= TILT_START, peak, i_td), peak)
            i_arr = _or(_first(np.linalg.norm(pos[:, :2] - pos[i_tb, :2], axis=1) <= ABOVE, i_travel, i_tb + 1), i_tb)
            i_dep = _or(_first(np.linalg.norm(pos - pos[i_te], axis=1) >= TRAVEL, i_te), i_te)
            zones[("transport", "pour")] = (i_arr, i_tb)
            # pour → transport: from upright again to the end of the last pause (else the
            # slowest instant) before it has covered PROGRESS of its way to where it is put down
            i_far2 = way_in(pos[:, :2], i_te, i_td, rest[:2])
            zones[("pour", "transport2")] = (i_te, max(i_te, last_pause_end(i_te, i_far2)))
            inst.update({"tilt_begin": i_tb, "tilt_end": i_te})
            leg_start = i_dep
            first_goal = pos[i_tb, :2]
        # lift → transport: from clear to the end of the last pause (else the slowest instant)
        # before it has covered PROGRESS of its way to where it goes (a lift that drifts aside
        # and is corrected is no transport)
        i_far = way_in(pos[:, :2], i_lo, i_td, first_goal)
        if i_far <= i_clear:
            zones[("lift", "transport")] = (i_far, i_clear)
        else:
            zones[("lift", "transport")] = (i_clear, last_pause_end(i_clear, i_far))
        leg_start = min(leg_start, i_td)
        i_above = _or(_first(np.linalg.norm(pos[:, :2] - rest[:2], axis=1) <= ABOVE, leg_start, i_td + 1), i_td)
        z_top = pos[leg_start:i_td + 1, 2].max()
        i_desc = _or(_last(pos[:, 2] >= z_top - DESCENT, leg_start, i_td + 1), leg_start)
        # descent → fine place: slow for good before the open, and the pause there
        i_fp = _last(~slow, leg_start, i_open)
        i_fp = leg_start if i_fp is None else i_fp + 1
        zones[("descent", "fine_place")] = (i_fp, fine_onset(i_fp, i_open, tool[i_open, :3]))
        # transport → descent: from arriving above the spot to the end of the last pause (else
        # the slowest instant) before the descent turns slow for the fine place
        i_above = min(i_above, i_fp)
        leg = "transport2" if e.pour_into is not None else "transport"
        zones[(leg, "descent")] = (i_above, last_pause_end(i_above, i_fp))
        inst.update({"above": i_above, "descent": i_desc, "fine_grasp": i_fg, "fine_place": i_fp})
        for kind in ("clear", "travel", "above", "descent"):
            ev(inst[kind], {"clear": "clear", "travel": "travel_begins", "above": "above_target",
                            "descent": "descent_begins"}[kind], log.name)
        ev(i_fg, "slow_near_object", log.name)
        ev(i_fp, "slow_near_target", log.name)
        ev(i_clear_hand, "hand_clear", log.name)
        if e.pour_into is not None:
            ev(inst["tilt_begin"], "tilt_begin", log.name)
            ev(inst["tilt_end"], "tilt_end", log.name)
        i_on = _first(on_target, i_lo)
        if i_on is not None:
            ev(i_on, "on_target", log.name)
            inst["on_target"] = i_on
        out.append(Episode(e.obj, tool[i_grip, :3].copy(), {k: float(t[v]) for k, v in inst.items()},
                           {k: (float(t[a]), float(t[b])) for k, (a, b) in zones.items()}))
        out[-1].instants["_i_release"] = i_rel  # indices, for the next engagement's reach
        out[-1].instants["_i_hand_clear"] = i_clear_hand
        start = i_clear_hand
    # fine place → the next reach: the retreat, until the hand heads for the next object: the
    # end of the last stand-still (else the slowest instant) before the tool moves fast
    # (≥ V_FINE) toward the next grasp (within acos(HEADING) of its direction)
    n = len(t)
    lo, hi = np.clip(np.arange(n) - 3, 0, n - 1), np.clip(np.arange(n) + 3, 0, n - 1)
    velocity = (tool[hi, :3] - tool[lo, :3]) / np.maximum(t[hi] - t[lo], 1e-9)[:, None]
    for k in range(len(out) - 1):
        i_rel = int(out[k].instants.pop("_i_release"))
        i_away = int(out[k].instants.pop("_i_hand_clear"))
        i_next = max(i_away + 1, int(np.searchsorted(t, out[k + 1].instants["fine_grasp"])))
        to_goal = out[k + 1].grasp_pos - tool[:, :3]
        to_goal /= np.maximum(np.linalg.norm(to_goal, axis=1), 1e-9)[:, None]
        heading = (np.sum(velocity * to_goal, axis=1) > HEADING * np.linalg.norm(velocity, axis=1)) & ~slow
        i_head = _or(_sustained_true(heading[:i_next], i_away, still_n), i_next - 1)
        idx = np.flatnonzero(runs[i_away:i_head])
        if len(idx):
            i_end = int(i_away + idx[-1] + 1)
        else:
            i_end = int(i_away + np.argmin(speed[i_away:i_head + 1]))
        out[k].zones[("fine_place", "next")] = (float(t[i_rel]), float(t[i_end]))
    if out:
        out[-1].instants.pop("_i_release", None)
        out[-1].instants.pop("_i_hand_clear", None)
    events.sort(key=lambda e: (e["t"], e["kind"]))
    return out, events


def ground_truth(w: PhysicsWatcher, claims: Claims, t_first: float, t_last: float) -> dict[str, Any]:
    """``{"primitives": [{"name", "start", "end"}], "zones": [{"after", "start", "end"}],
    "physics_events": [...], "episodes": [...], "source": "teleoperated"}``."""
    eps, events = episodes(w, claims)
    zones = []
    for i, (before, after) in enumerate(claims.boundaries()):
        k, phase = before
        k2, phase2 = after
        if k2 != k:
            z = eps[k].zones[("fine_place", "next")]
        else:
            z = eps[k].zones[(phase, phase2)]
        zones.append({"after": i, "start": round(z[0], 3), "end": round(z[1], 3)})
    # zones in time order; a later one never starts before an earlier one ends
    for a, b in itertools.pairwise(zones):
        if b["start"] < a["end"]:
            raise GroundTruthError(f"the transition after primitive {a['after']} ends after the next one begins")
    names = [r.name for r in claims.readings]
    cuts = [t_first] + [z["end"] for z in zones] + [t_last]
    primitives = [{"name": n, "start": round(a, 3), "end": round(b, 3)} for n, a, b in zip(names, cuts, cuts[1:])]
    return {
        "primitives": primitives,
        "zones": zones,
        "source": "teleoperated",
        "physics_events": events,
        "episodes": [{"object": e.obj, "instants": {k: round(v, 3) for k, v in e.instants.items()},
                      "zones": {f"{a}->{b}": [round(z[0], 3), round(z[1], 3)] for (a, b), z in e.zones.items()}}
                     for e in eps],
    }


def speeds_of(record: dict) -> tuple[np.ndarray, np.ndarray]:
    """(t, tool speed) of a record's samples (for tests and plots)."""
    t = np.asarray(record["samples"]["t"], float)
    return t, tool_speed(t, np.asarray(record["samples"]["pose"], float))


__all__ = ["GroundTruthError", "PhysicsWatcher", "Sequence", "ground_truth", "speeds_of", "tool_speed"]
