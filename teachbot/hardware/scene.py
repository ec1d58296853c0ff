"""Workcell scenes: what stands where before a task starts (§5.2.1–5.2.2, §5.2.4).

A scene comes either from a ``teachbot-scene/1`` file or, by name, from the
demonstration and test setups of the reference's Tables 5-1 and 5-2
(``teachbot/data/thesis_setups.json``). This module is pure Python: it knows no
simulator, so the dialogue, the learner and the demonstration generator can all
read scenes.

Conventions (all SI):

* A pose is ``(x, y, z, qx, qy, qz, qw)`` in metres in the robot base (= world)
  frame, quaternion in scipy's order.
* An object's pose is the centre of its **bottom face** (the point where it rests
  on its support), z up, x along the object's long side (the blade of a knife, the
  long edge of a placemat). The platform's ("table") pose is the centre of the
  bottom of its legs; its top surface is :data:`PLATFORM_TOP_Z` above.
* ``robot_start`` is the pose of the tool frame (Fig 4-7b: X along the approach
  direction) the arm starts from.

Named scenes built from the thesis data:

* ``lay_out_table_demo``, ``lay_out_table_setup_N`` (N = 1..10),
  ``pour_liquid_demo``, ``pour_liquid_setup_N`` (N = 1..10) and ``workcell``
  (every model of the workcell at once, for exploration and object teaching).
* The thesis gives each object's position in mm and its orientation as rotations
  (alpha, beta, gamma) in degrees about the world x, y, z axes (extrinsic, scipy
  ``"xyz"``); a test setup adds its differences to the demonstration pose.
* The z the thesis reports is what its vision system measured on the object, not
  the height of the object's bottom face. The simulated objects therefore stand on
  the platform: z = :data:`PLATFORM_TOP_Z` plus the setup's dz when dz is at least
  :data:`RAISED_SUPPORT_MIN_DZ` (the thesis' "raised support", 45–80 mm), else
  plus nothing (smaller dz are measurement scatter). The workcell puts a support
  block under any object that rests above the platform top.
* Every named scene also holds the platform, name ``"table"``, model
  ``"platform"``, at the pose of Table 5-2 ((580, 0) mm; the thesis pre-set it).
  Lay out Table's setups list no table, but its objects stand on it; it is the
  target of "place the bottle onto the table".
* Nothing else is added: the Lay out Table scenes hold knife, fork, placemat; the
  Pour Liquid scenes hold bottle and cup, as in the tables.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scipy.spatial.transform import Rotation

from teachbot.errors import FormatError, TeachbotError
from teachbot.hardware.models import PLATFORM_TOP_Z, PLATFORM_XY, known_models

Pose = tuple[float, float, float, float, float, float, float]

SCENE_FORMAT = "teachbot-scene/1"
SETUPS_FORMAT = "teachbot-thesis-setups/1"

#: A setup's dz at or above this is a raised support, below it measurement scatter.
RAISED_SUPPORT_MIN_DZ = 0.020

#: A scene file's limits: more objects slow every control period down; objects are somewhere on the
#: robot's table (the base at the origin), resting on it or on the platform, never below it.
MAX_SCENE_OBJECTS = 40
MAX_OBJECT_DISTANCE = 1.5  # m from the robot's base, horizontally
OBJECT_Z_RANGE = (-0.005, 0.6)  # m, the bottom face's height

_TASK_KEYS = {"lay_out_table": ("knife", "fork", "placemat"), "pour_liquid": ("bottle", "cup")}

_SETUPS_PATH = Path(__file__).resolve().parent.parent / "data" / "thesis_setups.json"


@dataclass(frozen=True)
class SceneObject:
    """One object of a scene; ``name`` is None for an object without a known name."""

    name: str | None
    model: str
    pose: Pose


@dataclass(frozen=True)
class Scene:
    """The objects of a workcell layout and the arm's starting tool pose."""

    objects: list[SceneObject]
    robot_start: Pose
    name: str = ""

    def find(self, name: str) -> SceneObject | None:
        """The first object called ``name`` (or of model ``name``), if any."""
        for obj in self.objects:
            if obj.name == name:
                return obj
        for obj in self.objects:
            if obj.model == name:
                return obj
        return None

    def to_dict(self) -> dict[str, Any]:
        """The ``teachbot-scene/1`` JSON object of this scene."""
        return {
            "format": SCENE_FORMAT,
            "objects": [{"name": o.name, "model": o.model, "pose": list(o.pose)} for o in self.objects],
            "robot_start": list(self.robot_start),
        }

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n", encoding="utf-8")


