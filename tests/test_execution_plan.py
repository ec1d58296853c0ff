"""Planning a run: the equivalent frames of half-turn symmetric objects (execution/plan.py)."""

import math
from types import SimpleNamespace

import pytest
from scipy.spatial.transform import Rotation

from teachbot.execution.plan import frame_choices


def _pose(x, y, yaw_deg):
    return (x, y, 0.109, *Rotation.from_euler("z", yaw_deg, degrees=True).as_quat())


def _yaw(pose):
    return math.degrees(Rotation.from_quat(pose[3:]).as_euler("xyz")[2])


def _task(taught, engaged):
    return SimpleNamespace(demonstration_poses=lambda: taught, engaged_objects=lambda: engaged)


def test_the_nearest_yaw_comes_first_then_the_other_half_turn():
    task = _task({"placemat": _pose(0.536, -0.316, 44), "knife": _pose(0.6, 0.186, 1)}, ["knife", "placemat"])
    seen = [SimpleNamespace(name="placemat", pose=_pose(0.615, 0.036, -68)),  # setup 3's mat
            SimpleNamespace(name="knife", pose=_pose(0.61, -0.27, -2)), SimpleNamespace(name=None, pose=_pose(0, 0, 0))]
    choices = frame_choices(task, seen, {"placemat": "half_turn", "knife": "none"})
    assert len(choices) == 2
    assert _yaw(choices[0]["placemat"]) == pytest.approx(112, abs=1e-6)  # nearest the taught 44°
    assert _yaw(choices[1]["placemat"]) == pytest.approx(-68, abs=1e-6)  # the same mat read the other way
    for frames in choices:  # the knife has no symmetry: never turned
        assert _yaw(frames["knife"]) == pytest.approx(-2, abs=1e-6)
        assert frames["placemat"][:3] == pytest.approx((0.615, 0.036, 0.109))


def test_objects_the_task_does_not_engage_or_without_symmetry_give_one_choice():
    task = _task({"placemat": _pose(0.5, 0.0, 0), "table": _pose(0.58, 0, 0)}, ["knife"])
    seen = [SimpleNamespace(name="placemat", pose=_pose(0.5, 0.0, 90)), SimpleNamespace(name="table", pose=_pose(0.58, 0, 0)),
            SimpleNamespace(name="knife", pose=_pose(0.6, 0.2, 30))]
    choices = frame_choices(task, seen, {"placemat": "half_turn", "table": "half_turn"})
    assert len(choices) == 1 and set(choices[0]) == {"placemat", "table", "knife"}
