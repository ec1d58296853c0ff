"""Demonstration records (`teachbot-demonstration/1`) as typed values.

A record holds what the robot observed while it was teleoperated: the sampled
end-effector poses, the gripper status, the objects found before the
demonstration and the teacher's timed utterances. ``ground_truth`` of generated
records is deliberately never read here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from teachbot.errors import FormatError
from teachbot.jsonfile import read_json_file

FORMAT = "teachbot-demonstration/1"


@dataclass(frozen=True)
class DemoObject:
    """An object found by the exploration: ``name`` is None when it cannot be named yet."""

    name: str | None
    model: str
    pose: tuple[float, ...]  # (x, y, z, qx, qy, qz, qw), metres

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self.pose[:3], dtype=float)


@dataclass(frozen=True)
class DemoEvent:
    """A timed utterance: ``kind`` is "cue" (segmentation cue) or "command" (e.g. pour).

    A command says what it commands as structured values: ``skill`` ("pour"), ``action``
    ("start" | "stop") and, for a start, ``direction`` ("left" | "right"); the teleoperation
    records them with the words, and a record without them gets them from its words here,
    in this one place (:func:`command_of`)."""

    t: float
    kind: str
    text: str
    skill: str | None = None
    action: str | None = None
    direction: str | None = None

    @property
    def pour_start(self) -> bool:
        return self.kind == "command" and self.skill == "pour" and self.action == "start"

    @property
    def pour_stop(self) -> bool:
        return self.kind == "command" and self.skill == "pour" and self.action == "stop"


def command_of(text: str) -> tuple[str | None, str | None, str | None]:
    """(skill, action, direction) of a command's words, for records that do not carry them:
    "start to pour to left" → ("pour", "start", "left"), "stop pouring" → ("pour", "stop", None)."""
    words = text.lower().split()
    if not any(w.startswith("pour") for w in words):
        return None, None, None
    if words and words[0] == "stop":
        return "pour", "stop", None
    return "pour", "start", "left" if "left" in words else "right"


@dataclass
class Demonstration:
    """One teleoperated demonstration: samples are arrays of equal length."""

    rate_hz: float
    robot_start: tuple[float, ...]
    objects: list[DemoObject]
    t: np.ndarray  # (n,) seconds
    pose: np.ndarray  # (n, 7) position + unit quaternion xyzw
    gripper: np.ndarray  # (n,) 0 open, 1 closed
    events: list[DemoEvent] = field(default_factory=list)
    source: str = "<memory>"

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        self.pose = np.asarray(self.pose, dtype=float)
        self.gripper = np.asarray(self.gripper, dtype=int)
        norms = np.linalg.norm(self.pose[:, 3:], axis=1, keepdims=True)
        self.pose[:, 3:] /= np.where(norms > 0, norms, 1.0)

    @property
    def n(self) -> int:
        return len(self.t)

    @property
    def positions(self) -> np.ndarray:
        return self.pose[:, :3]

    @property
    def quaternions(self) -> np.ndarray:
        return self.pose[:, 3:]

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.n else 0.0

    def index_at(self, time: float) -> int:
        """Index of the sample nearest to ``time``."""
        i = int(np.searchsorted(self.t, time))
        if i <= 0:
            return 0
        if i >= self.n:
            return self.n - 1
        return i if self.t[i] - time < time - self.t[i - 1] else i - 1

    def events_of(self, kind: str, contains: str | None = None) -> list[DemoEvent]:
        return [e for e in self.events
                if e.kind == kind and (contains is None or contains in e.text.lower())]


def _require(data: dict, key: str, path) -> object:
    if not isinstance(data, dict) or key not in data:
        raise FormatError(path, key)
    return data[key]


def _pose(value, path, key: str) -> tuple[float, ...]:
    try:
        pose = tuple(float(v) for v in value)
    except (TypeError, ValueError, OverflowError):
        raise FormatError(path, key, "is not a list of 7 numbers") from None
    if len(pose) != 7 or not np.all(np.isfinite(pose)):
        raise FormatError(path, key, "is not a list of 7 numbers")
    if np.linalg.norm(pose[3:]) < 1e-9:
        raise FormatError(path, key, "has a zero quaternion")
    return pose


#: what a teleoperated recording can plausibly be; beyond these it is broken, not unusual
MAX_RATE_HZ = 10_000.0
MAX_SAMPLES = 2_000_000
MAX_DURATION_S = 24 * 3600.0
MAX_REACH_M = 10.0  # no pose of the hand is this far from the robot's base
MAX_EVENTS = 1000
MAX_EVENTS_PER_S = 2.0  # a teacher does not say more than two cues or commands a second


def _number(value, path, key: str, what: str = "a number") -> float:
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise FormatError(path, key, f"is not {what}") from None
    if not np.isfinite(x):
        raise FormatError(path, key, f"is {x}, not a finite number")
    return x


def _numbers(value, path, key: str) -> np.ndarray:
    try:
        out = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise FormatError(path, key, "holds values that are not numbers") from None
    return out


def demonstration_from_dict(data: dict, path="<memory>") -> Demonstration:
    """Build a Demonstration from the parsed JSON; raises FormatError naming the key.

    Besides missing and malformed keys it refuses what no recording can be: non-finite
    times or poses, times out of order, a rate beyond ``MAX_RATE_HZ``, gripper values
    other than 0 and 1, hand positions more than ``MAX_REACH_M`` from the base, more
    events than a teacher can say (``MAX_EVENTS``, ``MAX_EVENTS_PER_S``).
    """
    if not isinstance(data, dict):
        raise FormatError(path, "format", "cannot be read: the record is not a JSON object")
    fmt = _require(data, "format", path)
    if fmt != FORMAT:
        raise FormatError(path, "format", f"is '{fmt}', expected '{FORMAT}'")
    rate = _number(_require(data, "rate_hz", path), path, "rate_hz")
    if not rate > 0:
        raise FormatError(path, "rate_hz", "must be positive")
    if rate > MAX_RATE_HZ:
        raise FormatError(path, "rate_hz", f"is {rate:g} Hz; a recording rate is at most {MAX_RATE_HZ:g} Hz")
    robot_start = _pose(_require(data, "robot_start", path), path, "robot_start")
    objects = []
    raw_objects = _require(data, "objects", path)
    if not isinstance(raw_objects, list):
        raise FormatError(path, "objects", "is not a list")
    for k, obj in enumerate(raw_objects):
        if not isinstance(obj, dict):
            raise FormatError(path, f"objects[{k}]", "is not an object")
        if "pose" not in obj:
            raise FormatError(path, f"objects[{k}].pose")
        name = obj.get("name")
        if name is not None and not isinstance(name, str):
            raise FormatError(path, f"objects[{k}].name", "is not a string or null")
        model = obj.get("model") or (name or "object")
        objects.append(DemoObject(name=name, model=str(model),
                                  pose=_pose(obj["pose"], path, f"objects[{k}].pose")))
    samples = _require(data, "samples", path)
    if not isinstance(samples, dict):
        raise FormatError(path, "samples", "is not an object with t, pose and gripper")
    t = _numbers(_require(samples, "t", path), path, "samples.t")
    pose = _numbers(_require(samples, "pose", path), path, "samples.pose")
    grip = _numbers(_require(samples, "gripper", path), path, "samples.gripper")
    if t.ndim != 1 or len(t) < 3:
        raise FormatError(path, "samples.t", "needs at least 3 times")
    if len(t) > MAX_SAMPLES:
        raise FormatError(path, "samples.t", f"holds {len(t)} samples, more than {MAX_SAMPLES} a recording can have")
    if not np.all(np.isfinite(t)):
        raise FormatError(path, "samples.t", "holds a time that is not a finite number")
    if np.any(np.diff(t) <= 0):
        raise FormatError(path, "samples.t", "is not strictly increasing")
    if t[-1] - t[0] > MAX_DURATION_S:
        raise FormatError(path, "samples.t", f"spans {t[-1] - t[0]:.3g} s, longer than a demonstration can last")
    if pose.shape != (len(t), 7):
        raise FormatError(path, "samples.pose", "must hold one 7-number pose per time")
    if not np.all(np.isfinite(pose)) or np.any(np.linalg.norm(pose[:, 3:], axis=1) < 1e-9):
        raise FormatError(path, "samples.pose", "holds a non-finite value or a zero quaternion")
    if np.any(np.linalg.norm(pose[:, :3], axis=1) > MAX_REACH_M):
        raise FormatError(path, "samples.pose", f"holds a position more than {MAX_REACH_M:g} m from the robot")
    if grip.shape != t.shape or not np.all(np.isin(grip, (0, 1))):
        raise FormatError(path, "samples.gripper", "must hold one 0 or 1 per time")
    events = []
    raw_events = data.get("events", [])
    if not isinstance(raw_events, list):
        raise FormatError(path, "events", "is not a list")
    limit = min(MAX_EVENTS, max(20, int(MAX_EVENTS_PER_S * (t[-1] - t[0]))))
    if len(raw_events) > limit:
        raise FormatError(path, "events", f"holds {len(raw_events)} events, more than a teacher can say in "
                                          f"{t[-1] - t[0]:.0f} s (at most {limit})")
    for k, ev in enumerate(raw_events):
        for key in ("t", "kind", "text"):
            if not isinstance(ev, dict) or key not in ev:
                raise FormatError(path, f"events[{k}].{key}")
        et = _number(ev["t"], path, f"events[{k}].t")
        if not isinstance(ev["text"], str):
            raise FormatError(path, f"events[{k}].text", "is not a text")
        skill, action, direction = ev.get("skill"), ev.get("action"), ev.get("direction")
        if str(ev["kind"]) == "command" and skill is None:
            skill, action, direction = command_of(ev["text"])
        if skill is not None and (skill != "pour" or action not in ("start", "stop")
                                  or action == "start" and direction not in ("left", "right")):
            raise FormatError(path, f"events[{k}]", "is a command that is not a pour start (left or right) or stop")
        events.append(DemoEvent(t=et, kind=str(ev["kind"]), text=ev["text"], skill=skill, action=action,
                                direction=direction if action == "start" else None))
    events.sort(key=lambda e: e.t)
    return Demonstration(rate_hz=rate, robot_start=robot_start, objects=objects, t=t, pose=pose,
                         gripper=grip.astype(int), events=events, source=str(path))


def load_demonstration(path) -> Demonstration:
    """Read a `teachbot-demonstration/1` JSON file."""
    path = Path(path)
    data = read_json_file(path, "demonstration record")
    if not isinstance(data, dict):
        raise FormatError(path, "format", "cannot be read: the file is not a JSON object")
    return demonstration_from_dict(data, path)


def demonstration_to_dict(demo: Demonstration) -> dict:
    """The JSON object of a Demonstration (without ground truth)."""
    return {
        "format": FORMAT,
        "rate_hz": demo.rate_hz,
        "robot_start": list(demo.robot_start),
        "objects": [{"name": o.name, "model": o.model, "pose": list(o.pose)} for o in demo.objects],
        "samples": {"t": demo.t.tolist(), "pose": demo.pose.tolist(), "gripper": demo.gripper.tolist()},
        "events": [{"t": e.t, "kind": e.kind, "text": e.text,
                    **({"skill": e.skill, "action": e.action} if e.skill else {}),
                    **({"direction": e.direction} if e.direction else {})} for e in demo.events],
    }
