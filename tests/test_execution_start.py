"""The start of a run that begins away from where the teacher started (execution/plan.py, following.py).

Pour Liquid learned from the teacher's hand stream of the end-to-end transcript
(``transcripts/demos/pour_liquid_hand.csv``: the hand translates only, the tool never turns on
the way to the bottle), in its demonstration setup. A practice that starts elsewhere (the arm
10 cm beside and 10 cm below the taught start) follows a path whose approach the adaptation
turns (the object-oriented frame pivots on where the robot stands); that turn must not hold
the hand back: its speed rises toward the teacher's as it does from the taught start, and it
reaches the docking stretch in about twice the teacher's time at half speed.
"""

from pathlib import Path

import numpy as np
import pytest

from teachbot.execution.following import FollowerSettings, PathFollower
from teachbot.execution.plan import plan_run
from teachbot.hardware.scene import load_scene
from teachbot.learning.demonstration import demonstration_from_dict
from teachbot.learning.learner import Learner
from teachbot.learning.storage import learned_task_from_result
from teachbot.tasks import load_task

ROOT = Path(__file__).resolve().parents[1]
HALF = 0.5
PERIOD = 0.02
#: the teleoperation's cues and pour commands, as the transcript says them
EVENTS = [(0.3, "cue", "first step"), (5.0, "cue", "next step"), (9.1, "command", "start to pour to right"),
          (15.3, "command", "stop pouring"), (20.9, "cue", "next step")]


@pytest.fixture(scope="module")
def learned():
    hand = np.genfromtxt(ROOT / "transcripts" / "demos" / "pour_liquid_hand.csv", delimiter=",", names=True)
    scene = load_scene("pour_liquid_demo")
    poses = np.c_[hand["x"], hand["y"], hand["z"], hand["qx"], hand["qy"], hand["qz"], hand["qw"]]
    record = {"format": "teachbot-demonstration/1", "rate_hz": 50.0, "robot_start": list(scene.robot_start),
              "objects": [{"name": o.name, "model": o.model, "pose": list(o.pose)} for o in scene.objects],
              "samples": {"t": hand["t"].tolist(), "pose": poses.tolist(), "gripper": hand["grip"].astype(int).tolist()},
              "events": [{"t": t, "kind": kind, "text": text} for t, kind, text in EVENTS]}
    result = Learner().learn(demonstration_from_dict(record), load_task("pour_liquid"))
    assert result.success
    objects = {o.name: tuple(o.pose) for o in scene.objects}
    return learned_task_from_result(result), objects, hand, poses


def _run_to_docking(task, objects, start):
    """Half-speed following from ``start`` until the first docking stretch begins: the hand's
    speed per control period (m/s) and the number of periods."""
    path = plan_run(task, objects, start).path
    docking = int(np.flatnonzero(path.critical)[0])
    # the arm's limits, as the Task-Performing Agent sets them
    follower = PathFollower(path, start, FollowerSettings(speed_scale=HALF, period_s=PERIOD,
                                                          max_linear_m_s=0.25, max_angular_rad_s=1.0))
    speeds, before = [], follower.pose[:3].copy()
    while follower.progress < docking and len(speeds) < 5000:
        follower.step()
        speeds.append(float(np.linalg.norm(follower.pose[:3] - before)) / PERIOD)
        before = follower.pose[:3].copy()
    return np.asarray(speeds), docking


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.0, 0.10, -0.10)], ids=["taught start", "beside and below"])
def test_a_practice_from_anywhere_starts_at_the_speed_the_teacher_showed(learned, offset):
    task, objects, hand, poses = learned
    start = poses[0].copy()
    start[:3] += offset
    speeds, docking = _run_to_docking(task, objects, start)
    # the teacher's hand: from standing still to its fastest (0.34 m/s, at 1.3 s) and down to the bottle
    t = hand["t"]
    step = np.linalg.norm(np.diff(poses[:, :3], axis=0), axis=1)
    assert (step / np.diff(t))[:80].max() == pytest.approx(0.344, abs=0.005)
    first_10cm = t[int(np.searchsorted(np.cumsum(step), 0.10)) + 1] - t[0]  # 0.88 s
    # twice the teacher's time at half speed (a quarter more allowed): to the end of its first 10 cm ...
    travelled = np.cumsum(speeds) * PERIOD
    n_10cm = int(np.searchsorted(travelled, 0.10)) + 1
    assert n_10cm * PERIOD <= 1.25 * 2.0 * first_10cm
    # ... and to the docking stretch
    assert len(speeds) * PERIOD <= 1.25 * 2.0 * (t[docking] - t[0])
    # over the first 10 cm the hand gathers speed toward the arm's half-speed limit (0.125 m/s) without
    # slowing down on the way: its 0.2 s averages never fall back
    means = speeds[: n_10cm // 10 * 10].reshape(-1, 10).mean(axis=1)
    assert np.all(np.diff(means) >= -0.02 * means[:-1])
