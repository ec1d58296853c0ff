"""Clearance over the objects standing on the table: a planned path is raised where the hand,
or what it carries, would pass lower than the top of an object it does not engage there.

The adapted path keeps the teacher's transport heights (§3.3.4), which cleared what stood in
the demonstration's way. A new setup can put an object under that transport — a fork carried to
the placemat over the knife laid there a moment before (Lay out Table setup 10), or over an
object the exploration found but the task never names. The reference's adaptation does not
look; here every non-critical point of the path is checked against every object's footprint
(an oriented rectangle seen from above) as it stands at that moment of the run — objects move
with the hand between a close and an open, and stay where they were put — and raised to pass
``CLEARANCE_M`` above it. Critical stretches (docking, the hand acting) are never changed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping, Sequence

import numpy as np
from scipy.ndimage import maximum_filter1d, uniform_filter1d
from scipy.spatial.transform import Rotation

#: how far the lowest point of what moves passes above an object's top, and beside its footprint
CLEARANCE_M = 0.02
#: the finger tips hang this far below the tool point (the tcp lies between them), with the tool
#: tilted as taught; the footprint of the finger tips seen from above (half extents along the
#: tool's heading and across it, where the open fingers stand 68 mm apart between the pads)
FINGER_DEPTH_M = 0.01
HAND_HALF_M = (0.02, 0.05)
#: a footprint this large is a support the objects stand on (the table), not an obstacle
SUPPORT_AREA_M2 = 0.3
#: raised stretches begin and end over about this long, so the path stays smooth
RAMP_S = 0.5


@dataclass(frozen=True)
class Footprint:
    """An object seen from above: centre (x, y) in m, yaw in rad, half extents along its own
    x and y (m), and the heights of its base and top (m)."""

    name: str | None
    x: float
    y: float
    yaw: float
    half: tuple[float, float]
    base: float
    top: float

    def corners(self) -> np.ndarray:
        """(4, 2) corners in the world."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.half
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ np.array([[c, s], [-s, c]]) + np.array([self.x, self.y])


def footprints(detected: Sequence) -> list[Footprint]:
    """Footprints of the objects the exploration found (name, pose, features.length/width along
    the object's own x and y, height above its support); supports are left out."""
    out = []
    for d in detected:
        f = getattr(d, "features", None)
        length, width = float(getattr(f, "length", 0.0) or 0.0), float(getattr(f, "width", 0.0) or 0.0)
        height = float(getattr(d, "height", 0.0) or 0.0)
        if length <= 0 or width <= 0 or height <= 0 or length * width >= SUPPORT_AREA_M2:
            continue
        pose = np.asarray(d.pose, dtype=float)
        yaw = float(Rotation.from_quat(pose[3:7]).as_euler("xyz")[2])
        out.append(Footprint(d.name, float(pose[0]), float(pose[1]), yaw, (length / 2, width / 2),
                             float(pose[2]), float(pose[2]) + height))
    return out