# --------------------------------------------------------------------------- files


def _pose_from_json(value: Any, path: str, key: str) -> Pose:
    if not isinstance(value, (list, tuple)) or len(value) != 7:
        raise FormatError(path, key, "must be a list of 7 numbers (x, y, z, qx, qy, qz, qw)")
    try:
        numbers = [float(v) for v in value]
    except (TypeError, ValueError):
        raise FormatError(path, key, "must hold numbers only") from None
    if not all(math.isfinite(v) for v in numbers):
        raise FormatError(path, key, "must hold finite numbers")
    norm = math.sqrt(sum(v * v for v in numbers[3:]))
    if norm < 1e-9:
        raise FormatError(path, key, "has a zero quaternion")
    return tuple(numbers[:3] + [v / norm for v in numbers[3:]])  # type: ignore[return-value]


def scene_from_dict(data: Any, path: str = "<scene>", name: str = "") -> Scene:
    """Validate a ``teachbot-scene/1`` object; errors name ``path`` and the key."""
    if not isinstance(data, dict):
        raise FormatError(path, "format", "is missing (the file is not a JSON object)")
    if data.get("format") != SCENE_FORMAT:
        problem = "is missing" if "format" not in data else f"must be '{SCENE_FORMAT}'"
        raise FormatError(path, "format", problem)
    raw_objects = data.get("objects")
    if not isinstance(raw_objects, list):
        raise FormatError(path, "objects", "is missing" if "objects" not in data else "must be a list")
    if len(raw_objects) > MAX_SCENE_OBJECTS:
        raise FormatError(path, "objects", f"holds {len(raw_objects)} objects; a scene may hold at most "
                                           f"{MAX_SCENE_OBJECTS}")
    models = known_models()
    objects: list[SceneObject] = []
    names: set[str] = set()
    for i, raw in enumerate(raw_objects):
        where = f"objects[{i}]"
        if not isinstance(raw, dict):
            raise FormatError(path, where, "must be an object")
        model = raw.get("model")
        if not isinstance(model, str) or not model:
            raise FormatError(path, where + ".model", "is missing" if "model" not in raw else "must be a text")
        if model not in models:
            raise FormatError(path, where + ".model", f"is '{model[:40]}', which the workcell does not know "
                                                      f"(it knows {', '.join(models)})")
        obj_name = raw.get("name")
        if obj_name is not None and (not isinstance(obj_name, str) or len(obj_name) > 80):
            raise FormatError(path, where + ".name", "must be a text (of at most 80 characters) or null")
        if obj_name and obj_name in names:
            raise FormatError(path, where + ".name", f"'{obj_name}' names two objects")
        names.add(obj_name or "")
        if "pose" not in raw:
            raise FormatError(path, where + ".pose")
        pose = _pose_from_json(raw["pose"], path, where + ".pose")
        if math.hypot(pose[0], pose[1]) > MAX_OBJECT_DISTANCE:
            raise FormatError(path, where + ".pose", f"puts the {model} {math.hypot(pose[0], pose[1]):.3g} m from "
                                                     f"the robot; objects stand within {MAX_OBJECT_DISTANCE} m of it")
        if not OBJECT_Z_RANGE[0] <= pose[2] <= OBJECT_Z_RANGE[1]:
            raise FormatError(path, where + ".pose", f"puts the {model}'s bottom at z = {pose[2]:.3g} m; it must "
                                                     f"rest between {OBJECT_Z_RANGE[0]} and {OBJECT_Z_RANGE[1]} m")
        objects.append(SceneObject(obj_name or None, model, pose))
    if "robot_start" not in data:
        raise FormatError(path, "robot_start")
    robot_start = _pose_from_json(data["robot_start"], path, "robot_start")
    return Scene(objects, robot_start, name)


def _read_scene_file(path: Path) -> Scene:
    from teachbot.jsonfile import read_json_file

    return scene_from_dict(read_json_file(path, "scene"), str(path), path.stem)


# --------------------------------------------------------------------------- thesis setups


def _thesis_pose(xyz_mm: list[float], abg_deg: list[float]) -> Pose:
    quat = Rotation.from_euler("xyz", abg_deg, degrees=True).as_quat()
    return (xyz_mm[0] / 1000.0, xyz_mm[1] / 1000.0, xyz_mm[2] / 1000.0, *map(float, quat))  # type: ignore[return-value]


