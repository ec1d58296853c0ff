"""`teachbot bench vision`: exploration over setup families, judged against the simulator's
ground truth.

The vision sees colour and depth only (no segmentation mask, no labels). Detections are
matched to the scene's objects by position — a one-to-one assignment of nearest
footprint centres within :data:`GATE` — never by name. Per family of setups and over all:

* ``detection_rate``: objects with a detection matched to them;
* ``identification_rate``: objects named right — a known object by its name, an unknown
  one (the distractor box) left unnamed;
* ``unknown_named``: unknown objects the vision gave a name (must stay 0);
* ``position_error_mm``: mean 3-D distance of the matched pose to the true bottom centre;
* ``yaw_error_deg``: mean yaw error of objects that have one (not the round bottle and cup,
  nor the unknown box, whose symmetry the robot cannot know), modulo the object's symmetry;
* ``spurious``: detections matched to no object (the platform apart).

The top-level figures are with the vision noise on, as the rest of the program runs it
(``VisionConfig`` defaults: 1 mm per axis, 0.3°); ``noise_off`` holds the same figures
from the same images without it. The reference's robot + stereo system measured 2.83 mm
(SD 1.17), §4.2.4.2.

Families: ``thesis`` (the 10 test setups of Tables 5-1 and 5-2 each; the demonstration
setups are left out, since the calibration scene holds knife, fork and placemat at their
demonstration poses),
``random`` (seeded random layouts of the known models), ``touching`` (objects against
each other and a block standing on the placemat), ``shadow`` (objects close behind the
bottle, in the part of the platform it hides from most views), ``distractor`` (a box the robot does not know, among known objects). Known
objects: the seed features plus spoon and spatula as if taught once, all from the
calibration scene ``workcell`` (:mod:`teachbot.hardware.calibration`), on which nothing
here measures.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.transform import Rotation

REFERENCE_MM = 2.83
RANDOM_SETUPS = 20
DISTRACTOR_SETUPS = 8
GATE = 0.04  # m: a detection further from every object is none of them
TARGETS = {"detection_rate": 0.99, "identification_rate": 0.98, "unknown_named": 0, "position_error_mm": 2.0,
           "yaw_error_deg": 0.5}
_ROUND = {"bottle", "cup"}
_UNKNOWN = {"box"}  # models the robot's knowledge does not hold
_HALF_TURN = {"placemat"}
FAMILIES = ("thesis", "random", "touching", "shadow", "distractor")


def _yawed(model: str, x: float, y: float, yaw_deg: float):
    from teachbot.hardware.scene import PLATFORM_TOP_Z, SceneObject

    q = Rotation.from_euler("z", yaw_deg, degrees=True).as_quat()
    return SceneObject(None if model in _UNKNOWN else model, model, (x, y, PLATFORM_TOP_Z, *map(float, q)))


def _scene(objects, name: str):
    from teachbot.hardware.scene import Scene, load_scene, platform_object

    return Scene([platform_object(), *objects], load_scene("lay_out_table_demo").robot_start, name)


def _beside(x: float, y: float, yaw_deg: float, along: float, across: float) -> tuple[float, float]:
    """The point ``along``, ``across`` (m) in the frame of an object at x, y turned by yaw."""
    a = math.radians(yaw_deg)
    return x + along * math.cos(a) - across * math.sin(a), y + along * math.sin(a) + across * math.cos(a)


def _random_scene(rng, index: int, models=("knife", "fork", "spoon", "spatula", "placemat", "bottle", "cup"),
                  extra: tuple[str, ...] = (), name: str = "random"):
    from teachbot.hardware.models import model_spec

    chosen = list(rng.choice(list(models), size=int(rng.integers(3, 6)), replace=False)) + list(extra)
    placed: list[tuple[float, float, float]] = []
    objects = []
    for model in chosen:
        radius = math.hypot(*model_spec(model).footprint) / 2
        for _ in range(200):
            x, y = rng.uniform(0.45, 0.80), rng.uniform(-0.45, 0.45)
            if all(math.hypot(x - px, y - py) > radius + pr + 0.02 for px, py, pr in placed):
                break
        else:
            continue
        placed.append((x, y, radius))
        yaw = rng.uniform(-90, 90) if model == "placemat" else rng.uniform(-180, 180)
        objects.append(_yawed(model, x, y, float(yaw)))
    return _scene(objects, f"{name}_{index}")


def _touching_scenes(rng, count: int = 6):
    """Objects against each other (0.5 mm apart): the cup against the bottle, a block's side
    against the cup or the bottle, the box against a block's end, a block on the placemat."""
    from dataclasses import replace

    from teachbot.hardware.models import BLOCK_SIZE, BOTTLE_RADIUS, BOX_SIZE, CUP_RADIUS, PLACEMAT_SIZE

    half_w, half_l = BLOCK_SIZE[1] / 2, BLOCK_SIZE[0] / 2
    gap = 0.0005
    scenes = []
    for k in range(count):
        x, y = float(rng.uniform(0.55, 0.70)), float(rng.uniform(-0.30, 0.05))
        yaw = float(rng.uniform(-60, 60))
        side = 1 if k % 2 == 0 else -1
        utensil, other = (("knife", "fork"), ("fork", "spoon"), ("spatula", "knife"))[k % 3]
        objects = [_yawed(utensil, x, y, yaw)]
        cx, cy = _beside(x, y, yaw, 0.02, side * (half_w + CUP_RADIUS + gap))  # cup against the long side
        objects.append(_yawed("cup", cx, cy, float(rng.uniform(-180, 180))))
        a = math.radians(float(rng.uniform(0, 360)))  # the bottle against the cup, from any side but the block's
        a = math.atan2(cy - y, cx - x) + (a % math.radians(120)) - math.radians(60)
        r = CUP_RADIUS + BOTTLE_RADIUS + gap
        objects.append(_yawed("bottle", cx + r * math.cos(a), cy + r * math.sin(a), 0.0))
        bx, by = _beside(x, y, yaw, -(half_l + BOX_SIZE[0] / 2 + gap), 0.0)  # the box against the block's end
        objects.append(_yawed("box", bx, by, yaw))
        # a second block standing on the placemat, near its corner (a block half on it would
        # stand tilted, its bottom's centre hidden)
        px, py = float(rng.uniform(0.50, 0.62)), float(rng.uniform(0.20, 0.32))
        pyaw = float(rng.uniform(-30, 30))
        objects.append(_yawed("placemat", px, py, pyaw))
        ox, oy = _beside(px, py, pyaw, PLACEMAT_SIZE[0] / 2 - 0.09, PLACEMAT_SIZE[1] / 2 - 0.09)
        other_obj = _yawed(other, ox, oy, pyaw + float(rng.uniform(60, 120)))
        # (dropped from just under the mat's top: the workcell would put a support under an
        # object placed higher than 3 mm above the platform)
        objects.append(replace(other_obj, pose=(*other_obj.pose[:2], other_obj.pose[2] + 0.0029,
                                                *other_obj.pose[3:])))
        scenes.append(_scene(objects, f"touching_{k + 1}"))
    return scenes


