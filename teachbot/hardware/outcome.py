"""Physical outcomes read from the simulator's ground truth, for transcripts' ``@expect`` lines.

This is the one place outside the benchmarks that reads where objects really are: it is the
examiner, not the robot. Nothing that perceives or decides may call it.

* :func:`placement` — whether an object rests on a target (touching it, not held, above its
  footprint) and how far its pose relative to the target is from the taught one (the
  relative pose at the end of the demonstration), allowing for the target's symmetry.
* :func:`beads_fraction` — the share of the beads inside a container.
* :func:`tilt` — how far an object's vertical axis leans, and whether it rests on something.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from teachbot.errors import TeachbotError
from teachbot.hardware.models import YAW_PERIOD
from teachbot.hardware.workcell import Body, Workcell

Pose = tuple[float, ...]
TOUCHING = 0.002  # m: surfaces this close touch (contacts exist only after a physics step)


@dataclass(frozen=True)
class Placement:
    resting: bool  # touches the target, is not held, and its centre is above the target's footprint
    position_mm: float | None  # distance of its pose in the target's frame from the taught one
    yaw_deg: float | None  # the same for the rotation (the smallest over the target's symmetry)
    height_mm: float  # of its frame above the target's frame


def _body(workcell: Workcell, name: str) -> Body:
    body = workcell.body(name)
    if body is None:
        raise TeachbotError(f"there is no {name} in the workcell.")
    return body


def _relative(frame: Pose, pose: Pose) -> tuple[np.ndarray, Rotation]:
    r = Rotation.from_quat(frame[3:7])
    return r.inv().apply(np.subtract(pose[:3], frame[:3])), r.inv() * Rotation.from_quat(pose[3:7])


def placement(workcell: Workcell, obj: str, target: str, taught: dict[str, Pose] | None) -> Placement:
    """Where ``obj`` is against ``target`` now, and against the taught relation (``taught``: the
    ground-truth poses at the end of the demonstration; None: no difference is measured)."""
    body, support = _body(workcell, obj), _body(workcell, target)
    pose, frame = workcell.object_pose(body), workcell.object_pose(support)
    p = workcell.p
    touching = bool(p.getClosestPoints(body.uid, support.uid, TOUCHING, physicsClientId=workcell.client))
    held = any(workcell.touching(body))
    local, rot = _relative(frame, pose)
    half = np.asarray(support.spec.footprint) / 2
    above = bool(abs(local[0]) <= half[0] and abs(local[1]) <= half[1])
    mm = deg = None
    if taught is not None and obj in taught and target in taught:
        taught_local, taught_rot = _relative(taught[target], taught[obj])
        period = YAW_PERIOD.get(support.spec.model)
        turns = [0.0] if period is None else [k * period for k in range(int(round(2 * math.pi / period)))]
        best = None
        for turn in turns:  # the target turned by its symmetry is the same target
            spin = Rotation.from_euler("z", turn)
            d = float(np.linalg.norm(local - spin.apply(taught_local))) * 1000.0
            a = math.degrees(((spin * taught_rot).inv() * rot).magnitude())
            if best is None or d + a < best[0] + best[1]:
                best = (d, a)
        mm, deg = best
    return Placement(touching and not held and above, mm, deg, float(local[2]) * 1000.0)


def beads_fraction(workcell: Workcell, container: str) -> float:
    """The share of the simulated beads inside ``container`` (0 when there are none)."""
    _body(workcell, container)
    return workcell.beads_in(container) / len(workcell.beads) if workcell.beads else 0.0


def tilt(workcell: Workcell, obj: str) -> tuple[float, bool]:
    """(degrees its vertical axis leans, whether something other than the hand supports it)."""
    body = _body(workcell, obj)
    up = Rotation.from_quat(workcell.object_pose(body)[3:7]).apply([0.0, 0.0, 1.0])
    lean = math.degrees(math.acos(max(-1.0, min(1.0, float(up[2])))))
    return lean, workcell.support_force(body) > 0.1 and not any(workcell.touching(body))


def ground_truth(workcell: Workcell) -> dict[str, Pose]:
    """Every named object's pose now (kept at the end of a demonstration as the taught placement)."""
    return {b.scene_object.name: workcell.object_pose(b) for b in workcell.bodies if b.scene_object.name}