def _resting_pose(xyz_mm: list[float], abg_deg: list[float], dz_mm: float) -> Pose:
    """Object pose on the platform, raised when the setup says so (module docstring)."""
    dz = dz_mm / 1000.0
    raise_by = dz if dz >= RAISED_SUPPORT_MIN_DZ else 0.0
    pose = _thesis_pose(xyz_mm, abg_deg)
    return (pose[0], pose[1], PLATFORM_TOP_Z + raise_by, *pose[3:])  # type: ignore[return-value]


def platform_object() -> SceneObject:
    """The platform ("table") as every named scene holds it."""
    return SceneObject("table", "platform", (PLATFORM_XY[0], PLATFORM_XY[1], 0.0, 0.0, 0.0, 0.0, 1.0))


def _load_setups(path: Path = _SETUPS_PATH) -> dict[str, Any]:
    data = json.loads(path.read_text(encoding="utf-8"))
    if data.get("format") != SETUPS_FORMAT:
        raise FormatError(path, "format", f"must be '{SETUPS_FORMAT}'")
    return data


def _num_list(value: Any, path: Path, key: str, n: int) -> list[float]:
    if not isinstance(value, list) or len(value) != n:
        raise FormatError(path, key, f"must be a list of {n} numbers")
    try:
        return [float(v) for v in value]
    except (TypeError, ValueError):
        raise FormatError(path, key, "must hold numbers only") from None


def _thesis_scene(task: str, setup_id: int | None, path: Path = _SETUPS_PATH) -> Scene:
    data = _load_setups(path)
    if task not in data:
        raise FormatError(path, task)
    demo = data[task].get("demonstration")
    if not isinstance(demo, dict):
        raise FormatError(path, f"{task}.demonstration")
    deltas: dict[str, Any] = {}
    if setup_id is not None:
        setups = data[task].get("setups")
        if not isinstance(setups, list):
            raise FormatError(path, f"{task}.setups")
        match = [s for s in setups if isinstance(s, dict) and s.get("id") == setup_id]
        if not match:
            raise TeachbotError(f"there is no setup {setup_id} for {task.replace('_', ' ')}.")
        deltas = match[0]

    def absolute(key: str) -> tuple[list[float], list[float], float]:
        base = _num_list(demo.get(key), path, f"{task}.demonstration.{key}", 6)
        d = deltas.get(key, {"d_xyz_mm": [0, 0, 0], "d_abg_deg": [0, 0, 0]})
        where = f"{task}.setups[{setup_id}].{key}"
        dxyz = _num_list(d.get("d_xyz_mm") if isinstance(d, dict) else None, path, where + ".d_xyz_mm", 3)
        dabg = _num_list(d.get("d_abg_deg") if isinstance(d, dict) else None, path, where + ".d_abg_deg", 3)
        xyz = [base[i] + dxyz[i] for i in range(3)]
        abg = [base[3 + i] + dabg[i] for i in range(3)]
        return xyz, abg, dxyz[2]

    objects = [platform_object()]
    for key in _TASK_KEYS[task]:
        xyz, abg, dz = absolute(key)
        objects.append(SceneObject(key, key, _resting_pose(xyz, abg, dz)))
    objects = _clear_of_raised_supports(objects)
    xyz, abg, _ = absolute("robot_start")
    suffix = "demo" if setup_id is None else f"setup_{setup_id}"
    return Scene(objects, _thesis_pose(xyz, abg), f"{task}_{suffix}")


SUPPORT_MARGIN = 0.01  # m: a raised object's support reaches this far beyond its footprint (the workcell's)


def _footprint_overlap(a: SceneObject, b: SceneObject, margin: float) -> bool:
    """Whether ``a``'s footprint reaches into ``b``'s grown by ``margin`` (sampled on a's footprint)."""
    import numpy as np

    from teachbot.hardware.models import model_spec

    def frame(o: SceneObject):
        yaw = Rotation.from_quat(o.pose[3:]).as_euler("xyz")[2]
        return np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]), np.array(o.pose[:2])

    (ra, ca), (rb, cb) = frame(a), frame(b)
    ax, ay = model_spec(a.model).footprint
    bx, by = model_spec(b.model).footprint
    grid = np.array([[x, y] for x in np.linspace(-ax / 2, ax / 2, 17) for y in np.linspace(-ay / 2, ay / 2, 7)])
    local = (grid @ ra.T + ca - cb) @ rb
    return bool(((np.abs(local[:, 0]) <= bx / 2 + margin) & (np.abs(local[:, 1]) <= by / 2 + margin)).any())


