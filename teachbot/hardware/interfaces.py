"""What the dialogue stages may ask of the robot, its eyes and its teleoperation (§4.2).

The stages depend only on these small protocols and plain data classes, never on
PyBullet, so a driver for a real arm could replace the simulation. Everything is
SI: metres, radians, seconds; poses are ``(x, y, z, qx, qy, qz, qw)`` in the robot
base (= world) frame; the tool frame has X along the approach direction (Fig 4-7b).

Agents of the reference and their protocols here:

* Robot Agent (§4.2.1, Fig 4-5): :class:`RobotArm` — status query, forward/inverse
  kinematics and reachability, motion control under speed limits for the holder of
  the exclusive control right, the safety unit's verdicts, emergency stop.
* Vision Agent (§4.2.4): :class:`Perception` — active exploration, the object under
  the gripper, identification by contour features.
* Teleoperation Agent (§4.2.2): :class:`Teleoperation` — follow / stop following a
  hand-pose stream, mapping A_R(t) = A_R(0)·(A_H(0)⁻¹·A_H(t)), recording.

The hardware package never imports the knowledge base: identification receives the
known objects' features as an argument, and features cross as plain dicts.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from enum import Enum
from typing import Any, Protocol, runtime_checkable

Pose = tuple[float, float, float, float, float, float, float]
Joints = tuple[float, float, float, float, float, float]


# --------------------------------------------------------------------------- robot agent


class GripperState(Enum):
    OPEN = 0
    CLOSED = 1


@dataclass(frozen=True)
class MotionLimits:
    """Speed limits of the motion control unit (§4.2.1: interpolation keeps speeds within limits)."""

    linear_speed: float = 0.25  # m/s of the tool centre point
    angular_speed: float = 1.0  # rad/s of the tool frame
    joint_speed: float = 1.5  # rad/s per joint


@dataclass(frozen=True)
class Verdict:
    """The safety unit's answer to a command: allowed, or refused with a reason for people."""

    allowed: bool
    reason: str = ""

    def __bool__(self) -> bool:
        return self.allowed


@dataclass(frozen=True)
class RobotStatus:
    """Robot Status Query (§4.2.1): pose, joints, hand, motion and control right."""

    pose: Pose
    joints: Joints
    gripper: GripperState
    moving: bool
    stopped: bool  # emergency stop latched
    controller: str | None  # holder of the exclusive control right
    time: float  # simulated seconds
    last_refusal: str = ""


class ControlRightError(RuntimeError):
    """A motion command from an agent that does not hold the control right."""


@runtime_checkable
class RobotArm(Protocol):
    """The Robot Agent of §4.2.1."""

    limits: MotionLimits

    # status query
    def status(self) -> RobotStatus: ...
    def pose(self) -> Pose: ...
    def joints(self) -> Joints: ...

    # kinematics
    def forward_kinematics(self, joints: Sequence[float]) -> Pose: ...
    def inverse_kinematics(self, pose: Sequence[float], near: Sequence[float] | None = None) -> Joints | None: ...
    def is_reachable(self, pose: Sequence[float]) -> Verdict: ...

    # exclusive control right
    def acquire(self, agent: str) -> bool: ...
    def release(self, agent: str) -> None: ...

    # motion control (only the holder of the right; refused commands return a Verdict)
    def move_towards(self, agent: str, pose: Sequence[float], speed_scale: float = 1.0) -> Verdict: ...
    def move_to(self, agent: str, pose: Sequence[float], speed_scale: float = 1.0, timeout: float = 30.0) -> Verdict: ...
    def set_gripper(self, agent: str, state: GripperState) -> Verdict: ...
    def stop(self) -> None: ...
    def reset_stop(self) -> None: ...

    # simulated time
    def advance(self, seconds: float) -> None: ...
    def wait_idle(self, timeout: float = 30.0) -> bool: ...


# --------------------------------------------------------------------------- vision agent