def _shadow_scenes(rng, count: int = 6):
    """An object just behind the tall bottle as the robot looks, in the part of the platform
    the bottle hides from the outward-looking views: a block across the line of sight, the
    cup, or a corner of the placemat (lying across the line of sight)."""
    from teachbot.hardware.models import BLOCK_SIZE, BOTTLE_RADIUS, CUP_RADIUS, PLACEMAT_SIZE

    scenes = []
    for k in range(count):
        kind = ("block", "cup", "placemat")[k % 3]
        near = kind == "placemat"  # the placemat reaches far out: the bottle stands nearer
        bx = float(rng.uniform(0.45, 0.52) if near else rng.uniform(0.60, 0.68))
        by = float(rng.uniform(-0.25, 0.25))
        out = math.atan2(by, bx)  # away from the robot
        ux, uy, lx, ly = math.cos(out), math.sin(out), -math.sin(out), math.cos(out)
        objects = [_yawed("bottle", bx, by, 0.0)]
        behind = BOTTLE_RADIUS + 0.012
        if kind == "block":
            d = behind + BLOCK_SIZE[1] / 2
            objects.append(_yawed(("knife", "fork")[k // 3 % 2], bx + d * ux, by + d * uy,
                                  math.degrees(out) + 90 + float(rng.uniform(-20, 20))))
        elif kind == "cup":
            d = behind + CUP_RADIUS
            objects.append(_yawed("cup", bx + d * ux, by + d * uy, 0.0))
        else:
            half_x, half_y = PLACEMAT_SIZE[0] / 2, PLACEMAT_SIZE[1] / 2
            side = 1 if k // 3 % 2 == 0 else -1
            d, lateral = behind + half_y, side * (half_x - 0.04)
            objects.append(_yawed("placemat", bx + d * ux + lateral * lx, by + d * uy + lateral * ly,
                                  math.degrees(out) + 90))
        scenes.append(_scene(objects, f"shadow_{k + 1}"))
    return scenes


def setups(quick: bool = False) -> list[tuple[str, object]]:
    """(family, scene) pairs of the benchmark; ``quick``: one touching setup with the distractor."""
    from teachbot.hardware.scene import load_scene

    rng = np.random.default_rng(2024)
    if quick:
        return [("touching", _touching_scenes(rng, 1)[0])]
    # the 20 test setups; not the demonstration setups, whose knife, fork and placemat stand
    # where the calibration scene has them
    out = [("thesis", load_scene(f"{task}_setup_{i}")) for task in ("lay_out_table", "pour_liquid")
           for i in range(1, 11)]
    out += [("random", _random_scene(rng, i)) for i in range(RANDOM_SETUPS)]
    out += [("touching", s) for s in _touching_scenes(rng)]
    out += [("shadow", s) for s in _shadow_scenes(rng)]
    out += [("distractor", _random_scene(rng, i, extra=("box",), name="distractor")) for i in range(DISTRACTOR_SETUPS)]
    return out


def _yaw_gap(a, b, model: str) -> float:
    ya = Rotation.from_quat(a[3:]).as_euler("xyz")[2]
    yb = Rotation.from_quat(b[3:]).as_euler("xyz")[2]
    period = math.pi if model in _HALF_TURN else 2 * math.pi
    return abs((ya - yb + period / 2) % period - period / 2)


def judge(truths: list[tuple[str, tuple]], detections) -> dict:
    """Match ``detections`` (DetectedObject) to ``truths`` ((model, true pose)) by position.

    The platform is judged apart: the largest detection (by footprint area) against it."""
    objects = [(m, p) for m, p in truths if m != "platform"]
    platform = [p for m, p in truths if m == "platform"]
    table = max(detections, key=lambda o: o.features.area, default=None)
    table = table if table is not None and table.features.area > 0.2 else None
    small = [o for o in detections if o is not table]
    cost = np.full((len(objects), len(small)), 1e3)
    for i, (_, truth) in enumerate(objects):
        for j, obj in enumerate(small):
            d = math.dist(obj.pose[:2], truth[:2])
            if d < GATE:
                cost[i, j] = d
    matched: dict[int, int] = {}
    if objects and small:
        rows, cols = linear_sum_assignment(cost)
        matched = {int(i): int(j) for i, j in zip(rows, cols) if cost[i, j] < GATE}
    found = []
    for i, (model, truth) in enumerate(objects):
        entry = {"model": model, "detected": i in matched}
        if i in matched:
            obj = small[matched[i]]
            expected = None if model in _UNKNOWN else model
            entry.update(name=obj.name, named_right=obj.name == expected,
                         position_error_mm=float(np.linalg.norm(np.subtract(obj.pose[:3], truth[:3]))) * 1000)
            if model not in _ROUND and model not in _UNKNOWN:
                entry["yaw_error_deg"] = math.degrees(_yaw_gap(obj.pose, truth, model))
        else:
            entry.update(name=None, named_right=False)
        found.append(entry)
    out = {"objects": found, "spurious": len(small) - len(matched)}
    if platform:
        out["table"] = {"detected": table is not None, "named_right": table is not None and table.name == "table",
                        "position_error_mm": None if table is None else
                        float(math.dist(table.pose[:2], platform[0][:2])) * 1000}
    return out


def summarize(judged: list[dict]) -> dict:
    """The brief's keys over the judged setups."""
    found = [f for j in judged for f in j["objects"]]
    total = len(found)
    pos = [f["position_error_mm"] for f in found if "position_error_mm" in f]
    yaw = [f["yaw_error_deg"] for f in found if "yaw_error_deg" in f]
    unknown = [f for f in found if f["model"] in _UNKNOWN]
    tables = [j["table"] for j in judged if "table" in j]
    return {
        "detection_rate": sum(f["detected"] for f in found) / total if total else 0.0,
        "identification_rate": sum(f["named_right"] for f in found) / total if total else 0.0,
        "unknown_named": sum(1 for f in unknown if f["detected"] and f["name"] is not None),
        "position_error_mm": float(np.mean(pos)) if pos else None,
        "yaw_error_deg": float(np.mean(yaw)) if yaw else None,
        "position_error_p90_mm": float(np.percentile(pos, 90)) if pos else None,
        "yaw_error_median_deg": float(np.median(yaw)) if yaw else None,
        "yaw_flips": int(sum(1 for e in yaw if e > 90)),
        "objects": total,
        "unknown_objects": len(unknown),
        "spurious": int(sum(j["spurious"] for j in judged)),
        "table_detected": sum(t["detected"] for t in tables) / len(tables) if tables else None,
        "table_named": sum(t["named_right"] for t in tables) / len(tables) if tables else None,
        "table_position_error_mm": float(np.mean([t["position_error_mm"] for t in tables if t["detected"]]))
        if any(t["detected"] for t in tables) else None,
        "setups": len(judged),
    }


def known_features(quick: bool = False) -> dict:
    """What the robot knows: the seed features, plus spoon and spatula as if taught once
    (both from the calibration scene). The quick run's setup holds neither spoon nor
    spatula, so it takes the seed features alone and spares the calibration exploration."""
    if quick:
        from teachbot.hardware.vision import seed_features

        return seed_features()
    from teachbot.hardware.calibration import reference_features

    return reference_features(("table", "knife", "fork", "placemat", "bottle", "cup", "spoon", "spatula"))


def measure(args) -> dict:
    from dataclasses import replace

    from teachbot.hardware.arm import SimulatedArm
    from teachbot.hardware.vision import VisionAgent, VisionConfig
    from teachbot.hardware.workcell import Workcell, WorkcellConfig

    quick = bool(getattr(args, "quick", False))
    started = time.perf_counter()
    known = known_features(quick)
    judged_on: dict[str, list[dict]] = {f: [] for f in FAMILIES}
    judged_off: dict[str, list[dict]] = {f: [] for f in FAMILIES}
    per_setup = []
    explore_seconds = []
    for k, (family, scene) in enumerate(setups(quick)):
        with Workcell(WorkcellConfig(beads=0), scene) as cell:
            arm = SimulatedArm(cell)
            noisy = VisionAgent(arm, VisionConfig(seed=k))
            quiet = VisionAgent(arm, replace(VisionConfig(seed=k), noise_position=0.0, noise_yaw=0.0))
            t0 = time.perf_counter()
            views = noisy.gather_views()
            on = noisy.detect(views, known)
            explore_seconds.append(time.perf_counter() - t0)
            off = quiet.detect(views, known)
            truths = [(b.scene_object.model, cell.object_pose(b)) for b in cell.bodies]
        j_on, j_off = judge(truths, on.objects), judge(truths, off.objects)
        judged_on[family].append(j_on)
        judged_off[family].append(j_off)
        per_setup.append({"setup": scene.name, "family": family, **{k: v for k, v in j_on.items()}})
        hits = sum(f["detected"] for f in j_on["objects"])
        named = sum(f["named_right"] for f in j_on["objects"])
        print(f"vision: {scene.name}: {hits} of {len(j_on['objects'])} detected, {named} named right, "
              f"{j_on['spurious']} spurious", file=sys.stderr)
    every_on = [j for f in FAMILIES for j in judged_on[f]]
    every_off = [j for f in FAMILIES for j in judged_off[f]]
    result = summarize(every_on)
    result["noise_off"] = summarize(every_off)
    result["families"] = {f: {**summarize(judged_on[f]), "noise_off": summarize(judged_off[f])}
                          for f in FAMILIES if judged_on[f]}
    result.update(reference_position_error_mm=REFERENCE_MM, targets=TARGETS, quick=quick, per_setup=per_setup,
                  explore_seconds_mean=float(np.mean(explore_seconds)), seconds=time.perf_counter() - started)
    return result


def report(result: dict) -> str:
    def num(v, fmt="{:.2f}"):
        return "n/a" if v is None else fmt.format(v)

    lines = [f"vision over {result['setups']} setups ({result['objects']} objects, {result['unknown_objects']} "
             f"unknown), colour and depth only; noise on (off):",
             f"  {'family':11s} {'setups':>6s} {'detected':>15s} {'named right':>15s} {'unknown named':>13s} "
             f"{'mm':>13s} {'deg':>13s} {'spurious':>8s}"]
    rows = [(f, result["families"][f]) for f in result["families"]] + [("all", result)]
    for name, r in rows:
        off = r["noise_off"]
        lines.append(
            f"  {name:11s} {r['setups']:6d} {num(r['detection_rate'] * 100, '{:6.1f}')} % "
            f"({num(off['detection_rate'] * 100, '{:5.1f}')}) {num(r['identification_rate'] * 100, '{:6.1f}')} % "
            f"({num(off['identification_rate'] * 100, '{:5.1f}')}) {r['unknown_named']:6d} ({off['unknown_named']:d})    "
            f"{num(r['position_error_mm'], '{:5.2f}')} ({num(off['position_error_mm'], '{:5.2f}')}) "
            f"{num(r['yaw_error_deg'], '{:5.2f}')} ({num(off['yaw_error_deg'], '{:5.2f}')}) {r['spurious']:8d}")
    lines.append(f"  targets: >= 99 % detected, >= 98 % named right, 0 unknown named, <= 2 mm, <= 0.5 deg "
                 f"(reference robot+stereo system: {REFERENCE_MM} mm)")
    lines.append(f"  table: detected {num(result['table_detected'] * 100, '{:.0f}')} %, named "
                 f"{num(result['table_named'] * 100, '{:.0f}')} %, centre off by "
                 f"{num(result['table_position_error_mm'])} mm; one exploration "
                 f"{num(result['explore_seconds_mean'], '{:.1f}')} s")
    return "\n".join(lines)
