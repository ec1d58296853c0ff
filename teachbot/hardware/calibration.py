"""Calibration of the vision's seed knowledge: the features of the initially identifiable
objects (§6.2.1), as if a teacher had shown and named each once.

This is the calibration tool, not perception: it explores the ``workcell`` scene (every
model at once, noise off) with the ordinary :class:`~teachbot.hardware.vision.VisionAgent`
and then uses the scene's ground truth to know which detected region is which object —
the nearest detection to each body, within a few centimetres. Calibration scenes are
kept apart from the scenes ``teachbot bench vision`` measures on.

``python -m teachbot.hardware.calibration`` rewrites ``teachbot/hardware/seed_features.json``.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

from teachbot.hardware.arm import SimulatedArm
from teachbot.hardware.interfaces import DetectedObject, ExplorationReport
from teachbot.hardware.vision import INITIALLY_IDENTIFIABLE, SEED_FEATURES_PATH, VisionAgent, VisionConfig
from teachbot.hardware.workcell import Workcell, WorkcellConfig

#: a detection further than this from every body is none of them
GATE = 0.03  # m
#: the calibration scene; no benchmark measures on it
CALIBRATION_SCENE = "workcell"


def label_by_ground_truth(cell: Workcell, report: ExplorationReport) -> dict[str, DetectedObject]:
    """Model → the detection nearest to that body's true position (within :data:`GATE`).
    The platform is the detection whose footprint is the platform's size."""
    out: dict[str, DetectedObject] = {}
    for body in cell.bodies:
        truth = cell.object_pose(body)
        model = body.scene_object.model
        if model == "platform":
            candidates = [o for o in report.objects if o.features.area > 0.2]
        else:
            candidates = [o for o in report.objects if o.features.area <= 0.2]
        if not candidates:
            continue
        best = min(candidates, key=lambda o: math.dist(o.pose[:2], truth[:2]))
        if model == "platform" or math.dist(best.pose[:2], truth[:2]) < GATE:
            out[model] = best
    return out


def reference_features(models: tuple[str, ...] = INITIALLY_IDENTIFIABLE, config: VisionConfig | None = None,
                       scene_name: str = CALIBRATION_SCENE) -> dict[str, list[dict]]:
    """Features of ``models`` seen in the calibration scene, under their names (the platform
    under "table"); plain JSON-ready data."""
    from teachbot.hardware.scene import load_scene

    cfg = replace(config or VisionConfig(), noise_position=0.0, noise_yaw=0.0)
    with Workcell(WorkcellConfig(beads=0), load_scene(scene_name)) as cell:
        agent = VisionAgent(SimulatedArm(cell), cfg)
        labelled = label_by_ground_truth(cell, agent.explore({}))
    out: dict[str, list[dict]] = {}
    for model, obj in labelled.items():
        name = "table" if model == "platform" else model
        if name in models:
            out.setdefault(name, []).append(obj.features.to_dict())
    return out


def write_seed_features(path: Path | None = None) -> dict[str, list[dict]]:
    objects = reference_features()
    data = {"format": "teachbot-visual-features/1", "objects": objects}
    (path or SEED_FEATURES_PATH).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    return objects


if __name__ == "__main__":
    written = write_seed_features()
    print(f"wrote {SEED_FEATURES_PATH}: {', '.join(sorted(written))}")
