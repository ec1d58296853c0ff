"""Demonstration records and task structures as typed values, with friendly format errors."""

import copy
import json

import numpy as np
import pytest

from teachbot.errors import FormatError
from teachbot.learning.demonstration import demonstration_from_dict, demonstration_to_dict, load_demonstration
from teachbot.learning.task import Slots, task_from_dict

RECORD = {
    "format": "teachbot-demonstration/1", "rate_hz": 10.0,
    "robot_start": [0.5, 0, 0.4, 0, 0, 0, 1],
    "objects": [{"name": "knife", "model": "knife", "pose": [0.6, 0.2, 0.1, 0, 0, 0, 1]},
                {"name": None, "model": "spoon", "pose": [0.4, 0.3, 0.1, 0, 0, 0, 1]}],
    "samples": {"t": [0.0, 0.1, 0.2, 0.3], "pose": [[0.5, 0, 0.4, 0, 0, 0, 2]] * 4, "gripper": [0, 0, 1, 1]},
    "events": [{"t": 0.25, "kind": "command", "text": "start to pour to right"},
               {"t": 0.1, "kind": "cue", "text": "next step", "extra": 1}],
    "ground_truth": {"primitives": []},
    "unknown": "ignored",
}


def test_record_loads_into_typed_values(tmp_path):
    path = tmp_path / "demo.json"
    path.write_text(json.dumps(RECORD))
    demo = load_demonstration(path)
    assert demo.n == 4 and demo.rate_hz == 10.0
    assert np.allclose(demo.quaternions[:, 3], 1.0)  # normalised
    assert demo.objects[1].name is None and demo.objects[1].model == "spoon"
    assert [e.kind for e in demo.events] == ["cue", "command"]  # sorted by time
    assert demo.index_at(0.21) == 2
    again = demonstration_from_dict(demonstration_to_dict(demo))
    assert np.allclose(again.pose, demo.pose) and "ground_truth" not in demonstration_to_dict(demo)


@pytest.mark.parametrize("mutate, key", [
    (lambda r: r.pop("rate_hz"), "rate_hz"),
    (lambda r: r.pop("samples"), "samples"),
    (lambda r: r["samples"].pop("gripper"), "gripper"),
    (lambda r: r["samples"].update(gripper=[0, 2, 1, 1]), "samples.gripper"),
    (lambda r: r["samples"].update(t=[0.0, 0.2, 0.1, 0.3]), "samples.t"),
    (lambda r: r["samples"].update(pose=[[0, 0, 0]] * 4), "samples.pose"),
    (lambda r: r.update(format="teachbot-task/1"), "format"),
    (lambda r: r["objects"][0].pop("pose"), "objects[0].pose"),
    (lambda r: r["objects"][0].update(pose=[1, 2, 3]), "objects[0].pose"),
    (lambda r: r["events"][0].pop("t"), "events[0].t"),
    (lambda r: r.update(robot_start="here"), "robot_start"),
])
def test_missing_or_malformed_keys_name_the_file_and_key(tmp_path, mutate, key):
    record = copy.deepcopy(RECORD)
    mutate(record)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(record))
    with pytest.raises(FormatError) as err:
        load_demonstration(path)
    assert err.value.key == key and str(path) in str(err.value)


def test_not_json_is_a_format_error(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("{oops")
    with pytest.raises(FormatError):
        load_demonstration(path)


def _slots(name):
    words = name.split()
    return Slots(action=words[0], object=words[-1])


def test_task_structure_lists_primitives_in_order_with_their_path():
    data = {"format": "teachbot-task/1", "name": "lay out table", "children": [
        {"name": "lay out knife", "children": [{"name": "pick up knife", "hand_actions": ["close"]},
                                               {"name": "place knife", "hand_actions": ["open"]}]},
        {"name": "wave   hand", "hand_actions": []}]}
    task = task_from_dict(data, _slots)
    assert [p.name for p in task.primitives] == ["pick up knife", "place knife", "wave hand"]
    assert task.primitives[0].hand_actions == ("close",)
    assert task.primitives[1].path == ("lay out table", "lay out knife")
    assert task.primitives[0].slots.object == "knife"


@pytest.mark.parametrize("node, key", [
    ({"name": "x"}, "task.hand_actions"),
    ({"name": "x", "hand_actions": ["squeeze"]}, "task.hand_actions"),
    ({"name": "x", "children": []}, "task.children"),
    ({"children": [{"name": "a", "hand_actions": []}]}, "task.name"),
])
def test_task_errors_name_the_key(node, key):
    with pytest.raises(FormatError) as err:
        task_from_dict({"format": "teachbot-task/1", **node}, _slots, "t.json")
    assert err.value.key == key
