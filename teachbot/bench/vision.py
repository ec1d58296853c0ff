"""`teachbot bench vision`: exploration over the 20 setups of Tables 5-1/5-2 and random setups.

Measures how many objects the Vision Agent detects, how many it names correctly, and
its pose error against the simulator's ground truth (position in mm; yaw in degrees
for objects that have one — bottle and cup are round), with the configured vision
noise on. The reference's robot + stereo system measured 2.83 mm (SD 1.17), §4.2.4.2.
Known objects: the seed features of the initially identifiable objects plus spoon and
spatula as if taught once (reference features from the ``workcell`` scene).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from scipy.spatial.transform import Rotation

REFERENCE_MM = 2.83
RANDOM_SETUPS = 10
_ROUND = {"bottle", "cup"}


def _random_scene(rng, index: int):
    from teachbot.hardware.models import model_spec
    from teachbot.hardware.scene import (
        PLATFORM_TOP_Z,
        Scene,
        SceneObject,
        load_scene,
        platform_object,
    )

    models = ["knife", "fork", "spoon", "spatula", "placemat", "bottle", "cup"]
    chosen = list(rng.choice(models, size=int(rng.integers(3, 6)), replace=False))
    placed: list[tuple[float, float, float]] = []
    objects = [platform_object()]
    for model in chosen:
        radius = math.hypot(*model_spec(model).footprint) / 2
        for _ in range(200):
            x, y = rng.uniform(0.45, 0.80), rng.uniform(-0.45, 0.45)
            if all(math.hypot(x - px, y - py) > radius + pr + 0.02 for px, py, pr in placed):
                break
        else:
            continue
        placed.append((x, y, radius))
        yaw = rng.uniform(-math.pi / 2, math.pi / 2) if model == "placemat" else rng.uniform(-math.pi, math.pi)
        quat = Rotation.from_euler("z", yaw).as_quat()
        objects.append(SceneObject(model, model, (x, y, PLATFORM_TOP_Z, *map(float, quat))))
    return Scene(objects, load_scene("lay_out_table_demo").robot_start, f"random_{index}")


def _yaw_gap(a, b, model: str) -> float:
    ya = Rotation.from_quat(a[3:]).as_euler("xyz")[2]
    yb = Rotation.from_quat(b[3:]).as_euler("xyz")[2]
    period = math.pi if model == "placemat" else 2 * math.pi
    return abs((ya - yb + period / 2) % period - period / 2)


def measure(args) -> dict:
    from teachbot.hardware.arm import SimulatedArm
    from teachbot.hardware.scene import load_scene
    from teachbot.hardware.vision import VisionAgent, VisionConfig, reference_features
    from teachbot.hardware.workcell import Workcell, WorkcellConfig

    started = time.perf_counter()
    known = reference_features(("table", "knife", "fork", "placemat", "bottle", "cup", "spoon", "spatula"))
    scenes = [load_scene(f"{task}_{kind}") for task in ("lay_out_table", "pour_liquid")
              for kind in ["demo"] + [f"setup_{i}" for i in range(1, 11)]]
    rng = np.random.default_rng(2024)
    scenes += [_random_scene(rng, i) for i in range(RANDOM_SETUPS)]
    total = detected = identified = 0
    pos_errors: list[float] = []
    yaw_errors: list[float] = []
    per_scene = []
    for k, scene in enumerate(scenes):
        with Workcell(WorkcellConfig(beads=0), scene) as cell:
            vision = VisionAgent(SimulatedArm(cell), VisionConfig(seed=k))
            report = vision.explore(known)
            found = 0
            details = []
            for body in cell.bodies:
                if body.scene_object.model == "platform":
                    continue
                total += 1
                truth = cell.object_pose(body)
                candidates = [o for o in report.objects if o.model == body.scene_object.model
                              and math.dist(o.pose[:2], truth[:2]) < 0.05]
                if not candidates:
                    continue
                obj = min(candidates, key=lambda o: math.dist(o.pose[:2], truth[:2]))
                detected += 1
                found += 1
                identified += obj.name == body.scene_object.model
                pos_errors.append(float(np.linalg.norm(np.subtract(obj.pose[:3], truth[:3]))) * 1000)
                yaw_error = None
                if body.scene_object.model not in _ROUND:
                    yaw_error = math.degrees(_yaw_gap(obj.pose, truth, body.scene_object.model))
                    yaw_errors.append(yaw_error)
                details.append({"model": body.scene_object.model, "name": obj.name,
                                "position_error_mm": round(pos_errors[-1], 2),
                                "yaw_error_deg": None if yaw_error is None else round(yaw_error, 2)})
            per_scene.append({"scene": scene.name, "objects": len(cell.bodies) - 1, "detected": found,
                              "found": details})
        print(f"vision: {scene.name}: {found} of {len(scene.objects) - 1} objects", file=sys.stderr)
    return {
        "detection_rate": detected / total if total else 0.0,
        "identification_rate": identified / total if total else 0.0,
        "position_error_mm": float(np.mean(pos_errors)) if pos_errors else None,
        "yaw_error_deg": float(np.mean(yaw_errors)) if yaw_errors else None,
        "yaw_error_median_deg": float(np.median(yaw_errors)) if yaw_errors else None,
        "yaw_flips": int(sum(1 for e in yaw_errors if e > 90)),
        "position_error_p90_mm": float(np.percentile(pos_errors, 90)) if pos_errors else None,
        "objects": total,
        "setups": len(scenes),
        "reference_position_error_mm": REFERENCE_MM,
        "per_setup": per_scene,
        "seconds": time.perf_counter() - started,
    }


def report(result: dict) -> str:
    def mm(v):
        return "n/a" if v is None else f"{v:.2f}"

    return "\n".join([
        f"vision over {result['setups']} setups ({result['objects']} objects, noise on):",
        f"  detected      {result['detection_rate'] * 100:5.1f} %   (target 100 %)",
        f"  identified    {result['identification_rate'] * 100:5.1f} %   (target 100 %)",
        f"  position error {mm(result['position_error_mm'])} mm mean, {mm(result['position_error_p90_mm'])} mm p90"
        f"   (reference robot+stereo system: {REFERENCE_MM} mm)",
        f"  yaw error     {mm(result['yaw_error_deg'])} deg mean, {mm(result['yaw_error_median_deg'])} deg median "
        f"(non-round objects; {result['yaw_flips']} turned end for end)",
    ])
