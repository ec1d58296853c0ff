"""Live hand-pose sources for the Teleoperation Agent (§4.2.2): keyboard jogging and UDP.

Both implement :class:`~teachbot.hardware.interfaces.HandPoseSource` and never end
(``duration() is None``). Their "hand" starts at the identity pose, so with the mapping
A_R(t) = A_R(0)·(A_H(0)⁻¹·A_H(t)) a jog moves the tool in its own frame:

* :class:`JogSource` — key presses add small steps in the tool frame (brief's
  conventions: forward/backward ±X, left/right ±Y, up/down ±Z, roll right/left ±X,
  turn down/up ±Y, turn left/right ±Z), toggle the gripper and switch between coarse
  and fine steps; the REPL shows :data:`KEY_BINDINGS` while following.
* :class:`UdpSource` — JSON datagrams ``{"pose": [x, y, z, qx, qy, qz, qw], "grip": 0|1}``
  from an external tracker, bound to 127.0.0.1 unless told otherwise; malformed
  packets are counted and dropped.
"""

from __future__ import annotations

import errno
import json
import math
import socket
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.errors import TeachbotError
from teachbot.hardware import kinematics as kin
from teachbot.hardware.interfaces import HandSample

#: key → (what it does, translation axis or rotation axis, sign); "g" toggles the gripper.
KEY_BINDINGS: dict[str, tuple[str, str, int]] = {
    "w": ("forward", "x", +1), "s": ("backward", "x", -1),
    "a": ("left", "y", +1), "d": ("right", "y", -1),
    "r": ("up", "z", +1), "f": ("down", "z", -1),
    "e": ("roll right", "rx", +1), "q": ("roll left", "rx", -1),
    "t": ("turn down", "ry", +1), "y": ("turn up", "ry", -1),
    "z": ("turn left", "rz", +1), "c": ("turn right", "rz", -1),
    "g": ("open/close the gripper", "grip", 0),
    "x": ("fine/coarse steps", "speed", 0),
}
#: Step sizes of keyboard jogging: (metres, radians) per key press, coarse and fine.
COARSE_STEPS = (0.01, math.radians(5.0))
FINE_STEPS = (0.002, math.radians(1.0))

_IDENTITY = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


@dataclass
class JogSource:
    """Keyboard jogging: each key press moves the virtual hand one step in the tool frame."""

    step: float = COARSE_STEPS[0]  # m
    angle_step: float = COARSE_STEPS[1]  # rad

    def __post_init__(self) -> None:
        self._pose = kin.pose_to_matrix(_IDENTITY)
        self._grip = 0

    @property
    def fine(self) -> bool:
        """True while the steps are the fine ones (:data:`FINE_STEPS`)."""
        return (self.step, self.angle_step) == FINE_STEPS

    def press(self, key: str) -> bool:
        """Apply one key; False if it is not bound."""
        binding = KEY_BINDINGS.get(key.lower())
        if binding is None:
            return False
        _, axis, sign = binding
        if axis == "grip":
            self._grip = 1 - self._grip
            return True
        if axis == "speed":
            self.step, self.angle_step = COARSE_STEPS if self.fine else FINE_STEPS
            return True
        translation, rotvec = np.zeros(3), np.zeros(3)
        if axis in ("x", "y", "z"):
            translation["xyz".index(axis)] = sign * self.step
        else:
            rotvec["xyz".index(axis[1])] = sign * self.angle_step
        self.move(translation, rotvec)
        return True

    def move(self, translation: np.ndarray, rotvec: np.ndarray) -> None:
        """Move the hand by ``translation`` (3,) m and ``rotvec`` (3,) rad in the present tool frame
        (a gamepad's continuous motion; a key press is one such step)."""
        motion = np.eye(4)
        motion[:3, 3] = translation
        motion[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
        self._pose = self._pose @ motion

    def sample_at(self, t: float) -> HandSample:
        return HandSample(float(t), kin.matrix_to_pose(self._pose), self._grip)  # type: ignore[arg-type]

    def duration(self) -> None:
        return None


MAX_DATAGRAM_BYTES = 1024  # a hand-pose message is under 200 bytes; longer ones are not read
MAX_DATAGRAMS_PER_POLL = 64  # per control period (20 ms): over 3,000 a second; a flood waits in the OS
MAX_HAND_COORDINATE = 100.0  # m; a tracker's frame may be anywhere, but not beyond this


def _udp_port(port: object) -> int:
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise TeachbotError(f"--udp needs a port number from 1024 to 65535, not {port}.")
    if 0 < port < 1024:
        raise TeachbotError(f"--udp needs a port number from 1024 to 65535 (ports below 1024 are the "
                            f"system's), not {port}.")
    return port


class UdpSource:
    """Hand poses from a localhost UDP stream of JSON datagrams (latest one wins).

    Datagrams that are not a hand pose (too long, not JSON, a pose that is not seven finite
    numbers, a grip that is not 0 or 1) are dropped and counted in ``malformed``."""

    def __init__(self, port: int = 0, host: str = "127.0.0.1") -> None:
        port = _udp_port(port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError as exc:
            self.sock.close()
            if exc.errno == errno.EADDRINUSE:
                raise TeachbotError(f"UDP port {port} is already in use by another program; choose another "
                                    "with --udp PORT.") from None
            raise TeachbotError(f"cannot listen on UDP {host}:{port} ({exc.strerror}).") from None
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()
        self.received = 0
        self.malformed = 0
        self._latest: HandSample | None = None

    def poll(self) -> None:
        """Read the datagrams waiting (at most :data:`MAX_DATAGRAMS_PER_POLL`)."""
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            try:
                data, _ = self.sock.recvfrom(MAX_DATAGRAM_BYTES + 1)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            sample = self._parse(data) if len(data) <= MAX_DATAGRAM_BYTES else None
            if sample is None:
                self.malformed += 1
            else:
                self.received += 1
                self._latest = sample

    @staticmethod
    def _parse(data: bytes) -> HandSample | None:
        """The hand pose in one datagram, or None when it is not one (never raises)."""
        try:
            message = json.loads(data.decode("utf-8"))
        except (ValueError, UnicodeDecodeError, RecursionError):
            return None
        if not isinstance(message, dict):
            return None
        pose, grip, t = message.get("pose"), message.get("grip", 0), message.get("t", 0.0)
        if not isinstance(pose, list) or len(pose) != 7 or not all(_is_number(v) for v in pose):
            return None
        if not all(math.isfinite(v) and abs(v) <= MAX_HAND_COORDINATE for v in pose):
            return None
        if float(np.linalg.norm(pose[3:])) < 1e-9:
            return None
        if grip not in (0, 1) or not _is_number(t) or not math.isfinite(t):
            return None
        return HandSample(float(t), tuple(float(v) for v in pose), int(grip))  # type: ignore[arg-type]

    def sample_at(self, t: float) -> HandSample | None:
        self.poll()
        if self._latest is None:
            return None
        return HandSample(float(t), self._latest.pose, self._latest.grip)

    def duration(self) -> None:
        return None

    def close(self) -> None:
        self.sock.close()


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)
