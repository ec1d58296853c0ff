"""Live hand-pose sources for the Teleoperation Agent (§4.2.2): keyboard jogging and UDP.

Both implement :class:`~teachbot.hardware.interfaces.HandPoseSource` and never end
(``duration() is None``). Their "hand" starts at the identity pose, so with the mapping
A_R(t) = A_R(0)·(A_H(0)⁻¹·A_H(t)) a jog moves the tool in its own frame:

* :class:`JogSource` — key presses add small steps in the tool frame (brief's
  conventions: forward/backward ±X, left/right ±Y, up/down ±Z, roll right/left ±X,
  turn down/up ±Y, turn left/right ±Z) and toggle the gripper; the REPL shows
  :data:`KEY_BINDINGS` in its toolbar while following.
* :class:`UdpSource` — JSON datagrams ``{"pose": [x, y, z, qx, qy, qz, qw], "grip": 0|1}``
  from an external tracker, bound to 127.0.0.1 unless told otherwise; malformed
  packets are counted and dropped.
"""

from __future__ import annotations

import json
import math
import socket
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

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
}

_IDENTITY = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


@dataclass
class JogSource:
    """Keyboard jogging: each key press moves the virtual hand one step in the tool frame."""

    step: float = 0.01  # m
    angle_step: float = math.radians(5.0)

    def __post_init__(self) -> None:
        self._pose = kin.pose_to_matrix(_IDENTITY)
        self._grip = 0

    def press(self, key: str) -> bool:
        """Apply one key; False if it is not bound."""
        binding = KEY_BINDINGS.get(key.lower())
        if binding is None:
            return False
        _, axis, sign = binding
        if axis == "grip":
            self._grip = 1 - self._grip
            return True
        motion = np.eye(4)
        if axis in ("x", "y", "z"):
            motion["xyz".index(axis), 3] = sign * self.step
        else:
            rotvec = np.zeros(3)
            rotvec["xyz".index(axis[1])] = sign * self.angle_step
            motion[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
        self._pose = self._pose @ motion  # in the present tool frame
        return True

    def sample_at(self, t: float) -> HandSample:
        return HandSample(float(t), kin.matrix_to_pose(self._pose), self._grip)  # type: ignore[arg-type]

    def duration(self) -> None:
        return None


class UdpSource:
    """Hand poses from a localhost UDP stream of JSON datagrams (latest one wins)."""

    def __init__(self, port: int = 0, host: str = "127.0.0.1") -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()
        self.received = 0
        self.malformed = 0
        self._latest: HandSample | None = None

    def poll(self) -> None:
        """Read every waiting datagram."""
        while True:
            try:
                data, _ = self.sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            sample = self._parse(data)
            if sample is None:
                self.malformed += 1
            else:
                self.received += 1
                self._latest = sample

    @staticmethod
    def _parse(data: bytes) -> HandSample | None:
        try:
            message = json.loads(data.decode("utf-8"))
            pose = [float(v) for v in message["pose"]]
            grip = 1 if float(message.get("grip", 0)) >= 0.5 else 0
            t = float(message.get("t", 0.0))
        except (ValueError, KeyError, TypeError, UnicodeDecodeError, AttributeError):
            return None
        if len(pose) != 7 or not all(math.isfinite(v) for v in pose) or np.linalg.norm(pose[3:]) < 1e-9:
            return None
        return HandSample(t, tuple(pose), grip)  # type: ignore[arg-type]

    def sample_at(self, t: float) -> HandSample | None:
        self.poll()
        if self._latest is None:
            return None
        return HandSample(float(t), self._latest.pose, self._latest.grip)

    def duration(self) -> None:
        return None

    def close(self) -> None:
        self.sock.close()
