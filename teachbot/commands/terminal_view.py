"""What the interactive session shows under the prompt: the stage line, a progress line while the
robot works, and the teleoperation readout and key legend while the keyboard drives the arm.

Every line is fitted to the terminal's width (80 columns is the smallest width designed for);
nothing here prints or takes a lock: the REPL calls these with values it read safely.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.spatial.transform import Rotation

#: The keys of the compact legend, in the order a teacher needs them (translation first).
_LEGEND_GROUPS = (("w/s", "fwd/back"), ("a/d", "left/right"), ("r/f", "up/down"), ("e/q t/y z/c", "turn"),
                  ("g", "grip"), ("x", "steps"))


@dataclass(frozen=True)
class Busy:
    """A teacher's turn the robot is still working on: what was said and when (monotonic seconds)."""

    text: str
    started: float


def fit(text: str, width: int) -> str:
    """``text`` shortened to ``width`` columns (an ellipsis marks the cut)."""
    if width <= 1 or len(text) <= width:
        return text if width > 1 else text[:max(width, 0)]
    return text[:width - 1] + "…"


def stage_line(status: dict[str, str], width: int) -> str:
    """The stage, what the teaching is at, and how to get help or leave."""
    parts = [f"stage: {status['stage']}"]
    if status.get("focus"):
        parts.append(f"focus: {status['focus']}")
    if status.get("node"):
        parts.append(status["node"])
    line = "  |  ".join(parts)
    for tail in ("  |  'what can I say' for help, Ctrl-D to leave", "  |  'what can I say' for help", ""):
        if len(line + tail) <= width:
            return line + tail
    return fit(line, width)


def _seconds(seconds: float) -> str:
    seconds = max(0, int(seconds))
    return f"{seconds} s" if seconds < 60 else f"{seconds // 60} min {seconds % 60:02d} s"


def progress_line(busy: Busy | None, now: float, stage: str, exploration: tuple[int, int] | None,
                  run, width: int, checking: bool = False) -> str | None:
    """What the robot is doing, for how long, and how far it is; None when it is doing nothing.

    ``exploration`` is the vision agent's (views done, views on the route) while it looks around,
    ``run`` a :class:`~teachbot.execution.performer.RunProgress` while a learned task runs,
    ``checking`` True while a task path is examined for reach before a run."""
    if exploration is not None:
        done, total = exploration
        elapsed = _seconds(now - busy.started) if busy is not None else ""
        line = f"▶ exploring the workcell · {elapsed} · view {min(done + 1, total)} of {total}"
    elif checking:
        elapsed = f" · {_seconds(now - busy.started)}" if busy is not None else ""
        line = f"▶ checking that I can reach every point of the task path{elapsed}"
    elif run is not None:
        doing = "held" if run.paused else ("practising" if stage == "practice" else "performing")
        line = (f"▶ {doing}" + (f": {run.subtask}" if run.subtask else "")
                + f" · {_seconds(run.elapsed_s)} · {run.fraction:.0%} of the task path")
    elif busy is not None:
        elapsed = _seconds(now - busy.started)
        if stage == "learning":
            line = f"▶ learning from your demonstration · {elapsed} · segmenting, grounding, generalizing"
        else:
            line = f"▶ working on '{busy.text}' · {elapsed}"
    else:
        return None
    return fit(line, width)


def orientation_degrees(quaternion) -> tuple[float, float, float]:
    """Roll, pitch and yaw (degrees) of a quaternion (x, y, z, w): rotations about the world's fixed
    X, Y and Z axes, applied in that order."""
    roll, pitch, yaw = Rotation.from_quat(quaternion).as_euler("xyz", degrees=True)
    return float(roll), float(pitch), float(yaw)


def jog_lines(pose, gripper: str, fine: bool, step_m: float, step_rad: float, width: int) -> list[str]:
    """The teleoperation readout and compact legend, three lines of at most ``width`` columns:
    the gripper's state ("open", "closed") and the step size, the tool's pose in the world frame, and
    the keys (which move the tool in its own frame)."""
    roll, pitch, yaw = (_unsigned_zero(round(a)) for a in orientation_degrees(pose[3:]))
    x, y, z = (_unsigned_zero(round(v, 3)) for v in pose[:3])
    steps = f"{'fine' if fine else 'coarse'} {step_m * 1000:.0f} mm/{math.degrees(step_rad):.0f}°"
    first = f"jogs in the tool frame · gripper {gripper} · {steps} · F1 all keys"
    second = f"world frame: x {x:.3f} y {y:.3f} z {z:.3f} m · roll {roll:.0f}° pitch {pitch:.0f}° yaw {yaw:.0f}°"
    legend = "Alt+ " + " ".join(f"{k} {what}" for k, what in _LEGEND_GROUPS)
    return [fit(first, width), fit(second, width), fit(legend, width)]


def _unsigned_zero(value: float) -> float:
    return 0.0 if value == 0 else value


def key_map(bindings: dict[str, tuple[str, str, int]]) -> str:
    """Every teleoperation key, one per line (what F1 prints)."""
    lines = ["Keyboard teleoperation, after 'teleoperation system follow me': hold Alt and",
             "press a key. Moves and turns are in the tool's own frame (x along the fingers);",
             "the readout under the prompt gives the tool's pose in the world frame."]
    for key, (what, axis, _sign) in bindings.items():
        lines.append(f"  Alt+{key}  {'move ' if axis in ('x', 'y', 'z') else ''}{what}")
    lines.append("Other Alt keys do nothing. Type cues ('next step') and commands as usual.")
    return "\n".join(lines)
