"""A gamepad (or a 3D mouse that presents itself as a joystick) driving keyboard jogging's virtual hand.

:class:`GamepadSource` is a :class:`~teachbot.hardware.interfaces.HandPoseSource` around a
:class:`~teachbot.hardware.sources.JogSource`: the keys still step the hand, and the pad's sticks
move it continuously, in the same tool frame and with the same axes (brief's conventions):

* left stick: forward/backward (±X, stick up is forward) and left/right (±Y);
* right stick: up/down (±Z, stick up is up) and turn left/right (±Z rotation);
* d-pad up/down: turn up/down (∓Y rotation); shoulder buttons: roll left/right (∓/±X rotation);
* first button (A / cross): open/close the gripper; second (B / circle): fine/coarse speed.

A stick fully over moves :data:`COARSE_SPEEDS` (or :data:`FINE_SPEEDS`); a dead zone keeps a stick at
rest from drifting. The pad is read through pygame's joystick support (SDL), a well-kept library
that knows most pads and 3D mice; :func:`open_gamepad` says in one line why there is none.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from teachbot.hardware.interfaces import HandSample
from teachbot.hardware.sources import JogSource

#: Full-stick speeds: (m/s, rad/s), coarse and fine.
COARSE_SPEEDS = (0.05, math.radians(30.0))
FINE_SPEEDS = (0.01, math.radians(6.0))
DEAD_ZONE = 0.15  # of full travel
MAX_STEP_S = 0.1  # a longer gap between samples (a pause) moves no further than this long


@dataclass(frozen=True)
class PadState:
    """One reading of a pad: axes in -1..1 (pygame's order: left x, left y, …), buttons, first hat."""

    axes: tuple[float, ...] = ()
    buttons: tuple[bool, ...] = ()
    hat: tuple[int, int] = (0, 0)


class PadReader(Protocol):
    """Where pad readings come from (a device through pygame; a script in tests)."""

    name: str

    def read(self) -> PadState: ...


def _dead(value: float) -> float:
    """A stick value with the dead zone cut out, rescaled so full travel stays 1."""
    if abs(value) <= DEAD_ZONE:
        return 0.0
    return math.copysign((abs(value) - DEAD_ZONE) / (1.0 - DEAD_ZONE), value)


def pad_velocity(state: PadState) -> tuple[np.ndarray, np.ndarray]:
    """(linear (3,), angular (3,)) in the tool frame as fractions of full speed, from one reading."""
    axes = [_dead(float(a)) if math.isfinite(a) else 0.0 for a in state.axes] + [0.0] * 6
    buttons = list(state.buttons) + [False] * 6
    # pygame: left x (0), left y (1, down positive), right x (3), right y (4) on most pads
    linear = np.array([-axes[1], -axes[0], -axes[4]])
    angular = np.array([float(buttons[5]) - float(buttons[4]), -float(state.hat[1]), -axes[3]])
    return np.clip(linear, -1, 1), np.clip(angular, -1, 1)


class GamepadSource:
    """Keyboard jogging plus a pad: ``jog`` keeps taking key presses; the pad moves it between samples."""

    def __init__(self, jog: JogSource, reader: PadReader) -> None:
        self.jog, self.reader = jog, reader
        self._last_t: float | None = None
        self._held: tuple[bool, bool] = (False, False)  # gripper and speed buttons, for their edges

    def press(self, key: str) -> bool:
        return self.jog.press(key)

    @property
    def fine(self) -> bool:
        return self.jog.fine

    def sample_at(self, t: float) -> HandSample:
        state = self.reader.read()
        grip, speed = (list(state.buttons) + [False, False])[:2]
        if grip and not self._held[0]:
            self.jog.press("g")
        if speed and not self._held[1]:
            self.jog.press("x")
        self._held = (bool(grip), bool(speed))
        dt = 0.0 if self._last_t is None else min(max(t - self._last_t, 0.0), MAX_STEP_S)
        self._last_t = t
        linear, angular = pad_velocity(state)
        metres, radians = FINE_SPEEDS if self.jog.fine else COARSE_SPEEDS
        if dt > 0 and (linear.any() or angular.any()):
            self.jog.move(linear * metres * dt, angular * radians * dt)
        return self.jog.sample_at(t)

    def duration(self) -> None:
        return None


class PygameReader:
    """The first joystick SDL finds, read through pygame (no window is opened)."""

    def __init__(self, joystick, pygame_module) -> None:
        self._stick, self._pygame = joystick, pygame_module
        self.name = joystick.get_name()

    def read(self) -> PadState:
        self._pygame.event.pump()  # SDL updates joystick state while it pumps events
        stick = self._stick
        hat = stick.get_hat(0) if stick.get_numhats() else (0, 0)
        return PadState(tuple(stick.get_axis(i) for i in range(stick.get_numaxes())),
                        tuple(bool(stick.get_button(i)) for i in range(stick.get_numbuttons())), tuple(hat))


def open_gamepad() -> tuple[PygameReader | None, str]:
    """(the first pad found, a line saying which) or (None, a line saying why there is none)."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # pygame's banner is not for the teacher
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # events without a window of SDL's own
    try:
        import pygame
    except ImportError:
        return None, "No gamepad support is installed (pip install 'teachbot[gamepad]'); the keys drive the arm."
    try:
        pygame.display.init()
        pygame.joystick.init()
        count = pygame.joystick.get_count()
        if count == 0:
            return None, "No gamepad or 3D mouse found; the keys drive the arm."
        stick = pygame.joystick.Joystick(0)
        stick.init()
    except pygame.error as exc:
        return None, f"The gamepad could not be opened ({exc}); the keys drive the arm."
    reader = PygameReader(stick, pygame)
    return reader, f"The gamepad {reader.name} drives the arm too (left stick: move, right stick: up/down and turn)."
