"""What the interactive session shows under the prompt, and the keyboard's fine/coarse steps."""

import math

import numpy as np

from teachbot.commands.terminal_view import (
    Busy,
    jog_lines,
    key_map,
    orientation_degrees,
    progress_line,
    stage_line,
)
from teachbot.execution.performer import RunProgress
from teachbot.hardware.sources import COARSE_STEPS, FINE_STEPS, KEY_BINDINGS, JogSource

START_POSE = (0.489, 0.0, 0.446, 0.0, math.sin(math.radians(25)), 0.0, math.cos(math.radians(25)))  # 50° about y


def test_orientation_is_roll_pitch_yaw_in_degrees():
    assert np.allclose(orientation_degrees(START_POSE[3:]), (0.0, 50.0, 0.0), atol=1e-9)
    half = math.radians(30) / 2  # 30° about z: yaw
    assert np.allclose(orientation_degrees((0.0, 0.0, math.sin(half), math.cos(half))), (0.0, 0.0, 30.0), atol=1e-9)


def test_the_teleoperation_readout_fits_80_columns_and_names_its_frames():
    lines = jog_lines(START_POSE, "open", False, *COARSE_STEPS, width=79)
    assert len(lines) == 3 and all(len(line) <= 79 for line in lines)
    assert not any(line.endswith("…") for line in lines), lines  # nothing cut off at 80 columns
    state, pose, legend = lines
    assert "tool frame" in state and "gripper open" in state and "coarse 10 mm/5°" in state and "F1" in state
    assert pose.startswith("world frame:") and "x 0.489 y 0.000 z 0.446 m" in pose
    assert "roll 0° pitch 50° yaw 0°" in pose
    for keys in ("w/s", "a/d", "r/f", "e/q", "t/y", "z/c", "g grip", "x steps"):
        assert keys in legend
    closed = jog_lines(START_POSE, "closed", True, *FINE_STEPS, width=79)[0]
    assert "gripper closed" in closed and "fine 2 mm/1°" in closed


def test_a_negative_zero_is_shown_as_zero():
    pose = (0.489, -0.00001, 0.446, 0.0, math.sin(math.radians(25)), 0.0, math.cos(math.radians(25)))
    assert "y 0.000" in jog_lines(pose, "open", False, *COARSE_STEPS, width=79)[1]


def test_the_key_map_lists_every_key_within_80_columns():
    text = key_map(KEY_BINDINGS)
    assert all(len(line) <= 80 for line in text.splitlines())
    for key, (what, _, _) in KEY_BINDINGS.items():
        assert f"Alt+{key}" in text and what in text
    assert "tool's own frame" in text and "world frame" in text


def test_the_stage_line_drops_the_help_hint_before_it_cuts_the_stage():
    status = {"stage": "introduce overall task", "focus": "", "node": "node: a rather long subtask name here"}
    wide = stage_line(status, 200)
    assert wide.endswith("Ctrl-D to leave")
    narrow = stage_line(status, 79)
    assert len(narrow) <= 79 and "node: a rather long subtask name here" in narrow


def test_progress_lines_say_what_how_long_and_how_far():
    busy = Busy("it is ready", started=100.0)
    exploring = progress_line(busy, 112.4, "demonstration", (2, 8), None, 79)
    assert "exploring the workcell" in exploring and "12 s" in exploring and "view 3 of 8" in exploring
    run = RunProgress(elapsed_s=75.0, fraction=0.42, subtask="place knife onto placemat", paused=False)
    practising = progress_line(None, 0.0, "practice", None, run, 79)
    assert "practising: place knife onto placemat" in practising and "1 min 15 s" in practising
    assert "42% of the task path" in practising
    held = progress_line(None, 0.0, "practice", None, RunProgress(3.0, 0.1, "", True), 79)
    assert held.startswith("▶ held")
    assert "performing" in progress_line(None, 0.0, "perform", None, run, 200)
    learning = progress_line(busy, 104.0, "learning", None, None, 79)
    assert "learning from your demonstration" in learning and "4 s" in learning
    checking = progress_line(busy, 105.0, "practice", None, None, 79, checking=True)
    assert "checking that I can reach every point of the task path · 5 s" in checking
    assert progress_line(None, 0.0, "practice", None, None, 79) is None  # nothing going on: no line
    assert all(len(line) <= 79 for line in (exploring, practising, learning, checking))


def test_the_x_key_switches_between_coarse_and_fine_steps():
    jog = JogSource()
    assert not jog.fine
    jog.press("w")
    assert np.isclose(jog.sample_at(0.0).pose[0], 0.01)
    assert jog.press("x") and jog.fine
    jog.press("w")
    assert np.isclose(jog.sample_at(0.0).pose[0], 0.012)  # 10 mm coarse, then 2 mm fine
    jog.press("e")  # a fine turn: 1° about the tool's x
    angle = 2 * math.degrees(math.acos(min(1.0, jog.sample_at(0.0).pose[6])))
    assert math.isclose(angle, 1.0, abs_tol=1e-6)
    jog.press("x")
    assert not jog.fine and (jog.step, jog.angle_step) == COARSE_STEPS