def _overlap(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    """Whether two convex outlines ((k, 2) corners) come closer than ``margin`` (separating axes)."""
    for poly in (a, b):
        for i in range(len(poly)):
            edge = poly[(i + 1) % len(poly)] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            norm = np.linalg.norm(axis)
            if norm == 0:
                continue
            axis /= norm
            pa, pb = a @ axis, b @ axis
            if pa.max() + margin < pb.min() or pb.max() + margin < pa.min():
                return False
    return True


def _heading(quaternion: np.ndarray) -> float:
    """The tool's heading seen from above: the direction of its X axis (the approach) in the world."""
    x_axis = Rotation.from_quat(quaternion).apply([1.0, 0.0, 0.0])
    return math.atan2(x_axis[1], x_axis[0])


def required_lift(positions: np.ndarray, quaternions: np.ndarray, critical: np.ndarray,
                  hand_events: Sequence[tuple[int, str, str | None]], objects: Sequence[Footprint],
                  clearance: float = CLEARANCE_M) -> np.ndarray:
    """(n,) how far each path point must rise to clear the objects it passes over.

    ``positions`` (n, 3), ``quaternions`` (n, 4) the tool path; ``critical`` (n,) bool;
    ``hand_events`` (path index, "close" | "open" | "pour", name of the object engaged there), in
    path order. Between two hand events the objects engaged at either end are not obstacles (the
    hand is coming to or leaving them: the cup a pour is aimed at, say), nor is what it carries."""
    n = len(positions)
    lift = np.zeros(n)
    events = sorted(hand_events)
    standing = {i: o for i, o in enumerate(objects)}
    carried: tuple[int, float, np.ndarray, float] | None = None  # (object key, hang, offset, yaw)
    e = 0
    for i in range(n):
        while e < len(events) and events[e][0] < i:  # the hand acted at the previous point
            at, kind, name = events[e]
            e += 1
            key = next((k for k, o in standing.items() if o.name is not None and o.name == name), None)
            if kind == "close" and key is not None and carried is None:
                o = standing[key]
                heading = _heading(quaternions[at])
                c, s = math.cos(-heading), math.sin(-heading)
                d = np.array([o.x - positions[at][0], o.y - positions[at][1]])
                offset = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
                carried = (key, positions[at][2] - o.base, offset, o.yaw - heading)
            elif kind == "open" and carried is not None:
                key, hang, offset, yaw = carried
                standing[key] = _carried_footprint(standing[key], positions[at], quaternions[at], hang, offset, yaw)
                carried = None
        if critical[i]:
            continue
        near = {events[k][2] for k in (e - 1, e) if 0 <= k < len(events)}
        heading = _heading(quaternions[i])
        hand = Footprint(None, positions[i][0], positions[i][1], heading, HAND_HALF_M,
                         positions[i][2] - FINGER_DEPTH_M, positions[i][2])
        movers = [(hand, FINGER_DEPTH_M)]
        if carried is not None:
            key, hang, offset, yaw = carried
            movers.append((_carried_footprint(standing[key], positions[i], quaternions[i], hang, offset, yaw), hang))
        for k, o in standing.items():
            if (carried is not None and k == carried[0]) or (o.name is not None and o.name in near):
                continue
            for mover, depth in movers:
                reach = math.hypot(*mover.half) + math.hypot(*o.half) + clearance
                if math.hypot(mover.x - o.x, mover.y - o.y) > reach:
                    continue
                need = o.top + clearance + depth - positions[i][2]
                if need > lift[i] and _overlap(mover.corners(), o.corners(), clearance):
                    lift[i] = need
    return lift


def _carried_footprint(o: Footprint, position, quaternion, hang: float, offset: np.ndarray, yaw: float) -> Footprint:
    heading = _heading(quaternion)
    c, s = math.cos(heading), math.sin(heading)
    x = position[0] + c * offset[0] - s * offset[1]
    y = position[1] + s * offset[0] + c * offset[1]
    base = position[2] - hang
    return replace(o, x=float(x), y=float(y), yaw=heading + yaw, base=float(base), top=float(base + o.top - o.base))


def smooth_lift(lift: np.ndarray, t: np.ndarray, critical: np.ndarray, ramp_s: float = RAMP_S) -> np.ndarray:
    """(n,) a smooth rise at least ``lift`` wherever it can be (widened by ``ramp_s``, then
    averaged over it), fading to nothing at the critical stretches, which keep their poses."""
    n = len(lift)
    if n == 0 or not np.any(lift > 0):
        return np.zeros(n)
    dt = float(np.median(np.diff(t))) if n > 1 else 1.0
    w = max(3, int(round(ramp_s / max(dt, 1e-6))))
    smooth = uniform_filter1d(maximum_filter1d(lift, size=3 * w, mode="nearest"), size=w, mode="nearest")
    # distance (in samples) to the nearest critical point, for the fade
    idx = np.flatnonzero(critical)
    if len(idx):
        gap = _gap_to(idx, n)
        smooth = smooth * np.clip(gap / w, 0.0, 1.0)
    smooth[critical] = 0.0
    return smooth


def _gap_to(idx: np.ndarray, n: int) -> np.ndarray:
    pos = np.searchsorted(idx, np.arange(n))
    left = np.abs(np.arange(n) - idx[np.clip(pos - 1, 0, len(idx) - 1)])
    right = np.abs(idx[np.clip(pos, 0, len(idx) - 1)] - np.arange(n))
    return np.minimum(left, right)


def clear_path(path, hand_events: Sequence[tuple[int, str, str | None]], objects: Sequence[Footprint]) -> float:
    """Raise ``path`` (a TaskPath, in place) to clear ``objects``; returns the largest rise (m).

    The raised points keep their taught times: each step's linear speed grows with its length
    (a step the teacher paused on, now a climb, takes the pause's time), so a raised path takes
    as long as the taught one. Steps from a critical point keep their taught speed."""
    positions = np.asarray(path.positions, dtype=float)
    critical = np.asarray(path.critical, dtype=bool)
    t = np.asarray(path.t, dtype=float)
    lift = required_lift(positions, np.asarray(path.quaternions, dtype=float), critical, hand_events, objects)
    rise = smooth_lift(lift, t, critical)
    if not np.any(rise > 0):
        return 0.0
    raised = positions.copy()
    raised[:, 2] += rise
    speed = getattr(path, "linear_speed", None)
    if speed is not None and len(speed) == len(positions) and len(positions) > 1:
        speed = np.asarray(speed, dtype=float).copy()
        old = np.linalg.norm(np.diff(positions, axis=0), axis=1)
        new = np.linalg.norm(np.diff(raised, axis=0), axis=1)
        dt = np.maximum(np.diff(t), 1e-6)
        changed = np.flatnonzero((np.abs(new - old) > 1e-9) & ~critical[:-1])  # critical steps keep theirs
        moving = old[changed] > 1e-6
        speed[changed] = np.where(moving, speed[changed] * new[changed] / np.where(moving, old[changed], 1.0),
                                  new[changed] / dt[changed])
        path.linear_speed = speed
    path.positions = raised
    return float(rise.max())


def hand_events_of(skills: Sequence, engaged: Mapping[int, str]) -> list[tuple[int, str, str | None]]:
    """(path index, kind, object engaged) of the close, open and pour skills of a plan."""
    return [(int(s.index), s.kind, engaged.get(int(s.index))) for s in skills if s.kind in ("close", "open", "pour")]
