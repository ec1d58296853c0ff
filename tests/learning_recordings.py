"""Small hand-made recordings for the learning tests: a scripted hand, written move by move.

Each recording is built from explicit pieces — a minimum-jerk move to a point in a given
time, a hold, a gripper change, a turn (a pour) — so a test knows, without any code under
test, where every phase begins and ends. Times are seconds, positions metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.learning.demonstration import demonstration_from_dict

RATE = 50.0
DOWN = Rotation.from_euler("y", 90, degrees=True)  # tool X (approach) pointing down


def min_jerk(x: float) -> float:
    """The share of a minimum-jerk move done at the share ``x`` of its time (held at 0 before, 1 after)."""
    x = min(max(x, 0.0), 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x * x)


@dataclass
class Script:
    """A hand that moves, holds and acts; ``marks`` remembers named instants."""

    start: tuple[float, float, float] = (0.45, 0.0, 0.40)
    objects: list[dict] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    pos: list[np.ndarray] = field(default_factory=list)
    rot: list[Rotation] = field(default_factory=list)
    grip: list[int] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    marks: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._p = np.asarray(self.start, dtype=float)
        self._r = DOWN
        self._g = 0
        self._now = 0.0
        self._sample(self._now)

    def _sample(self, time: float) -> None:
        self.t.append(time)
        self.pos.append(self._p.copy())
        self.rot.append(self._r)
        self.grip.append(self._g)

    @property
    def now(self) -> float:
        return self._now

    def mark(self, name: str) -> "Script":
        self.marks[name] = self._now
        return self

    def move(self, to, seconds: float) -> "Script":
        """A minimum-jerk move to ``to`` (absolute, m) in ``seconds``."""
        a, b = self._p.copy(), np.asarray(to, dtype=float)
        n = max(1, int(round(seconds * RATE)))
        for k in range(1, n + 1):
            self._p = a + (b - a) * min_jerk(k / n)
            self._now += 1.0 / RATE
            self._sample(self._now)
        return self

    def move_and_correct(self, to, seconds: float, correction, correction_s: float, overlap_s: float) -> "Script":
        """A minimum-jerk move to ``to`` with a corrective sub-movement (a minimum-jerk displacement
        ``correction``, m, lasting ``correction_s``) that begins ``overlap_s`` before the move ends, so the
        hand never comes to rest between them (overlapping sub-movements, as people correct)."""
        a, b, c = self._p.copy(), np.asarray(to, dtype=float), np.asarray(correction, dtype=float)
        begin = seconds - overlap_s
        total = begin + correction_s
        n = max(1, int(round(total * RATE)))

        for k in range(1, n + 1):
            now = k / RATE
            self._p = a + (b - a) * min_jerk(now / seconds) + c * min_jerk((now - begin) / correction_s)
            self._now += 1.0 / RATE
            self._sample(self._now)
        return self

    def by(self, dx=0.0, dy=0.0, dz=0.0, seconds: float = 1.0) -> "Script":
        return self.move(self._p + np.array([dx, dy, dz]), seconds)

    def hold(self, seconds: float) -> "Script":
        for _ in range(max(1, int(round(seconds * RATE)))):
            self._now += 1.0 / RATE
            self._sample(self._now)
        return self

    def close(self) -> "Script":
        self._g = 1
        self.marks.setdefault("close", self._now)
        return self.hold(0.02)

    def open(self) -> "Script":
        self._g = 0
        self.marks.setdefault("open", self._now)
        return self.hold(0.02)

    def turn(self, degrees: float, seconds: float) -> "Script":
        """Roll about the tool's X axis (the pour skill), minimum jerk."""
        start = self._r
        axis = start.apply([1.0, 0.0, 0.0])
        n = max(1, int(round(seconds * RATE)))
        for k in range(1, n + 1):
            self._r = Rotation.from_rotvec(axis * np.radians(degrees) * min_jerk(k / n)) * start
            self._now += 1.0 / RATE
            self._sample(self._now)
        return self

    def say(self, text: str, at: float | None = None, kind: str = "cue") -> "Script":
        self.events.append({"t": self._now if at is None else at, "kind": kind, "text": text})
        return self

    def add_object(self, name: str | None, model: str, x: float, y: float, z: float) -> "Script":
        self.objects.append({"name": name, "model": model, "pose": [x, y, z, 0.0, 0.0, 0.0, 1.0]})
        return self

    def record(self) -> dict:
        quat = np.array([r.as_quat() for r in self.rot])
        return {"format": "teachbot-demonstration/1", "rate_hz": RATE,
                "robot_start": [*self.start, *DOWN.as_quat()], "objects": self.objects,
                "samples": {"t": [float(x) for x in self.t],
                            "pose": np.hstack([np.array(self.pos), quat]).tolist(), "gripper": list(self.grip)},
                "events": sorted(self.events, key=lambda e: e["t"])}

    def demo(self):
        return demonstration_from_dict(self.record())


