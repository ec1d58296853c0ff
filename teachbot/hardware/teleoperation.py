"""The Teleoperation Agent (§4.2.2, Figs 4-6, 4-7) and the demonstration recorder.

While following, every control period maps the hand pose to the arm with

    A_R(t) = A_R(0) · (A_H(0)⁻¹ · A_H(t))                                 (§4.2.2)

(4×4 homogeneous transforms: the hand's motion relative to its starting pose is
imitated by the tool relative to its own starting pose). A stream expressed in any
fixed frame works, as long as the hand frame's axes are the tool's (X along the
approach); a stream that starts at the robot's start pose is reproduced exactly.
The gripper follows the stream's grip value. The pour skill (§5.2.2) overrides the
orientation while active; the position stays the teacher's.

The recorder keeps what the robot did at a fixed rate — its tool pose from the
measured joints and the gripper command — with cue and command events and the
objects the preceding exploration found, as a ``teachbot-demonstration/1`` record.

Sources: :class:`RecordedHandStream` reads a CSV file ``t,x,y,z,qx,qy,qz,qw,grip``
or a demonstration record and plays it in simulated time; keyboard jogging and UDP
live in :mod:`teachbot.hardware.sources`.
"""

from __future__ import annotations

import bisect
import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from teachbot.errors import FormatError, TeachbotError
from teachbot.hardware import kinematics as kin
from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.interfaces import (
    GripperState,
    HandPoseSource,
    HandSample,
    Verdict,
)
from teachbot.hardware.pour import PourSkill
from teachbot.jsonfile import MAX_BYTES, parse_json_text

DEMONSTRATION_FORMAT = "teachbot-demonstration/1"
CSV_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw", "grip")
#: What a hand-pose file may hold: two hours at 50 Hz, at most 1 kHz, coordinates within 100 m.
MAX_STREAM_SAMPLES = 360_000
MAX_STREAM_RATE_HZ = 1000.0
MAX_HAND_COORDINATE = 100.0


def checked_samples(samples: Sequence[HandSample], path: str) -> list[HandSample]:
    """``samples`` of a hand-pose file, refused with a :class:`FormatError` naming the file and the
    sample when they are not a stream the arm can follow: times finite and increasing, at most
    :data:`MAX_STREAM_RATE_HZ`, poses of seven finite numbers with a non-zero quaternion, grips 0 or 1."""
    if len(samples) > MAX_STREAM_SAMPLES:
        raise FormatError(path, "samples", f"holds {len(samples)} samples; a stream may hold at most "
                                           f"{MAX_STREAM_SAMPLES}")
    previous = -math.inf
    for n, sample in enumerate(samples):
        where = f"sample {n + 1}"
        if not math.isfinite(sample.t):
            raise FormatError(path, f"{where}.t", "must be a finite number of seconds")
        if sample.t <= previous:
            raise FormatError(path, f"{where}.t", f"is {sample.t:g} s, not after the sample before it "
                                                  f"({previous:g} s): times must increase")
        previous = sample.t
        pose = sample.pose
        if len(pose) != 7 or not all(math.isfinite(v) and abs(v) <= MAX_HAND_COORDINATE for v in pose):
            raise FormatError(path, f"{where}.pose", f"must be 7 finite numbers of at most {MAX_HAND_COORDINATE:g}")
        if float(np.linalg.norm(pose[3:])) < 1e-9:
            raise FormatError(path, f"{where}.pose", "has a zero quaternion")
        if sample.grip not in (0, 1):
            raise FormatError(path, f"{where}.grip", "must be 0 (open) or 1 (closed)")
    if len(samples) > 1:
        rate = (len(samples) - 1) / (samples[-1].t - samples[0].t)
        if rate > MAX_STREAM_RATE_HZ:
            raise FormatError(path, "t", f"gives {rate:.3g} samples a second; a stream has at most "
                                         f"{MAX_STREAM_RATE_HZ:g}")
    return list(samples)


# --------------------------------------------------------------------------- sources