@dataclass(frozen=True)
class VisualFeatures:
    """The contour features of §4.2.4.1, items (1)–(6): what identifies an object.

    ``mean_rgb`` is in 0..1, ``hu_moments`` the seven Hu invariants (log-scaled,
    sign kept), ``area`` the contour's area in m² seen from above (scale, used
    only as a weak cue), ``length``/``width`` its principal extents in metres.
    """

    extent: float
    roundness: float
    solidity: float
    mean_rgb: tuple[float, float, float]
    child_contours: int
    hu_moments: tuple[float, ...]
    area: float = 0.0
    length: float = 0.0
    width: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["mean_rgb"] = list(self.mean_rgb)
        data["hu_moments"] = list(self.hu_moments)
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> VisualFeatures:
        return cls(
            extent=float(data["extent"]),
            roundness=float(data["roundness"]),
            solidity=float(data["solidity"]),
            mean_rgb=tuple(float(v) for v in data["mean_rgb"]),  # type: ignore[arg-type]
            child_contours=int(data["child_contours"]),
            hu_moments=tuple(float(v) for v in data["hu_moments"]),
            area=float(data.get("area", 0.0)),
            length=float(data.get("length", 0.0)),
            width=float(data.get("width", 0.0)),
        )


@dataclass(frozen=True)
class DetectedObject:
    """One object the exploration found.

    ``name`` is None when no known object's features match. ``pose`` is estimated from
    the images (§4.2.4.1 items 7–8), ``height`` the top of the object above its support.
    What kind of object it is (round, symmetric) is the knowledge base's to say, by name.
    """

    name: str | None
    pose: Pose
    features: VisualFeatures
    distance: float = float("inf")  # weighted feature distance to the chosen name
    height: float = 0.0

    def to_record(self) -> dict[str, Any]:
        """The entry of a demonstration record's ``objects`` list: ``model`` is the robot's
        own word for the object (its name, or "object" while it has none)."""
        return {"name": self.name, "model": self.name or "object", "pose": list(self.pose)}


@dataclass(frozen=True)
class ExplorationReport:
    objects: list[DetectedObject] = field(default_factory=list)

    @property
    def named(self) -> list[DetectedObject]:
        return [o for o in self.objects if o.name]

    @property
    def unnamed(self) -> list[DetectedObject]:
        return [o for o in self.objects if not o.name]

    def find(self, name: str) -> DetectedObject | None:
        return next((o for o in self.objects if o.name == name), None)


KnownFeatures = Mapping[str, Sequence[Mapping[str, Any]]]
"""Known objects for identification: name → list of stored feature dicts."""


@runtime_checkable
class Perception(Protocol):
    """The Vision Agent of §4.2.4 (active exploration only, as in the reference)."""

    def explore(self, known: KnownFeatures | None = None) -> ExplorationReport: ...
    def object_under_gripper(self, known: KnownFeatures | None = None) -> DetectedObject | None: ...
    def identify(self, features: VisualFeatures, known: KnownFeatures) -> tuple[str | None, float]: ...


# --------------------------------------------------------------------------- teleoperation agent


@dataclass(frozen=True)
class HandSample:
    """One sample of a hand-pose stream: time (s), hand pose, grip (0 open, 1 closed)."""

    t: float
    pose: Pose
    grip: int


@runtime_checkable
class HandPoseSource(Protocol):
    """A stream of hand poses in simulated time (file, UDP, keyboard)."""

    def sample_at(self, t: float) -> HandSample | None: ...
    def duration(self) -> float | None: ...


@runtime_checkable
class Teleoperation(Protocol):
    """The Teleoperation Agent of §4.2.2."""

    def attach(self, source: HandPoseSource) -> None: ...
    def stream_time(self) -> float: ...
    def follow(self, source: HandPoseSource | None = None, resume: bool = False) -> Verdict: ...
    def stop_following(self) -> None: ...
    @property
    def following(self) -> bool: ...
    def add_event(self, kind: str, text: str) -> None: ...
    def start_pour(self, direction: str) -> Verdict: ...
    def stop_pour(self) -> None: ...
    def recording(self) -> dict[str, Any] | None: ...
    def stream_finished(self) -> bool: ...


__all__ = [
    "ControlRightError",
    "DetectedObject",
    "ExplorationReport",
    "GripperState",
    "HandPoseSource",
    "HandSample",
    "Joints",
    "KnownFeatures",
    "MotionLimits",
    "Perception",
    "Pose",
    "RobotArm",
    "RobotStatus",
    "Teleoperation",
    "Verdict",
]
