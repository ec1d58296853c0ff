"""The pour skill (§5.2.2): on "start to pour to right/left" the end effector rotates
slowly by 95° about the tool X axis in the requested direction, then holds the pose
until "stop pouring"; the position stays with whoever commands it (the teacher's
teleoperation, or the practising task). After "stop pouring" it turns back at the
same rate. "Roll right" is +rotation about tool X (brief: tool-frame conventions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.spatial.transform import Rotation

POUR_ANGLE = math.radians(95.0)


@dataclass
class PourSkill:
    speed: float = math.radians(20.0)  # rad/s: "slowly"
    angle_target: float = POUR_ANGLE
    direction: int = 0  # +1 right, -1 left
    angle: float = 0.0
    pouring: bool = False
    base: Rotation | None = None  # tool orientation when the pour started

    @staticmethod
    def sign_of(direction: str) -> int:
        word = direction.strip().lower()
        if word in ("right", "r", "+"):
            return 1
        if word in ("left", "l", "-"):
            return -1
        raise ValueError(f"pour direction must be left or right, not '{direction}'")

    def start(self, direction: str, orientation: Rotation) -> None:
        self.direction = self.sign_of(direction)
        self.base = orientation
        self.pouring = True

    def stop(self) -> None:
        self.pouring = False

    @property
    def active(self) -> bool:
        return self.pouring or self.angle > 1e-9

    @property
    def holding(self) -> bool:
        """Rotated all the way and waiting for "stop pouring"."""
        return self.pouring and self.angle >= self.angle_target - 1e-9

    def update(self, dt: float) -> float:
        """Advance the rotation by one period; returns the present angle (rad)."""
        if self.pouring:
            self.angle = min(self.angle_target, self.angle + self.speed * dt)
        else:
            self.angle = max(0.0, self.angle - self.speed * dt)
        return self.angle

    def orientation(self, commanded: Rotation) -> Rotation:
        """The tool orientation while pouring: the pour's start orientation rolled by the
        present angle about tool X (the teacher's own rotation is ignored meanwhile,
        also while it turns back); once turned back, ``commanded`` again."""
        if not self.active or self.base is None:
            return commanded
        return self.base * Rotation.from_rotvec([self.direction * self.angle, 0.0, 0.0])