KNIFE = (0.60, 0.20, 0.10)
PLACEMAT = (0.55, -0.30, 0.11)


def table_scene(script: Script) -> Script:
    script.add_object("table", "platform", 0.58, 0.0, 0.0)
    script.add_object("knife", "knife", KNIFE[0], KNIFE[1], KNIFE[2] - 0.075)
    script.add_object("placemat", "placemat", PLACEMAT[0], PLACEMAT[1], PLACEMAT[2] - 0.08)
    return script


def grasp_point() -> np.ndarray:
    return np.array(KNIFE, dtype=float)


def release_point() -> np.ndarray:
    return np.array(PLACEMAT, dtype=float)


def reach_with_correction(s: Script) -> Script:
    """Reach: a fast move that stops 3 cm short, a quick correction, a pause, then the slow fine
    adjustment (two small slow steps with a hesitation) down onto the knife. Marks the instants."""
    g = grasp_point()
    s.hold(1.0)
    s.mark("reach_start")
    s.move(g + [0.0, -0.03, 0.13], 3.0)  # primary, 3 cm short
    s.move(g + [0.0, 0.0, 0.12], 0.8)  # quick correction, no pause
    s.mark("reach_end")
    s.hold(1.2)
    s.mark("fine_start")
    s.move(g + [0.0, 0.0, 0.05], 3.0)  # slow fine steps
    s.hold(0.6)
    s.move(g, 3.0)
    s.hold(0.4)
    return s


def lift(s: Script, height: float = 0.15) -> Script:
    s.hold(0.8)
    s.mark("lift_start")
    s.by(dz=height, seconds=2.0)
    s.mark("lift_end")
    s.hold(1.0)
    return s


def transport_and_descend(s: Script, pause_half_way: bool = True) -> Script:
    """Transport above the placemat (with a short pause half-way), descend, pause, fine place."""
    r = release_point()
    here = np.array(s.pos[-1])
    s.mark("transport_start")
    if pause_half_way:
        mid = here + 0.5 * (np.array([r[0], r[1], here[2]]) - here)
        s.move(mid, 2.5)
        s.mark("transport_pause")
        s.hold(0.5)
    s.move([r[0], r[1], here[2]], 2.5)
    s.mark("transport_end")
    s.hold(0.8)
    s.mark("descent_start")
    s.move(r + [0.0, 0.0, 0.05], 2.0)
    s.mark("descent_end")
    s.hold(1.2)
    s.mark("place_start")
    s.move(r + [0.0, 0.0, 0.02], 2.5)
    s.hold(0.5)
    s.move(r, 2.5)
    s.hold(0.4)
    return s


def retreat(s: Script) -> Script:
    s.hold(0.8)
    s.mark("retreat_start")
    s.by(dz=0.12, seconds=2.0)
    s.hold(1.0)
    return s


def two_pause_pick(s: Script, g: np.ndarray, pace: float = 1.0, cue_after: str | None = None) -> Script:
    """Fast to 10 cm above the grasp point ``g`` (shape (3,)) and pause, briskly down to 5 cm and
    pause again, slowly onto it and grasp; lift, carry to the placemat, place: either pause may open
    the fine adjustment. A cue 0.6 s after a pause ends (``cue_after``: "pause_1" or "pause_2")
    names that pause. ``pace`` scales the approach's movements."""
    s.hold(1.0)
    s.move(g + [0.0, -0.05, 0.10], 2.0 * pace)
    s.mark("pause_1").hold(1.2).mark("pause_1_end")
    s.move(g + [0.0, 0.0, 0.05], 1.0 * pace)
    s.mark("pause_2").hold(1.2).mark("pause_2_end")
    s.move(g + [0.0, 0.0, 0.02], 3.0 * pace)
    s.hold(0.5)
    s.move(g, 3.0 * pace)
    s.hold(0.4)
    s.close()
    lift(s)
    transport_and_descend(s)
    s.open()
    retreat(s)
    if cue_after is not None:
        s.say("then", at=s.marks[cue_after + "_end"] + 0.6)
    return s