class RecordedHandStream:
    """A hand-pose stream from a file, played in simulated time from its first sample."""

    def __init__(self, samples: Sequence[HandSample], name: str = "stream") -> None:
        if not samples:
            raise TeachbotError(f"the hand-pose stream {name} holds no samples.")
        ordered = sorted(samples, key=lambda s: s.t)
        t0 = ordered[0].t
        self.name = name
        self.times = np.array([s.t - t0 for s in ordered])
        self.positions = np.array([s.pose[:3] for s in ordered])
        quats = np.array([s.pose[3:] for s in ordered], float)
        quats /= np.linalg.norm(quats, axis=1)[:, None]
        self.rotations = Rotation.from_quat(quats)
        self.grips = [int(s.grip) for s in ordered]
        keep = np.r_[True, np.diff(self.times) > 1e-9]
        self._slerp = Slerp(self.times[keep], self.rotations[np.flatnonzero(keep)]) if keep.sum() > 1 else None

    def duration(self) -> float:
        return float(self.times[-1])

    def sample_at(self, t: float) -> HandSample | None:
        """The interpolated sample at ``t`` s after the start (None after the end)."""
        if t > self.times[-1] + 1e-9:
            return None
        t = min(max(t, 0.0), float(self.times[-1]))
        i = bisect.bisect_right(self.times, t) - 1
        j = min(i + 1, len(self.times) - 1)
        span = self.times[j] - self.times[i]
        a = 0.0 if span <= 0 else (t - self.times[i]) / span
        pos = (1 - a) * self.positions[i] + a * self.positions[j]
        rot = self._slerp([t])[0] if self._slerp is not None else self.rotations[0]
        return HandSample(float(t), (*map(float, pos), *map(float, rot.as_quat())), self.grips[i])

    # ------------------------------------------------------------------ readers

    @classmethod
    def from_file(cls, path: str | Path) -> RecordedHandStream:
        """A CSV hand-pose stream or a ``teachbot-demonstration/1`` record."""
        path = Path(path)
        try:
            if path.stat().st_size > MAX_BYTES:
                raise TeachbotError(f"{path} is too big for a hand-pose stream.")
            text = path.read_bytes().decode("utf-8-sig")
        except UnicodeDecodeError:
            raise TeachbotError(f"{path} is not UTF-8 text, so it cannot be a hand-pose stream.") from None
        except IsADirectoryError:
            raise TeachbotError(f"{path} is a folder, not a hand-pose stream.") from None
        except FileNotFoundError:
            raise TeachbotError(f"cannot find the hand-pose stream {path}.") from None
        if path.suffix.lower() == ".json" or text.lstrip().startswith(("{", "[")):
            return cls.from_demonstration(parse_json_text(text, str(path), "demonstration record"), str(path))
        return cls.from_csv_text(text, str(path))

    @classmethod
    def from_csv_text(cls, text: str, path: str = "<csv>") -> RecordedHandStream:
        rows = list(csv.reader(line for line in text.splitlines() if line.strip() and not line.startswith("#")))
        if not rows:
            raise FormatError(path, "t", "is missing (the file is empty)")
        header = [h.strip() for h in rows[0]]
        for column in CSV_COLUMNS:
            if column not in header:
                raise FormatError(path, column, "is missing from the header")
        index = {c: header.index(c) for c in CSV_COLUMNS}
        if len(rows) - 1 > MAX_STREAM_SAMPLES:
            raise FormatError(path, "samples", f"holds {len(rows) - 1} rows; a stream may hold at most "
                                               f"{MAX_STREAM_SAMPLES}")
        samples = []
        for n, row in enumerate(rows[1:], start=2):
            try:
                values = {c: float(row[index[c]]) for c in CSV_COLUMNS}
            except (ValueError, IndexError):
                raise FormatError(path, f"line {n}", "must hold nine numbers") from None
            pose = tuple(values[c] for c in CSV_COLUMNS[1:8])
            grip = int(values["grip"]) if values["grip"] in (0.0, 1.0) else -1
            samples.append(HandSample(values["t"], pose, grip))  # type: ignore[arg-type]
        return cls(checked_samples(samples, path), path)

    @classmethod
    def from_demonstration(cls, data: Any, path: str = "<demonstration>") -> RecordedHandStream:
        if not isinstance(data, dict) or data.get("format") != DEMONSTRATION_FORMAT:
            raise FormatError(path, "format", f"must be '{DEMONSTRATION_FORMAT}'")
        samples = data.get("samples")
        if not isinstance(samples, dict):
            raise FormatError(path, "samples")
        for key in ("t", "pose", "gripper"):
            if not isinstance(samples.get(key), list):
                raise FormatError(path, f"samples.{key}")
        t, poses, grips = samples["t"], samples["pose"], samples["gripper"]
        if not (len(t) == len(poses) == len(grips)):
            raise FormatError(path, "samples", "must hold lists of the same length")
        items = []
        for n, (a, b, c) in enumerate(zip(t, poses, grips), start=1):
            if not _number(a) or not isinstance(b, list) or len(b) != 7 or not all(_number(v) for v in b):
                raise FormatError(path, f"samples, sample {n}", "must hold a time and a pose of 7 numbers")
            items.append(HandSample(float(a), tuple(float(v) for v in b), c if c in (0, 1) else -1))
        return cls(checked_samples(items, path), path)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def write_csv(path: str | Path, samples: Sequence[HandSample]) -> None:
    """Write a hand-pose stream (the brief's CSV format)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(CSV_COLUMNS)
        for s in samples:
            writer.writerow([f"{s.t:.4f}", *(f"{v:.6f}" for v in s.pose), int(s.grip)])


def empty_record(rate_hz: float, robot_start, objects) -> dict[str, Any]:
    """A ``teachbot-demonstration/1`` record with no samples yet (teleoperation, task runs)."""
    return {"format": DEMONSTRATION_FORMAT, "rate_hz": float(rate_hz), "robot_start": list(robot_start),
            "objects": [dict(o) for o in objects], "samples": {"t": [], "pose": [], "gripper": []}, "events": []}


# --------------------------------------------------------------------------- mapping


def map_hand_to_robot(robot_start: Sequence[float], hand_start: Sequence[float], hand_now: Sequence[float]) -> tuple[float, ...]:
    """A_R(t) = A_R(0)·(A_H(0)⁻¹·A_H(t)) (§4.2.2) on poses (x, y, z, qx, qy, qz, qw)."""
    a_r0 = kin.pose_to_matrix(robot_start)
    a_h0 = kin.pose_to_matrix(hand_start)
    a_ht = kin.pose_to_matrix(hand_now)
    return kin.matrix_to_pose(a_r0 @ np.linalg.inv(a_h0) @ a_ht)


# --------------------------------------------------------------------------- agent


class TeleoperationAgent:
    """Follows a hand-pose stream with the arm and records the demonstration."""

    NAME = "teleoperation"

    def __init__(self, arm: SimulatedArm, rate_hz: float = 50.0, pour: PourSkill | None = None) -> None:
        self.arm = arm
        self.workcell = arm.workcell
        self.rate_hz = float(rate_hz)
        self.pour = pour or PourSkill()
        self.source: HandPoseSource | None = None
        self.objects: list[dict[str, Any]] = []
        self._following = False
        self._t0 = 0.0  # simulated time the present following began
        self._stream_t0 = 0.0  # simulated time the present stream was attached
        self._time_offset = 0.0  # record time at which the present following began (resume)
        self._robot_start: tuple[float, ...] | None = None
        self._hand_start: tuple[float, ...] | None = None
        self._record: dict[str, Any] | None = None
        self._next_sample = 0.0
        self._last_grip: int | None = None
        self._robot_turn = False  # the robot performs a part itself; the recording goes on
        self.refusals: list[str] = []
        self.workcell.add_controller(self._control, first=True)

    # ------------------------------------------------------------------ commands

    @property
    def following(self) -> bool:
        return self._following

    def set_objects(self, objects: Sequence[Any]) -> None:
        """The objects the preceding exploration found (DetectedObject or record dicts)."""
        self.objects = [o.to_record() if hasattr(o, "to_record") else dict(o) for o in objects]

    def attach(self, source: HandPoseSource) -> None:
        """Start streaming ``source`` (``@teleop``): its clock runs from now, but the arm
        moves only while following."""
        self.source = source
        self._stream_t0 = self.workcell.time

    def stream_time(self) -> float:
        """Seconds since the present stream was attached (``T@12.5`` in transcripts)."""
        return self.workcell.time - self._stream_t0

    def follow(self, source: HandPoseSource | None = None, resume: bool = False) -> Verdict:
        """"teleoperation system follow me": take the control right and start recording
        (``resume`` continues the last recording instead of starting a new one). A
        ``source`` given here is attached now; otherwise the attached one continues."""
        if self._following:
            return Verdict(False, "I am already following you")
        if source is not None:
            self.attach(source)
        if self.source is None:
            return Verdict(False, "there is no hand-pose stream to follow")
        if not self.arm.acquire(self.NAME):
            return Verdict(False, f"the arm is busy ({self.arm.controller} controls it)")
        first = self.source.sample_at(self.stream_time())
        if first is None:
            self.arm.release(self.NAME)
            return Verdict(False, "the hand-pose stream has no pose to follow now")
        self._hand_start = first.pose
        self._robot_start = self.arm.commanded_pose()
        self._t0 = self.workcell.time
        self._following = True
        self._last_grip = None
        if resume and self._record is not None and self._record["samples"]["t"]:
            self._time_offset = self._record["samples"]["t"][-1] + 1.0 / self.rate_hz
        else:
            self._time_offset = 0.0
            self._record = empty_record(self.rate_hz, self.arm.pose(), self.objects)
        self._next_sample = self._time_offset
        return Verdict(True)

    @property
    def robot_turn(self) -> bool:
        return self._following and self._robot_turn

    def hand_over(self, text: str) -> Verdict:
        """"you do X" while following: the arm is released for the robot's own controller, the
        recording goes on (the arm's poses are recorded as they come), and a ``performed`` event
        with ``action`` start marks where the robot's part begins."""
        if not self._following:
            return Verdict(False, "I am not following you")
        if self._robot_turn:
            return Verdict(False, "I am already doing a part myself")
        self.pour.stop()
        self.arm.halt()
        self.arm.release(self.NAME)
        self._robot_turn = True
        self.add_event("performed", text, action="start")
        return Verdict(True)

    def take_back(self, text: str) -> Verdict:
        """The robot's part is over: the teacher's hand has the arm again, and the end is marked. The
        hand's mapping onto the arm is the one before the part, so the arm first goes back (in a
        straight line, within the arm's limits) to where the teacher's hand holds it; the hand's
        grip takes over only when it changes (a part that ends holding an object keeps holding it)."""
        if not self._robot_turn:
            return Verdict(True)
        self._robot_turn = False
        self.add_event("performed", text, action="end")
        if not self._following:
            return Verdict(True)
        if not self.arm.acquire(self.NAME):
            self._following = False
            return Verdict(False, f"the arm is busy ({self.arm.controller} controls it)")
        sample = self.source.sample_at(self.stream_time()) if self.source is not None else None
        self._last_grip = sample.grip if sample is not None else None
        return Verdict(True)

    def stop_following(self) -> None:
        """"teleoperation system stop following me": halt, release the arm, close the record."""
        if not self._following:
            return
        if self._robot_turn:
            self._robot_turn = False
            self.add_event("performed", "", action="end")
            self._following = False
            return
        self._following = False
        self.pour.stop()
        self.pour.angle = 0.0
        self.arm.halt()
        self.arm.release(self.NAME)

    def elapsed(self) -> float:
        """Record time now (s since the recording began)."""
        return self._time_offset + (self.workcell.time - self._t0 if self._following else 0.0)

    def stream_finished(self) -> bool:
        """True once a recorded stream has played to its end (live sources never end)."""
        if self.source is None:
            return True
        duration = self.source.duration()
        return duration is not None and self.stream_time() > duration

    def add_event(self, kind: str, text: str, t: float | None = None, **command: str) -> None:
        """A cue ("next step") or command ("start to pour to right") at the present record time; a
        command also records what it commands (``skill``, ``action``, ``direction``) as values."""
        if self._record is None:
            return
        when = self.elapsed() if t is None else float(t)
        self._record["events"].append({"t": round(when, 4), "kind": kind, "text": text, **command})

    def start_pour(self, direction: str) -> Verdict:
        """"start to pour to right/left" (§5.2.2); records the command event."""
        try:
            sign = PourSkill.sign_of(direction)
        except ValueError as exc:
            return Verdict(False, str(exc))
        word = "right" if sign > 0 else "left"
        self.pour.start(word, Rotation.from_quat(self.arm.commanded_pose()[3:]))
        self.add_event("command", f"start to pour to {word}", skill="pour", action="start", direction=word)
        return Verdict(True)

    def stop_pour(self) -> None:
        self.pour.stop()
        self.add_event("command", "stop pouring", skill="pour", action="stop")

    def recording(self) -> dict[str, Any] | None:
        """The present (or last) ``teachbot-demonstration/1`` record."""
        return self._record

    def export(self, path: str | Path) -> None:
        if self._record is None:
            raise TeachbotError("there is no demonstration to save yet.")
        Path(path).write_text(json.dumps(self._record) + "\n", encoding="utf-8")

    # ------------------------------------------------------------------ control period

    def _control(self, _t: float) -> None:
        if self._following and self._robot_turn:  # the robot moves itself: only recorded
            self._record_sample()
            return
        if not self._following or self.source is None:
            return
        dt = self.workcell.control_period
        sample = self.source.sample_at(self.stream_time())
        if sample is not None:
            target = map_hand_to_robot(self._robot_start, self._hand_start, sample.pose)
            self.pour.update(dt)
            rot = self.pour.orientation(Rotation.from_quat(target[3:]))
            target = (*target[:3], *rot.as_quat())
            verdict = self.arm.move_towards(self.NAME, target)
            if not verdict and (not self.refusals or self.refusals[-1] != verdict.reason):
                self.refusals.append(verdict.reason)
            if sample.grip != self._last_grip:
                self.arm.set_gripper(self.NAME, GripperState.CLOSED if sample.grip else GripperState.OPEN)
                self._last_grip = sample.grip
        elif self.pour.active:
            self.pour.update(dt)
            current = self.arm.commanded_pose()
            rot = self.pour.orientation(Rotation.from_quat(current[3:]))
            self.arm.move_towards(self.NAME, (*current[:3], *rot.as_quat()))
        self._record_sample()

    def _record_sample(self) -> None:
        now = self.elapsed()
        if self._record is None or now + 1e-9 < self._next_sample:
            return
        samples = self._record["samples"]
        samples["t"].append(round(now, 4))
        samples["pose"].append([round(v, 6) for v in self.arm.pose()])
        samples["gripper"].append(1 if self.arm.gripper == GripperState.CLOSED else 0)
        self._next_sample += 1.0 / self.rate_hz