def _clear_of_raised_supports(objects: list[SceneObject]) -> list[SceneObject]:
    """The reference's coordinates put a raised object partly over another raised object's support in
    one setup (Table 5-1, setup 9: the knife 40 % over the raised placemat, whose support is 6 mm
    higher than the knife's), where the simulated block could only stand tilted on that support's
    edge. Such an object is moved by the shortest shift (5 mm steps, 24 directions) that clears its
    footprint of the other's support, so it stands as the reference's measured heights say it stood:
    beside the other object, not on it."""
    out = list(objects)
    raised = [i for i, o in enumerate(out) if o.model != "platform" and o.pose[2] - PLATFORM_TOP_Z > 0.003]
    for i in raised:
        for j in raised:
            if i == j or out[j].pose[2] <= out[i].pose[2] or not _footprint_overlap(out[i], out[j], SUPPORT_MARGIN):
                continue  # only a higher support tilts an object that reaches over it
            a = out[i]
            for step in range(1, 41):
                moved = [SceneObject(a.name, a.model, (a.pose[0] + 0.005 * step * math.cos(t),
                                                       a.pose[1] + 0.005 * step * math.sin(t), *a.pose[2:]))
                         for t in (k * math.pi / 12 for k in range(24))]
                clear = [m for m in moved if not _footprint_overlap(m, out[j], SUPPORT_MARGIN)]
                if clear:
                    out[i] = clear[0]
                    break
    return out


def _workcell_scene() -> Scene:
    """Every model at once, laid out without overlaps within the arm's reach."""
    z = PLATFORM_TOP_Z

    def yawed(x: float, y: float, yaw_deg: float) -> Pose:
        q = Rotation.from_euler("z", yaw_deg, degrees=True).as_quat()
        return (x, y, z, *map(float, q))  # type: ignore[return-value]

    objects = [
        platform_object(),
        SceneObject("knife", "knife", yawed(0.600, 0.186, 1.0)),
        SceneObject("fork", "fork", yawed(0.601, 0.282, 0.0)),
        SceneObject(None, "spoon", yawed(0.400, 0.330, 10.0)),
        SceneObject(None, "spatula", yawed(0.400, 0.160, -8.0)),
        SceneObject("placemat", "placemat", yawed(0.536, -0.316, 44.0)),
        SceneObject("bottle", "bottle", yawed(0.740, 0.040, -3.0)),
        SceneObject("cup", "cup", yawed(0.760, -0.110, -2.0)),
    ]
    return Scene(objects, _thesis_pose([489, 0, 446], [0, 50, 0]), "workcell")


def list_scene_names() -> list[str]:
    """Every scene ``load_scene`` accepts by name."""
    names = []
    for task in _TASK_KEYS:
        names.append(f"{task}_demo")
        names.extend(f"{task}_setup_{i}" for i in range(1, 11))
    names.append("workcell")
    return names


def load_scene(name_or_path: str | Path) -> Scene:
    """A scene by name (see :func:`list_scene_names`) or from a ``teachbot-scene/1`` file."""
    text = str(name_or_path).strip()
    for task in _TASK_KEYS:
        if text == f"{task}_demo":
            return _thesis_scene(task, None)
        prefix = f"{task}_setup_"
        if text.startswith(prefix) and text[len(prefix):].isdigit():
            return _thesis_scene(task, int(text[len(prefix):]))
    if text == "workcell":
        return _workcell_scene()
    path = Path(name_or_path)
    if path.is_file():
        return _read_scene_file(path)
    if path.suffix == ".json" or "/" in text or "\\" in text:
        raise TeachbotError(f"cannot find the scene file {path}.")
    raise TeachbotError(
        f"there is no scene called '{text}'; try lay_out_table_demo, lay_out_table_setup_1 to 10, "
        "pour_liquid_demo, pour_liquid_setup_1 to 10, workcell, or the path of a scene file."
    )


__all__ = [
    "PLATFORM_TOP_Z",
    "Pose",
    "Scene",
    "SceneObject",
    "list_scene_names",
    "load_scene",
    "platform_object",
    "scene_from_dict",
]
