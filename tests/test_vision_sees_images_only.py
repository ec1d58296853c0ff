"""Perception reads what a real camera gives — colour and depth — and the arm's own
kinematics, never the simulator's segmentation mask, bodies, labels or object poses."""

import ast
from pathlib import Path

from teachbot.hardware import segmentation, vision

PERCEPTION = [Path(vision.__file__), Path(segmentation.__file__)]
#: what the vision may ask of the workcell: the renderer, its client id, the camera link's pose
#: (the arm's kinematics) and the passing of time while the arm settles
WORKCELL_ALLOWED = {"p", "client", "link_pose", "advance", "window"}  # window: the --gui display, told, never asked
#: the simulator's ground truth and labels (its floor, too, is only reachable through the workcell)
FORBIDDEN = {"bodies", "body", "scene_object", "uid", "object_pose", "scenery", "beads", "robot",
             "getBasePositionAndOrientation", "getVisualShapeData", "scene", "model", "spec",
             "ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX"}


def _trees():
    return [(path.name, ast.parse(path.read_text(encoding="utf-8"))) for path in PERCEPTION]


def test_perception_reads_no_simulator_labels_or_poses():
    for name, tree in _trees():
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute):
                assert node.attr not in FORBIDDEN, f"{name}:{node.lineno} reads .{node.attr}"
                inner = node.value
                if isinstance(inner, ast.Attribute) and inner.attr == "workcell":
                    assert node.attr in WORKCELL_ALLOWED, f"{name}:{node.lineno} reads workcell.{node.attr}"
            if isinstance(node, ast.Name):
                assert node.id not in FORBIDDEN, f"{name}:{node.lineno} uses {node.id}"


def test_every_camera_image_is_rendered_without_the_segmentation_mask():
    calls = []
    for name, tree in _trees():
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "getCameraImage":
                calls.append(node)
                flags = [k.value for k in node.keywords if k.arg == "flags"]
                assert flags and isinstance(flags[0], ast.Attribute) and flags[0].attr == "ER_NO_SEGMENTATION_MASK", \
                    f"{name}:{node.lineno} renders with the segmentation mask"
            # the answer's fifth item is the mask: nothing unpacks five items or indexes [4]
            if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant) and node.slice.value == 4:
                raise AssertionError(f"{name}:{node.lineno} indexes [4]")
    assert len(calls) == 1
