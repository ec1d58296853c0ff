"""A gamepad moves keyboard jogging's virtual hand continuously, in the tool frame (issue 18).

No pad is plugged in here: the pad's readings come from a script through the same
``GamepadSource`` the REPL uses, and the arm follows through the real teleoperation path. The
real pygame reader is asked for a pad and must say in one line that there is none."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teachbot.hardware.gamepad import GamepadSource, PadState, open_gamepad, pad_velocity
from teachbot.hardware.interfaces import GripperState
from teachbot.hardware.sources import JogSource


class ScriptedPad:
    """Readings a person holding the pad would give: ``state`` until changed."""

    name = "scripted pad"

    def __init__(self):
        self.state = PadState(axes=(0.0,) * 6, buttons=(False,) * 6)

    def read(self):
        return self.state


def _pad(**axes_buttons) -> PadState:
    axes = [0.0] * 6
    for i, v in axes_buttons.get("axes", {}).items():
        axes[i] = v
    buttons = [False] * 6
    for i in axes_buttons.get("buttons", ()):
        buttons[i] = True
    return PadState(tuple(axes), tuple(buttons), axes_buttons.get("hat", (0, 0)))


@pytest.mark.parametrize("state, linear, angular", [
    (_pad(axes={1: -1.0}), (1, 0, 0), (0, 0, 0)),  # left stick pushed away: forward
    (_pad(axes={0: -1.0}), (0, 1, 0), (0, 0, 0)),  # left stick to the left: left
    (_pad(axes={4: -1.0}), (0, 0, 1), (0, 0, 0)),  # right stick up: up
    (_pad(axes={3: 1.0}), (0, 0, 0), (0, 0, -1)),  # right stick right: turn right
    (_pad(buttons=(5,)), (0, 0, 0), (1, 0, 0)),  # right shoulder: roll right
    (_pad(hat=(0, 1)), (0, 0, 0), (0, -1, 0)),  # d-pad up: turn up
    (_pad(axes={0: 0.1, 1: -0.12, 4: float("nan")}), (0, 0, 0), (0, 0, 0)),  # a resting stick, a broken axis
])
def test_each_stick_moves_along_one_tool_axis(state, linear, angular):
    lin, ang = pad_velocity(state)
    assert lin == pytest.approx(linear) and ang == pytest.approx(angular)


def test_holding_the_stick_moves_the_arm_at_the_pads_speed_and_a_button_press_toggles_once(rig):
    arm, teleop = rig
    pad = ScriptedPad()
    source = GamepadSource(JogSource(), pad)
    start = arm.pose()
    assert teleop.follow(source)
    pad.state = _pad(axes={1: -1.0})  # full forward for one second, coarse: 5 cm
    arm.advance(1.0)
    pad.state = _pad()
    arm.advance(0.5)
    forward = Rotation.from_quat(start[3:]).apply([1, 0, 0])
    moved = np.subtract(arm.pose()[:3], start[:3])
    assert moved == pytest.approx(0.05 * forward, abs=2e-3)
    pad.state = _pad(buttons=(0,))  # the gripper button held down for a while: one toggle
    arm.advance(0.5)
    pad.state = _pad()
    arm.advance(0.3)
    assert arm.gripper == GripperState.CLOSED
    pad.state = _pad(buttons=(1,))  # the speed button: fine
    arm.advance(0.1)
    assert source.fine
    here = arm.pose()
    pad.state = _pad(axes={1: -1.0})
    arm.advance(1.0)
    pad.state = _pad()
    arm.advance(0.5)
    assert np.linalg.norm(np.subtract(arm.pose()[:3], here[:3])) == pytest.approx(0.01, abs=2e-3)
    assert source.press("r")  # the keys still step the same hand
    teleop.stop_following()


def test_without_a_pad_the_real_reader_says_so_in_one_line():
    reader, line = open_gamepad()
    assert reader is None
    assert "\n" not in line and "keys drive the arm" in line
